"""The trials of ``gslbench tune``: one seeded search per ``[[method]]``, the same budget for each.

Rule (the same for every method; docs/reference/tuning.md):

* a trial fixes every searched parameter to one value and runs the method's cells on every seed
  of the config (tuning seeds only, :mod:`.rules`), through the same harness and results store
  as ``gslbench run``; its value is the mean over its cells (every dataset of every seed) of the
  ``test`` condition's accuracy (the validation sets, drawn from the tuning seeds at the config's
  own test condition);
* trial 0 is the method's current default (when it lies inside the declared space), so that
  every report shows the default beside the best; the other trials are proposed by Optuna's
  TPE sampler, seeded per method and trial number (:func:`trial_seed`);
* a trial whose cell fails, or that scores no test set, is a failed trial (no value); it counts
  against the budget;
* the best trial: the highest value; ties go to the earliest trial (the default first); a trial
  with a training failure among its cells (accuracy within 5 points of chance) is never the best
  and the report names it a failure (its accuracy stays the sampler's objective, so the proposals
  are those of the plain rule).

Resuming: the proposals depend only on the seeds, the values of the earlier trials and the Optuna
version (recorded with the run), and every finished cell is in ``OUT/results.sqlite``; a rerun of
the same command proposes the same trials, finds their cells done, and goes on where the
interrupted run stopped. A failed cell is retried: if it now succeeds, the later proposals change.
TPE proposes at random for its first 10 trials (Optuna's ``n_startup_trials``), so a budget of 11
or fewer is a seeded random search after the default.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from dataclasses import dataclass
from typing import Any, Callable

import optuna

from gslbench.methods.base import load_method, method_parameters
from gslbench.methods.search_space import Choice, as_config_value, contains

from gslbench.benchmark.harness.config import BenchmarkConfig, MethodEntry
from gslbench.benchmark.harness.matrix import Cell, expand
from gslbench.benchmark.harness.store import ResultStore
from gslbench.benchmark.report.training_failure import is_training_failure, trained_rooms
from gslbench.benchmark.tuning.rules import searched_space
from gslbench.benchmark.tuning.space import decode, distributions, encode

#: the sampler of every method's search (Optuna's default sampler; its own defaults otherwise)
SAMPLER = "optuna.samplers.TPESampler"


@dataclass(frozen=True)
class Trial:
    """One finished trial.

    Attributes
    ----------
    number : int
        0 for the default, then 1, 2, ...
    params : dict
        The searched parameters' values (fixed ones are the entry's).
    value : float or None
        Mean validation accuracy over the seeds; None for a failed trial.
    per_seed : dict
        Seed -> accuracy (None where the cell failed).
    origin : str
        ``"default"`` or ``"sampler"``.
    error : str or None
        Why the trial failed (the first failed cell's error).
    training_failures : int
        Its cells that are training failures (:mod:`gslbench.benchmark.report.training_failure`):
        their accuracy is still the sampler's objective, but reports name them failures.
    """

    number: int
    params: dict[str, Any]
    value: float | None
    per_seed: dict[int, float | None]
    origin: str
    error: str | None = None
    training_failures: int = 0


@dataclass(frozen=True)
class MethodStudy:
    """The trials of one ``[[method]]`` entry."""

    entry: MethodEntry
    space: dict[str, Any]
    trials: tuple[Trial, ...]

    @property
    def best(self) -> Trial | None:
        """The highest value; ties to the earliest trial; None when every trial failed (or failed to train)."""
        scored = [t for t in self.trials if t.value is not None and not t.training_failures]
        return max(scored, key=lambda t: (t.value, -t.number)) if scored else None

    @property
    def default(self) -> Trial | None:
        """The default's trial (None when the default lies outside the space)."""
        return next((t for t in self.trials if t.origin == "default"), None)


#: runs the cells of one trial into the store and returns them (the harness's plan, generate, run)
CellRunner = Callable[[BenchmarkConfig, list[Cell]], None]


def default_inside(space: dict[str, Any], defaults: dict[str, Any]) -> dict[str, Any] | None:
    """The searched parameters' defaults, or None if one lies outside its dimension.

    A choice's default is given as the matching choice itself (``(-10, 10)`` for a default
    ``[-10.0, 10.0]``), so that it encodes to one of the sampler's categories.
    """
    if any(not contains(dim, defaults.get(name)) for name, dim in space.items()):
        return None
    return {name: next(c for c in dim.choices if contains(Choice(c), defaults[name])) if isinstance(dim, Choice)
            else defaults[name] for name, dim in space.items()}


def trial_seed(entry: MethodEntry, number: int) -> int:
    """The sampler's seed for one trial of one entry: from its method, label and trial number."""
    text = f"{entry.name}|{entry.label or ''}|{number}"
    return int(hashlib.sha256(text.encode()).hexdigest()[:8], 16)


def trial_config(config: BenchmarkConfig, entry: MethodEntry, params: dict[str, Any]) -> BenchmarkConfig:
    """The config of one trial: only ``entry``, with the trial's values fixed."""
    fixed = {**entry.params, **{k: (as_config_value(v),) for k, v in params.items()}}
    return dataclasses.replace(config, methods=(MethodEntry(entry.name, fixed, entry.label),))


def _score(store: ResultStore, cells: list[Cell]) -> tuple[float | None, dict[int, float | None], str | None, int]:
    """Mean ``test`` accuracy over the cells (every dataset of every seed), the mean per seed, the
    first error (None when every cell scored), and how many cells are training failures."""
    keys = {c.key: c.seed for c in cells}
    rows = {r["cell_key"]: r for r in store.rows(list(keys)) if r["condition"] == "test"}
    error = next((f"seed {keys[k]}: {r['status']}: {r['error']}" for k, r in rows.items() if r["status"] != "ok"), None)
    accs = {c.key: rows[c.key]["accuracy"] if c.key in rows else None for c in cells}
    failures = sum(r["status"] == "ok" and r["accuracy"] is not None
                   and is_training_failure(float(r["accuracy"]), trained_rooms(r["rooms"])) for r in rows.values())
    per_seed: dict[int, float | None] = {}
    for seed in dict.fromkeys(c.seed for c in cells):
        mine = [accs[c.key] for c in cells if c.seed == seed]
        per_seed[seed] = None if any(a is None or math.isnan(a) for a in mine) else sum(mine) / len(mine)
    if error is not None or any(a is None or math.isnan(a) for a in accs.values()):
        return None, per_seed, error or "no accuracy (no test set scored)", failures
    return sum(accs.values()) / len(accs), per_seed, None, failures


def tune_entry(config: BenchmarkConfig, entry: MethodEntry, budget: int, store: ResultStore,
               run_cells: CellRunner) -> MethodStudy:
    """``budget`` trials of one entry (trial 0 the default, when inside the space).

    Parameters
    ----------
    config : BenchmarkConfig
        The tuning config (checked by :func:`gslbench.benchmark.tuning.rules.check_tuning_config`).
    entry : MethodEntry
        One of its ``[[method]]`` entries, every parameter fixed to one value.
    budget : int
        Trials for this entry (every entry gets the same).
    store : ResultStore
        The open results store of OUT (cells already there are not run again).
    run_cells : callable
        ``run_cells(trial_config, cells)`` runs the cells not yet complete into ``store``.

    Returns
    -------
    MethodStudy
    """
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = searched_space(entry)
    dists = distributions(space)
    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.TPESampler(seed=trial_seed(entry, 0)))
    start = default_inside(space, method_parameters(load_method(entry.name)))
    if start is not None:
        study.enqueue_trial({name: encode(space[name], value) for name, value in start.items()})
    trials = []
    for number in range(budget):
        study.sampler = optuna.samplers.TPESampler(seed=trial_seed(entry, number))
        ask = study.ask(dists)
        params = decode(space, ask.params)
        origin = "default" if start is not None and number == 0 else "sampler"
        cfg = trial_config(config, entry, params)
        cells = expand(cfg)
        run_cells(cfg, cells)
        value, per_seed, error, failures = _score(store, cells)
        if value is None:
            study.tell(ask, state=optuna.trial.TrialState.FAIL)
        else:
            study.tell(ask, value)
        trials.append(Trial(number, params, value, per_seed, origin, error, failures))
    return MethodStudy(entry, space, tuple(trials))
