"""The conformance check of a gslbench method, like scikit-learn's ``check_estimator``.

:func:`check_method` runs every check on a method class and raises ``AssertionError`` naming
each failed one; :func:`run_checks` yields one :class:`CheckResult` per check (``gslbench check
METHOD`` prints them). The checks, in order (:data:`CHECKS`):

- ``interface``: a :class:`~gslbench.methods.base.Method` with every phase;
- ``parameter table``: ``parameter_constraints`` names every constructor parameter and nothing
  else, and the defaults pass it;
- ``search space``: a declared ``search_space`` (optional, :mod:`gslbench.methods.search_space`)
  names constructor parameters only, lies inside their constraints and contains every searched
  default (a tuning study's trial 0 is the default);
- ``clone and get/set params``: parameters stored unchanged, ``clone`` and ``set_params`` keep them;
- ``fit and predict``: on a tiny generated dataset (:mod:`gslbench.methods.tiny_rooms`),
  ``prepare`` returns the same type before and after ``fit``, ``fit`` returns the estimator,
  ``predict`` gives one known label per set, the same with and without ``prepare_fitted``,
  and better than chance;
- ``deterministic``: a second fit (the same ``random_state``, if the method takes one) predicts
  and scores the same;
- ``bad parameters refused``: for every parameter, values its constraints reject make
  ``check_params``, ``invalid_reason`` and ``fit`` refuse them with an
  :class:`~gslbench.datasets.errors.InputError` naming the parameter;
- ``synapses()``: ``None`` or integer counts >= 0 whose layers add up;
- ``no ground-truth imports``: in a fresh interpreter, importing the method (and its
  ``runtime_imports``) and fitting it loads none of the generator's ground-truth modules
  (:data:`GROUND_TRUTH_MODULES`).
"""

from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from typing import Any, Callable, Iterator

import numpy as np

from gslbench.datasets.errors import InputError
from gslbench.methods.base import Method, Synapses, method_parameters
from gslbench.methods.constraints import Integer, Real, as_constraint, invalid_message
from gslbench.methods.search_space import defaults_outside, outside_constraints
from gslbench.methods.tiny_rooms import tiny_floor_plan, tiny_rooms

#: module prefixes a method must never import: the simulator's and the room files' ground truth
GROUND_TRUTH_MODULES = ("gslbench.datasets.simulator", "gslbench.datasets.rooms", "gslbench.datasets.buildings")

CHECKS = ("interface", "parameter table", "search space", "clone and get/set params", "fit and predict", "deterministic",
          "bad parameters refused", "synapses()", "no ground-truth imports")

#: a value no sensible constraint accepts but a string option's (tried first for every parameter)
NOT_A_VALUE = "<not a valid value>"


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one check.

    Attributes
    ----------
    name : str
        One of :data:`CHECKS`.
    passed : bool
    detail : str
        Why it failed (empty when it passed, or a short note).
    """

    name: str
    passed: bool
    detail: str = ""


def fit_kwargs(cls: type) -> dict[str, Any]:
    """What ``fit`` is given beyond (X, y): the tiny rooms' floor plan for a method that knows it."""
    return {"floor_plan": tiny_floor_plan()} if "floor_plan" in getattr(cls, "knows", frozenset()) else {}


class _Fitted:
    """The tiny dataset and one fitted estimator, shared by the checks that need a fit."""

    def __init__(self, cls: type) -> None:
        self.cls = cls
        self.train_runs, self.y_train, self.test_runs, self.y_test = tiny_rooms()
        self.estimator: Any = None
        self.X_test: Any = None

    def fit(self) -> Any:
        """A fitted estimator with default parameters (fitted once)."""
        if self.estimator is None:
            est = self.cls()
            X = est.prepare(self.train_runs)
            returned = est.fit(X, self.y_train, **fit_kwargs(self.cls))
            if returned is not est:
                raise AssertionError(f"fit returned {type(returned).__name__}, not the estimator itself")
            self.estimator, self.X_test = est, est.prepare(self.test_runs)
        return self.estimator


def _same(a: Any, b: Any) -> bool:
    """Parameter values equal, numpy-safe (a tuple and the same list differ: stored unchanged)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return bool(np.array_equal(a, b))
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    try:
        return bool(a == b)
    except Exception:  # noqa: BLE001 -- objects without a usable ==
        return a is b


# ---------------------------------------------------------------------- the checks
def check_interface(cls: type, fitted: _Fitted) -> str:
    if not (inspect.isclass(cls) and issubclass(cls, Method)):
        raise AssertionError(f"{cls!r} is not a subclass of gslbench.methods.base.Method (subclass ImageMethod or CloudMethod)")
    missing = [m for m in ("prepare", "fit", "prepare_fitted", "predict", "synapses", "check_params")
               if not callable(getattr(cls, m, None))]
    if missing:
        raise AssertionError(f"missing phases: {', '.join(missing)}")
    return ""


def check_parameter_table(cls: type, fitted: _Fitted) -> str:
    params = method_parameters(cls)
    table = getattr(cls, "parameter_constraints", {})
    undeclared = [p for p in params if p not in table]
    if undeclared:
        raise AssertionError((f"no constraints for {', '.join(undeclared)}: declare every constructor parameter in "
                "parameter_constraints (gslbench.methods.constraints)"))
    unknown = [p for p in table if p not in params]
    if unknown:
        raise AssertionError(f"parameter_constraints names {', '.join(unknown)}, which the constructor does not take")
    for name, constraints in table.items():
        if not isinstance(constraints, (list, tuple)) or not constraints:
            raise AssertionError(f"parameter_constraints[{name!r}] must be a non-empty list of constraints")
        for c in constraints:
            as_constraint(c)  # TypeError names a bad entry
    no_default = [p for p, d in params.items() if d is inspect.Parameter.empty]
    if no_default:
        raise AssertionError(f"parameters without a default: {', '.join(no_default)} (a config may leave any parameter out)")
    cls().check_params()
    return ""


def check_search_space(cls: type, fitted: _Fitted) -> str:
    space = getattr(cls, "search_space", {})
    bad = outside_constraints(space, getattr(cls, "parameter_constraints", {})) + defaults_outside(space, method_parameters(cls))
    if bad:
        raise AssertionError("search_space: " + "; ".join(bad))
    return f"{len(space)} parameter(s) searched" if space else "none declared (optional)"


def check_clone_and_params(cls: type, fitted: _Fitted) -> str:
    from sklearn.base import clone

    est = cls()
    defaults = method_parameters(cls)
    stored = est.get_params(deep=False)
    changed = [p for p, d in defaults.items() if not _same(stored.get(p), d)]
    if changed:
        raise AssertionError(f"__init__ does not store {', '.join(changed)} unchanged (scikit-learn convention)")
    copy = clone(est)
    if copy is est or not all(_same(copy.get_params(deep=False)[p], v) for p, v in stored.items()):
        raise AssertionError("clone does not reproduce the parameters")
    if est.set_params(**stored) is not est:
        raise AssertionError("set_params does not return the estimator")
    if not all(_same(est.get_params(deep=False)[p], v) for p, v in stored.items()):
        raise AssertionError("set_params(**get_params()) changes the parameters")
    return ""


def check_fit_and_predict(cls: type, fitted: _Fitted) -> str:
    fresh = cls()
    before = fresh.prepare(fitted.test_runs)
    est = fitted.fit()
    after = est.prepare(fitted.test_runs)
    if type(before) is not type(after):
        raise AssertionError(f"prepare returns {type(before).__name__} unfitted and {type(after).__name__} fitted; it must return one type")
    y_pred = np.asarray(est.predict(fitted.X_test))
    n = len(fitted.test_runs)
    if y_pred.shape != (n,):
        raise AssertionError(f"predict returned shape {y_pred.shape} for {n} sets")
    unknown = set(y_pred.tolist()) - set(fitted.y_train.tolist())
    if unknown:
        raise AssertionError(f"predict returned labels {sorted(unknown)} that are not training labels")
    via_fitted = np.asarray(est.predict(est.prepare_fitted(fitted.X_test)))
    if not np.array_equal(via_fitted, y_pred):
        raise AssertionError("predict(prepare_fitted(X)) differs from predict(X)")
    accuracy = float(np.mean(y_pred == fitted.y_test))
    chance = 1.0 / len(np.unique(fitted.y_train))
    if accuracy <= chance:
        raise AssertionError(f"accuracy {accuracy:.2f} on three rooms of clearly different sizes, no better than chance ({chance:.2f})")
    return f"accuracy {accuracy:.2f} on the tiny dataset"


def _outputs(est: Any, X: Any) -> list[np.ndarray]:
    out = [np.asarray(est.predict(X))]
    for name in ("decision_function", "predict_proba"):
        if callable(getattr(est, name, None)):
            out.append(np.asarray(getattr(est, name)(X)))
    return out


def check_deterministic(cls: type, fitted: _Fitted) -> str:
    first = fitted.fit()
    second = cls()
    second.fit(second.prepare(fitted.train_runs), fitted.y_train, **fit_kwargs(cls))
    a, b = _outputs(first, fitted.X_test), _outputs(second, second.prepare(fitted.test_runs))
    if not all(np.array_equal(x, y, equal_nan=x.dtype.kind == "f") for x, y in zip(a, b)):
        seeded = "the same random_state" if "random_state" in method_parameters(cls) else "the same parameters"
        raise AssertionError(f"two fits with {seeded} predict or score differently")
    return ""


def _bad_values(constraints: list) -> list[Any]:
    """Values the constraints reject: a string, then one step outside each numeric bound."""
    candidates: list[Any] = [NOT_A_VALUE]
    for c in constraints:
        c = as_constraint(c)
        if isinstance(c, (Integer, Real)):
            step = 1 if isinstance(c, Integer) else 0.5
            candidates += [c.low - step] if c.low is not None else []
            candidates += [c.high + step] if c.high is not None else []
    return [v for v in candidates if invalid_message("x", v, constraints) is not None][:2]


def check_bad_params_refused(cls: type, fitted: _Fitted) -> str:
    for name, constraints in getattr(cls, "parameter_constraints", {}).items():
        for value in _bad_values(list(constraints)):
            where = f"{name} = {value!r}"
            try:
                cls(**{name: value}).check_params()
                raise AssertionError(f"check_params accepts {where}")
            except InputError as exc:
                if not str(exc).startswith(name):
                    raise AssertionError(f"check_params refuses {where} without naming it first: {exc}") from None
            if not (cls.invalid_reason({name: value}) or "").startswith(name):
                raise AssertionError(f"invalid_reason does not name {name} for {where}")
            est = cls(**{name: value})
            try:
                est.fit(est.prepare(fitted.train_runs), fitted.y_train, **fit_kwargs(cls))
                raise AssertionError(f"fit accepts {where}; call self.check_params() at the start of fit")
            except InputError:
                pass
    return ""


def check_synapses(cls: type, fitted: _Fitted) -> str:
    s = fitted.fit().synapses()
    if s is None:
        return "None: sizes reported as unknown"
    if not isinstance(s, Synapses):
        raise AssertionError(f"synapses() returned {type(s).__name__}, not gslbench.methods.base.Synapses or None")
    for field in ("connections", "free_parameters"):
        value = getattr(s, field)
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 0:
            raise AssertionError(f"{field} = {value!r}: must be an integer >= 0")
    if s.layers:
        for field in ("connections", "free_parameters"):
            total = sum(int(layer.get(field, 0)) for layer in s.layers.values())
            if total != getattr(s, field):
                raise AssertionError(f"layers' {field} add up to {total}, not {getattr(s, field)}")
    return f"{s.connections} connections, {s.free_parameters} free parameters"


_IMPORT_PROBE = """
import importlib, json, sys
module, qualname = sys.argv[1], sys.argv[2]
obj = importlib.import_module(module)
for part in qualname.split("."):
    obj = getattr(obj, part)
for name in getattr(obj, "runtime_imports", ()):
    importlib.import_module(name)
from gslbench.methods.tiny_rooms import tiny_floor_plan, tiny_rooms
train, y, test, _ = tiny_rooms()
est = obj()
known = {"floor_plan": tiny_floor_plan()} if "floor_plan" in getattr(obj, "knows", ()) else {}
est.fit(est.prepare(train), y, **known)
est.predict(est.prepare_fitted(est.prepare(test)))
print(json.dumps(sorted(sys.modules)))
"""


def check_no_ground_truth_imports(cls: type, fitted: _Fitted) -> str:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    done = subprocess.run([sys.executable, "-P", "-c", _IMPORT_PROBE, cls.__module__, cls.__qualname__],
                          capture_output=True, text=True, env=env, timeout=600)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise AssertionError(f"importing and fitting it in a fresh interpreter failed: {last}")
    loaded = json.loads(done.stdout.strip().splitlines()[-1])
    truth = [m for m in loaded if any(m == p or m.startswith(p + ".") for p in GROUND_TRUTH_MODULES)]
    if truth:
        raise AssertionError(f"it imports the ground truth: {', '.join(truth)}")
    return ""


_RUNNERS: dict[str, Callable[[type, _Fitted], str]] = dict(zip(CHECKS, (
    check_interface, check_parameter_table, check_search_space, check_clone_and_params, check_fit_and_predict, check_deterministic,
    check_bad_params_refused, check_synapses, check_no_ground_truth_imports,
)))

def run_checks(cls: type, checks: tuple[str, ...] = CHECKS) -> Iterator[CheckResult]:
    """Run the named checks on ``cls`` in order; yield each result as it is known.

    Each check returns a note when it passes and raises ``AssertionError`` with its finding
    when it fails; any other exception also fails it (its type and message are the detail). The
    later checks still run, except that nothing runs after a failed ``interface`` check.
    """
    fitted = _Fitted(cls)
    for name in checks:
        try:
            passed, detail = True, _RUNNERS[name](cls, fitted)
        except AssertionError as exc:
            passed, detail = False, " ".join(str(exc).split())
        except Exception as exc:  # noqa: BLE001 -- a failing method is this check's finding
            passed, detail = False, f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        yield CheckResult(name, passed, detail)
        if name == "interface" and not passed:
            return


def check_method(cls: type, checks: tuple[str, ...] = CHECKS) -> list[CheckResult]:
    """Check a method class against gslbench's Method contract (module docstring).

    Parameters
    ----------
    cls : type
        The method class (e.g. ``load_method("rfnn")``).
    checks : tuple of str
        Which of :data:`CHECKS` to run (all by default).

    Returns
    -------
    list of CheckResult
        Every check run, all passed.

    Raises
    ------
    AssertionError
        Listing every failed check and why.
    """
    results = list(run_checks(cls, checks))
    failed = [r for r in results if not r.passed]
    if failed:
        raise AssertionError(f"{cls.__qualname__} fails {len(failed)} check(s): "
                             + "; ".join(f"{r.name}: {r.detail}" for r in failed))
    return results
