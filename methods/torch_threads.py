"""Run torch on one intra-op thread while a small network trains or predicts."""

from __future__ import annotations

import contextlib
from typing import Iterator

import torch


@contextlib.contextmanager
def one_torch_thread() -> Iterator[None]:
    """Run torch on one intra-op thread, then restore the caller's setting.

    gslbench's torch networks are tiny (160 x 29 x 29 full batches): on a busy 2-core machine a
    second thread made training steps 5-60x slower, and one thread also makes the float
    reductions, hence the weights, independent of the machine's core count.
    """
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)
