"""A cell's peak memory and model size (issue 15): measured, not estimated."""

from __future__ import annotations

import pickle
import sys

import numpy as np
import pytest

from gslbench.benchmark.harness.cell_costs import peak_memory_mb, pickled_size, process_name, reset_peak_memory


def test_pickled_size_is_the_length_of_the_pickle():
    model = {"weights": np.arange(100_000, dtype=np.float64), "classes": ["a", "b"]}
    assert pickled_size(model) == len(pickle.dumps(model, protocol=5))
    assert pickled_size(lambda x: x) is None  # a lambda does not pickle


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the high-water mark is reset on Linux only")
def test_the_peak_is_the_cell_s_own_after_a_reset():
    big = np.ones(64 * 2**20 // 8)  # 64 MiB, touched
    del big
    assert reset_peak_memory()
    before = peak_memory_mb()
    block = np.ones(32 * 2**20 // 8)  # 32 MiB more than after the reset
    after = peak_memory_mb()
    del block
    assert after - before >= 30
    assert reset_peak_memory() and peak_memory_mb() < after  # the reset forgets the 32 MiB block
    assert process_name().endswith(f":{__import__('os').getpid()}")
