"""The results store's tables: the contract between the runner (writer) and the report (reader).

One row of ``results`` per cell and test condition (DESIGN.md, "Results").
"""

from __future__ import annotations

#: ``results`` columns and their SQLite types, in order.
RESULT_COLUMNS: dict[str, str] = {
    "cell_key": "TEXT NOT NULL",          # hash of (dataset spec, method, params, seed)
    "condition": "TEXT NOT NULL",         # "test", or "robustness:<axis>=<value>" (axis: sonar|rotation_deg|translation|
                                          # start_heading_error_deg|furniture_shift_m|furniture_remove|none)
    "method": "TEXT NOT NULL",            # registered name
    "params": "TEXT NOT NULL",            # canonical JSON of the method params (sorted keys)
    "variant": "TEXT NOT NULL",           # label: every expanded or non-default param, e.g. "rfnn max_epochs=60"
    "seed": "INTEGER NOT NULL",
    "dataset_key": "TEXT NOT NULL",       # DatasetSpec.key() of the data the row was tested on
    "train_sonar": "REAL", "train_rotation_deg": "REAL", "train_translation": "REAL",
    "test_sonar": "REAL", "test_rotation_deg": "REAL", "test_translation": "REAL",
    "start_heading_error_deg": "REAL",    # the test sets' initial heading error (degrees); NULL for digits
    "n_train": "INTEGER", "n_test": "INTEGER",
    "accuracy": "REAL",                   # fraction in [0, 1], over the test sets of rooms the model was trained on
    "connections": "INTEGER",             # NULL when the method does not report synapses
    "free_parameters": "INTEGER",
    "prepare_train_ms_per_set": "REAL",   # preprocessing of the training sets, per set
    "prepare_ms_per_set": "REAL",         # preprocessing of this row's test sets, per set
    "train_s": "REAL",                    # fit wall time
    "predict_s": "REAL",                  # predict wall time for this row's test sets
    "status": "TEXT NOT NULL",            # "ok" | "failed" | "skipped"
    "error": "TEXT",                      # error text (failed) or reason (skipped)
    "rooms": "TEXT",                      # JSON list of class names, label order
    "y_true": "TEXT",                     # JSON list of true labels of the test sets (-1: an unknown room)
    "y_pred": "TEXT",                     # JSON list of predicted labels
    # the open studies (§5.2-5.3); NULL in rows written before these columns existed
    "test_furniture_shift_m": "REAL",     # test sets' obstacles moved by up to this (metres); NULL for digits
    "test_furniture_remove": "REAL",      # test sets' probability of removing each obstacle; NULL for digits
    "dataset_kind": "TEXT",               # "rooms" | "digits" (scikit-learn's handwritten digits, §5.2)
    "unknown_rooms": "TEXT",              # JSON list of rooms withheld from training (their y_true: -1), or NULL
    "score_source": "TEXT",               # unknown rooms only: "decision_function" | "predict_proba" | NULL (none)
    "scores": "TEXT",                     # unknown rooms only: JSON list, each test set's top class score
}

#: ``runs`` columns: one row per invocation of ``gslbench run``.
RUN_COLUMNS: dict[str, str] = {
    "run_id": "TEXT PRIMARY KEY",         # a fresh id per invocation
    "config_key": "TEXT NOT NULL",        # hash of the canonical config (a changed config is refused without --force)
    "config_toml": "TEXT NOT NULL",       # the config file text as given
    "config_json": "TEXT NOT NULL",       # the parsed, canonical config
    "started_at": "TEXT NOT NULL",        # ISO 8601 UTC
    "finished_at": "TEXT",
    "wall_s": "REAL",
    "machine": "TEXT",                    # JSON: platform, cpu count, memory, python
    "versions": "TEXT",                   # JSON: package -> version
    "git_commit": "TEXT",
    "jobs": "INTEGER",
    "backend": "TEXT",                    # "loky" | "dask" | "sequential"
}
