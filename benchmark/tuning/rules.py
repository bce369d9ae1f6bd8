"""What ``gslbench tune`` accepts: tuning seeds only, validation at the config's own test
condition, one value per fixed parameter, a method with something to search.

Reports use dataset seeds 0-4; **tuning seeds are 90-99** (docs/architecture.md, "Scientific
honesty"). A tuning config is an ordinary benchmark config: its training sets train each trial and
its test sets, drawn from the tuning seeds at the config's test condition, are the validation sets.
"""

from __future__ import annotations

from gslbench.datasets.errors import InputError
from gslbench.methods.base import load_method

from gslbench.benchmark.harness.config import BenchmarkConfig

#: the dataset seeds tuning may use; no report uses them
TUNING_SEEDS = range(90, 100)


def check_tuning_config(config: BenchmarkConfig) -> None:
    """Refuse a config ``gslbench tune`` must not run, in one line.

    Raises
    ------
    InputError
        A seed outside :data:`TUNING_SEEDS` (a reported seed), a ``[robustness]`` table (the
        validation is the config's own test condition, nothing else), a list of values in a
        ``[[method]]`` (the search chooses; fix each parameter to one value), or a method with
        nothing to search.
    """
    where = str(config.path)
    reported = [s for s in config.seeds if s not in TUNING_SEEDS]
    if reported:
        raise InputError(f"{where}: [dataset] seed {reported[0]} is not a tuning seed; gslbench tune validates on "
                         f"tuning seeds {TUNING_SEEDS.start}-{TUNING_SEEDS.stop - 1} only (reports use the others): "
                         "set seeds to tuning seeds")
    if config.robustness is not None:
        raise InputError(f"{where}: [robustness]: gslbench tune validates at the config's own test condition only; "
                         "remove the [robustness] table")
    for i, entry in enumerate(config.methods):
        listed = sorted(k for k, values in entry.params.items() if len(values) > 1)
        if listed:
            raise InputError(f"{where}: [[method]] #{i + 1} ({entry.name}) params.{listed[0]} is a list; "
                             "gslbench tune searches the method's search_space: fix each parameter to one value")
        space = set(getattr(load_method(entry.name), "search_space", {})) - set(entry.params)
        if not space:
            raise InputError(f"{where}: [[method]] #{i + 1} ({entry.name}): nothing to search (the method declares no "
                             "search_space, or the entry fixes all of it); remove the entry or free a parameter")
