"""SplitMix64: the one random stream of training, identical in the JIT kernel and in Python.

numpy's `Generator` cannot be used inside numba's nopython mode, and numba's own `np.random`
is a different stream from CPython's. So training draws from SplitMix64 (Steele, Lea and
Flood 2014; the seeding generator of xoshiro), written twice: once for the JIT kernel (uint64
arithmetic wraps) and once in plain Python (masked to 64 bits). The two give the same numbers,
which lets a test prove the fast loop equals the textbook loop step by step.

Derived draws, both versions alike:
- `uniform`: the top 53 bits over 2**53, in [0, 1);
- `below(n)`: the top 32 bits times n, shifted down by 32, in [0, n) for n < 2**32.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["SplitMix64", "seed_state", "sm_below", "sm_next", "sm_uniform"]

_MASK = 0xFFFFFFFFFFFFFFFF
_GOLDEN = 0x9E3779B97F4A7C15
_MIX1 = 0xBF58476D1CE4E5B9
_MIX2 = 0x94D049BB133111EB
_INV53 = 1.0 / 9007199254740992.0  # 2**-53

_U_GOLDEN = np.uint64(_GOLDEN)
_U_MIX1 = np.uint64(_MIX1)
_U_MIX2 = np.uint64(_MIX2)
_U30 = np.uint64(30)
_U27 = np.uint64(27)
_U31 = np.uint64(31)
_U11 = np.uint64(11)
_U32 = np.uint64(32)


def seed_state(seed: int) -> int:
    """The 64-bit generator state for an integer seed (negative seeds wrap, two's complement)."""
    return int(seed) & _MASK


class SplitMix64:
    """Plain-Python SplitMix64 (the reference for the JIT version)."""

    def __init__(self, seed: int) -> None:
        self.state = seed_state(seed)

    def next(self) -> int:
        self.state = (self.state + _GOLDEN) & _MASK
        z = self.state
        z = ((z ^ (z >> 30)) * _MIX1) & _MASK
        z = ((z ^ (z >> 27)) * _MIX2) & _MASK
        return z ^ (z >> 31)

    def uniform(self) -> float:
        return (self.next() >> 11) * _INV53

    def below(self, n: int) -> int:
        return ((self.next() >> 32) * n) >> 32


@numba.njit(cache=True, inline="always")
def sm_next(state: np.ndarray) -> np.uint64:
    """Advance `state[0]` (uint64 array of one) and return the next 64-bit output."""
    s = state[0] + _U_GOLDEN
    state[0] = s
    z = (s ^ (s >> _U30)) * _U_MIX1
    z = (z ^ (z >> _U27)) * _U_MIX2
    return z ^ (z >> _U31)


@numba.njit(cache=True, inline="always")
def sm_uniform(state: np.ndarray) -> float:
    return float(sm_next(state) >> _U11) * _INV53


@numba.njit(cache=True, inline="always")
def sm_below(state: np.ndarray, n: int) -> int:
    # int64, not uint64: numba would turn uint64 mixed with int64 into float64.
    return int(np.int64(((sm_next(state) >> _U32) * np.uint64(n)) >> _U32))
