"""``gslbench methods``: every registered method, one per line, name first, with its parameters."""

from __future__ import annotations

import inspect

from gslbench.methods.base import load_all_methods, method_parameters


def describe_method(name: str, cls: type) -> str:
    """One line: the name, the class path, then ``param=default`` for each parameter."""
    params = ", ".join(
        p if d is inspect.Parameter.empty else f"{p}={d!r}" for p, d in method_parameters(cls).items()
    )
    return f"{name}  ({cls.__module__}.{cls.__qualname__})  {params}"


def methods_command() -> int:
    """Print every loadable method; return 0."""
    for name, cls in load_all_methods().items():
        print(describe_method(name, cls))
    return 0
