"""Where cells run: in this process, on local loky workers, or on an existing Dask cluster.

Local workers go through joblib (``parallel_config``); the Dask cluster through its client's
``submit`` (task arguments may hold Dask futures, e.g. scattered dataset files:
:mod:`gslbench.benchmark.harness.cluster_data`). Results stream back as tasks finish; the
parent writes them.
"""

from __future__ import annotations

import re
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Sequence

from joblib import Parallel, delayed, parallel_config
from joblib.externals.loky import get_reusable_executor

from gslbench.datasets.errors import InputError

from gslbench.benchmark.harness.signals import quiet_worker


#: the network schemes of a Dask scheduler address
SCHEMES = ("tcp", "tls", "ws", "wss", "ucx")
SCHEDULER_ADDRESS = re.compile(rf"(({'|'.join(SCHEMES)})://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):[0-9]{{1,5}}")


def backend_name(backend: str, jobs: int) -> str:
    """The backend that runs: ``"sequential"`` for one local job, else ``backend``."""
    return "sequential" if backend == "loky" and jobs == 1 else backend


@contextmanager
def dask_client(scheduler: str) -> Iterator[Any]:
    """A client of an existing Dask scheduler, the default one while the context lasts.

    It waits for the scheduler up to dask's ``distributed.comm.timeouts.connect``.

    Raises
    ------
    InputError
        If the scheduler cannot be reached.
    """
    from distributed import Client

    if not SCHEDULER_ADDRESS.fullmatch(scheduler):  # checked here: a Client that fails to parse it can deadlock on close
        raise InputError(f"--scheduler {scheduler}: not a Dask scheduler address; give [SCHEME://]HOST:PORT, "
                         f"e.g. tcp://10.0.0.5:8786 (schemes: {', '.join(SCHEMES)})")
    try:
        client = Client(scheduler, set_as_default=True)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:  # unreachable, or not an address
        raise InputError(
            f"--scheduler {scheduler}: cannot reach the Dask scheduler ({exc}); start one "
            "(`dask scheduler`, then `dask worker ADDR` on each machine) or check the address"
        ) from None
    with client:
        yield client


def execute(fn: Callable[..., Any], tasks: Sequence[tuple], *, backend: str, jobs: int) -> Iterator[Any]:
    """Call ``fn(*task)`` for each task; yield the results in the order they finish.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled to the workers).
    tasks : sequence of tuple
        Positional arguments of each call.
    backend : {"loky", "dask"}
        ``"dask"`` needs an open :func:`dask_client`.
    jobs : int
        Local workers (loky); 1 runs in this process.
    """
    name = backend_name(backend, jobs)
    if name == "sequential":
        for task in tasks:
            yield fn(*task)
        return
    if name == "dask":
        yield from _on_dask(fn, tasks)
        return
    try:
        with parallel_config(backend=name, n_jobs=jobs, initializer=quiet_worker):  # workers leave Ctrl-C to the parent
            yield from Parallel(return_as="generator_unordered", batch_size=1)(delayed(fn)(*task) for task in tasks)
    except BaseException:  # stopped (Ctrl-C, SIGTERM) or failed: no worker may outlive the run
        get_reusable_executor(reuse=True).shutdown(wait=False, kill_workers=True)
        raise
    # all tasks are done: free the idle workers' memory (their memoized datasets) now
    # rather than after loky's idle timeout, while the report is written
    get_reusable_executor(reuse=True).shutdown(wait=True)


def _on_dask(fn: Callable[..., Any], tasks: Sequence[tuple]) -> Iterator[Any]:
    """The tasks on the default Dask client's cluster, results as they finish; cancelled if stopped."""
    from distributed import as_completed, get_client

    client = get_client()
    futures = [client.submit(fn, *task, pure=False) for task in tasks]
    try:
        for future in as_completed(futures):
            result = future.result()
            future.release()  # the worker may forget it
            yield result
    except BaseException:  # stopped or failed: the cluster drops the remaining tasks
        client.cancel(futures)
        raise
