"""Shared test settings: numba compiles (or loads its cache) on first call, so no per-example
deadline; examples stay deterministic run to run."""

from hypothesis import settings

settings.register_profile("hilare", deadline=None, derandomize=True, max_examples=60)
settings.load_profile("hilare")
