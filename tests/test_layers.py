"""Layers that do not bend (docs/explanation/data-flow.md, "Layers"), read from the source with ``ast``:

- the report never imports the CLI;
- importing any gslbench module loads no plugin (no entry point is loaded at import time);
- the harness, report and CLI never name a registered source or method: no comparison with
  the name, no ``.get(name)``, no assignment of it (a baseline is a parameter), and
- no ``isinstance`` on a concrete source class outside that source's own module.

Only the paper's own report module may name the paper's methods (§5 claims are about them).
"""

from __future__ import annotations

import ast
import importlib
import importlib.metadata
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

from gslbench.datasets.source import source_entry_points
from gslbench.methods.base import method_entry_points

ROOT = Path(__file__).resolve().parents[1]
BENCHMARK = ROOT / "benchmark"
#: the one module allowed to name methods (the paper's claims)
ALLOWED = {BENCHMARK / "report" / "paper.py"}


def _tree(path: Path) -> ast.AST:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
    return found


def names_used(path: Path, names: set[str]) -> list[str]:
    """``file:line`` of every comparison with, ``.get(...)`` of, or assignment of one of ``names``."""
    hits = []

    def hit(node: ast.AST, what: str, value: str) -> None:
        hits.append(f"{path.relative_to(ROOT)}:{node.lineno} {what} {value!r}")

    def named(node: ast.AST | None) -> str | None:
        return node.value if isinstance(node, ast.Constant) and node.value in names else None

    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Compare):
            for operand in (node.left, *node.comparators):
                if named(operand):
                    hit(node, "compares with", named(operand))
                elif isinstance(operand, (ast.Tuple, ast.List, ast.Set)):
                    for element in operand.elts:
                        if named(element):
                            hit(node, "compares with", named(element))
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "get":
            if node.args and named(node.args[0]):
                hit(node, ".get of", named(node.args[0]))
        elif isinstance(node, (ast.Assign, ast.AnnAssign)) and named(node.value):
            hit(node, "assigns", named(node.value))
        elif isinstance(node, ast.keyword) and named(node.value):  # a default given by keyword, e.g. default="x"
            hit(node.value, "passes", named(node.value))
        elif isinstance(node, ast.arguments):
            for default in (*node.defaults, *node.kw_defaults):
                if named(default):
                    hit(default, "defaults to", named(default))
    return hits


def isinstance_on_sources(path: Path, classes: dict[str, str]) -> list[str]:
    """``file:line`` of every ``isinstance(x, C)`` with C a concrete source class defined in another module."""
    module = ".".join(("gslbench", *path.relative_to(ROOT).with_suffix("").parts))
    hits = []
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "isinstance" and len(node.args) == 2:
            kinds = node.args[1].elts if isinstance(node.args[1], ast.Tuple) else [node.args[1]]
            for kind in kinds:
                name = kind.id if isinstance(kind, ast.Name) else kind.attr if isinstance(kind, ast.Attribute) else None
                if name in classes and classes[name] != module:
                    hits.append(f"{path.relative_to(ROOT)}:{node.lineno} isinstance on {name}")
    return hits


def _code_files() -> list[Path]:
    return [p for folder in ("benchmark", "datasets", "methods") for p in (ROOT / folder).rglob("*.py")]


def test_the_report_never_imports_the_cli():
    hits = [f"{p.relative_to(ROOT)} imports {m}" for p in (BENCHMARK / "report").rglob("*.py") for m in _imports(p)
            if m.startswith("gslbench.benchmark.cli")]
    assert hits == []


@pytest.mark.slow  # imports every module (torch, matplotlib, ...) in a fresh interpreter: about 8 s
def test_importing_every_module_loads_no_plugin():
    script = (
        "import importlib, importlib.metadata as md, pkgutil\n"
        "loaded = []\n"
        "original = md.EntryPoint.load\n"
        "md.EntryPoint.load = lambda self: loaded.append(self.name) or original(self)\n"
        "for pkg in ('gslbench.datasets', 'gslbench.methods', 'gslbench.benchmark'):\n"
        "    for info in pkgutil.walk_packages(importlib.import_module(pkg).__path__, pkg + '.'):\n"
        "        importlib.import_module(info.name)\n"
        "print(loaded)\n"
    )
    out = subprocess.run([sys.executable, "-P", "-c", script], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", f"plugins loaded at import time: {out}"


def test_the_harness_report_and_cli_never_name_a_source_or_method():
    """A name that is also a ``[dataset]`` key of a source (``rooms``, ``buildings``: a table key) is
    not looked for; ``benchmark/perf/`` measures named methods by design."""
    keys = {k for entry in source_entry_points().values() for k in entry.load().keys}
    names = (set(source_entry_points()) | set(method_entry_points())) - keys
    files = [p for layer in ("harness", "report", "cli") for p in (BENCHMARK / layer).rglob("*.py") if p not in ALLOWED]
    assert len(files) > 30
    hits = [hit for p in files for hit in names_used(p, names)]
    assert hits == []


def test_no_isinstance_on_a_concrete_source_outside_its_module():
    classes = {}
    for entry in source_entry_points().values():
        module, _, name = entry.value.partition(":")
        classes[name] = module
    hits = [hit for p in _code_files() for hit in isinstance_on_sources(p, classes)]
    assert hits == []


def test_the_guard_catches_every_form(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text(
        'BASELINE = "driftmatch"\n'
        'if method == "rfnn": pass\n'
        'if name in ("kohonen", "x"): pass\n'
        'row = table.get("mlp")\n'
        'def f(baseline="cnn"): pass\n'
        'g(method="scancontext")\n'
        'ok = isinstance(source, RoomsSource)\n', encoding="utf-8")
    relative = Path(*bad.parts[1:])
    global ROOT
    saved, ROOT = ROOT, Path(bad.parts[0])
    try:
        hits = names_used(bad, {"driftmatch", "rfnn", "kohonen", "mlp", "cnn", "scancontext"})
        found = isinstance_on_sources(bad, {"RoomsSource": "gslbench.datasets.simulator.source"})
    finally:
        ROOT = saved
    assert [h.split(" ", 1)[1] for h in hits] == [
        "assigns 'driftmatch'", "compares with 'rfnn'", "compares with 'kohonen'", ".get of 'mlp'", "defaults to 'cnn'",
        "passes 'scancontext'"], hits
    assert found == [f"{relative}:7 isinstance on RoomsSource"]


def test_every_module_imports():
    for pkg in ("gslbench.datasets", "gslbench.methods", "gslbench.benchmark"):
        for info in pkgutil.walk_packages(importlib.import_module(pkg).__path__, pkg + "."):
            importlib.import_module(info.name)
    assert importlib.metadata.version("gslbench")
