"""The room filter of the ``tour`` method: which room the robot is in after a tour (issue 23).

A tour's rooms ``r_1 .. r_k`` are drawn backwards from the last (:mod:`gslbench.datasets.buildings.tours`):
the last room is any room, each room before it is drawn given the room after it, and the drive
``d_i`` into room ``r_i`` depends on the pair. Its joint probability, with the runs' evidence
``e_i(r) = p(run_i | r)``, is

    P(r_1..r_k, runs, drives) = P(r_k) * prod_i e_i(r_i) * prod_{i>1} B(r_{i-1} | r_i) L(d_i | r_{i-1}, r_i)

and the belief over the current room after each room follows from one pass in tour order
(:func:`filter_rooms`): ``m_1 = e_1``, ``m_i(b) = e_i(b) * sum_a m_{i-1}(a) M_i[a, b]`` with
``M_i[a, b] = B(a | b) L(d_i | a, b)``, and ``P(r_k | ...) ∝ P(r_k) m_k(r_k)``. It is exact for
that model: the tests compare it with the sum over every room sequence.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.special import logsumexp


def filter_rooms(log_emissions: np.ndarray, log_moves: Sequence[np.ndarray], log_prior: np.ndarray | None = None) -> np.ndarray:
    """The log posterior of the current room after each room of one tour.

    Parameters
    ----------
    log_emissions : ndarray of shape (k, n_rooms)
        ``log e_i(r)`` of each room of the tour, oldest first.
    log_moves : sequence of k - 1 ndarrays of shape (n_rooms, n_rooms)
        ``log M_i[a, b]``: the drive into room ``i + 1`` (0-based ``i + 1``) came from ``a`` to ``b``.
    log_prior : ndarray of shape (n_rooms,), optional
        ``log P(r_k)`` of the current room (default: uniform).

    Returns
    -------
    ndarray of shape (k, n_rooms)
        Row ``i``: the normalized log posterior of the current room after room ``i`` (the tour
        cut there).
    """
    log_emissions = np.asarray(log_emissions, dtype=np.float64)
    k, n = log_emissions.shape
    if len(log_moves) != k - 1:
        raise ValueError(f"{len(log_moves)} drives for a tour of {k} rooms: need {k - 1}")
    prior = np.zeros(n) if log_prior is None else np.asarray(log_prior, dtype=np.float64)
    out = np.empty((k, n))
    message = log_emissions[0].copy()
    for i in range(k):
        if i > 0:
            message = log_emissions[i] + logsumexp(message[:, None] + np.asarray(log_moves[i - 1]), axis=0)
        posterior = message + prior
        out[i] = posterior - logsumexp(posterior)
    return out
