"""The one shape of a trajectory source: what every method reads of an instance's candidate
trajectories ``xi_ij`` (Section 4.1).  Host code only: no JAX.

A method reads distances ``D`` (eq. 4.4), the canonical trajectory ``xi_ij`` of a (robot,
goal) pair, and, when the source holds them, the distances to a goal on the unmodified
roadmap and the conflict graph ``A`` (eq. 4.19).  Two classes provide it (like pypibt's one
``DistTable``, each answers every question; what a source does not hold it says so by its
answer, never by a missing attribute):

* :class:`jaxmrta.paths.tables.GoalTables`: one breadth-first search per goal (``N x V``
  distances, trajectories on demand, no conflict graph);
* :class:`jaxmrta.types.Evaluation`: the kernels' output (``D``, padded ``paths``, and the
  packed conflict graph when it was computed).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from .constants import NO_VERTEX


class TrajectorySource(Protocol):
    """Distances and canonical trajectories of one deployment.

    Attributes:
      D: ``int32[N, N]`` ``D_ij = d(x_i, g_j)`` (eq. 4.4); ``UNREACHABLE`` when no path.
      starts: ``int32[N]`` the robots' start vertices ``x_i(0)``.
      has_conflict_graph: whether :meth:`assignment_conflicts` and ``A`` are available.
    """

    @property
    def D(self) -> np.ndarray:
        """``int32[N, N]`` ``D_ij = d(x_i, g_j)`` (eq. 4.4); ``UNREACHABLE`` when no path."""
        ...

    @property
    def starts(self) -> np.ndarray:
        """``int32[N]`` the robots' start vertices ``x_i(0)``."""
        ...

    @property
    def has_conflict_graph(self) -> bool:
        """Whether :meth:`assignment_conflicts` and :attr:`A` are available."""
        ...

    def path(self, i: int, j: int) -> tuple[int, ...] | None:
        """``xi_ij``, the canonical trajectory of robot ``i`` to goal ``j`` (the lowest-index
        neighbour one step closer); ``None`` when the goal is unreachable."""
        ...

    def trajectory_table(self, robots: Sequence[int]) -> np.ndarray:
        """``int32[len(robots), N, T+1]``: ``xi_ij`` of each listed robot to every goal, ``-1``
        after arrival (the :class:`~jaxmrta.types.Evaluation` layout)."""
        ...

    def goal_distances(self, j: int) -> np.ndarray | None:
        """``int32[V]`` hop distances to goal ``j`` on the unmodified roadmap; ``None`` when
        the source does not hold them."""
        ...

    def assignment_conflicts(self, phi) -> np.ndarray:
        """``bool[N, N]`` ``A[i, phi_i, k, phi_k]`` (eq. 4.20); only when
        :attr:`has_conflict_graph` (:class:`~jaxmrta.errors.JaxmrtaError` otherwise)."""
        ...

    @property
    def A(self) -> np.ndarray:
        """``bool[N, N, N, N]`` the conflict graph; only when :attr:`has_conflict_graph`."""
        ...


def table_from_paths(source: TrajectorySource, robots: Sequence[int]) -> np.ndarray:
    """:meth:`TrajectorySource.trajectory_table` from :meth:`TrajectorySource.path`, for a
    source that holds no table (``-1`` padded to the longest trajectory)."""
    robots = [int(i) for i in robots]
    N = np.asarray(source.D).shape[1]
    rows = [[source.path(i, j) or () for j in range(N)] for i in robots]
    width = max((len(p) for ps in rows for p in ps), default=1)
    out = np.full((len(robots), N, width), NO_VERTEX, dtype=np.int32)
    for a, ps in enumerate(rows):
        for j, p in enumerate(ps):
            out[a, j, : len(p)] = p
    return out
