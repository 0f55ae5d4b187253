"""Helpers the tests, benchmarks and README screenshots share: one copy each."""
