"""Progress of a run on stderr: a tqdm bar (done / total, failures, ETA) or, quiet, one log line per item."""

from __future__ import annotations

import sys
import time

from tqdm import tqdm


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"


class Progress:
    """Count finished items of a run.

    Parameters
    ----------
    total : int
        Items in the whole run (those finished by earlier runs included).
    initial : int
        Items already finished before this invocation.
    desc : str
        What is counted, e.g. ``"cells"``.
    quiet : bool
        Log lines instead of a bar.
    failures : bool
        Show the count of failed items.
    """

    def __init__(self, total: int, initial: int = 0, desc: str = "cells", quiet: bool = False, failures: bool = True):
        self.total, self.initial, self.done, self.desc = total, initial, initial, desc
        self.failures = 0
        self.show_failures = failures
        self.start = time.perf_counter()
        self.bar = None if quiet else tqdm(
            total=total, initial=initial, desc=desc, unit=desc.rstrip("s") or "item", file=sys.stderr,
            dynamic_ncols=True, smoothing=0.1, postfix={"failures": 0} if failures else None,
        )

    def update(self, label: str, failed: bool = False) -> None:
        """One more item finished; ``label`` describes it (quiet mode logs it)."""
        self.done += 1
        self.failures += int(failed)
        if self.bar is not None:
            if failed:
                self.bar.set_postfix(failures=self.failures, refresh=False)
            self.bar.update(1)
            return
        elapsed = time.perf_counter() - self.start
        fresh = self.done - self.initial
        eta = elapsed / fresh * (self.total - self.done)
        failures = f"failures={self.failures}, " if self.show_failures else ""
        print(
            f"[{self.done}/{self.total} {self.desc}] {label}  ({failures}elapsed {_duration(elapsed)}, eta {_duration(eta)})",
            file=sys.stderr, flush=True,
        )

    def close(self) -> None:
        """Finish the bar."""
        if self.bar is not None:
            self.bar.close()
