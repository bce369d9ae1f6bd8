"""numpy's pairwise summation, compiled: so that a compiled kernel's sums are numpy's to the last bit.

``np.sum`` (and ``np.mean``, its sum divided by the count) of a contiguous float64 vector adds in
blocks of eight partial sums and splits longer vectors in halves; a sequential sum of the same
values can differ in the last bits. The recall kernels that must return numpy's scores exactly
(driftmatch's per-leg penalty, the Kohonen's fine-shift scores) use :func:`numpy_sum`.
"""

from __future__ import annotations

import numba


@numba.njit(cache=True)
def numpy_sum(a):
    """``np.sum`` of a contiguous float64 vector, numpy's pairwise summation reproduced bit for bit."""
    n = a.shape[0]
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    if n <= 128:
        r = a[:8].copy()
        i = 8
        while i < n - (n % 8):
            for j in range(8):
                r[j] += a[i + j]
            i += 8
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        while i < n:
            res += a[i]
            i += 1
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return numpy_sum(a[:n2]) + numpy_sum(a[n2:])
