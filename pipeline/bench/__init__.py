"""Benchmarks: they print tables; targets live here, never in timed tests."""
