"""Truth isolation, made structural: no module under ``methods/`` imports the generator's ground truth.

Every import statement of every module of the installed ``gslbench.methods`` package is read
with :mod:`ast` (those inside functions too, and ``importlib.import_module("...")`` calls with a
literal name), relative imports resolved, and compared with
:data:`gslbench.methods.checks.GROUND_TRUTH_MODULES`: the simulator (geometry, robot, sonar,
free space, furniture changes), the room files and the building maps.
"""

from __future__ import annotations

import ast
from pathlib import Path

import gslbench.methods
from gslbench.methods.checks import GROUND_TRUTH_MODULES

METHODS_ROOT = Path(gslbench.methods.__file__).parent


def _module_name(path: Path) -> str:
    parts = ("gslbench", "methods", *path.relative_to(METHODS_ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(source: str, module: str, is_package: bool = False) -> set[str]:
    """Every module name ``source`` (the text of ``module``) imports, anywhere in its body.

    ``from a import b`` counts as importing both ``a`` and ``a.b`` (``b`` may be a submodule).
    """
    package = module if is_package else module.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
        elif (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)
              and ((isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
                   or (isinstance(node.func, ast.Name) and node.func.id in ("import_module", "__import__")))):
            found.add(node.args[0].value)
    return found


def ground_truth_imports(source: str, module: str, is_package: bool = False) -> list[str]:
    """The ground-truth modules among ``imported_modules``."""
    return sorted(m for m in imported_modules(source, module, is_package)
                  if any(m == p or m.startswith(p + ".") for p in GROUND_TRUTH_MODULES))


def test_no_method_module_imports_the_ground_truth():
    files = sorted(METHODS_ROOT.rglob("*.py"))
    assert len(files) >= 15 and any(f.name == "classifier.py" for f in files)  # the real package, not an empty folder
    offenders = {}
    for path in files:
        found = ground_truth_imports(path.read_text(), _module_name(path), path.name == "__init__.py")
        if found:
            offenders[str(path.relative_to(METHODS_ROOT))] = found
    assert offenders == {}


def test_the_import_reader_catches_every_form():
    """The check can fail: each way of importing the ground truth is caught, lazy imports included."""
    module = "gslbench.methods.kohonen.classifier"
    cases = {
        "import gslbench.datasets.simulator.sonar": ["gslbench.datasets.simulator.sonar"],
        "from gslbench.datasets.simulator.robot import explore": ["gslbench.datasets.simulator.robot",
                                                                 "gslbench.datasets.simulator.robot.explore"],
        "from gslbench.datasets import rooms": ["gslbench.datasets.rooms"],
        "def f():\n    from gslbench.datasets.rooms.loader import load_rooms\n": [
            "gslbench.datasets.rooms.loader", "gslbench.datasets.rooms.loader.load_rooms"],
        "from ...datasets.simulator import geometry": ["gslbench.datasets.simulator", "gslbench.datasets.simulator.geometry"],
        "import importlib\nimportlib.import_module('gslbench.datasets.simulator.cspace')": [
            "gslbench.datasets.simulator.cspace"],
        "from gslbench.datasets.buildings import maps": ["gslbench.datasets.buildings", "gslbench.datasets.buildings.maps"],
    }
    for source, expected in cases.items():
        assert ground_truth_imports(source, module) == sorted(expected), source
    # what methods may import: the robot's own knowledge
    allowed = "from gslbench.datasets.dataset import Run\nfrom gslbench.datasets.characters import gross_shift\nimport numpy"
    assert ground_truth_imports(allowed, module) == []
