"""Every canonical trajectory of a deployment at once, on the host, from the distances rooted
at its goals: the table that ``"lazy-cliques"`` reads its occupancy cliques from
(:mod:`jaxmrta.assign.lazy`).  NumPy only.

The canonical trajectory ``xi_ij`` from ``x_i`` to ``g_j`` steps, at each vertex ``v``, to
the first neighbour ``w`` of ``v`` (in the roadmap's sorted neighbour order: the lowest
index) with ``d(w, g_j) = d(v, g_j) - 1``, the rule of
:func:`jaxmrta.paths.graphs.canonical_path` (Algorithm 9's tie-break).  Here that step is
one table per goal, ``hop[j, v]``, computed for all vertices with one comparison per
neighbour slot; the trajectories then advance all ``(i, j)`` pairs together, one time step
at a time.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..constants import NO_VERTEX, UNREACHABLE


def next_hops(neighbours: Sequence[np.ndarray], dist: np.ndarray) -> np.ndarray:
    """``int64[M, V]``: ``hop[j, v]``, the canonical step from ``v`` toward goal ``j`` (``v``
    itself at the goal and where the goal is unreachable).

    Args:
      neighbours: per vertex, its neighbours in ascending order (:attr:`Roadmap.neighbours`).
      dist: ``int[M, V]`` ``dist[j, v] = d(v, g_j)`` (``UNREACHABLE`` where no path).
    """
    d = np.asarray(dist).astype(np.int64)
    M, V = d.shape
    degree = max((len(n) for n in neighbours), default=0)
    slots = np.full((V, max(degree, 1)), -1, dtype=np.int64)
    for v, ns in enumerate(neighbours):
        slots[v, : len(ns)] = ns
    hop = np.broadcast_to(np.arange(V, dtype=np.int64), (M, V)).copy()
    for k in range(degree - 1, -1, -1):  # the first slot that qualifies wins
        w = slots[:, k]
        real = w >= 0
        w = np.where(real, w, 0)
        closer = real[None, :] & (d[:, w] == d - 1) & (d < UNREACHABLE)
        hop = np.where(closer, w[None, :], hop)
    return hop


def canonical_table(neighbours: Sequence[np.ndarray], dist: np.ndarray,
                    starts: np.ndarray) -> np.ndarray:
    """``int32[R, M, T+1]``: ``xi_ij^t`` for the robots at ``starts: int[R]`` and every goal
    ``j`` of ``dist: int[M, V]``, ``-1`` (``NO_VERTEX``) after arrival and in every step of a
    pair whose goal is unreachable; ``T`` the longest finite distance among them.  The
    layout of :meth:`jaxmrta.source.TrajectorySource.trajectory_table`, equal to
    :func:`jaxmrta.source.table_from_paths` entry for entry."""
    s = np.asarray(starts, dtype=np.int64).reshape(-1)
    d = np.asarray(dist)
    M = d.shape[0]
    left = d[:, s].T.astype(np.int64)  # [R, M]: steps still to go
    reach = left < UNREACHABLE
    T1 = int(left[reach].max()) + 1 if reach.any() else 1
    left = np.where(reach, left, -1)
    hop = next_hops(neighbours, d).ravel()  # hop[j V + v]
    row = np.arange(M, dtype=np.int64)[None, :] * d.shape[1]
    here = np.broadcast_to(s[:, None], left.shape).copy()
    out = np.empty((T1, len(s), M), dtype=np.int32)  # time-major: each step one contiguous write
    for t in range(T1):
        out[t] = np.where(left >= 0, here, NO_VERTEX)
        here = np.where(left > 0, hop[row + here], here)
        left -= 1
    return np.ascontiguousarray(out.transpose(1, 2, 0))
