"""What ``gslbench tune`` accepts: tuning seeds only, validation at the config's own test
condition, one value per fixed parameter, a method with something to search.

Reports use dataset seeds 0-4; **tuning seeds are 90-99** (docs/architecture.md, "Scientific
honesty"). A tuning config is an ordinary benchmark config: its training sets train each trial and
its test sets, drawn from the tuning seeds at the config's test condition, are the validation sets.
"""

from __future__ import annotations

from typing import Any

from gslbench.datasets.errors import InputError
from gslbench.methods.base import load_method, method_parameters
from gslbench.methods.search_space import defaults_outside, outside_constraints

from gslbench.benchmark.harness.config import BenchmarkConfig, MethodEntry

#: the dataset seeds tuning may use; no report uses them
TUNING_SEEDS = range(90, 100)


def searched_space(entry: MethodEntry) -> dict[str, Any]:
    """The method's declared ``search_space`` less the parameters the entry fixes."""
    space = getattr(load_method(entry.name), "search_space", {})
    return {name: dim for name, dim in space.items() if name not in entry.params}


def check_tuning_config(config: BenchmarkConfig) -> None:
    """Refuse a config ``gslbench tune`` must not run, in one line.

    Raises
    ------
    InputError
        A seed outside :data:`TUNING_SEEDS` (a reported seed), a ``[robustness]`` table (the
        validation is the config's own test condition, nothing else), two entries of one method
        with the same label, a list of values in a ``[[method]]`` (the search chooses; fix each
        parameter to one value), a search space that is not valid (outside the constraints, or
        without the default), or a method with nothing to search.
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
    names = [(entry.name, entry.label) for entry in config.methods]
    twice = next((n for n in names if names.count(n) > 1), None)
    if twice is not None:
        raise InputError(f"{where}: two [[method]] entries of {twice[0]} share the label {twice[1]!r}; give each a distinct "
                         "label (the label names the entry's trials and seeds its sampler)")
    for i, entry in enumerate(config.methods):
        listed = sorted(k for k, values in entry.params.items() if len(values) > 1)
        if listed:
            raise InputError(f"{where}: [[method]] #{i + 1} ({entry.name}) params.{listed[0]} is a list; "
                             "gslbench tune searches the method's search_space: fix each parameter to one value")
        cls = load_method(entry.name)
        declared = getattr(cls, "search_space", {})
        bad = outside_constraints(declared, getattr(cls, "parameter_constraints", {})) + defaults_outside(declared, method_parameters(cls))
        if bad:
            raise InputError(f"{where}: [[method]] #{i + 1} ({entry.name}): its search_space is not valid ({bad[0]}); "
                             f"fix the method's search_space (`gslbench check {entry.name}` lists every problem)")
        if not searched_space(entry):
            raise InputError(f"{where}: [[method]] #{i + 1} ({entry.name}): nothing to search (the method declares no "
                             "search_space, or the entry fixes all of it); remove the entry or free a parameter")
