"""Benchmark suites that reproduce the seed documents' tables in simulation."""
