"""Training failures (issue 26): a cell whose model did not learn is reported as a training failure,
never drawn or tabulated as an accuracy.

Rule (our operational reading of "accuracy near chance"): a cell is a **training failure** when
its main result (condition ``test``, status ``ok``) has a test accuracy less than
:data:`NEAR_CHANCE_POINTS` percentage points above chance, chance being 1 / N for the N rooms the
model was trained on (the length of the row's ``rooms``). At N = 10 that is below 15 %, at N = 235
below 5.4 %. The loss curve (the issue's other sign) is not in the results rows, so it is not part
of the rule.

Whoever reads results for a report, a table or the leaderboard applies
:func:`mark_training_failures`: every row of such a cell (each of its conditions) becomes
``status = "failed"`` with the reason in ``error`` (:data:`PREFIX`), so it is counted among the
failed cells and never averaged, ranked or drawn as an accuracy. The stored results are not
changed (``gslbench compare`` compares them as they are).
"""

from __future__ import annotations

import json

import pandas as pd

#: how far above chance (percentage points) a model must score to count as trained
NEAR_CHANCE_POINTS = 5.0


def trained_rooms(rooms: object) -> int:
    """N, the rooms a row's model was trained on (its ``rooms`` JSON list); 0 when unknown."""
    return len(json.loads(rooms)) if isinstance(rooms, str) and rooms else 0


def is_training_failure(accuracy: float, n_rooms: int) -> bool:
    """Whether ``accuracy`` (a fraction) is within :data:`NEAR_CHANCE_POINTS` of chance 1 / ``n_rooms``
    (never with one room or fewer: nothing to learn)."""
    return n_rooms > 1 and 100.0 * accuracy < 100.0 / n_rooms + NEAR_CHANCE_POINTS - 1e-9  # 1e-9: 15 % at N = 10 is not below


def training_failures(rows: pd.DataFrame) -> pd.Series:
    """Which rows (with ``accuracy`` and ``rooms``) are training failures, by the module's rule."""
    if rows.empty:
        return pd.Series(dtype=bool, index=rows.index)
    return pd.Series([is_training_failure(float(a), trained_rooms(r)) for a, r in zip(rows["accuracy"], rows["rooms"])],
                     index=rows.index, dtype=bool)


#: how a marked row's ``error`` starts
PREFIX = "training failure"


def mark_training_failures(results: pd.DataFrame) -> pd.DataFrame:
    """``results`` with every row of a training-failure cell marked failed (module docstring)."""
    main = results[(results["condition"] == "test") & (results["status"] == "ok") & results["accuracy"].notna()]
    failed = main[training_failures(main)]
    if failed.empty:
        return results
    reasons = {key: f"{PREFIX}: test accuracy {100 * float(a):.1f} % is less than {NEAR_CHANCE_POINTS:g} points above "
                    f"chance ({100 / trained_rooms(r):.2f} %, N = {trained_rooms(r)} rooms)"
               for key, a, r in zip(failed["cell_key"], failed["accuracy"], failed["rooms"])}
    out = results.copy()
    out["error"] = out["error"].astype(object)
    hit = out["cell_key"].isin(list(reasons))
    out.loc[hit, "status"] = "failed"
    out.loc[hit, "error"] = out.loc[hit, "cell_key"].map(reasons)
    return out


def marked_failures(results: pd.DataFrame) -> pd.DataFrame:
    """The main-result rows that :func:`mark_training_failures` marked."""
    return results[(results["condition"] == "test") & (results["status"] == "failed")
                   & results["error"].fillna("").astype(str).str.startswith(PREFIX)]


def failure_text(accuracy: float, n_rooms: int) -> str:
    """``training failure (2.3 %; chance 0.4 %)``."""
    return f"training failure ({100 * accuracy:.1f} %; chance {100 / n_rooms:.1f} %)"
