"""The robots' own planning: distances and trajectories each robot computes, and what it pays.

The robots of Chapter 5 each compute their own distances ``D_i`` (eq. 4.4) and canonical
trajectories ``xi_ij`` (Section 4.1); decentralized MCTA's robots also their neighbours'
trajectories to every goal (:func:`.bids.local_conflict_rows`).  The simulator computes each
piece once on the host (:class:`OwnPlanning`: the goal-rooted tables of
:func:`jaxmrta.paths.tables.goal_tables`, one breadth-first search per goal, timed) and bills
every robot that uses a piece at its measured cost (:class:`PlanningCharges`), so that a
robot's execution time holds the planning it would have done itself.
"""

from __future__ import annotations

import time
from collections.abc import Hashable, Sequence

import numpy as np

from ..errors import JaxmrtaError
from ..paths.tables import goal_tables
from ..source import table_from_paths


class PlanningCharges:
    """What each robot pays for planning work that the simulator does once and shares.

    Each piece (a distance field to a goal on a graph, a trajectory) is computed once and its
    cost remembered (:meth:`record`); every robot that uses it pays that cost once, the first
    time (:meth:`bill`), unless it computed the piece itself (its own timed work then holds
    it).  A robot keeps what it computed or paid for: a later use is free.

    Attributes:
      charges: ``float64[N]`` seconds billed to each robot so far.
    """

    def __init__(self, n_robots: int):
        self.charges = np.zeros(n_robots)
        self._cost: dict = {}
        self._paid: dict = {}

    def known(self, key: Hashable) -> bool:
        """Whether the cost of piece ``key`` has been recorded (:meth:`record`)."""
        return key in self._cost

    def record(self, key: Hashable, seconds: float, by: int | None = None) -> None:
        """A piece computed once, in ``seconds``, by robot ``by`` (``None``: the simulator)."""
        if key not in self._cost:
            self._cost[key] = float(seconds)
            self._paid[key] = set() if by is None else {int(by)}

    def bill(self, robot: int | None, key: Hashable) -> None:
        """Robot ``robot`` uses piece ``key`` (``None``: a measurement, nobody pays)."""
        if robot is None or key not in self._cost:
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


class OwnPlanning:
    """The robots' planning on the unmodified roadmap: a
    :class:`~jaxmrta.source.TrajectorySource` (no conflict graph) that bills its users.

    The ``N`` breadth-first searches are timed together; each goal's field is recorded at an
    equal share (:attr:`field_cost`, one search on the unmodified roadmap), each trajectory at
    the time of its extraction.

    Attributes:
      D, starts: as :class:`~jaxmrta.paths.tables.GoalTables`.
      field_cost: seconds of one breadth-first search on the unmodified roadmap (the mean).
      charges: the :class:`PlanningCharges` of this instance's robots.
    """

    has_conflict_graph = False

    def __init__(self, roadmap, starts: Sequence[int], goals: Sequence[int]):
        t0 = time.perf_counter()
        self.tables = goal_tables(roadmap, starts, goals)
        self.field_cost = (time.perf_counter() - t0) / max(1, len(goals))
        self.D = self.tables.D
        self.starts = self.tables.starts
        self.charges = PlanningCharges(len(self.starts))
        for j in range(len(goals)):
            self.charges.record(field_key(j), self.field_cost)

    def goal_distances(self, j: int) -> np.ndarray:
        """``int32[V]`` hop distances to goal ``j`` on the unmodified roadmap."""
        return self.tables.goal_distances(j)

    def path(self, i: int, j: int, by: int | None = None) -> tuple[int, ...] | None:
        """``xi_ij`` (``None`` if unreachable); its extraction, timed the first time, is
        recorded as done by robot ``by`` (``None``: the simulator)."""
        key = path_key(i, j)
        if self.charges.known(key):
            return self.tables.path(i, j)
        t0 = time.perf_counter()
        p = self.tables.path(i, j)
        self.charges.record(key, time.perf_counter() - t0, by=by)
        return p

    def bill_path(self, robot: int | None, i: int, j: int) -> tuple[int, ...] | None:
        """``xi_ij`` used by robot ``robot``, who pays for goal ``j``'s field and for the
        extraction."""
        p = self.path(i, j, by=robot)
        self.charges.bill(robot, field_key(j))
        self.charges.bill(robot, path_key(i, j))
        return p

    def trajectory_table(self, robots: Sequence[int]) -> np.ndarray:
        """``int32[len(robots), N, T+1]`` (:meth:`~jaxmrta.source.TrajectorySource.trajectory_table`)."""
        return table_from_paths(self, robots)

    def assignment_conflicts(self, phi) -> np.ndarray:
        """Raises :class:`~jaxmrta.errors.JaxmrtaError`: the robots' own planning holds no conflict
        graph (:attr:`has_conflict_graph` is false; :class:`~jaxmrta.source.TrajectorySource`)."""
        raise JaxmrtaError("the robots' own planning holds no conflict graph")

    @property
    def A(self) -> np.ndarray:
        """Raises :class:`~jaxmrta.errors.JaxmrtaError`: the robots' own planning holds no conflict
        graph ``A`` (eq. 4.19)."""
        raise JaxmrtaError("the robots' own planning holds no conflict graph")
