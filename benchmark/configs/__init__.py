"""Benchmark configs shipped with gslbench (``paper.toml``, ``quick.toml``, ...)."""
