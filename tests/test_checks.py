"""``gslbench.methods.checks.check_method`` and ``gslbench check``: every registered method and
the example plugin pass; a method that breaks one rule fails the check for that rule."""

from __future__ import annotations

from importlib.metadata import distribution

import pytest

import broken_methods as broken
from gslbench.benchmark.cli.main import main
from gslbench.methods.base import method_entry_points
from gslbench.methods.checks import CHECKS, check_method, run_checks

#: every check but the fresh-interpreter import probe (a few seconds each)
IN_PROCESS = tuple(c for c in CHECKS if c != "no ground-truth imports")
#: the example plugin's deliberately broken method (it raises in fit); every other registered method must pass
BROKEN_ON_PURPOSE = ("raises-in-fit",)
#: gslbench's own methods: the entry points its own distribution declares (never a hand-kept list)
BUILTIN = tuple(sorted(ep.name for ep in distribution("gslbench").entry_points if ep.group == "gslbench.methods"))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(set(method_entry_points()) - set(BROKEN_ON_PURPOSE)))
def test_every_registered_method_passes_check_method(name):
    results = check_method(method_entry_points()[name].load())
    assert [r.name for r in results] == list(CHECKS) and all(r.passed for r in results)


def test_the_registry_holds_what_is_checked():
    assert len(BUILTIN) >= 8  # the package declares its methods
    assert set(BUILTIN + ("nearest-centroid",) + BROKEN_ON_PURPOSE) <= set(method_entry_points())


def test_a_correct_method_passes_the_in_process_checks():
    results = check_method(broken.Centroids, IN_PROCESS)
    assert [r.name for r in results] == list(IN_PROCESS)
    assert results[IN_PROCESS.index("fit and predict")].detail == "accuracy 1.00 on the tiny dataset"


@pytest.mark.parametrize("cls, check, detail", [
    (broken.Undeclared, "parameter table", "no constraints for random_state"),
    (broken.SearchesOutside, "search space", "metric: Choice('euclidean', 'cosine') is not inside its constraints"),
    (broken.SearchesWithoutItsDefault, "search space", "metric: the default 'euclidean' is not in Choice('manhattan',)"),
    (broken.ChangesParams, "clone and get/set params", "does not store metric unchanged"),
    (broken.ClassifiesInPrepare, "fit and predict", "prepare returns ndarray unfitted and list fitted"),
    (broken.FitSkipsValidation, "bad parameters refused", "fit accepts metric = '<not a valid value>'"),
    (broken.Unseeded, "deterministic", "two fits with the same random_state predict or score differently"),
    (broken.BadSynapses, "synapses()", "layers' connections add up to 3, not 10"),
])
def test_a_method_breaking_one_rule_fails_that_check(cls, check, detail):
    results = {r.name: r for r in run_checks(cls, IN_PROCESS)}
    assert not results[check].passed and detail in results[check].detail, results[check]
    with pytest.raises(AssertionError, match=check.replace("(", r"\(").replace(")", r"\)")):
        check_method(cls, IN_PROCESS)


def test_a_class_that_is_no_method_stops_at_the_interface_check():
    results = list(run_checks(dict))
    assert [(r.name, r.passed) for r in results] == [("interface", False)]
    assert "not a subclass of gslbench.methods.base.Method" in results[0].detail


@pytest.mark.slow
def test_importing_the_ground_truth_fails_the_import_check():
    """In a fresh interpreter, so that what the test process imported does not count."""
    (result,) = run_checks(broken.ReadsTheTruth, ("no ground-truth imports",))
    assert not result.passed and "gslbench.datasets.simulator.geometry" in result.detail
    (clean,) = run_checks(broken.Centroids, ("no ground-truth imports",))
    assert clean.passed, clean.detail


def test_gslbench_check_refuses_an_unknown_method_with_status_2(capsys):
    assert main(["check", "no-such-method"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown method 'no-such-method'" in err and "rfnn" in err


@pytest.mark.slow
def test_gslbench_check_prints_one_line_per_check_and_exits_1_on_a_failure(capsys):
    assert main(["check", "raises-in-fit"]) == 1
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(CHECKS) + 1 and lines[-1] == "raises-in-fit: 4 check(s) failed"
    status = {line[6:].split("  ")[0].strip(): line[:4].strip() for line in lines[:-1]}
    assert status == {"interface": "ok", "parameter table": "ok", "clone and get/set params": "ok",
                      "fit and predict": "FAIL", "deterministic": "FAIL", "bad parameters refused": "ok",
                      "synapses()": "FAIL", "no ground-truth imports": "FAIL", "search space": "ok"}
    assert "RuntimeError: this plugin always fails in fit" in lines[CHECKS.index("fit and predict")]


@pytest.mark.slow
def test_gslbench_check_exits_0_when_every_check_passes(capsys):
    assert main(["check", "nearest-centroid"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1] == "nearest-centroid: every check passed" and all(line.startswith("ok") for line in out[:-1])


def test_the_readme_plugin_example_passes_the_check():
    """The plugin guide's code (docs/guide/your-method.md), run as written, conforms (issue 14)."""
    import re
    import sys
    import types
    from pathlib import Path

    readme = (Path(__file__).resolve().parents[1] / "docs" / "guide" / "your-method.md").read_text()
    (code,) = re.findall(r"```python\n(# my_gsl/my_gsl/centroid\.py\n.*?)```", readme, flags=re.S)
    module = types.ModuleType("readme_centroid")
    sys.modules["readme_centroid"] = module
    try:
        exec(compile(code, "docs/guide/your-method.md", "exec"), module.__dict__)  # noqa: S102 -- the project's own docs
        results = check_method(module.NearestRoom, IN_PROCESS)
    finally:
        del sys.modules["readme_centroid"]
    assert all(r.passed for r in results)
