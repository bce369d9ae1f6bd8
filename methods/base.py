"""The method plugin interface and the entry-point registry (docs/reference/method.md).

A method sees what the robot knows (a :class:`gslbench.datasets.dataset.Run` per data set: the mapped
points and the dead-reckoned pose of the firing behind each point), never the true poses.
The harness drives every method through the same declared phases and times each one,
without knowing which method it runs:

1. ``prepare(runs)`` -- per-set preprocessing that needs no fitted model (gross shifting,
   digitization, splitting into legs), timed as *preprocessing*; it returns the same type
   whether or not the estimator is fitted;
2. ``fit(X, y)`` -> self, on the prepared training sets;
3. ``prepare_fitted(X)`` -- per-set preprocessing that needs the fitted model (the Kohonen
   method's fine shifting, which the paper's §5.1 counts as preprocessing), on the prepared
   test sets only, also timed as *preprocessing*; the default returns ``X`` unchanged;
4. ``predict(X)`` -> labels (recall), timed as *prediction*; it accepts ``X`` from
   ``prepare`` or from ``prepare_fitted`` and gives the same labels for both;
5. ``synapses()`` -> :class:`Synapses` or ``None`` (unknown).

Parameters are declared once, in the class attribute ``parameter_constraints``
(:mod:`gslbench.methods.constraints`); :meth:`Method.check_params` validates the stored values
against it, and :func:`gslbench.methods.checks.check_method` checks a class against this contract.

:class:`ImageMethod` (gross shifting + digitization) and :class:`CloudMethod` (gross shifting)
provide ``prepare`` so that a plugin author writes only ``fit`` and ``predict``.

Methods are found through the entry-point group ``gslbench.methods`` (gslbench's own included),
loaded lazily; a plugin that fails to import gives a warning naming it, the others still load.
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint
from typing import Any, ClassVar, Mapping, Sequence

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

from gslbench.datasets.characters import IMAGE_SHAPE, gross_shift, room_character
from gslbench.datasets.dataset import Run
from gslbench.datasets.errors import InputError
from gslbench.datasets.registry import load_each, load_registered, registered
from gslbench.methods.constraints import validate_params

ENTRY_POINT_GROUP = "gslbench.methods"


@dataclass(frozen=True)
class Synapses:
    """Size of a trained method, counted as the paper and LeCun count it.

    Attributes
    ----------
    connections : int
        Weights between neurons, biases excluded, as each method's own literature counts
        them: for the RFNN the paper's §5.2 count (a feature's shared patch weights once per
        feature: 100 input-to-hidden + 25,000 FEM-to-output for 4 features); for LeCun-style
        networks LeCun's count (every link, a shared weight once per use). ``layers`` says which.
    free_parameters : int
        Distinct trainable values, biases included.
    layers : dict
        Per-layer breakdown, ``{layer name: {"connections": int, "free_parameters": int}}``.
    pruned_connections : int or None
        Connections removed by pruning after training (not counted in ``connections``); None
        for a method that does not prune.
    """

    connections: int
    free_parameters: int
    layers: dict[str, dict[str, int]] = field(default_factory=dict)
    pruned_connections: int | None = None


class Method(ClassifierMixin, BaseEstimator):
    """Base of every gslbench method: a scikit-learn classifier with declared phases (module docstring).

    Subclasses store their parameters unchanged in ``__init__`` (scikit-learn convention),
    learn attributes ending in ``_`` in ``fit``, and return ``self`` from ``fit``.

    Attributes
    ----------
    parameter_constraints : dict
        ``{parameter: [constraint, ...]}`` for every constructor parameter
        (:mod:`gslbench.methods.constraints`); a value is valid if one constraint accepts it.
    runtime_imports : tuple of str
        Modules the method imports lazily, inside its phases (so that listing methods stays
        fast); :func:`load_method` imports them, so that no phase the harness times pays for an
        import.
    knows : frozenset of str
        What the method knows beyond the robot's own runs. Empty for the paper's methods;
        ``{"floor_plan"}``: the harness passes the source's occupancy map to ``fit`` as
        ``floor_plan=`` (:meth:`gslbench.datasets.source.DataSource.floor_plan`), and such a
        method is an upper reference in another information regime (issue 16).
    search_space : dict
        ``{parameter: IntRange | FloatRange | Choice}``: what a tuning study searches
        (:mod:`gslbench.methods.search_space`); optional, inside :attr:`parameter_constraints`.
    reads_tours : bool
        Whether the method reads a run's :class:`~gslbench.datasets.dataset.Tour` (issue 23): the
        report's tours section checks that every other method predicts alike at every tour length.
    paired_params : tuple of str
        The *switches*: parameters that do not change the random draws of training (e.g. a
        recall-time search, or pruning after training). Variants of a cell that differ only in
        them get the same ``random_state`` from the harness, so an ablation's difference is the
        switch's effect, not the seed's.
    """

    parameter_constraints: ClassVar[Mapping[str, list]] = {}
    search_space: ClassVar[Mapping[str, Any]] = {}
    runtime_imports: ClassVar[tuple[str, ...]] = ()
    knows: ClassVar[frozenset[str]] = frozenset()
    reads_tours: ClassVar[bool] = False
    paired_params: ClassVar[tuple[str, ...]] = ()

    def prepare(self, runs: Sequence[Run]) -> Any:
        """Turn runs into this method's input ``X`` (timed as preprocessing); the same type fitted or not."""
        raise NotImplementedError

    def fit(self, X: Any, y: np.ndarray) -> "Method":
        """Learn the rooms from prepared training sets ``X`` with labels ``y``."""
        raise NotImplementedError

    def prepare_fitted(self, X: Any) -> Any:
        """Per-set preprocessing that needs the fitted model (timed as preprocessing); default: ``X``.

        The harness calls it on prepared test sets, after ``fit`` and before ``predict``;
        ``predict(prepare_fitted(X))`` must equal ``predict(X)``.
        """
        return X

    def predict(self, X: Any) -> np.ndarray:
        """Room label of each prepared set in ``X`` (from ``prepare`` or ``prepare_fitted``)."""
        raise NotImplementedError

    def synapses(self) -> Synapses | None:
        """Connections and free parameters of the fitted method, or ``None`` if unknown."""
        return None

    def check_params(self) -> None:
        """Raise :class:`~gslbench.datasets.errors.InputError` if the stored parameters cannot run.

        The default validates them against :attr:`parameter_constraints`. A subclass with
        constraints that tie parameters together overrides it, calls ``super().check_params()``
        first, then checks those (built-in methods check on the paper's 29 x 29 character).
        """
        validate_params(self.get_params(deep=False), self.parameter_constraints)

    @classmethod
    def seeded_as(cls, name: str, params: dict[str, Any]) -> tuple[str, dict[str, Any], tuple[str, ...]]:
        """Whose seed a cell of this method gets: ``(method name, params, paired params)`` for
        :func:`gslbench.benchmark.harness.matrix.paired_seed`. Default: its own (``name``,
        ``params``, :attr:`paired_params`); a wrapper (``tour``) names the method it wraps."""
        return name, params, tuple(cls.paired_params)

    @classmethod
    def invalid_reason(cls, params: dict[str, Any]) -> str | None:
        """Why a cell with these params cannot run (the harness then skips it), or ``None``.

        Builds the estimator and calls :meth:`check_params`; a subclass overrides only that.
        """
        try:
            cls(**params).check_params()
        except (InputError, TypeError) as exc:
            return str(exc)
        return None


class ImageMethod(Method):
    """A method on 29 x 29 room characters: ``prepare`` = gross shifting + digitization (§4.3)."""

    def prepare(self, runs: Sequence[Run]) -> np.ndarray:
        """Images of shape (n_sets, 29, 29), float32 in {0, 1}."""
        images = np.zeros((len(runs), *IMAGE_SHAPE), dtype=np.float32)
        for i, run in enumerate(runs):
            images[i] = room_character(run.points)[0]
        return images


class CloudMethod(Method):
    """A method on point clouds: ``prepare`` = gross shifting (§4.3)."""

    def prepare(self, runs: Sequence[Run]) -> list[np.ndarray]:
        """A list of gross-shifted clouds, each of shape (n_i, 2)."""
        return [gross_shift(run.points) for run in runs]


# ---------------------------------------------------------------------- registry
def method_entry_points() -> dict[str, EntryPoint]:
    """Registered methods by name (not imported yet), sorted by name."""
    return registered(ENTRY_POINT_GROUP)


def load_method(name: str) -> type[Method]:
    """Import and return the class registered as ``name``, with its :attr:`Method.runtime_imports`.

    Raises
    ------
    KeyError
        If no method of that name is registered (the message lists the known names).
    """
    cls = load_registered(method_entry_points(), name, "method", "methods")
    for module in getattr(cls, "runtime_imports", ()):
        importlib.import_module(module)
    return cls


def load_all_methods() -> dict[str, type[Method]]:
    """Every method that imports (without its runtime imports); each broken plugin gives one warning naming it."""
    return load_each(method_entry_points(), "method")


def method_parameters(cls: type) -> dict[str, Any]:
    """Constructor parameters of a method class and their defaults (``inspect.Parameter.empty`` if none)."""
    sig = inspect.signature(cls.__init__)
    return {
        p.name: p.default
        for p in sig.parameters.values()
        if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    }
