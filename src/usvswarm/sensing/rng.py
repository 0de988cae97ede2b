"""Counter-based random numbers for numba kernels: a value is a pure function of a seed and
up to three integer indices (splitmix64 finaliser, Steele, Lea & Flood 2014), so a draw for
(receiver, sender, message) needs no stored state and no sequential generator, and threads
give the same numbers as one thread.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_INV53 = 1.0 / 9007199254740992.0  # 2**-53


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def _mix(z):
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def hash4(seed, a, b, c):
    """64-bit hash of (seed, a, b, c), all non-negative integers."""
    z = _mix(np.uint64(seed) + _GOLDEN)
    z = _mix(z ^ (np.uint64(a) + _GOLDEN))
    z = _mix(z ^ (np.uint64(b) + _GOLDEN))
    return _mix(z ^ (np.uint64(c) + _GOLDEN))


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def uniform(seed, a, b, c):
    """Uniform in [0, 1) from (seed, a, b, c)."""
    return float(hash4(seed, a, b, c) >> _S11) * _INV53


@numba.njit(cache=True, forceinline=True, error_model="numpy")
def normal2(seed, a, b, c):
    """Two independent standard normals from (seed, a, b, c) (Box-Muller)."""
    u1 = 1.0 - uniform(seed, a, b, 2 * c)  # (0, 1]
    u2 = uniform(seed, a, b, 2 * c + 1)
    r = math.sqrt(-2.0 * math.log(u1))
    t = 2.0 * math.pi * u2
    return r * math.cos(t), r * math.sin(t)
