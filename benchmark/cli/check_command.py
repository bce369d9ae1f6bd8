"""``gslbench check METHOD``: the conformance check of a registered method, one line per check."""

from __future__ import annotations

from gslbench.datasets.errors import InputError
from gslbench.methods.base import load_method
from gslbench.methods.checks import CHECKS, run_checks


def check_command(name: str) -> int:
    """Run :func:`gslbench.methods.checks.run_checks` on the method registered as ``name``.

    Returns
    -------
    int
        0 if every check passed, 1 if one failed.

    Raises
    ------
    InputError
        If no method of that name is registered (exit status 2).
    """
    try:
        cls = load_method(name)
    except KeyError as exc:
        raise InputError(f"METHOD: {exc.args[0]}") from None
    failed = 0
    width = max(len(c) for c in CHECKS)
    for result in run_checks(cls):
        failed += not result.passed
        detail = f"  {result.detail}" if result.detail else ""
        print(f"{'ok  ' if result.passed else 'FAIL'}  {result.name:<{width}}{detail}", flush=True)
    print(f"{name}: {'every check passed' if not failed else f'{failed} check(s) failed'}")
    return 1 if failed else 0
