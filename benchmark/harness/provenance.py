"""What a run records about where it ran: package versions, the git commit, the machine."""

from __future__ import annotations

import json
import os
import platform
import subprocess
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from gslbench.datasets.cpu_numerics import numerics_description
from gslbench.methods.base import method_entry_points

#: distributions whose versions can change a result
CORE_DISTRIBUTIONS = (
    "gslbench", "numpy", "scipy", "numba", "scikit-learn", "minisom", "torch", "joblib", "dask", "distributed",
    "optuna",  # gslbench tune's sampler: its version decides the proposals
)


def package_versions(methods: list[str]) -> dict[str, str]:
    """Versions of the core distributions and of those providing ``methods`` (plugins included)."""
    versions: dict[str, str] = {}
    for name in CORE_DISTRIBUTIONS:
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            continue
    eps = method_entry_points()
    for method in methods:
        dist = getattr(eps.get(method), "dist", None)
        if dist is not None:
            versions[dist.name] = dist.version
    return dict(sorted(versions.items()))


#: tracked paths whose changes do not make a checkout ``-dirty``: the generated reports (a run
#: rewrites its own ``reports/<name>/`` files, and the next report must not be marked dirty by that)
GENERATED_PATHS = ("reports",)


def git_commit(checkout: Path | None = None) -> str | None:
    """The commit of the gslbench checkout (or of the git checkout holding ``checkout``), or
    ``None`` outside a git checkout.

    ``-dirty`` is appended when a tracked file other than the generated reports
    (:data:`GENERATED_PATHS`) differs from the commit: the code or a config was edited.
    """
    here = Path(checkout) if checkout is not None else Path(__file__).resolve().parent
    excluded = [f":(top,exclude){path}" for path in GENERATED_PATHS]
    try:
        sha = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no", "--", ":(top)", *excluded],
            capture_output=True, text=True, timeout=10, check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{sha}-dirty" if dirty else sha


def machine() -> str:
    """JSON text: platform, processor, CPU count, physical memory (bytes), Python version and the
    CPU numerics pin (:func:`gslbench.datasets.cpu_numerics.numerics_description`)."""
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        memory = None
    return json.dumps({
        "platform": platform.platform(), "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(), "memory_bytes": memory, "python": platform.python_version(),
        "numerics": numerics_description(),
    }, sort_keys=True)
