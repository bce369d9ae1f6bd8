"""``gslbench methods``: every registered method, its parameters, their defaults and constraints.

Fast: it loads each method class without its :attr:`~gslbench.methods.base.Method.runtime_imports`
(torch, numba and the like are imported only when a method runs).
"""

from __future__ import annotations

import inspect
import shutil
import textwrap

from gslbench.methods.base import load_all_methods, method_parameters
from gslbench.methods.constraints import describe

#: the widest ``name = default`` column before the constraint moves to its own line
MAX_DEFAULT_COLUMN = 40
INDENT = "    "


def describe_method(name: str, cls: type, width: int = 100) -> list[str]:
    """The method's lines: ``name  (module.Class)``, then one (wrapped) line per parameter.

    A parameter's line is ``param = default`` and, in a second column, what the method's
    ``parameter_constraints`` allow ("not declared" if the table lacks it).
    """
    table = getattr(cls, "parameter_constraints", {})
    lines = [f"{name}  ({cls.__module__}.{cls.__qualname__})"]
    params = [(p, "(required)" if d is inspect.Parameter.empty else f"{p} = {d!r}", table.get(p))
              for p, d in method_parameters(cls).items()]
    column = min(max((len(text) for _, text, _ in params), default=0), MAX_DEFAULT_COLUMN) + 2
    for _, text, constraints in params:
        allowed = describe(constraints) if constraints else "not declared"
        first = f"{INDENT}{text:<{column}}"
        if len(text) > MAX_DEFAULT_COLUMN or width - len(first) < 20:
            lines.append(f"{INDENT}{text}")
            first = INDENT * 2
        lines += textwrap.wrap(allowed, width=max(width, len(first) + 20), initial_indent=first,
                               subsequent_indent=" " * len(first), break_on_hyphens=False) or [first.rstrip()]
    return lines


def methods_command() -> int:
    """Print every loadable method, wrapped to the terminal's width; return 0."""
    width = shutil.get_terminal_size((100, 24)).columns
    for name, cls in load_all_methods().items():
        print("\n".join(describe_method(name, cls, width)))
    return 0
