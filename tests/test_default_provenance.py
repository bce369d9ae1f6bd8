"""Every default of a built-in method has a provenance row in docs/reference/defaults.md (issue 26).

The built-in methods are the ``gslbench.methods`` entry points of gslbench's own distribution,
loaded through the harness's registry (:func:`gslbench.methods.base.load_method`); plugins
installed beside it (the test environment's ``tests/plugin_example``) are not checked. For each,
every constructor parameter needs one row whose default is the code's (compared as Python
literals, so ``1e-4`` and ``0.0001`` agree), and every row needs a parameter the method still has.
"""

from __future__ import annotations

import ast
import inspect
import re
from importlib.metadata import distribution
from pathlib import Path
from typing import Any

import pytest

from gslbench.methods.base import ENTRY_POINT_GROUP, load_method, method_parameters

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "docs" / "reference" / "defaults.md"
TABLE_NAME = TABLE.relative_to(ROOT).as_posix()
#: the kinds of provenance the page defines
KINDS = ("study", "paper", "design", "check", "unstudied")
#: gslbench's own methods: the entry points its own distribution declares
BUILTIN = tuple(sorted(ep.name for ep in distribution("gslbench").entry_points if ep.group == ENTRY_POINT_GROUP))
#: a table row: five cells, the first three in backticks (method, parameter, default)
ROW = re.compile(r"^\|\s*`([^`]+)`\s*\|\s*`([^`]+)`\s*\|\s*`([^`]+)`\s*\|\s*([^|]*?)\s*\|\s*(.*?)\s*\|\s*$")


def read_table(text: str) -> dict[tuple[str, str], tuple[str, str, str]]:
    """The provenance rows of the page.

    Parameters
    ----------
    text : str
        The page's Markdown.

    Returns
    -------
    dict
        ``{(method, parameter): (default, kind, provenance)}``, the default as written (a Python
        literal).

    Raises
    ------
    AssertionError
        If a (method, parameter) has two rows.
    """
    rows: dict[tuple[str, str], tuple[str, str, str]] = {}
    for line in text.splitlines():
        match = ROW.match(line)
        if match is None:
            continue
        method, parameter, default, kind, provenance = match.groups()
        assert (method, parameter) not in rows, f"{TABLE_NAME}: two rows for {method}.{parameter}"
        rows[(method, parameter)] = (default, kind, provenance)
    return rows


def same_default(written: str, default: Any) -> bool:
    """Whether the literal ``written`` in the table is the code's ``default``.

    Parameters
    ----------
    written : str
        The table's default cell, a Python literal (``repr`` of the value).
    default : object
        The constructor's default.

    Returns
    -------
    bool
        True if ``written`` parses to a value whose ``repr`` is ``default``'s.
    """
    try:
        value = ast.literal_eval(written)
    except (ValueError, SyntaxError):
        return False
    return repr(value) == repr(default)


ROWS = read_table(TABLE.read_text(encoding="utf-8"))


def test_the_builtin_methods_are_the_packages():
    assert set(BUILTIN) >= {"rfnn", "kohonen", "mlp", "cnn", "driftmatch", "frontier", "scancontext", "mcl"}


@pytest.mark.parametrize("name", BUILTIN)
def test_every_default_has_a_provenance_row(name):
    """A declared parameter without a row, or with a row whose default is not the code's, fails."""
    problems = []
    for parameter, default in method_parameters(load_method(name)).items():
        shown = "no default" if default is inspect.Parameter.empty else repr(default)
        row = ROWS.get((name, parameter))
        if row is None:
            problems.append(f"method {name!r}, parameter {parameter!r} (default {shown}) has no provenance row: "
                            f"add the row `{name}` | `{parameter}` | `{shown}` | kind | provenance to {TABLE_NAME}")
        elif not same_default(row[0], default):
            problems.append(f"method {name!r}, parameter {parameter!r}: {TABLE_NAME} states the default {row[0]}, "
                            f"the code {shown}: correct the row (and its provenance) in {TABLE_NAME}")
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("name", BUILTIN)
def test_every_row_names_a_parameter_the_method_has(name):
    parameters = method_parameters(load_method(name))
    stale = [p for m, p in ROWS if m == name and p not in parameters]
    assert not stale, (f"{TABLE_NAME} has rows for parameters method {name!r} no longer has: {stale}; "
                       f"remove them from {TABLE_NAME}")


def test_every_row_names_a_builtin_method():
    unknown = sorted({m for m, _ in ROWS} - set(BUILTIN))
    assert not unknown, f"{TABLE_NAME} has rows for methods that are not built in: {unknown}"


def test_every_row_gives_a_kind_and_a_provenance():
    bad = [f"{m}.{p}: kind {kind!r}" for (m, p), (_, kind, provenance) in ROWS.items()
           if kind not in KINDS or not provenance]
    assert not bad, f"{TABLE_NAME}: each row's kind is one of {KINDS}, with a provenance: {bad}"


def test_an_unstudied_row_names_the_commit_that_set_it():
    bare = [f"{m}.{p}" for (m, p), (_, kind, provenance) in ROWS.items()
            if kind == "unstudied" and not re.search(r"\bset at [0-9a-f]{7,40}\b", provenance)]
    assert not bare, f"{TABLE_NAME}: an unstudied row says 'set at <commit>': {bare}"


def test_the_check_catches_a_missing_row_and_a_wrong_default():
    rows = read_table("| `rfnn` | `features` | `3` | paper | §5 |\n| `rfnn` | `patch` | `5.0` | paper | §4 |")
    assert ("rfnn", "overlap") not in rows
    assert same_default(rows[("rfnn", "features")][0], 3)
    assert not same_default(rows[("rfnn", "patch")][0], 5)
    assert same_default("0.0001", 1e-4) and same_default("(0.1, 0.9)", (0.1, 0.9)) and not same_default("x y", 0)
