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
    "recall": "gslbench.benchmark.perf.recall",
}


def perf_command(sections: list[str], sets: int | None = None, sizes: str | None = None, methods: str | None = None,
                 repeat: int | None = None) -> int:
    """Run the named sections (all when empty); return 0.

    ``sets``, ``sizes``, ``methods`` and ``repeat`` (``--sets``, ``--n``: comma-separated room counts
    or ``all``, ``--methods``: comma-separated method names, ``--repeat``: passes per variant) are
    the ``recall`` section's options; given without it, they are refused.
    """
    chosen = sections or list(SECTIONS)
    for name in chosen:
        if name not in SECTIONS:
            raise InputError(f"perf section {name!r} unknown; choose from: {', '.join(SECTIONS)}")
    if (sets is not None or sizes is not None or methods is not None or repeat is not None) and "recall" not in chosen:
        raise InputError("--sets, --n, --methods and --repeat are options of the recall section; "
                         "run gslbench perf recall --sets S --n 10,30")
    options = {}
    if sets is not None:
        options["sets"] = sets
    if sizes is not None:
        options["sizes"] = [s.strip() for s in sizes.split(",") if s.strip()]
    if methods is not None:
        options["methods"] = [m.strip() for m in methods.split(",") if m.strip()]
    if repeat is not None:
        options["repeats"] = repeat
    for name in chosen:
        print(f"== perf: {name} ==", flush=True)
        module = importlib.import_module(SECTIONS[name])
        if name == "recall":
            module.main(**options)
        else:
            module.main()
    return 0
