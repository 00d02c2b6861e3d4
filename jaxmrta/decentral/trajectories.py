"""The candidate trajectories ``xi_ij`` that the decentralized methods read (Section 4.1).

The decentralized methods need distances ``D`` (eq. 4.4) and, for the chosen goals, the
canonical trajectories on the unmodified roadmap; decentralized MCTA also needs each robot's
and its neighbours' trajectories to all goals (:func:`.cbaa.local_conflict_rows`).  Never the
full conflict graph ``A``.  They come from an evaluation, read through :func:`trajectory`:

* a :class:`jaxmrta.Evaluation` (``D``, ``paths[i, j]`` padded with ``-1``; its ``A`` is not
  read), or
* any object with ``D`` and a ``path(i, j)`` method, such as :class:`HostEvaluation`, which
  computes them on the host from one breadth-first search per goal (``N x V``, no
  ``V x V`` table) with the canonical tie-break of :func:`jaxmrta.paths.graphs.canonical_path`
  (from ``u`` toward ``g`` the lowest-index neighbour one step closer).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..constants import NO_VERTEX, UNREACHABLE
from ..paths.graphs import canonical_path, distances_from_goals


class HostEvaluation:
    """``D`` and canonical trajectories of one instance, from the ``N`` goals only.

    Attributes:
      D: ``int32[N, N]`` ``D_ij = d(x_i, g_j)``; ``UNREACHABLE`` when no path.
    """

    def __init__(self, roadmap, starts: Sequence[int], goals: Sequence[int]):
        self._neighbours = roadmap.neighbours
        self._starts = [int(s) for s in starts]
        self._dist = np.asarray(distances_from_goals(roadmap, [int(g) for g in goals]),
                                dtype=np.int32)  # [N, V]
        self.D = np.ascontiguousarray(self._dist[:, self._starts].T)
        self._paths: dict = {}

    def goal_distances(self, j: int) -> np.ndarray:
        """``int32[V]`` hop distances to goal ``j`` on the unmodified roadmap."""
        return self._dist[j]

    def path(self, i: int, j: int) -> tuple[int, ...] | None:
        """``xi_ij``, the canonical trajectory of robot ``i`` to goal ``j``; ``None`` if
        unreachable."""
        key = (i, j)
        if key not in self._paths:
            p = canonical_path(self._neighbours, self._dist[j], self._starts[i])
            self._paths[key] = None if p is None else tuple(p)
        return self._paths[key]


def trajectory(evaluation, i: int, j: int) -> tuple[int, ...] | None:
    """``xi_ij`` from ``evaluation``: the one place the decentralized methods read a
    trajectory (``None`` when goal ``j`` is unreachable from robot ``i``)."""
    if hasattr(evaluation, "path"):
        return evaluation.path(i, j)
    d = int(evaluation.D[i, j])
    row = evaluation.paths[i, j]
    if d >= UNREACHABLE or d >= len(row):
        return None
    return tuple(int(v) for v in row[: d + 1])


def trajectory_table(evaluation, robots: Sequence[int]) -> np.ndarray:
    """``int32[len(robots), N, T+1]``: ``xi_ij`` of each listed robot to every goal, ``-1``
    after arrival (the :class:`jaxmrta.Evaluation` layout)."""
    robots = [int(i) for i in robots]
    if not hasattr(evaluation, "path"):
        return np.asarray(evaluation.paths[robots], dtype=np.int32)
    N = np.asarray(evaluation.D).shape[1]
    rows = [[trajectory(evaluation, i, j) or () for j in range(N)] for i in robots]
    width = max((len(p) for ps in rows for p in ps), default=1)
    out = np.full((len(robots), N, width), NO_VERTEX, dtype=np.int32)
    for a, ps in enumerate(rows):
        for j, p in enumerate(ps):
            out[a, j, : len(p)] = p
    return out
