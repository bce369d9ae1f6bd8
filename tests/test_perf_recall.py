"""``gslbench perf recall`` (``gslbench.benchmark.perf.recall``) on a tiny synthetic input."""

from __future__ import annotations

import numpy as np
import pytest

from gslbench.benchmark.cli.main import main as cli_main
from gslbench.benchmark.perf.recall import Variant, chosen_variants, default_variants, format_row, main, measure, parse_sizes
from gslbench.datasets.errors import InputError
from gslbench.methods.drift.classifier import DriftMatchClassifier
from gslbench.methods.tiny_rooms import tiny_rooms


def test_perf_recall_measures_each_variant_on_nested_room_subsets():
    train_runs, y_train, test_runs, y_test = tiny_rooms(train_per_room=3, test_per_room=2)
    variants = [
        Variant("driftmatch shortlist=0", "driftmatch", {"map_passes": 1}, {"shortlist": 0}),
        Variant("driftmatch shortlist=1", "driftmatch", {"map_passes": 1}, {"shortlist": 1}, twin="driftmatch shortlist=0"),
        Variant("scancontext", "scancontext", {}, {}),
    ]
    printed = []
    rows = measure((train_runs, y_train), (test_runs, y_test), [2, 3], 4, variants, say=printed.append)
    assert printed == rows and [(r.n_rooms, r.label) for r in rows] == [(n, v.label) for n in (2, 3) for v in variants]
    for r in rows:
        assert r.ms_per_set > 0 and r.cpu_ms_per_set > 0 and 0 <= r.accuracy <= 1 and r.fit_s > 0
    exhaustive, short, scan = rows[3:]
    assert exhaustive.recall == 1.0 and exhaustive.k == 3 and exhaustive.differs is None
    assert short.k == 1 and short.fit_s == exhaustive.fit_s  # one fit, the shortlist switched at recall
    assert scan.recall is None and scan.k is None
    # the shortlisted row's recall@1, recomputed: same rooms (all 3), same 4 sets drawn by the same seed
    rng = np.random.default_rng(0)
    rng.permutation(3)
    rng.choice(np.arange(4), 4, replace=False)  # N = 2: its 4 sets drawn
    sets = np.sort(rng.choice(np.arange(len(y_test)), 4, replace=False))
    model = DriftMatchClassifier(map_passes=1, shortlist=1).fit(DriftMatchClassifier().prepare(train_runs), y_train)
    lists = model.shortlists(model.prepare([test_runs[i] for i in sets]))
    assert short.recall == np.mean(lists[:, 0] == y_test[sets])
    assert 0 <= short.differs <= 4 and "predicted otherwise" in format_row(short)


def test_perf_recall_sizes_and_missing_buildings(tmp_path, capsys):
    assert parse_sizes(["all", "10", "30", "500"], 225) == [10, 30, 225]
    for bad in ("0", "ten"):
        with pytest.raises(InputError, match="--n"):
            parse_sizes([bad], 225)
    main(root=tmp_path / "absent")
    out = capsys.readouterr().out
    assert out.count("\n") == 1 and "not found" in out and "not measured" in out


def test_perf_recall_options_belong_to_the_recall_section(capsys):
    assert cli_main(["perf", "rfnn", "--sets", "3"]) == 2
    assert "recall section" in capsys.readouterr().err


def test_perf_recall_times_only_the_named_methods_and_refuses_unknown_ones(capsys):
    labels = [v.label for v in chosen_variants(["driftmatch"])]
    assert labels and all(label.startswith("driftmatch") for label in labels)
    assert {v.method for v in chosen_variants(["rfnn", "cnn"])} == {"rfnn", "cnn"}
    assert chosen_variants(None) == default_variants()
    with pytest.raises(InputError, match="--methods.*nosuch.*choose from"):
        chosen_variants(["driftmatch", "nosuch"])
    assert cli_main(["perf", "recall", "--methods", "nosuch"]) == 2
    assert "--methods" in capsys.readouterr().err


def test_perf_recall_repeats_keep_the_least_time_interleaved_and_refuse_none(tmp_path, monkeypatch):
    """With repeats, every variant's recall is timed that many times, the passes interleaved, the least time kept."""
    import gslbench.benchmark.perf.recall as recall

    passes = []
    timed = recall._recall_time

    def counted(est, runs):
        passes.append(type(est).__name__)
        seconds, cpu, y, X = timed(est, runs)
        return 10.0 - len(passes), 10.0 - len(passes), y, X  # each pass "faster" than the one before

    monkeypatch.setattr(recall, "_recall_time", counted)
    train_runs, y_train, test_runs, y_test = tiny_rooms(train_per_room=2, test_per_room=1)
    variants = [Variant("scancontext", "scancontext", {}, {}), Variant("driftmatch", "driftmatch", {"map_passes": 1}, {})]
    rows = measure((train_runs, y_train), (test_runs, y_test), [2], 2, variants, repeats=3)
    scan, drift = "ScanContextClassifier", "DriftMatchClassifier"
    assert passes == [scan, drift] * 3
    assert [r.cpu_ms_per_set for r in rows] == [(10.0 - 5) / 2 * 1e3, (10.0 - 6) / 2 * 1e3]  # each its last, least pass
    with pytest.raises(InputError, match="--repeat"):
        main(root=tmp_path, repeats=0)
    assert cli_main(["perf", "rfnn", "--repeat", "2"]) == 2
