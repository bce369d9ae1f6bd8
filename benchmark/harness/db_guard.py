"""Owning only our database: recognise a gslbench store before touching it, and say what went wrong.

A results database carries a marker table, :data:`SCHEMA_TABLE`, holding its schema version.
:func:`inspect_database` looks at a file read-only before anything writes to it:

- absent or empty: a new store;
- a marker: ours (a newer version than :data:`SCHEMA_VERSION` gives a warning);
- no marker, but exactly the tables and key columns of a store written before the marker
  existed (``results``, ``runs``, ``cells``): ours, marked on the first write;
- anything else (another program's tables, not SQLite at all): refused, the file unchanged.

:func:`database_errors` turns an ``sqlite3`` error into one line naming the file and the
real cause (read-only, locked, damaged, disk), so a user is never told to delete a valid
database. :func:`check_typed_columns` refuses hand-edited values of the wrong type.
"""

from __future__ import annotations

import sqlite3
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import pandas as pd

from gslbench.datasets.errors import InputError, warn

#: the marker table and the schema version this gslbench writes
SCHEMA_TABLE = "gslbench_schema"
SCHEMA_VERSION = 1
#: the tables of a gslbench store (the marker aside) and the columns that identify ours
OWN_TABLES = {"results", "runs", "cells"}
KEY_COLUMNS = {"results": {"cell_key", "condition", "method", "params", "status"}, "runs": {"run_id", "config_key"},
               "cells": {"cell_key", "status", "run_id"}}
_SQLITE_HEADER = b"SQLite format 3\x00"


def _cause(path: Path, exc: sqlite3.Error) -> str:
    """One line: the file, sqlite's message, what it means and the fix."""
    text = str(exc)
    low = text.lower()
    if "readonly" in low or "read-only" in low:
        return (f"{path}: cannot write the results database ({text}): the file or its folder is read-only; "
                "make both writable (chmod u+w) or choose another --out")
    if "locked" in low or "busy" in low:
        return f"{path}: the results database stayed locked by another process ({text}); wait for it to finish and rerun"
    if "malformed" in low or "not a database" in low or "encrypted" in low:
        return (f"{path}: damaged or not an SQLite database ({text}); it was left unchanged: "
                "choose another --out or move the file away")
    if "disk" in low or "full" in low or "i/o" in low:
        return f"{path}: disk error while using the results database ({text}); free space or check the disk, then rerun"
    if "unable to open" in low:
        return f"{path}: cannot open the results database ({text}); check that the folder exists and is writable"
    return f"{path}: results database error ({type(exc).__name__}: {text})"


@contextmanager
def database_errors(path: Path) -> Iterator[None]:
    """Turn an ``sqlite3`` error of the file (not of our SQL) raised inside into an :class:`InputError` naming ``path``."""
    try:
        yield
    except (sqlite3.IntegrityError, sqlite3.ProgrammingError, sqlite3.InterfaceError):
        raise  # a bug of ours, not of the file
    except sqlite3.Error as exc:
        raise InputError(_cause(path, exc)) from None


def _read_only(path: Path) -> sqlite3.Connection:
    return sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)


def inspect_database(path: Path) -> int | None:
    """What ``path`` is, read-only: ``None`` for a new store, else its schema version (0: unmarked, ours).

    Raises
    ------
    InputError
        The file is not SQLite, or it holds tables that are not a gslbench store's; it is not changed.
    """
    if not path.exists() or path.stat().st_size == 0:
        return None
    with path.open("rb") as f:
        header = f.read(len(_SQLITE_HEADER))
    if header != _SQLITE_HEADER:
        raise InputError(f"{path}: not a gslbench results database (not an SQLite file); it was left unchanged: "
                         "choose another --out or move the file away")
    with database_errors(path):
        con = _read_only(path)
        try:
            tables = {row[0] for row in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if SCHEMA_TABLE in tables:
                version = con.execute(f"SELECT max(version) FROM {SCHEMA_TABLE}").fetchone()[0]
                if not isinstance(version, int):
                    raise InputError(f"{path}: table {SCHEMA_TABLE} holds no schema version; the file is not a "
                                     "gslbench results database or was edited: choose another --out")
                if version > SCHEMA_VERSION:
                    warn(f"{path}: written by a newer gslbench (schema version {version}; this one knows "
                         f"{SCHEMA_VERSION}); upgrade gslbench if anything looks wrong")
                return version
            if not tables:
                return None
            columns = {t: {row[1] for row in con.execute(f"PRAGMA table_info({t})")} for t in tables & OWN_TABLES}
        finally:
            con.close()
    foreign = sorted(tables - OWN_TABLES)
    missing = [t for t in sorted(columns) if not KEY_COLUMNS[t] <= columns[t]]
    if foreign or "results" not in tables or missing:
        what = ", ".join(foreign or missing or ["no results table"])
        raise InputError(f"{path}: not a gslbench results database (tables: {what}); it was left unchanged: "
                         "choose another --out or move the file away")
    return 0


def mark(con: sqlite3.Connection) -> None:
    """Create the marker table with this version if absent (inside the caller's transaction)."""
    con.execute(f"CREATE TABLE IF NOT EXISTS {SCHEMA_TABLE} (version INTEGER NOT NULL)")
    if con.execute(f"SELECT count(*) FROM {SCHEMA_TABLE}").fetchone()[0] == 0:
        con.execute(f"INSERT INTO {SCHEMA_TABLE} (version) VALUES (?)", (SCHEMA_VERSION,))


def check_typed_columns(frame: pd.DataFrame, types: dict[str, str], path: Path, table: str) -> None:
    """Refuse a ``REAL`` or ``INTEGER`` column holding text (a hand-edited database).

    Raises
    ------
    InputError
        Naming the file, the table, the column and the first bad value.
    """
    for column, kind in types.items():
        if column not in frame or kind.split()[0] not in ("REAL", "INTEGER"):
            continue
        values = frame[column]
        bad = values.notna() & pd.to_numeric(values, errors="coerce").isna()
        if bad.any():
            value = values[bad].iloc[0]
            raise InputError(f"{path}: table {table}, column {column} holds {value!r}, not a number; "
                             "the database was edited by hand: restore it or rerun into another --out")
