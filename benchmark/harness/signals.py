"""Stopping cleanly on Ctrl-C (SIGINT) and SIGTERM.

While :func:`stop_on_signals` lasts, both signals raise :class:`Stopped` (a
``KeyboardInterrupt``) in the parent, which then kills its workers, exports the CSV and
prints one line (the ``gslbench`` command's exit status is 128 + the signal number). The
store needs nothing: a cell's rows are one transaction, so a stopped run leaves every cell
complete or absent.

Workers leave SIGINT to the parent (:func:`quiet_worker`): Ctrl-C reaches every process of
the terminal's process group, and a worker that died of it would print a traceback. The
parent recognises its workers by :data:`PARENT_ENV`, which it sets before starting them.
"""

from __future__ import annotations

import os
import signal
import threading
from contextlib import contextmanager
from typing import Any, Iterator

#: environment variable holding the pid of the gslbench process that started the workers
PARENT_ENV = "GSLBENCH_PARENT_PID"
_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Stopped(KeyboardInterrupt):
    """The run was asked to stop by a signal.

    Attributes
    ----------
    signum : int
    """

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def interrupt_of(exc: BaseException) -> KeyboardInterrupt | None:
    """The interrupt behind ``exc``: itself, or the one numba's kernels wrapped in SystemErrors
    (a signal handler that raises while compiled code runs surfaces as a chain of them)."""
    seen: BaseException | None = exc
    while isinstance(seen, SystemError):
        seen = seen.__cause__ or seen.__context__
    return seen if isinstance(seen, KeyboardInterrupt) else None


def _raise(signum: int, frame: Any) -> None:
    raise Stopped(signum)


def stopped_signal(exc: BaseException) -> int | None:
    """The signal number that stopped a run, from the exception that ended it (SIGINT for a plain
    Ctrl-C); None when ``exc`` is no interrupt (the caller re-raises it)."""
    stop = interrupt_of(exc)
    return None if stop is None else getattr(stop, "signum", signal.SIGINT)


@contextmanager
def stop_on_signals() -> Iterator[None]:
    """SIGINT and SIGTERM raise :class:`Stopped` in the main thread while the context lasts.

    Outside the main thread (a library caller's worker thread) nothing is installed.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    os.environ[PARENT_ENV] = str(os.getpid())
    previous = {s: signal.signal(s, _raise) for s in _SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def quiet_worker() -> None:
    """In a worker process of a gslbench run: ignore SIGINT (the parent stops the workers)."""
    parent = os.environ.get(PARENT_ENV)
    if parent and parent != str(os.getpid()) and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
