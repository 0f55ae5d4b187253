"""How the law functions are compiled: numba with its reference counting off (`_nrt=False`, a
private numba switch). They allocate nothing, and without reference counting the path arrays
cost nothing to pass into them (docs/controllers.md, "In the kernel")."""

from numba import njit

law_jit = njit(cache=True, _nrt=False)  # type: ignore[call-overload]
