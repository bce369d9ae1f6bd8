"""The results database read into pandas frames, and the aggregates the report shows.

Row semantics (``gslbench.benchmark.harness.schema``): one row per (cell, condition). ``condition == "test"``
rows are the main result; ``robustness:<axis>=<value>`` rows re-test the trained model at other
test corruptions (``robustness:none=0``: no corruption at all). A *variant* is a (method, params)
pair; its figures are aggregated over seeds.

Confidence intervals: the half-width of the two-sided 95 % Student-t interval of the mean over
seeds (``scipy.stats.t``, n - 1 degrees of freedom). With a single result (one seed, one
dataset) there is no spread over seeds to estimate, so the half-width is NaN, never 0, and the
summary gives the 95 % Wilson interval of the proportion over that result's test sets instead
(:func:`accuracy_interval`; ``ci_kind = "wilson"``).
"""

from __future__ import annotations

import functools
import inspect
import json
import math
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from gslbench.datasets.axes import AXES, CORRUPTION_AXES
from gslbench.datasets.errors import InputError
from gslbench.datasets.source import DEFAULT_SOURCE, DataSource, load_source
from gslbench.methods.base import load_method, method_parameters

from gslbench.benchmark.harness.db_guard import check_typed_columns, database_errors, inspect_database
from gslbench.benchmark.harness.row_check import check_rows
from gslbench.benchmark.harness.schema import RUN_COLUMNS, result_columns
from gslbench.benchmark.report.training_failure import mark_training_failures

#: robustness axis -> the ``results`` column holding its test value (the axes' registry)
AXIS_COLUMNS: dict[str, str] = {name: axis.column for name, axis in AXES.items()}

#: robustness axis -> readable axis label with its unit
AXIS_LABELS: dict[str, str] = {name: axis.label for name, axis in AXES.items()}


@dataclass
class ReportData:
    """Everything the report reads from a results directory.

    Attributes
    ----------
    results_dir : Path
        The directory holding ``results.sqlite``.
    results : DataFrame
        Every row of table ``results``, in a deterministic order.
    runs : DataFrame
        Every row of table ``runs`` (empty when the table is absent), oldest first.
    config : dict
        The parsed ``config_json`` of the latest run (``{}`` when there is none).
    """

    results_dir: Path
    results: pd.DataFrame
    runs: pd.DataFrame
    config: dict[str, Any]

    @property
    def source_name(self) -> str:
        """The latest run's data source (``[dataset] source``; ``kind`` in configs before sources existed)."""
        table = self.config.get("dataset", {})
        return str(table.get("source", table.get("kind", DEFAULT_SOURCE)))

    @property
    def source(self) -> type[DataSource]:
        """The latest run's data source class.

        Raises
        ------
        InputError
            If that source is not installed.
        """
        try:
            return load_source(self.source_name)
        except KeyError as exc:
            raise InputError(f"{self.results_dir}: the results are of {exc.args[0]}; install it to report them") from None

    def source_at_first_seed(self) -> DataSource:
        """The latest run's data source rebuilt from its stored ``[dataset]`` table, at its first seed.

        Raises
        ------
        InputError
            If the table cannot be rebuilt (e.g. its rooms folder is gone).
        """
        cls = self.source
        table = self.config.get("dataset", {})
        seeds = table.get("seeds") or [0]
        own = {k: v for k, v in table.items() if k in cls.keys}
        return cls.from_table(own, self.results_dir, "the run's [dataset]").with_seed(int(seeds[0]))

    @property
    def ok_test(self) -> pd.DataFrame:
        """The successful main-result rows (``condition == "test"``, ``status == "ok"``)."""
        r = self.results
        return r[(r["condition"] == "test") & (r["status"] == "ok")]

    def configured_methods(self) -> list[str]:
        """Method names in the latest run's config, in config order, without duplicates."""
        names = [m.get("name") for m in self.config.get("method", []) if isinstance(m, dict)]
        return list(dict.fromkeys(n for n in names if isinstance(n, str)))

    def method_order(self) -> list[str]:
        """Configured methods first (config order), then any other method in the results, sorted."""
        configured = self.configured_methods()
        others = sorted(set(self.results["method"]) - set(configured))
        return configured + others


def _config_json(results_dir: Path, config_dir: Path | None) -> Any:
    """``toml_text -> canonical config JSON``, parsed as ``gslbench run`` does, relative paths
    against ``config_dir`` (default ``results_dir``)."""
    import tomllib

    from gslbench.benchmark.harness.config import parse_config

    base = Path(config_dir if config_dir is not None else results_dir)

    def parse(text: str) -> str:
        try:
            return parse_config(tomllib.loads(text), base / "config.toml", text).canonical_json()
        except InputError as exc:
            if config_dir is not None:
                raise
            raise InputError(f"{exc} (the report's printed config, its relative paths read against {results_dir}: "
                             f"give `gslbench report {results_dir} --config-dir FOLDER`, the folder its config file "
                             "was in when it ran)") from None

    return parse


def load_committed(results_dir: Path, config_dir: Path | None = None) -> ReportData:
    """A committed report folder (``results.csv`` and ``report.md``, no store) as report data.

    The rows are ``results.csv``'s (:func:`gslbench.benchmark.harness.results_reader.read_results`);
    the run records are read back from the report's own "Run facts"
    (:func:`gslbench.benchmark.report.run_record.runs_from_report`), its config re-parsed from
    the TOML printed there.

    Parameters
    ----------
    results_dir : Path
        The committed report folder.
    config_dir : Path, optional
        The folder the run's config file was in: the printed config's relative paths (a
        ``buildings`` or ``logs`` folder) are resolved against it. Default: ``results_dir``.

    Raises
    ------
    InputError
        If the folder lacks either file, the report has no run facts to read back, or the printed
        config does not parse (a relative path that does not resolve names ``--config-dir``).
    """
    from gslbench.benchmark.harness.results_reader import read_results
    from gslbench.benchmark.report.run_record import runs_from_report

    results_dir = Path(results_dir)
    results = read_results(results_dir)
    runs = runs_from_report(results_dir / "report.md", _config_json(results_dir, config_dir))
    results = results.sort_values(["method", "params", "seed", "condition", "cell_key"], kind="stable")
    _fill_axis_defaults(results)
    results = mark_training_failures(results)
    return ReportData(results_dir=results_dir, results=results.reset_index(drop=True), runs=runs,
                      config=json.loads(runs["config_json"].iloc[-1]))


def load_report_data(results_dir: Path, config_dir: Path | None = None) -> ReportData:
    """Read ``results_dir/results.sqlite`` (tables ``results`` and ``runs``), else a committed report folder.

    A folder without the store but with ``results.csv`` and ``report.md`` (a committed report)
    is read by :func:`load_committed` (``config_dir``: the folder its config file was in when it
    ran; unused with a store, which holds the parsed config).

    Raises
    ------
    InputError
        If the database is missing, not a gslbench store, damaged, or hand-edited (a number
        column holding text, a config that is not JSON).
    """
    db = Path(results_dir) / "results.sqlite"
    if not db.is_file() and (Path(results_dir) / "results.csv").is_file() and (Path(results_dir) / "report.md").is_file():
        return load_committed(Path(results_dir), config_dir)
    if not db.is_file():
        raise InputError(f"{db}: no results database; run `gslbench run CONFIG --out {results_dir}` first")
    if inspect_database(db) is None:
        raise InputError(f"{db}: an empty results database; run `gslbench run CONFIG --out {results_dir}` first")
    with database_errors(db):
        con = sqlite3.connect(f"{db.resolve().as_uri()}?mode=ro", uri=True)
        try:
            tables = {row[0] for row in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            results = pd.read_sql("SELECT * FROM results", con)
            runs = (pd.read_sql("SELECT * FROM runs ORDER BY started_at, run_id", con) if "runs" in tables
                    else pd.DataFrame())
        finally:
            con.close()
    check_typed_columns(results, result_columns(), db, "results")
    check_typed_columns(runs, RUN_COLUMNS, db, "runs")
    check_rows(results, db)  # hand-edited list columns or accuracies
    for column in result_columns():  # a database written before a column existed: NULL, as the store migrates it
        if column not in results:
            results[column] = None
    results = results.sort_values(["method", "params", "seed", "condition", "cell_key"], kind="stable")
    _fill_axis_defaults(results)
    results = mark_training_failures(results)
    config: dict[str, Any] = {}
    if len(runs) and isinstance(runs["config_json"].iloc[-1], str):
        try:
            config = json.loads(runs["config_json"].iloc[-1])
        except json.JSONDecodeError as exc:
            config = None
            reason = str(exc)
        else:
            reason = "not a JSON object"
        if not isinstance(config, dict):
            raise InputError(f"{db}: table runs, column config_json of run {runs['run_id'].iloc[-1]} is {reason}; "
                             "the database was edited by hand: restore it or rerun into another --out")
    return ReportData(results_dir=Path(results_dir), results=results.reset_index(drop=True), runs=runs, config=config)


def _fill_axis_defaults(results: pd.DataFrame) -> None:
    """A row written before an axis's column existed holds NULL: its source's default value.

    A row's source is its ``source`` column, else ``dataset_kind`` (databases before sources
    were plugins), else the default source; only axes the source supports are filled.
    """
    legacy = results["dataset_kind"] if "dataset_kind" in results else pd.Series(None, index=results.index)
    names = results["source"].astype(object).fillna(legacy.astype(object)).fillna(DEFAULT_SOURCE)
    for name in names.unique():
        try:
            axes = load_source(str(name)).axes
        except KeyError:
            continue
        rows = names == name
        for axis in axes:
            column = AXES[axis].column
            results.loc[rows & results[column].isna(), column] = AXES[axis].default


def wilson(correct: float, n: int) -> tuple[float, float]:
    """Wilson score 95 % interval of a proportion ``correct / n``: (low, high); NaN for ``n = 0``."""
    if n == 0:
        return math.nan, math.nan
    ci = stats.binomtest(int(round(correct)), n).proportion_ci(confidence_level=0.95, method="wilson")
    return float(ci.low), float(ci.high)


def known_sets(row: pd.Series) -> int:
    """The test sets of a result row that its accuracy is over: those of trained classes (``y_true >= 0``).

    ``n_test`` when the row stores no labels.
    """
    y_true = row.get("y_true")
    if isinstance(y_true, str):
        return int(np.sum(np.asarray(json.loads(y_true), int) >= 0))
    return 0 if pd.isna(row.get("n_test")) else int(row["n_test"])


def accuracy_interval(rows: pd.DataFrame) -> tuple[float, float, float, float, str]:
    """Mean accuracy (%) of result rows and its 95 % interval: ``(mean, half, low, high, kind)``.

    Several rows (seeds, or datasets of a seed): the Student-t interval of the mean
    (:func:`mean_ci`; ``kind = "t"``, ``low, high = mean -+ half``). One row: the Wilson interval
    of its proportion over its test sets (:func:`wilson`; ``kind = "wilson"``, ``half`` NaN).
    No row: NaN everywhere, ``kind = ""``.
    """
    acc, half = mean_ci(100.0 * rows["accuracy"])
    if math.isnan(acc):
        return math.nan, math.nan, math.nan, math.nan, ""
    if len(rows) > 1:
        return acc, half, acc - half, acc + half, "t"
    n = known_sets(rows.iloc[0])
    low, high = wilson(acc / 100.0 * n, n)
    return acc, half, 100.0 * low, 100.0 * high, "wilson"


def mean_ci(values: Any) -> tuple[float, float]:
    """Mean and 95 % Student-t confidence half-width of ``values`` (NaN half-width for one value)."""
    x = np.asarray(values, dtype=np.float64)
    x = x[~np.isnan(x)]
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) == 1:
        return float(x[0]), math.nan
    half = stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))
    return float(x.mean()), float(half)


@functools.lru_cache(maxsize=None)
def method_defaults(method: str) -> tuple[tuple[str, Any], ...]:
    """The registered method's constructor defaults (empty when it cannot be loaded)."""
    try:
        cls = load_method(method)
    except (KeyError, ImportError, AttributeError):
        return ()
    return tuple((k, v) for k, v in method_parameters(cls).items() if v is not inspect.Parameter.empty)


def effective_params(method: str, params_json: str) -> dict[str, Any]:
    """A variant's params with the method's defaults filled in (e.g. ``fine_shift`` when the config omits it)."""
    return dict(method_defaults(method)) | json.loads(params_json)


def params_sort_key(params_json: str) -> tuple:
    """A total order on canonical params JSON: numbers numerically, everything else as text."""
    items = json.loads(params_json).items() if params_json else ()
    key = []
    for name, value in sorted(items):
        if isinstance(value, (bool, int, float)):
            key.append((name, 0, float(value), ""))
        else:
            key.append((name, 1, 0.0, json.dumps(value, sort_keys=True)))
    return tuple(key)


def summary(data: ReportData) -> pd.DataFrame:
    """One row per variant: accuracy over seeds and cost, from the successful ``test`` rows.

    Columns: ``method, params, variant, seeds`` (distinct successful seeds), ``results`` (successful
    results: seeds times the source's datasets per seed), ``not_ok`` (failed or skipped results),
    ``accuracy_pct, accuracy_ci, ci_low, ci_high, ci_kind`` (:func:`accuracy_interval`), ``misclass_pct,
    connections_min, connections_max, free_min, free_max, prepare_ms, prepare_train_ms, train_s,
    predict_ms, pruned_min, pruned_max`` (connections removed by pruning; NaN when the method
    does not prune or the results predate the column). Accuracies are in percent; times are means over seeds; the prediction time per
    set is ``1000 * predict_s / n_test``; ``total_ms`` is the cost of one query, preprocessing
    plus prediction per test set.
    """
    r = data.results
    not_ok = r[(r["condition"] == "test") & (r["status"] != "ok")].groupby(["method", "params"]).size()
    rows = []
    for (method, params), g in data.ok_test.groupby(["method", "params"], sort=False):
        acc, ci, low, high, kind = accuracy_interval(g)
        predict_ms = (1000.0 * g["predict_s"] / g["n_test"]).mean()
        rows.append({
            "method": method, "params": params, "variant": sorted(g["variant"])[0], "seeds": int(g["seed"].nunique()),
            "results": len(g), "not_ok": int(not_ok.get((method, params), 0)),
            "accuracy_pct": acc, "accuracy_ci": ci, "ci_low": low, "ci_high": high, "ci_kind": kind,
            "misclass_pct": 100.0 - acc,
            "connections_min": g["connections"].min(), "connections_max": g["connections"].max(),
            "free_min": g["free_parameters"].min(), "free_max": g["free_parameters"].max(),
            "prepare_ms": g["prepare_ms_per_set"].mean(), "prepare_train_ms": g["prepare_train_ms_per_set"].mean(),
            "train_s": g["train_s"].mean(), "predict_ms": predict_ms,
            "total_ms": g["prepare_ms_per_set"].mean() + predict_ms,
            "pruned_min": g["pruned_connections"].min() if "pruned_connections" in g else math.nan,
            "pruned_max": g["pruned_connections"].max() if "pruned_connections" in g else math.nan,
        })
    frame = pd.DataFrame(rows, columns=[
        "method", "params", "variant", "seeds", "results", "not_ok", "accuracy_pct", "accuracy_ci", "ci_low",
        "ci_high", "ci_kind", "misclass_pct", "connections_min", "connections_max", "free_min", "free_max",
        "prepare_ms", "prepare_train_ms", "train_s", "predict_ms", "total_ms", "pruned_min", "pruned_max",
    ])
    order = {m: i for i, m in enumerate(data.method_order())}
    keys = [(order.get(m, len(order)), m, params_sort_key(p)) for m, p in zip(frame["method"], frame["params"])]
    return frame.iloc[sorted(range(len(frame)), key=keys.__getitem__)].reset_index(drop=True)


def best_variants(table: pd.DataFrame) -> pd.DataFrame:
    """The best variant of each method: highest mean test accuracy (ties: fewest connections, then label)."""
    ranked = table.assign(_c=table["connections_max"].fillna(np.inf)).sort_values(
        ["accuracy_pct", "_c", "variant"], ascending=[False, True, True], kind="stable"
    )
    best = ranked.drop_duplicates("method").drop(columns="_c")
    order = {m: i for i, m in enumerate(table["method"].drop_duplicates())}
    return best.sort_values("method", key=lambda s: s.map(order), kind="stable").reset_index(drop=True)


def parse_condition(condition: str) -> tuple[str, float] | None:
    """``"robustness:<axis>=<value>"`` -> (axis, value); ``None`` for any other condition."""
    if not condition.startswith("robustness:") or "=" not in condition:
        return None
    axis, value = condition[len("robustness:"):].split("=", 1)
    try:
        return axis, float(value)
    except ValueError:
        return None


def robustness(data: ReportData, variants: pd.DataFrame) -> pd.DataFrame:
    """Accuracy vs test corruption on each axis, for the given variants (rows of :func:`summary`).

    A point's x is the row's own test corruption on that axis (e.g. ``test_rotation_deg``). The
    ``robustness:<axis>=…`` rows give the curve; a ``test`` or ``robustness:none=0`` row lies on
    the same curve when its other two axes equal the sweep's (the runner varies one axis from the
    test corruption, so the ``test`` row is the point at the test level), and is added at an x
    the sweep lacks.

    Returns
    -------
    DataFrame
        Columns ``axis, x, method, variant, accuracy_pct, accuracy_ci, seeds``, sorted by axis, variant, x.
    """
    r = data.results[data.results["status"] == "ok"]
    r = r.assign(_axis=[p[0] if p else None for p in r["condition"].map(parse_condition)])
    rows = []
    for _, v in variants.iterrows():
        mine = r[(r["method"] == v["method"]) & (r["params"] == v["params"])]
        for axis, column in AXIS_COLUMNS.items():
            own = mine[mine["_axis"] == axis]
            if own.empty:
                continue
            points = [own]
            # the other axes the rows record (an axis their source does not support stays NULL)
            held = {c: set(own[c].astype(float)) for a, c in AXIS_COLUMNS.items() if a != axis and own[c].notna().any()}
            if all(len(values) == 1 for values in held.values()):
                for condition in ("test", "robustness:none=0"):
                    extra = mine[mine["condition"] == condition]
                    for c, values in held.items():
                        extra = extra[extra[c].astype(float) == next(iter(values))]
                    points.append(extra)
            frame = pd.concat(points).assign(_x=lambda f: f[column].astype(float))
            # one point per trained model and x, the sweep's own row first; a source with several
            # datasets per seed (buildings x doors) tells them apart by its own columns
            parts = [c for c in data.source.columns if c in frame.columns and c not in AXIS_COLUMNS.values()]
            frame = frame.drop_duplicates(["seed", *parts, "_x"], keep="first")
            for x, g in frame.groupby("_x", sort=True):
                acc, ci = mean_ci(100.0 * g["accuracy"])
                rows.append({"axis": axis, "x": float(x), "method": v["method"], "variant": v["variant"],
                             "accuracy_pct": acc, "accuracy_ci": ci, "seeds": len(g)})
    return pd.DataFrame(rows, columns=["axis", "x", "method", "variant", "accuracy_pct", "accuracy_ci", "seeds"])


def other_axes(data: ReportData, axis: str) -> dict[str, list[float]]:
    """The distinct values of the *other* axes in the ``robustness:<axis>=…`` rows.

    The three corruption axes always; heading error and furniture only where not all 0.
    """
    r = data.results[data.results["condition"].str.startswith(f"robustness:{axis}=")]
    values = {a: sorted(set(r[c].dropna().astype(float))) for a, c in AXIS_COLUMNS.items() if a != axis}
    return {a: v for a, v in values.items() if a in CORRUPTION_AXES or any(x != 0 for x in v)}


def clean_accuracy(data: ReportData, method: str, params: str) -> tuple[float, float]:
    """Mean accuracy (%) and CI of a variant at no test corruption (``robustness:none=0``); NaN if absent."""
    return condition_accuracy(data, method, params, "robustness:none=0")


def condition_accuracy(data: ReportData, method: str, params: str, condition: str) -> tuple[float, float]:
    """Mean accuracy (%) and CI of a variant's successful rows of one condition; NaN if absent."""
    r = data.results
    g = r[(r["method"] == method) & (r["params"] == params) & (r["condition"] == condition) & (r["status"] == "ok")]
    return mean_ci(100.0 * g["accuracy"])


def confusion(data: ReportData, method: str, params: str) -> tuple[list[str], np.ndarray] | None:
    """Confusion counts of a variant's successful test rows, summed over seeds (trained rooms only).

    Only rows with the first row's classes are summed (a source of several datasets, e.g. one per
    building, has other classes in its other datasets).

    Returns
    -------
    rooms : list of str
        Class names (label order) of the first row.
    counts : ndarray of shape (n_rooms, n_rooms), int
        ``counts[i, j]``: test sets of room i predicted as room j.
    None
        When no row of the variant stores its labels.
    """
    t = data.ok_test
    g = t[(t["method"] == method) & (t["params"] == params)]
    g = g[g["rooms"].notna() & g["y_true"].notna() & g["y_pred"].notna()]
    if g.empty:
        return None
    rooms: list[str] = json.loads(g["rooms"].iloc[0])
    g = g[g["rooms"] == g["rooms"].iloc[0]]  # a source of several datasets (parts): the first one's classes
    counts = np.zeros((len(rooms), len(rooms)), dtype=np.int64)
    for y_true, y_pred in zip(g["y_true"], g["y_pred"]):
        t, p = np.asarray(json.loads(y_true), int), np.asarray(json.loads(y_pred), int)
        known = t >= 0  # -1: a room the model was not trained on (its own section)
        np.add.at(counts, (t[known], p[known]), 1)
    return rooms, counts


def test_levels(data: ReportData) -> dict[str, float]:
    """The test corruption of the main ``test`` rows on each axis (when it is one value)."""
    levels = {}
    for axis, column in AXIS_COLUMNS.items():
        values = set(data.ok_test[column].dropna().astype(float))
        if len(values) == 1:
            levels[axis] = values.pop()
    return levels


def axis_costs(curves: pd.DataFrame, levels: dict[str, float]) -> pd.DataFrame:
    """How many accuracy points each corruption axis costs, averaged over the curves' variants.

    For each axis and variant: the drop from the lowest tested corruption ``x0`` to the largest
    ``x_max``, and (by linear interpolation) from ``x0`` to the main test condition's level on
    that axis, when ``x0`` is below that level and the sweep reaches it.

    Returns
    -------
    DataFrame
        Columns ``axis, x0, x_max, drop_max, level, drop_level`` (points of accuracy; NaN when
        not covered), largest cost first: by ``drop_level`` when every axis has one and starts at
        0 (the axes are then compared over the same span, 0 to the level the main result was
        tested at), else by ``drop_max``.
    """
    rows = []
    for axis, g in curves.groupby("axis", sort=False):
        drops_max, drops_level = [], []
        x0, x_max, level = g["x"].min(), g["x"].max(), levels.get(axis, math.nan)
        for _, v in g.groupby("variant", sort=False):
            v = v.sort_values("x")
            base = v["accuracy_pct"].iloc[0]
            drops_max.append(base - v["accuracy_pct"].iloc[-1])
            if v["x"].iloc[0] < level <= v["x"].iloc[-1]:
                drops_level.append(base - float(np.interp(level, v["x"], v["accuracy_pct"])))
        rows.append({"axis": axis, "x0": x0, "x_max": x_max, "drop_max": float(np.mean(drops_max)),
                     "level": level, "drop_level": float(np.mean(drops_level)) if drops_level else math.nan})
    frame = pd.DataFrame(rows, columns=["axis", "x0", "x_max", "drop_max", "level", "drop_level"])
    return frame.sort_values("drop_level" if level_basis(frame) else "drop_max", ascending=False,
                             kind="stable").reset_index(drop=True)


def level_basis(costs: pd.DataFrame) -> bool:
    """Whether :func:`axis_costs` compares the axes from 0 to the main test level."""
    return bool(len(costs)) and bool(costs["drop_level"].notna().all()) and bool((costs["x0"] == 0).all())


def pareto(table: pd.DataFrame) -> pd.DataFrame:
    """Variants not beaten by another that is both more accurate and smaller (known sizes only).

    Sorted by connections, smallest first.
    """
    sized = table[table["connections_max"].notna()].sort_values(
        ["connections_max", "accuracy_pct"], ascending=[True, False], kind="stable")
    keep, best = [], -math.inf
    for i, acc in zip(sized.index, sized["accuracy_pct"]):
        if acc > best:
            keep.append(i)
            best = acc
    return sized.loc[keep]
