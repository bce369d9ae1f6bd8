"""gslbench's harness: config, benchmark matrix, runner, results store, reports, perf and the CLI."""
