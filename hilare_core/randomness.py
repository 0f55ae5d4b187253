"""Per-run random numbers inside the numba kernel: SplitMix64 (Steele, Lea & Flood 2014).

The generator's whole state is one uint64 the kernel keeps in a local variable, so each run
draws its own stream from its seed alone: a batched run under `prange` draws exactly what the
single run draws, whatever thread it lands on. numba's `np.random.*` keeps a per-thread state
and costs 12-40 ns a draw; these cost a few ns, which keeps disturbed runs near the ideal
kernel's speed (docs/experiment.md).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_MIX_1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX_2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)
_TO_UNIT = 2.0**-53


@njit(cache=True)
def _mix(z: np.uint64) -> np.uint64:
    z = (z ^ (z >> _S30)) * _MIX_1
    z = (z ^ (z >> _S27)) * _MIX_2
    return z ^ (z >> _S31)


@njit(cache=True)
def seed_state(seed: int) -> np.uint64:
    """The generator state of a seed (an int64 >= 0), mixed so neighbouring seeds are unrelated."""
    return _mix(np.uint64(seed) + _GAMMA)


@njit(cache=True)
def uniform(state: np.uint64) -> tuple[np.uint64, float]:
    """(next state, a uniform draw in [0, 1) with 53 random bits)."""
    state = state + _GAMMA
    return state, (_mix(state) >> _S11) * _TO_UNIT


@njit(cache=True)
def normal_pair(state: np.uint64) -> tuple[np.uint64, float, float]:
    """(next state, two independent standard normal draws) by the Box-Muller transform."""
    state, u1 = uniform(state)
    state, u2 = uniform(state)
    radius = math.sqrt(-2.0 * math.log(1.0 - u1))  # 1 - u1 is in (0, 1]
    angle = 2.0 * math.pi * u2
    return state, radius * math.cos(angle), radius * math.sin(angle)


@njit(cache=True)
def substream(state: np.uint64, index: int) -> np.uint64:
    """An independent stream's state derived from a run's state, one per error source, so
    switching one source off leaves the draws of the others unchanged."""
    return _mix(state ^ _mix(np.uint64(index) + _GAMMA))
