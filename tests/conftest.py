"""Shared test fixtures: small, seeded datasets."""

from __future__ import annotations

import pytest

from gslbench.datasets.dataset import Dataset
from gslbench.datasets.simulator.generate import generate
from gslbench.datasets.simulator.spec import DatasetSpec


@pytest.fixture(scope="session")
def small_spec() -> DatasetSpec:
    """The paper's protocol, reduced: 10 built-in rooms x 4 training / 4 test sets, seed 0."""
    return DatasetSpec(train_per_room=4, test_per_room=4, seed=0)


@pytest.fixture(scope="session")
def small_dataset(small_spec: DatasetSpec) -> Dataset:
    """``generate(small_spec)``: 80 data sets (40 train, 40 test)."""
    return generate(small_spec)
