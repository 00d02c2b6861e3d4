"""Space-time search with waits against other robots' fixed trajectories.

A robot's trajectory with waits is a list of vertices ``xi^0, xi^1, ...`` in which
``xi^{t+1}`` is ``xi^t`` (a wait) or a neighbour of it.  :class:`Reservations` holds the
trajectories already fixed; :func:`plan_path` finds, for one more robot, a trajectory that
collides with none of them by Definition 1 under the table's semantics:

* a *vertex* conflict: two robots on one vertex at one time;
* an *edge* conflict: two robots swapping the ends of an edge during ``(t, t+1)``;
* under ``"stay"`` a robot occupies its goal forever after its arrival at ``L = len(xi) - 1``;
  under ``"vanish"`` it leaves the roadmap after ``L`` (Algorithm 1 compares up to the shorter
  length), so it occupies nothing after ``L``.

Under ``"stay"`` a trajectory may end at its goal at time ``t`` only if no fixed trajectory
visits that vertex at any time ``>= t`` (otherwise that robot would run into the parked one).
A trajectory collision-free under ``"stay"`` is collision-free under ``"vanish"`` too: every
time that ``"vanish"`` compares, ``"stay"`` compares with the same positions.


:func:`plan_path` is A* on ``(vertex, time)`` with unit costs (a move or a wait) and a consistent
heuristic, so the first trajectory found has the earliest arrival: from ``(v, t)`` the true
distance ``d(v, g)`` to the goal, or under ``"stay"`` the wait ``t_g - t`` until the earliest
time ``t_g`` at which the trajectory may end on ``g`` (one step after the last reserved visit
of ``g``) when that is longer.  Ties go to the deeper state, then to the one nearer the goal.

**Horizon**: let ``T_res`` be the last time any fixed trajectory moves or arrives. From ``T_res
+ 1`` on the obstacles are static (parked robots only): whether ``v`` is free, whether a move
is free and whether a trajectory may end on ``v`` no longer depend on the time. So every state
``(v, t)`` with ``t > T_res`` is one state ``v`` reached at its earliest time, a wait there
never helps, and the search space is at most ``V (T_res + 1)`` states in time-dependent layers
plus ``V`` static ones: the search always terminates, finds the earliest arrival, and returns
``None`` only when no trajectory exists (or an explicit bound given by the caller is reached).
Memory grows with the states the search touches and with the reserved trajectories (``O(sum_i
|xi_i|)`` table entries), never with ``V x T x N``.

Host code only: no JAX.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence

from ..constants import UNREACHABLE
from ..errors import SolverError
from ..semantics import Semantics


class Reservations:
    """The reservation table: vertex-time and edge-time occupancy of fixed trajectories.

    Sparse: one entry per reserved ``(v, t)`` and per move, so its size is
    ``O(sum_i |xi_i|)`` whatever ``V``.

    Attributes:
      semantics: the :class:`~jaxmrta.semantics.Semantics` (its name accepted).
    """

    def __init__(self, semantics: Semantics | str = "stay"):
        self.semantics = Semantics.parse(semantics)
        self._vertex: dict[tuple[int, int], int] = {}  # (v, t) -> robot
        self._edge: dict[tuple[int, int, int], int] = {}  # (u, w, t): moves u -> w in (t, t+1)
        self._parked: dict[int, tuple[int, int]] = {}  # v -> (arrival time, robot)  ("stay")
        self._times: dict[int, dict[int, int]] = {}  # v -> {t: robot}, for can_end
        self._paths: dict[int, tuple[int, ...]] = {}  # robot -> its reserved trajectory
        self._ends: dict[int, int] = {}  # arrival time -> how many reserved robots arrive then
        self._last = 0

    def __contains__(self, robot: int) -> bool:
        return robot in self._paths

    @property
    def last_time(self) -> int:
        """``T_res``: the last arrival time of a reserved trajectory (0 when empty)."""
        return self._last

    def path(self, robot: int) -> tuple[int, ...]:
        """``robot``'s reserved trajectory."""
        return self._paths[robot]

    def add(self, robot: int, path: Sequence[int]) -> None:
        """Reserve ``robot``'s trajectory (it must not already hold one)."""
        if robot in self._paths:
            raise SolverError(f"robot {robot} already holds a reservation")
        path = tuple(int(v) for v in path)
        self._paths[robot] = path
        vertex, edge, times = self._vertex, self._edge, self._times
        for t, v in enumerate(path):
            vertex[(v, t)] = robot
            times.setdefault(v, {})[t] = robot
            if t + 1 < len(path) and path[t + 1] != v:
                edge[(v, path[t + 1], t)] = robot
        if self.semantics.parks:
            self._parked[path[-1]] = (len(path) - 1, robot)
        L = len(path) - 1
        self._ends[L] = self._ends.get(L, 0) + 1
        self._last = max(self._last, L)

    def remove(self, robot: int) -> tuple[int, ...]:
        """Release ``robot``'s reservation; returns its trajectory."""
        path = self._paths.pop(robot)
        for t, v in enumerate(path):
            del self._vertex[(v, t)]
            visits = self._times[v]
            del visits[t]
            if not visits:
                del self._times[v]
            if t + 1 < len(path) and path[t + 1] != v:
                del self._edge[(v, path[t + 1], t)]
        if self.semantics.parks:
            del self._parked[path[-1]]
        L = len(path) - 1
        self._ends[L] -= 1
        if not self._ends[L]:
            del self._ends[L]
            if L == self._last:
                self._last = max(self._ends, default=0)
        return path

    def vertex_free(self, v: int, t: int) -> bool:
        """Whether no reserved robot is on ``v`` at time ``t``."""
        if (v, t) in self._vertex:
            return False
        parked = self._parked.get(v)
        return parked is None or t < parked[0]

    def move_free(self, u: int, w: int, t: int) -> bool:
        """Whether a robot on ``u`` at ``t`` may be on ``w`` at ``t + 1`` (``w == u``: a wait)."""
        if not self.vertex_free(w, t + 1):
            return False
        return w == u or (w, u, t) not in self._edge

    def can_end(self, v: int, t: int) -> bool:
        """Whether a trajectory may end on ``v`` at ``t``: under ``"stay"`` nobody reserved
        visits ``v`` at any time ``>= t``; under ``"vanish"`` always."""
        if not self.semantics.parks:
            return True
        if v in self._parked:
            return False
        return all(s < t for s in self._times.get(v, ()))


def plan_path(neighbours, start: int, goal: int, reservations: Reservations,
              dist_to_goal: Sequence[int], *, max_time: int | None = None,
              max_cost: int | None = None, max_expansions: int | None = None) -> list[int] | None:
    """The earliest-arrival trajectory with waits from ``start`` to ``goal`` that collides with
    no reserved trajectory, or ``None`` when there is none (within the bounds).

    Args:
      neighbours: :attr:`Roadmap.neighbours` (Python lists are fastest).
      dist_to_goal: ``int[V]`` true hop distances to ``goal`` (a list, or a NumPy row such as
        one of :func:`jaxmrta.paths.graphs.distances_from_goals`); ``UNREACHABLE`` where there is
        no path.
      max_time: a horizon on the arrival time; default none (the search is finite anyway,
        module docstring).
      max_cost: only trajectories arriving by ``max_cost`` are wanted (prunes ``f > max_cost``;
        for improvement searches that accept nothing longer).
      max_expansions: give up (``None``) after expanding this many states; default none.  A
        cheap refusal for callers that have a fallback, at the price of completeness.
    """
    # A NumPy row is read through a memoryview: Python ints per item, no copy of V entries.
    h = memoryview(dist_to_goal) if hasattr(dist_to_goal, "__array_interface__") else dist_to_goal
    if h[start] >= UNREACHABLE or not reservations.vertex_free(start, 0):
        return None
    limit = UNREACHABLE if max_time is None else max_time
    if max_cost is not None:
        limit = min(limit, max_cost)
    budget = UNREACHABLE if max_expansions is None else max_expansions
    static = reservations.last_time + 1  # from here on the obstacles no longer change
    # The earliest time the trajectory may end on the goal (under "stay" after the last visit
    # of a reserved robot): ``max(h(v), ready - t)`` is a consistent heuristic too.
    visits = reservations._times.get(goal) if reservations.semantics.parks else None
    ready = max(visits) + 1 if visits else 0
    vertex, edge, parked = reservations._vertex, reservations._edge, reservations._parked
    parent: dict[tuple[int, int], tuple[int, int] | None] = {(start, 0): None}
    earliest: dict[int, int] = {}  # v -> earliest time reached, for states with t >= static
    heap = [(max(h[start], ready), 0, h[start], start)]  # (f, -t, h, v): ties deeper, nearer
    pop, push = heapq.heappop, heapq.heappush
    while heap:
        f, neg_t, _, v = pop(heap)
        t = -neg_t
        if t >= static and earliest[v] < t:
            continue  # reached earlier since it was pushed
        if v == goal and reservations.can_end(v, t):
            path = []
            node = (v, t)
            while node is not None:
                path.append(node[0])
                node = parent[node]
            return path[::-1]
        budget -= 1
        if t >= limit or budget < 0:
            if budget < 0:
                return None
            continue
        t1 = t + 1
        for w in (v, *neighbours[v]):
            if t1 > static:
                if w == v or earliest.get(w, UNREACHABLE) <= t1:
                    continue  # waiting among static obstacles never helps
            elif (w, t1) in parent:
                continue
            if (w, t1) in vertex:
                continue
            hw = h[w]
            if t1 + hw > limit:
                continue
            p = parked.get(w)
            if p is not None and t1 >= p[0]:
                continue
            if w != v and (w, v, t) in edge:
                continue
            if t1 >= static:
                earliest[w] = t1
            parent[(w, t1)] = (v, t)
            push(heap, (max(t1 + hw, ready), -t1, hw, w))
    return None


def trim(path: Sequence[int]) -> list[int]:
    """``path`` without its trailing waits (a robot that no longer moves has arrived)."""
    path = list(path)
    while len(path) > 1 and path[-1] == path[-2]:
        path.pop()
    return path


def sum_of_costs(paths: Sequence[Sequence[int]]) -> int:
    """``sum_i (len(xi_i) - 1)``: arrival times, waits included."""
    return sum(len(p) - 1 for p in paths)


def makespan(paths: Sequence[Sequence[int]]) -> int:
    """``max_i (len(xi_i) - 1)``, the last arrival time."""
    return max((len(p) - 1 for p in paths), default=0)


def travelled(path: Sequence[int]) -> int:
    """Edges travelled by one trajectory (waits excluded)."""
    return sum(1 for a, b in zip(path, path[1:], strict=False) if a != b)
