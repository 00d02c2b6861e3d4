"""Minimum Distance Task Assignment (MDTA), eq. (B.1), with scipy's Hungarian-type solver."""

from __future__ import annotations

import functools
import importlib.machinery
import importlib.util
import os
import sys

import numpy as np

from ..paths.collisions import conflict_pairs


@functools.cache
def lsap():
    """scipy's ``linear_sum_assignment`` (the compiled ``scipy.optimize._lsap``, which is what
    ``scipy.optimize`` exports), loaded from its file without running the package
    ``scipy.optimize``'s ``__init__``, which imports ``scipy.linalg``, ``fft`` and ``special``
    (most of the start-up of a small solve); from ``scipy.optimize`` itself where the file is
    not found."""
    mod = sys.modules.get("scipy.optimize._lsap")
    if mod is None:
        import scipy

        folder = os.path.join(os.path.dirname(scipy.__file__), "optimize")
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            path = os.path.join(folder, "_lsap" + suffix)
            if os.path.exists(path):
                spec = importlib.util.spec_from_file_location("scipy.optimize._lsap", path)
                mod = importlib.util.module_from_spec(spec)
                spec.loader.exec_module(mod)
                break
    if mod is not None and hasattr(mod, "linear_sum_assignment"):
        return mod.linear_sum_assignment
    from scipy.optimize import linear_sum_assignment  # pragma: no cover - another layout

    return linear_sum_assignment  # pragma: no cover


def solve_mdta(D: np.ndarray) -> np.ndarray:
    """``int[N]`` the goal of each robot minimizing ``sum_ij phi_ij D_ij`` (eqs. B.1-B.4).

    ``D: int[N, N]`` may hold ``UNREACHABLE`` entries; they are large enough never to be chosen
    when a finite assignment exists (instances guarantee one).  Ties are broken by scipy's
    ``linear_sum_assignment`` (deterministic for a given ``D``).  It solves on ``float64``
    (exact for integers below ``2^53``); ``D`` is converted once, straight to it.
    """
    rows, cols = lsap()(np.asarray(D, dtype=np.float64))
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
