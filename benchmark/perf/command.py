"""``gslbench perf``: the speed benchmarks, each printing ratios measured side by side in one run.

Each section lives in its own module with a ``main() -> None`` that prints its figures.
"""

from __future__ import annotations

import importlib

from gslbench.datasets.errors import InputError

#: section name -> module whose ``main()`` runs it
SECTIONS: dict[str, str] = {
    "simulator": "gslbench.benchmark.perf.simulator",
    "rfnn": "gslbench.benchmark.perf.rfnn",
    "fine_shift": "gslbench.benchmark.perf.fine_shift",
}


def perf_command(sections: list[str]) -> int:
    """Run the named sections (all when empty); return 0."""
    chosen = sections or list(SECTIONS)
    for name in chosen:
        if name not in SECTIONS:
            raise InputError(f"perf section {name!r} unknown; choose from: {', '.join(SECTIONS)}")
    for name in chosen:
        print(f"== perf: {name} ==", flush=True)
        importlib.import_module(SECTIONS[name]).main()
    return 0
