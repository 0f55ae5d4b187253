"""Hilare tests; `tests.support` holds the helpers they share."""
