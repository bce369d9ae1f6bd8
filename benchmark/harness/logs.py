"""A run's log files in OUT: ``run.log`` (what happened, one line per event) and ``errors.log``
(every failed cell's full traceback).

Both are appended to, run after run, each line or block stamped with the time and run id, so a
resumed run keeps the history of the earlier ones. ``results.csv`` keeps one line per failure
(``error``: phase, exception and where); the traceback behind it is in ``errors.log``.
"""

from __future__ import annotations

from pathlib import Path

from gslbench.benchmark.harness.store import utc_now

RUN_LOG = "run.log"
ERRORS_LOG = "errors.log"


class RunLogs:
    """Append-only ``OUT/run.log`` and ``OUT/errors.log`` of one invocation.

    Parameters
    ----------
    out : Path
        The run's output directory (it exists: the store created it).
    run_id : str
        The invocation's id (table ``runs``), written on every line.
    """

    def __init__(self, out: Path, run_id: str):
        self.run_log = Path(out) / RUN_LOG
        self.errors_log = Path(out) / ERRORS_LOG
        self.run_id = run_id
        self.n_errors = 0

    def _append(self, path: Path, text: str) -> None:
        with path.open("a", encoding="utf-8") as f:
            f.write(text)

    def line(self, message: str) -> None:
        """One event in ``run.log``."""
        text = " ".join(message.split())  # one line, whatever the message holds
        self._append(self.run_log, f"{utc_now()} {self.run_id} {text}\n")

    def skipped(self, variant: str, seed: int, cell_key: str, reason: str) -> None:
        """A cell its method declared invalid, with the method's reason."""
        self.line(f"skipped {variant} seed={seed} (cell {cell_key}): {reason}")

    def failed(self, variant: str, seed: int, cell_key: str, error: str, traceback_text: str | None) -> None:
        """A failed cell: one line in ``run.log``, its full traceback in ``errors.log``."""
        self.n_errors += 1
        self.line(f"failed {variant} seed={seed} (cell {cell_key}): {error}; traceback in {self.errors_log.name}")
        header = f"=== {utc_now()} run {self.run_id} cell {cell_key}: {variant} seed={seed}\n{error}\n"
        body = (traceback_text or "(no traceback recorded)\n").rstrip("\n") + "\n\n"
        self._append(self.errors_log, header + body)
