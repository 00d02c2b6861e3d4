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

import time
from collections.abc import Hashable, Sequence

import numpy as np

from ..constants import NO_VERTEX, UNREACHABLE
from ..paths.graphs import canonical_path, distances_from_goals


class PlanningCharges:
    """What each robot pays for planning work that the simulator does once and shares.

    The robots of Chapter 5 each compute their own distances and trajectories.  The simulator
    computes each piece once (a distance field to a goal on a graph, a trajectory) and
    remembers what it cost (``record``); every robot that uses a piece pays its cost once,
    the first time it uses it (``bill``), unless it computed the piece itself (then its own
    timed work already holds it).  A robot keeps what it computed: a later use is free.

    Attributes:
      charges: ``float64[N]`` seconds billed to each robot so far.
    """

    def __init__(self, n_robots: int):
        self.charges = np.zeros(n_robots)
        self._cost: dict = {}
        self._paid: dict = {}

    def known(self, key: Hashable) -> bool:
        return key in self._cost

    def record(self, key: Hashable, seconds: float, by: int | None = None) -> None:
        """A piece computed once, in ``seconds``, by robot ``by`` (``None``: the simulator)."""
        if key not in self._cost:
            self._cost[key] = float(seconds)
            self._paid[key] = set() if by is None else {int(by)}

    def bill(self, robot: int | None, key: Hashable) -> None:
        """Robot ``robot`` uses piece ``key`` (``None``: a measurement, nobody pays)."""
        if robot is None:
            return
        paid = self._paid[key]
        if robot not in paid:
            paid.add(robot)
            self.charges[robot] += self._cost[key]


def field_key(goal: int, removed: frozenset = frozenset()) -> tuple:
    """The :class:`PlanningCharges` key of the distance field to goal ``goal`` on the roadmap
    less ``removed``."""
    return ("field", int(goal), removed)


def path_key(robot: int, goal: int) -> tuple:
    """The key of ``xi_ij`` on the unmodified roadmap (extracted from goal ``j``'s field)."""
    return ("path", int(robot), int(goal))


class HostEvaluation:
    """``D`` and canonical trajectories of one instance, from the ``N`` goals only.

    The ``N`` breadth-first searches are timed together; each goal's field is recorded in
    :attr:`charges` at an equal share (one search on the unmodified roadmap), and each
    trajectory at the time of its extraction, so that the robots that use them pay.

    Attributes:
      D: ``int32[N, N]`` ``D_ij = d(x_i, g_j)``; ``UNREACHABLE`` when no path.
      field_cost: seconds of one breadth-first search on the unmodified roadmap (the mean).
      charges: the :class:`PlanningCharges` of this instance's robots.
    """

    def __init__(self, roadmap, starts: Sequence[int], goals: Sequence[int]):
        self._neighbours = roadmap.neighbours
        self._starts = [int(s) for s in starts]
        t0 = time.perf_counter()
        self._dist = np.asarray(distances_from_goals(roadmap, [int(g) for g in goals]),
                                dtype=np.int32)  # [N, V]
        self.field_cost = (time.perf_counter() - t0) / max(1, len(goals))
        self.D = np.ascontiguousarray(self._dist[:, self._starts].T)
        self._paths: dict = {}
        self.charges = PlanningCharges(len(self._starts))
        for j in range(len(goals)):
            self.charges.record(field_key(j), self.field_cost)

    def goal_distances(self, j: int) -> np.ndarray:
        """``int32[V]`` hop distances to goal ``j`` on the unmodified roadmap."""
        return self._dist[j]

    def path(self, i: int, j: int, by: int | None = None) -> tuple[int, ...] | None:
        """``xi_ij``, the canonical trajectory of robot ``i`` to goal ``j``; ``None`` if
        unreachable.  Its extraction, timed the first time, is recorded as done by robot
        ``by`` (``None``: the simulator; :class:`PlanningCharges`)."""
        key = (i, j)
        if key not in self._paths:
            t0 = time.perf_counter()
            p = canonical_path(self._neighbours, self._dist[j], self._starts[i])
            self._paths[key] = None if p is None else tuple(p)
            self.charges.record(path_key(i, j), time.perf_counter() - t0, by=by)
        return self._paths[key]

    def bill_path(self, robot: int | None, i: int, j: int) -> tuple[int, ...] | None:
        """``xi_ij`` used by robot ``robot``, who pays for goal ``j``'s field and for the
        extraction (:class:`PlanningCharges`)."""
        p = self.path(i, j, by=robot)
        self.charges.bill(robot, field_key(j))
        self.charges.bill(robot, path_key(i, j))
        return p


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
