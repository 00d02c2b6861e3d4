"""Decentralized initial task assignment: CBAA (Appendix B.3, Algorithms 10 and 11) and bids.

CBAA runs in synchronous rounds on a fixed communication graph (the neighbourhoods at
``t = 0``).  One round is, for every robot at once, the auction (Algorithm 10) and then the
consensus (Algorithm 11) on the lists that the neighbours held after their auctions.

Bids are costs: the lowest bid wins, and a tie goes to the lower robot index, so bids are
compared as pairs ``(y, z)`` (bid, bidder) lexicographically.  Two places where Appendix B.3
reads differently from what is implemented here:

* Algorithm 11, line 4 writes ``z_ij = argmin_k y_kj``, the *neighbour* holding the lowest
  bid; what that neighbour knows as the winner, ``z_kj``, is meant (standard CBAA): the
  winner is whoever placed the bid, possibly several hops away.
* Algorithm 10, lines 10-11: a robot may bid on goal ``j`` when ``(F_ij, i) < (y_ij, z_ij)``
  (ties to the lower index), and when no goal is available it places no bid this round
  (``argmin`` over an all-zero ``sigma`` would otherwise pick goal 0).

The rounds stop as soon as every robot holds a goal and the held goals are distinct: each
held goal's holder then holds the lowest bid ever placed on it, which no later round can beat,
so the assignment is final (the simulator checks this globally; a robot alone would run the
``N * diameter`` rounds that standard CBAA needs).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from ..constants import UNREACHABLE
from ..errors import SolverError
from .comm import MessageCounter, check_connected

#: No winner recorded for a goal (``z_ij = -1``, Algorithm 10 line 4).
NO_ROBOT = -1


class CBAAResult(NamedTuple):
    """The outcome of :func:`run_cbaa`.

    Attributes:
      assignment: ``int[N]`` the goal ``J_i`` won by each robot (a permutation).
      rounds: synchronous rounds (one auction and one consensus each) until convergence.
      busy: ``float[N]`` each robot's processing time, seconds (``time.perf_counter``).
    """

    assignment: np.ndarray
    rounds: int
    busy: np.ndarray


def mdta_bids(D: np.ndarray) -> np.ndarray:
    """``float64[N, N]`` decentralized MDTA bids ``F_ij = D_ij`` (eq. 5.7)."""
    return np.asarray(D, dtype=np.float64)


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
                        semantics: str) -> np.ndarray:
    """``bool[N, K, N]``: robot ``i``'s local conflict rows ``A[i, :, N_i, :]`` (eq. 4.19).

    Robot ``i`` builds them itself from its own candidate trajectories and those of its
    ``K = |N_i|`` neighbours (each computable from a neighbour's position): entry
    ``[j, k, h]`` is whether ``xi_ij`` and ``xi_kh`` collide by Definition 1 under
    ``semantics`` (the same vertex at the same time, or a swap along an edge), and ``j != h``.
    Exactly the full graph's entries ``A[i, j, N_i[k], h]``, row by row, ``O(K N^2 T)``.

    Args:
      paths_i: ``int[N, T+1]`` ``xi_ij`` for every goal ``j``, ``-1`` after arrival.
      paths_nbrs: ``int[K, N, T+1]`` ``xi_kh`` of each neighbour ``k`` (same padding).
      semantics: ``"vanish"`` (an arrived robot is nowhere) or ``"stay"`` (it stays on its
        goal, the padding is read as its last vertex).
    """
    a = _positions(np.asarray(paths_i), semantics)[:, None, None, :]  # [N, 1, 1, T+1]
    b = _positions(np.asarray(paths_nbrs), semantics)[None]  # [1, K, N, T+1]
    here = (a >= 0) & (b >= 0)
    vertex = (here & (a == b)).any(-1)
    a0, a1, b0, b1 = a[..., :-1], a[..., 1:], b[..., :-1], b[..., 1:]
    swap = (here[..., :-1] & here[..., 1:] & (a1 == b0) & (a0 == b1) & (a0 != a1)).any(-1)
    rows = vertex | swap
    n = rows.shape[0]
    rows[np.arange(n), :, np.arange(n)] = False  # j == h: two robots never share a goal
    return rows


def _positions(paths: np.ndarray, semantics: str) -> np.ndarray:
    """``paths`` with the ``-1`` after arrival replaced by the goal under ``"stay"``."""
    if semantics == "vanish" or paths.shape[-1] == 0:
        return paths
    last = np.maximum((paths >= 0).sum(-1, keepdims=True) - 1, 0)
    t = np.minimum(np.arange(paths.shape[-1]), last)
    return np.take_along_axis(paths, t, axis=-1)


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


def random_assignment(n_robots: int) -> np.ndarray:
    """Random TA (Section 5.4): robot ``i`` takes goal ``i``; goals are deployed at random."""
    return np.arange(n_robots, dtype=np.int32)


def run_cbaa(F: np.ndarray, comm_nbrs: Sequence[frozenset[int]],
             counter: MessageCounter | None = None,
             max_rounds: int | None = None) -> CBAAResult:
    """CBAA, Algorithms 10 and 11, in synchronous rounds.

    Args:
      F: ``float[N, N]`` bids ``F_ij`` of robot ``i`` for goal ``j`` (lower is better).
      comm_nbrs: ``N_i`` per robot (symmetric), the communication graph; it must be connected.
      counter: message counter; each round every robot sends each of its neighbours one
        message, ``y_i`` (``cbaa_bid``) with ``z_i`` (``cbaa_winner``) carried on it
        (Algorithm 11, line 1).
      max_rounds: a safety cap; defaults to ``N * (N + 1) + 1``, beyond the ``N * diameter``
        rounds that CBAA needs.

    Returns:
      :class:`CBAAResult`.

    Raises:
      DisconnectedError: the communication graph is not connected.
      SolverError: no convergence within ``max_rounds`` (a bug; never expected).
    """
    F = np.asarray(F, dtype=np.float64)
    N = F.shape[0]
    check_connected(comm_nbrs)
    if max_rounds is None:
        max_rounds = N * (N + 1) + 1
    comm_lists = [sorted(ks) for ks in comm_nbrs]
    held = np.full(N, NO_ROBOT, dtype=np.int64)  # J_i when x_i has a one, else -1
    y = np.full((N, N), np.inf)  # y_i: lowest bid known per goal
    z = np.full((N, N), NO_ROBOT, dtype=np.int64)  # z_i: its bidder
    busy = np.zeros(N)
    idx = np.arange(N)
    for rounds in range(1, max_rounds + 1):
        # Algorithm 10: auction, each robot on its own lists.
        for i in range(N):
            t0 = time.perf_counter()
            if held[i] == NO_ROBOT:
                # sigma_ij: (F_ij, i) beats (y_ij, z_ij); an empty z (-1) never ties a finite F.
                sigma = (F[i] < y[i]) | ((F[i] == y[i]) & (i < z[i]))
                if sigma.any():
                    J = int(np.argmin(np.where(sigma, F[i], np.inf)))
                    held[i] = J
                    y[i, J] = F[i, J]
                    z[i, J] = i
            busy[i] += time.perf_counter() - t0
        # Algorithm 11: consensus on the lists after everyone's auction (synchronous).
        y_prev, z_prev = y.copy(), z.copy()
        for i in range(N):
            t0 = time.perf_counter()
            ks = [i, *comm_lists[i]]
            if counter is not None and len(ks) > 1:
                counter.send("cbaa_bid", len(ks) - 1)
                counter.send("cbaa_winner", len(ks) - 1)
            ys, zs = y_prev[ks], z_prev[ks]  # [|ks|, N]
            # Lowest (y, z): lowest bid, ties to the lower bidder; -1 only with y = inf.
            zkey = np.where(zs == NO_ROBOT, N, zs)
            best = np.lexsort((zkey, ys), axis=0)[0]
            y[i] = ys[best, idx]
            z[i] = zs[best, idx]
            if held[i] != NO_ROBOT and z[i, held[i]] != i:
                held[i] = NO_ROBOT
            busy[i] += time.perf_counter() - t0
        if (held != NO_ROBOT).all() and len(set(held.tolist())) == N:
            return CBAAResult(assignment=held.astype(np.int32), rounds=rounds, busy=busy)
    raise SolverError(f"CBAA did not converge within {max_rounds} rounds")
