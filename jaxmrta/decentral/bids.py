"""The decentralized initial assignment's bids, costs that CBAA (:mod:`.cbaa`) and the
auction compare (the lowest wins): the distances (5.7), decentralized MCTA's expected
collisions in a robot's neighbourhood (5.3-5.6) from the local conflict rows it builds
itself, and beyond the thesis the conditional expectation given the goals the neighbours
hold and a convex term on the distances.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np

from ..constants import UNREACHABLE
from ..paths.collisions import cross_conflicts
from ..semantics import Semantics


def mdta_bids(D: np.ndarray) -> np.ndarray:
    """``float64[N, N]`` decentralized MDTA bids ``F_ij = D_ij`` (eq. 5.7)."""
    return np.asarray(D, dtype=np.float64)


def balanced_bids(D: np.ndarray, balance: float) -> np.ndarray:
    """``float64[N, N]`` bids ``F_ij = D_ij + balance * D_ij^1.5`` (beyond the thesis,
    :class:`.options.DecentralOptions` ``balance``): a convex term on the distance bids (5.7),
    so that of assignments of about the same total distance the auction prefers the one with
    the shorter moves; ``balance = 0`` gives :func:`mdta_bids`."""
    F = mdta_bids(D)
    return F + balance * F**1.5 if balance else F


def default_w2(D: np.ndarray) -> float:
    """A weight ``w2`` with ``w1 = 1`` that makes (5.6) exactly lexicographic.

    ``b_ij`` is a multiple of ``1 / ((N-1) |N_i|)``, so two robots' expected collisions differ
    by at least ``1 / (N-1)^3`` when they differ at all; distances differ by at most the
    largest finite ``D_ij``.  ``w2 = (N-1)^3 (max D + 1)`` therefore lets fewer expected
    collisions win every comparison, in CBAA across robots too, and distance break ties.
    """
    D = np.asarray(D)
    N = D.shape[0]
    finite = D[D < UNREACHABLE]
    dmax = float(finite.max()) if finite.size else 0.0
    return float(max(N - 1, 1) ** 3 * (dmax + 1.0))


def local_conflict_rows(paths_i: np.ndarray, paths_nbrs: np.ndarray,
                        semantics: Semantics | str) -> np.ndarray:
    """``bool[N, K, N]``: robot ``i``'s local conflict rows ``A[i, :, N_i, :]`` (eq. 4.19).

    Robot ``i`` builds them itself from its own candidate trajectories and those of its
    ``K = |N_i|`` neighbours (each computable from a neighbour's position): entry
    ``[j, k, h]`` is whether ``xi_ij`` and ``xi_kh`` collide by Definition 1 under
    ``semantics`` (the same vertex at the same time, or a swap along an edge), and ``j != h``:
    the host occupancy check across the two sets of trajectories
    (:func:`jaxmrta.paths.collisions.cross_conflicts`).  Exactly the full graph's entries
    ``A[i, j, N_i[k], h]``.

    Args:
      paths_i: ``int[N, T+1]`` ``xi_ij`` for every goal ``j``, ``-1`` after arrival.
      paths_nbrs: ``int[K, N, T+1]`` ``xi_kh`` of each neighbour ``k`` (same padding).
      semantics: the :class:`~jaxmrta.semantics.Semantics` (or its name): under ``"vanish"``
        an arrived robot is nowhere, under ``"stay"`` it stays on its goal.
    """
    paths_i, paths_nbrs = np.asarray(paths_i), np.asarray(paths_nbrs)
    N, K = paths_i.shape[0], paths_nbrs.shape[0]
    rows = cross_conflicts(list(paths_i), list(paths_nbrs.reshape(K * N, paths_nbrs.shape[-1])),
                           semantics).reshape(N, K, N)
    rows[np.arange(N), :, np.arange(N)] = False  # j == h: two robots never share a goal
    return rows


def expected_collisions(rows: np.ndarray) -> np.ndarray:
    """``float64[N]`` robot ``i``'s row ``b_ij`` of eq. (5.3), with ``p_kh = 1 / (N - 1)``.

    ``b_ij = 1/|N_i| sum_{k in N_i} sum_h a_(i,j),(k,h) p_kh`` from the local rows
    ``rows = A[i, :, N_i, :]`` (``bool[N, |N_i|, N]``, :func:`local_conflict_rows`): the
    expected number of collisions of ``xi_ij`` with the neighbourhood's trajectories,
    normalised by the neighbourhood's size.  ``a_(i,j),(k,j)`` is zero (two robots never share
    a goal), so the sum over ``h`` covers the ``N - 1`` goals left for robot ``k``.  A robot
    with no neighbour (or ``N = 1``) expects no collision.
    """
    rows = np.asarray(rows)
    N, K = rows.shape[0], rows.shape[1]
    if N < 2 or K == 0:
        return np.zeros(N)
    return rows.sum(axis=(1, 2), dtype=np.int64) / ((N - 1) * K)


def mcta_bids(D: np.ndarray, build_rows: Callable[[int], np.ndarray], w1: float = 1.0,
              w2: float | None = None, busy: np.ndarray | None = None) -> np.ndarray:
    """``float64[N, N]`` decentralized MCTA bids ``F_ij = w1 D_ij + w2 b_ij`` (eqs. 5.3-5.6).

    Each robot ``i`` builds its own local conflict rows ``A[i, :, N_i, :]`` with
    ``build_rows(i)`` (:func:`local_conflict_rows` on its and its neighbours' trajectories)
    and computes its bids from them; both are timed and added to ``busy[i]`` when given, so
    that a robot is charged for building its part of the conflict graph (Section 6.2).
    ``w2`` defaults to :func:`default_w2` (with ``w1 = 1``: ``w1 << w2``).
    """
    D = np.asarray(D, dtype=np.float64)
    if w2 is None:
        w2 = default_w2(D)
    F = np.empty_like(D)
    for i in range(D.shape[0]):
        t0 = time.perf_counter()
        F[i] = w1 * D[i] + w2 * expected_collisions(build_rows(i))
        if busy is not None:
            busy[i] += time.perf_counter() - t0
    return F


def conditional_bids(D: np.ndarray, rows: Sequence[np.ndarray], nbrs: Sequence[Sequence[int]],
                     w1: float = 1.0, w2: float | None = None) -> Callable:
    """Decentralized MCTA's bids as a conditional expectation (beyond the thesis: its
    Chapter 7, "each robot keeps updating a conditional expectation as the bid based on the
    decision of the neighborhood's assignment").

    Robot ``i`` bids ``F_ij = w1 D_ij + w2 b_ij`` as in (5.6), with the expectation (5.3)
    taken given what its winner list ``z_i`` says now: a neighbour ``k`` that ``z_i`` names
    as the holder of goal ``h_k`` takes it (``p_kh = 1`` for ``h = h_k``), and one that holds
    no goal in ``z_i`` takes any goal without a holder in ``z_i`` but ``j`` with equal
    probability.  With nothing known (the first round) this is (5.3) exactly.  A robot
    computes the row when it bids (Algorithm 10: it holds no goal), from its own lists:
    CBAA's lists still only fall, so its convergence and stopping rule hold as for fixed bids.

    Args:
      D: ``int[N, N]`` distances.
      rows: robot ``i``'s local rows ``A[i, :, nbrs[i], :]`` (``bool[N, K_i, N]``,
        :func:`local_conflict_rows`), for every ``i``.
      nbrs: the neighbours of each robot, in the order of its rows.
      w1, w2: the weights of (5.6); ``w2=None`` picks :func:`default_w2`.

    Returns:
      ``rebid(bidders, zkey) -> float64[len(bidders), N]``, the bidders' rows of ``F`` from
      their winner lists (``zkey int[N, N]``, ``N`` for no robot).
    """
    D = np.asarray(D, dtype=np.float64)
    N = D.shape[0]
    w2 = default_w2(D) if w2 is None else w2
    nbrs = [np.asarray(list(ks), dtype=np.int64) for ks in nbrs]

    def rebid(bidders: np.ndarray, zkey: np.ndarray) -> np.ndarray:
        out = np.empty((len(bidders), N))
        for row, i in enumerate(np.asarray(bidders).tolist()):
            out[row] = w1 * D[i] + w2 * _conditional_expectation(rows[i], nbrs[i], zkey[i])
        return out

    return rebid


def _conditional_expectation(rows: np.ndarray, nbrs: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``float64[N]``: :func:`conditional_bids`'s ``b_ij`` of one robot from its rows
    ``bool[N, K, N]``, its neighbours ``int[K]`` and its winner list ``z`` (``int[N]``)."""
    N, K = rows.shape[0], len(nbrs)
    if N < 2 or K == 0:
        return np.zeros(N)
    goal_of = np.full(N + 1, -1, dtype=np.int64)  # the goal z names each robot's (N: none)
    goal_of[z[::-1]] = np.arange(N)[::-1]  # the lowest goal where z names a robot twice
    held = goal_of[nbrs]
    known, unknown = np.flatnonzero(held >= 0), np.flatnonzero(held < 0)
    b = rows[:, known, held[known]].sum(axis=1, dtype=np.int64).astype(np.float64)
    if len(unknown):
        free = z == N
        hits = rows[:, unknown][:, :, free].sum(axis=(1, 2), dtype=np.int64)
        choices = free.sum() - free  # goals without a holder, j itself excluded
        b += np.where(choices > 0, hits / np.maximum(choices, 1), 0.0)
    return b / K
