"""The harness: config, benchmark matrix, runner, results store, execution backends."""
