"""Matrix expansion, cell keys (stable under reordering, changed by any value) and per-cell seeds."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from gslbench.benchmark.harness.config import load_config
from gslbench.benchmark.harness.matrix import derived_seed, expand, skip_reason
from gslbench.datasets.errors import InputError
from gslbench.methods.base import ImageMethod

CONFIG = """
[dataset]
train_per_room = 2
test_per_room = 1
train_corruption = {sonar = 0.05, rotation_deg = 9.0}
seeds = [0, 1]

[[method]]
name = "nearest-centroid"
params = {metric = ["euclidean", "manhattan"], shrink = [0.0, 0.5]}

[[method]]
name = "raises-in-fit"
"""

# the same config: tables, keys and inline-table entries in another order
REORDERED = """
[[method]]
params = {shrink = [0.0, 0.5], metric = ["euclidean", "manhattan"]}
name = "nearest-centroid"

[[method]]
name = "raises-in-fit"

[dataset]
seeds = [0, 1]
train_corruption = {rotation_deg = 9.0, sonar = 0.05}
test_per_room = 1
train_per_room = 2
"""


def cells_of(tmp_path: Path, text: str, name: str = "c.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return expand(load_config(path))


def test_lists_expand_by_cartesian_product(tmp_path):
    cells = cells_of(tmp_path, CONFIG)
    assert len(cells) == 2 * (2 * 2 + 1)
    nc = [c for c in cells if c.method == "nearest-centroid" and c.seed == 0]
    assert sorted((c.params["metric"], c.params["shrink"]) for c in nc) == [
        ("euclidean", 0.0), ("euclidean", 0.5), ("manhattan", 0.0), ("manhattan", 0.5)
    ]
    assert {c.variant for c in nc} == {
        'nearest-centroid metric="euclidean" shrink=0.0', 'nearest-centroid metric="euclidean" shrink=0.5',
        'nearest-centroid metric="manhattan" shrink=0.0', 'nearest-centroid metric="manhattan" shrink=0.5',
    }
    assert [c.seed for c in cells] == [0] * 5 + [1] * 5
    assert all(c.source.spec.seed == c.seed for c in cells)
    assert len({c.key for c in cells}) == len(cells)
    assert all(len(c.key) == 16 and int(c.key, 16) >= 0 for c in cells)


def test_reordered_toml_gives_the_same_keys(tmp_path):
    a = {c.key for c in cells_of(tmp_path, CONFIG, "a.toml")}
    b = {c.key for c in cells_of(tmp_path, REORDERED, "b.toml")}
    assert a == b


@pytest.mark.parametrize("old, new, changed", [
    ("shrink = [0.0, 0.5]", "shrink = [0.0, 0.25]", 4),     # the shrink=0.5 cells: 2 per seed
    ("seeds = [0, 1]", "seeds = [0, 2]", 5),                  # every cell of the new seed
    ("test_per_room = 1", "test_per_room = 2", 10),           # the dataset: every cell
    ("sonar = 0.05", "sonar = 0.06", 10),
])
def test_a_changed_value_gives_new_keys(tmp_path, old, new, changed):
    before = {c.key for c in cells_of(tmp_path, CONFIG, "a.toml")}
    after = {c.key for c in cells_of(tmp_path, CONFIG.replace(old, new), "b.toml")}
    assert len(after - before) == changed


def test_label_changes_the_variant_not_the_key(tmp_path):
    plain = cells_of(tmp_path, CONFIG, "a.toml")
    labelled = cells_of(tmp_path, CONFIG.replace('name = "raises-in-fit"', 'name = "raises-in-fit"\nlabel = "broken"'), "b.toml")
    assert [c.key for c in plain] == [c.key for c in labelled]
    assert {c.variant for c in labelled if c.method == "raises-in-fit"} == {"broken"}


def test_random_state_is_paired_across_a_methods_variants():
    class Seeded(ImageMethod):
        paired_params = ("prune",)

        def __init__(self, random_state=None, depth=1, prune=False):
            self.random_state = random_state
            self.depth = depth
            self.prune = prune

    from gslbench.benchmark.harness.matrix import Cell, cell_key
    from gslbench.datasets.simulator.source import RoomsSource
    from gslbench.datasets.simulator.spec import DatasetSpec

    def cell(seed=0, **params):
        source = RoomsSource(spec=DatasetSpec(seed=seed))
        return Cell(source=source, method="x", params=params, variant="x", key=cell_key(source, "x", params))

    plain = cell(depth=2)
    assert plain.estimator_params(Seeded) == {"depth": 2, "random_state": derived_seed(plain.key)}
    # a switch is paired: same random_state with and without it, so the difference is the switch's
    assert cell(depth=2, prune=True).estimator_params(Seeded)["random_state"] == derived_seed(plain.key)
    # any other parameter, or another dataset, gives another seed
    assert cell(depth=3).estimator_params(Seeded)["random_state"] != derived_seed(plain.key)
    assert cell(seed=1, depth=2).estimator_params(Seeded)["random_state"] != derived_seed(plain.key)
    assert derived_seed("00ff00ff00ff00ff") != derived_seed("00ff00ff00ff00fe")
    fixed = Cell(source=RoomsSource(), method="x", params={"random_state": 7}, variant="x", key="00ff00ff00ff00ff")
    assert fixed.estimator_params(Seeded) == {"random_state": 7}
    from gslbench_plugin_example import NearestCentroid  # takes no random_state: none is added

    assert plain.estimator_params(NearestCentroid) == {"depth": 2}


def test_a_method_may_declare_a_cell_invalid(tmp_path):
    cells = cells_of(tmp_path, CONFIG.replace('"manhattan"]', '"chebyshev"]'))
    reasons = {c.params.get("metric"): skip_reason(c) for c in cells if c.method == "nearest-centroid"}
    assert reasons["euclidean"] is None
    assert reasons["chebyshev"] == "metric = 'chebyshev': must be one of 'euclidean', 'manhattan'"


def test_repeated_cells_and_clashing_variants_are_refused(tmp_path):
    twice = CONFIG + '\n[[method]]\nname = "raises-in-fit"\n'
    with pytest.raises(InputError, match=r"\[\[method\]\] #3: repeats the cell 'raises-in-fit'"):
        cells_of(tmp_path, twice)
    # the default message set explicitly: another cell (other params), the same label
    clash = CONFIG + '\n[[method]]\nname = "raises-in-fit"\nparams = {message = "this plugin always fails in fit"}\n'
    with pytest.raises(InputError, match="variant name 'raises-in-fit' is used twice; give the entries distinct labels"):
        cells_of(tmp_path, clash)
    labelled = clash.replace('fails in fit"}', 'fails in fit"}\nlabel = "other"')
    assert len(cells_of(tmp_path, labelled)) == 12


def test_labels_show_every_parameter_that_differs_from_the_default(tmp_path):
    text = CONFIG.replace('params = {metric = ["euclidean", "manhattan"], shrink = [0.0, 0.5]}',
                          'params = {metric = "manhattan", shrink = 0.0}')
    text += '\n[[method]]\nname = "raises-in-fit"\nlabel = "loud"\nparams = {message = "boom"}\n'
    variants = {c.variant for c in cells_of(tmp_path, text) if c.seed == 0}
    # metric fixed at a non-default value is shown; shrink fixed at its default (0.0) is not
    assert variants == {'nearest-centroid metric="manhattan"', "raises-in-fit", 'loud message="boom"'}


def test_a_default_value_written_out_keeps_the_label_and_changes_no_other_key(tmp_path):
    plain = cells_of(tmp_path, CONFIG, "a.toml")
    text = CONFIG.replace('name = "raises-in-fit"', 'name = "raises-in-fit"\nparams = {message = "this plugin always fails in fit"}')
    spelled = cells_of(tmp_path, text, "b.toml")
    assert [c.variant for c in plain] == [c.variant for c in spelled]
    assert [c.key for c in plain if c.method != "raises-in-fit"] == [c.key for c in spelled if c.method != "raises-in-fit"]


@pytest.mark.parametrize("a, b, same", [
    (1, 1.0, True), (45.0, 45, True), (True, 1, False), (False, False, True),
    ((1, 2), [1, 2], True), ((1, 2), (1, 3), False), (None, None, True), ("x", "y", False),
])
def test_same_value(a, b, same):
    from gslbench.benchmark.harness.matrix import same_value

    assert same_value(a, b) is same
