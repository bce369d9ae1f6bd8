"""The paper's "6 sigma Gaussian" corruption (§2.2.1-2.2.2) and the random streams behind it.

A corruption range C gives errors e = C * z / 3 with z a standard normal truncated to
[-3, 3] (resampled, not clipped): sigma = C / 3, so every error lies in [-C, C] and 99.73 % of
the untruncated mass is kept, as in Holman's 6-sigma convention the paper cites [17].

Random numbers come from *counter-based streams*: draw ``i`` of a stream is a pure function of
(stream key, i), computed with the splitmix64 mixer. A data set owns a few keys (one per kind
of draw: path choices, turns, legs, sonar, ...), derived from (seed, split, room, set) by
:func:`stream_keys`. So the j-th turn of a set always gets the same z whatever the corruption
level and whatever the other streams consumed: robustness curves over C are paired draws.
"""

from __future__ import annotations

import numba
import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11, _S8 = (np.uint64(s) for s in (30, 27, 31, 11, 8))
_INV53 = 1.0 / 9007199254740992.0  # 2**-53

#: stream indices within a data set's keys
PATH, TURN, LEG, SONAR, START, FURNITURE = range(6)
N_STREAMS = 6


def stream_keys(seed: int, split_id: int, room: int, index: int) -> np.ndarray:
    """The stream keys of one data set, shape (N_STREAMS,), uint64.

    Derived with ``numpy.random.SeedSequence([seed, split_id, room, index])`` so that every
    (seed, split, room, set) gets statistically independent streams.
    """
    return np.random.SeedSequence([seed, split_id, room, index]).generate_state(N_STREAMS, dtype=np.uint64)


@numba.njit(cache=True)
def _mix(z: np.uint64) -> np.uint64:
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@numba.njit(cache=True)
def stream_uniform(key: np.uint64, i: np.int64) -> float:
    """Draw ``i`` of stream ``key``: a uniform number in (0, 1)."""
    z = _mix(key + (np.uint64(i) + np.uint64(1)) * _GOLDEN)
    return ((z >> _S11) + 0.5) * _INV53


@numba.njit(cache=True)
def stream_z(key: np.uint64, i: np.int64) -> float:
    """Draw ``i`` of stream ``key``: a standard normal truncated to [-3, 3] (Box-Muller, resampled)."""
    base = np.int64(i) << np.int64(8)
    for attempt in range(128):
        u1 = stream_uniform(key, base + 2 * attempt)
        u2 = stream_uniform(key, base + 2 * attempt + 1)
        z = np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
        if -3.0 <= z <= 3.0:
            return z
    return 0.0  # unreachable in practice: P(128 rejections) = 0.0027**128


@numba.njit(cache=True)
def six_sigma(c: float, key: np.uint64, i: np.int64) -> float:
    """Draw ``i`` of stream ``key`` as a 6-sigma error of range ``c``: in [-c, c], sigma = c / 3."""
    if c == 0.0:
        return 0.0
    return c * stream_z(key, i) / 3.0


@numba.njit(cache=True)
def six_sigma_array(c: float, key: np.uint64, start: np.int64, n: np.int64) -> np.ndarray:
    """Draws ``start .. start + n - 1`` of stream ``key`` as 6-sigma errors, shape (n,)."""
    out = np.empty(n)
    for k in range(n):
        out[k] = six_sigma(c, key, start + k)
    return out
