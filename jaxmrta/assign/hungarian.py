"""Minimum Distance Task Assignment (MDTA), eq. (B.1), with scipy's Hungarian-type solver."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..paths.collisions import conflict_pairs


def solve_mdta(D: np.ndarray) -> np.ndarray:
    """``int[N]`` the goal of each robot minimizing ``sum_ij phi_ij D_ij`` (eqs. B.1-B.4).

    ``D: int[N, N]`` may hold ``UNREACHABLE`` entries; they are large enough never to be chosen
    when a finite assignment exists (instances guarantee one).  Ties are broken by scipy's
    ``linear_sum_assignment`` (deterministic for a given ``D``).  It solves on ``float64``
    (exact for integers below ``2^53``); ``D`` is converted once, straight to it.
    """
    rows, cols = linear_sum_assignment(np.asarray(D, dtype=np.float64))
    phi = np.empty(len(rows), dtype=np.int64)
    phi[rows] = cols
    return phi


def total_distance(D: np.ndarray, phi) -> int:
    """``f(phi) = sum_i D_{i, phi_i}`` (eq. 4.4)."""
    phi = np.asarray(phi)
    return int(np.asarray(D)[np.arange(len(phi)), phi].sum())


def assignment_conflicts(A: np.ndarray, phi) -> np.ndarray:
    """``bool[N, N]``: ``A[i, phi_i, k, phi_k]``, the conflict graph restricted to the chosen
    trajectories (symmetric, zero diagonal).  The one place this gather is written."""
    phi = np.asarray(phi)
    r = np.arange(len(phi))
    return np.asarray(A)[r[:, None], phi[:, None], r[None, :], phi[None, :]]


def conflicting_pairs(A: np.ndarray, phi) -> list[tuple[int, int]]:
    """Robot pairs ``(i, k)``, ``i < k``, whose trajectories conflict under ``phi``:
    ``A[i, phi_i, k, phi_k]``."""
    return conflict_pairs(assignment_conflicts(A, phi))


def count_conflicts(A: np.ndarray, phi) -> int:
    """``h_A(phi)``, eq. (4.20): the number of conflicting robot pairs."""
    return len(conflict_pairs(assignment_conflicts(A, phi)))


def lower_bound(D: np.ndarray) -> int:
    """The MDTA total distance ``min_phi f(phi)`` (eq. B.1): a lower bound of the total
    distance of every plan, collision-free or not."""
    return total_distance(D, solve_mdta(D))
