"""Shared test fixtures: small, seeded datasets."""
