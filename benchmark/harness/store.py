"""The results store: ``OUT/results.sqlite`` (stdlib sqlite3) and its CSV export.

Tables: ``results`` and ``runs`` as fixed in :mod:`gslbench.benchmark.harness.schema`, plus ``cells`` (which run
last wrote each cell, bookkeeping). Only the parent process writes. A cell's rows go in one
transaction, so a run killed at any moment leaves every cell either complete or absent: a
rerun skips the complete ones and no row is lost or duplicated (``(cell_key, condition)`` is
the primary key of ``results``).

Before anything is written the file is recognised as ours (:mod:`gslbench.benchmark.harness.db_guard`:
a marker table with the schema version); another program's database is refused unchanged, and
every sqlite error becomes one line naming the file and the cause. The CSV export is atomic,
through a temporary file of its own (:mod:`gslbench.datasets.safe_io`).
"""

from __future__ import annotations

import csv
import functools
import io
import sqlite3
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence, TypeVar

from gslbench.datasets.errors import InputError
from gslbench.datasets.safe_io import write_text

from gslbench.benchmark.harness.db_guard import database_errors, inspect_database, mark
from gslbench.benchmark.harness.schema import RUN_COLUMNS, result_columns

DB_NAME = "results.sqlite"
CSV_NAME = "results.csv"

#: row order of the CSV export (and of the report's reader)
EXPORT_ORDER = ("method", "params", "seed", "condition", "cell_key")


_F = TypeVar("_F", bound=Callable[..., Any])


def _named_errors(method: _F) -> _F:
    """Run a store method with its sqlite errors turned into one line naming the database."""
    @functools.wraps(method)
    def wrapper(self: "ResultStore", *args: Any, **kwargs: Any) -> Any:
        with database_errors(self.path):
            return method(self, *args, **kwargs)
    return wrapper  # type: ignore[return-value]


def utc_now() -> str:
    """The current time, ISO 8601 UTC."""
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


class ResultStore:
    """An open results database in a run's output directory.

    Parameters
    ----------
    out : Path
        The output directory (created if needed); the database is ``out / "results.sqlite"``.

    Raises
    ------
    InputError
        The database is a link, not a gslbench store (left unchanged), or cannot be opened.
    """

    def __init__(self, out: Path):
        out.mkdir(parents=True, exist_ok=True)
        self.path = out / DB_NAME
        if self.path.is_symlink():
            raise InputError(f"{self.path}: is a symbolic link; gslbench never writes through links: "
                             "remove the link or choose another --out")
        self.version = inspect_database(self.path)  # refuses a foreign file before anything touches it
        with database_errors(self.path):
            self.con = sqlite3.connect(self.path, timeout=30)
            self._create()

    def __enter__(self) -> "ResultStore":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection (committed cells are on disk already)."""
        self.con.close()

    def _create(self) -> None:
        cols = ", ".join(f"{name} {kind}" for name, kind in result_columns().items())
        run_cols = ", ".join(f"{name} {kind}" for name, kind in RUN_COLUMNS.items())
        with self.con:
            mark(self.con)
            self.con.execute(f"CREATE TABLE IF NOT EXISTS results ({cols}, PRIMARY KEY (cell_key, condition))")
            self.con.execute(f"CREATE TABLE IF NOT EXISTS runs ({run_cols})")
            self.con.execute(
                "CREATE TABLE IF NOT EXISTS cells (cell_key TEXT PRIMARY KEY, status TEXT NOT NULL, "
                "run_id TEXT NOT NULL, finished_at TEXT NOT NULL)"
            )
            # a database written before a column was added to the schema gains it (NULL in old rows)
            for table, columns in (("results", result_columns()), ("runs", RUN_COLUMNS)):
                have = {row[1] for row in self.con.execute(f"PRAGMA table_info({table})")}
                for name, kind in columns.items():
                    if name not in have:
                        self.con.execute(f"ALTER TABLE {table} ADD COLUMN {name} {kind.replace(' NOT NULL', '')}")

    # ------------------------------------------------------------------ runs
    @_named_errors
    def last_run(self) -> dict[str, Any] | None:
        """The latest row of ``runs`` as a dict, or ``None`` if this store has none."""
        cur = self.con.execute("SELECT * FROM runs ORDER BY started_at DESC, rowid DESC LIMIT 1")
        row = cur.fetchone()
        return None if row is None else dict(zip([d[0] for d in cur.description], row))

    @_named_errors
    def start_run(self, run: dict[str, Any]) -> None:
        """Insert a ``runs`` row (keys of :data:`RUN_COLUMNS`; missing ones are NULL)."""
        unknown = set(run) - set(RUN_COLUMNS)
        if unknown:
            raise ValueError(f"unknown runs columns: {sorted(unknown)}")
        names = list(run)
        with self.con:
            self.con.execute(
                f"INSERT INTO runs ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})",
                [run[n] for n in names],
            )

    @_named_errors
    def finish_run(self, run_id: str, wall_s: float) -> None:
        """Record the end of a run that went to completion."""
        with self.con:
            self.con.execute("UPDATE runs SET finished_at = ?, wall_s = ? WHERE run_id = ?", (utc_now(), wall_s, run_id))

    # ------------------------------------------------------------------ cells
    @_named_errors
    def completed(self, required: dict[str, Sequence[str]]) -> set[str]:
        """The cells that need no rerun.

        Parameters
        ----------
        required : dict
            Cell key -> the conditions the current config asks of it.

        Returns
        -------
        set of str
            Keys with a ``skipped`` row, or an ``ok`` row for every required condition.
            Failed cells are never complete: "recorded, never cached".
        """
        have: dict[str, dict[str, str]] = {}
        for key, cond, status in self.con.execute("SELECT cell_key, condition, status FROM results"):
            have.setdefault(key, {})[cond] = status
        done = set()
        for key, conds in required.items():
            mine = have.get(key, {})
            if "skipped" in mine.values() or all(mine.get(c) == "ok" for c in conds):
                done.add(key)
        return done

    @_named_errors
    def write_cell(self, cell_key: str, rows: Sequence[dict[str, Any]], conditions: Iterable[str], run_id: str) -> None:
        """Replace a cell's rows in one transaction.

        The cell's failed or skipped rows and its rows for ``conditions`` (those the current
        config asks for) are deleted, then ``rows`` inserted; rows of other conditions, written
        under an earlier config (``--force``), stay.
        """
        conds = list(conditions)
        names = list(result_columns())
        with self.con:
            self.con.execute(
                f"DELETE FROM results WHERE cell_key = ? AND (status != 'ok' OR condition IN ({', '.join('?' * len(conds))}))",
                [cell_key, *conds],
            )
            self.con.executemany(
                f"INSERT INTO results ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})",
                [[row[n] for n in names] for row in rows],
            )
            status = "failed" if any(r["status"] == "failed" for r in rows) else rows[0]["status"]
            self.con.execute(
                "INSERT OR REPLACE INTO cells (cell_key, status, run_id, finished_at) VALUES (?, ?, ?, ?)",
                (cell_key, status, run_id, utc_now()),
            )

    def relabel(self, variants: dict[str, str]) -> int:
        """Set the stored ``variant`` label of cells (cell key -> label) where it differs.

        Labels are presentation, not identity (the cell key is): a finished cell stored under an
        older label takes the current one, so that one report never shows two labels for a
        variant. Returns the number of rows changed.
        """
        with self.con:
            cur = self.con.executemany(
                "UPDATE results SET variant = ? WHERE cell_key = ? AND variant != ?",
                [(label, key, label) for key, label in variants.items()],
            )
        return cur.rowcount

    @_named_errors
    def rows(self, cell_keys: Sequence[str] | None = None) -> list[dict[str, Any]]:
        """Every ``results`` row (or those of ``cell_keys``) as a dict, in :data:`EXPORT_ORDER`."""
        where, args = ("", ()) if cell_keys is None else (f"WHERE cell_key IN ({', '.join('?' * len(cell_keys))})", tuple(cell_keys))
        cur = self.con.execute(f"SELECT * FROM results {where} ORDER BY {', '.join(EXPORT_ORDER)}", args)
        names = [d[0] for d in cur.description]
        return [dict(zip(names, row)) for row in cur]

    @_named_errors
    def export_csv(self, path: Path) -> int:
        """Write every ``results`` row to ``path`` (NULL as an empty field); return the row count."""
        rows = self.rows()
        text = io.StringIO(newline="")
        writer = csv.writer(text)
        writer.writerow(result_columns())
        for row in rows:
            writer.writerow(["" if row[n] is None else row[n] for n in result_columns()])
        write_text(path, text.getvalue())  # a temporary file of this writer alone, then an atomic rename
        return len(rows)
