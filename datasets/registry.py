"""Entry-point registries: how gslbench finds its data sources and methods (its own and plugins').

Both plugin kinds follow the same rules: entries are listed by name without importing them, one
is imported on request (an unknown name lists the known ones), and loading them all skips a
plugin that fails to import with one warning naming it.
"""

from __future__ import annotations

import warnings
from importlib.metadata import EntryPoint, entry_points
from typing import Any


def registered(group: str) -> dict[str, EntryPoint]:
    """The entry points of ``group`` by name (not imported yet), sorted by name."""
    return {ep.name: ep for ep in sorted(entry_points(group=group), key=lambda e: e.name)}


def load_registered(eps: dict[str, EntryPoint], name: str, what: str, plural: str) -> Any:
    """Import the entry ``name`` of ``eps``.

    Parameters
    ----------
    eps : dict
        From :func:`registered`.
    name : str
    what, plural : str
        The kind, for the message, e.g. ``"data source"`` and ``"sources"``.

    Raises
    ------
    KeyError
        If ``name`` is not registered (the message lists the known names).
    """
    if name not in eps:
        raise KeyError(f"unknown {what} {name!r}; registered {plural}: {', '.join(eps) or 'none'}")
    return eps[name].load()


def load_each(eps: dict[str, EntryPoint], what: str) -> dict[str, Any]:
    """Every entry of ``eps`` that imports; each broken plugin gives one warning naming it."""
    loaded: dict[str, Any] = {}
    for name, ep in eps.items():
        try:
            loaded[name] = ep.load()
        except Exception as exc:  # noqa: BLE001 -- a broken plugin must not stop the others
            warnings.warn(f"gslbench {what} plugin {name!r} ({ep.value}) failed to load: {exc}", stacklevel=3)
    return loaded
