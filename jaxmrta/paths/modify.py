"""Centralized local graph modification: Algorithm 3 (Section 4.3).

:func:`modify_graphs` resolves the colliding pairs one at a time with Algorithm 4
(:func:`jaxmrta.paths.avoidance.choose_option`: Table 4.1's options, the wait options, the
goal-exchange monitor) until none is left, on the robots' :class:`~jaxmrta.paths.avoidance.RobotState`.

Choices where the thesis is silent or vague
-------------------------------------------
* **Which colliding pair first** (Algorithm 3, line 2): the pair whose first collision is
  earliest in time, ties broken by the lowest ``(i, k)``.
* **No option left**: stop with :attr:`Status.NO_COLLISION_FREE_PLAN` and the reason, keeping
  the current (colliding) trajectories.
* **The objective** ``"makespan"`` (beyond the thesis): each choice is scored against the
  plan's makespan as it stands (:func:`~jaxmrta.paths.avoidance.best_candidate`; the bound grows
  only when no candidate stays within it).  With waits, when the best option would still push
  one of the pair past the initial assignment's longest distance (the *target*), options
  9-12 (:data:`SPACE_TIME_OPTIONS`) compete too: one robot of the pair, or both in turn,
  replanned by a space-time search with waits against every other robot's current
  trajectory, arriving earlier than that best option's later robot and at most one step past
  the current makespan (each robot at most :data:`REPLANS_PER_ROBOT` times); the choice among
  all is then scored against the target.  In the dense cases the waits of options 7 and 8 alone
  only postpone a head-on meeting step by step (``experiments/BENCHMARKS.md``, "Makespan on
  the dense cases").  ``"sum"`` (the default) is the thesis's score unchanged, and every
  plan it gives is the same.

Termination.  Every iteration applies an option that either removes an edge that is on the
modified robot's current path, hence not yet removed (monotone: at most ``N |E|`` removals in
all), or exchanges goals with every graph unchanged and reaches an assignment not visited since
the last removal (at most ``N!`` in a row).  So the loop ends after finitely many iterations;
``max_iterations`` and ``deadline`` only bound the time in practice.  Waits (options 7, 8) do
not make the loop monotone, so with them it is bounded by ``max_iterations`` (default
``10 N``).  The final trajectories
are checked again (:func:`jaxmrta.paths.collisions.collisions`), so a result is never declared
collision-free when it is not.
"""

from __future__ import annotations

import dataclasses
import heapq
import time
from collections.abc import Sequence

from ..assign.objectives import OBJECTIVES
from ..errors import SolverError
from ..status import Status
from .avoidance import (
    TABLE_4_1,
    Candidate,
    Option,
    PairRobot,
    PathContext,
    RobotState,
    VisitedAssignments,
    best_candidate,
    choose_option,
)
from .collisions import Collision, collisions, describe
from .spacetime import Reservations, plan_path

#: Under the objective ``"makespan"`` with waits: robot ``i`` (9) or ``k`` (10) replanned by
#: a space-time search against every other robot's current trajectory, or both, ``i`` first
#: (11) or ``k`` first (12); ``modify`` names the robot planned first (:class:`_Replanner`).
SPACE_TIME_OPTIONS: tuple[Option, ...] = (
    Option(9, swap=False, modify=PairRobot.I, wait=True),
    Option(10, swap=False, modify=PairRobot.K, wait=True),
    Option(11, swap=False, modify=PairRobot.I, wait=True),
    Option(12, swap=False, modify=PairRobot.K, wait=True),
)
_BOTH = frozenset({11, 12})

#: How many times options 9-12 may replan one robot; with waits the loop is bounded by its
#: iterations anyway, this keeps the replans from chasing each other.
REPLANS_PER_ROBOT: int = 2


@dataclasses.dataclass(frozen=True)
class ModifyResult:
    """Outcome of :func:`modify_graphs`.

    Attributes:
      states: final :class:`RobotState` of every robot.
      status: :attr:`Status.OK` (no collision left), :attr:`Status.NO_COLLISION_FREE_PLAN`
        (no option left, or ``max_iterations`` reached) or :attr:`Status.TIME_LIMIT`.
      reason: why, when not OK.
      collisions: colliding pairs ``(i, k)`` of the final trajectories.
      iterations, edge_removals, goal_exchanges, waits: counters (Figure 6.3(d); ``waits``
        counts options 7 and 8).
      replans: how many times options 9-12 were chosen (objective ``"makespan"`` with
        waits).
      stuck: ``(i, k, p_col)`` of the collision that could not be resolved, or ``None``.
    """

    states: tuple[RobotState, ...]
    status: Status
    reason: str
    collisions: tuple[tuple[int, int], ...]
    iterations: int
    edge_removals: int
    goal_exchanges: int
    waits: int = 0
    stuck: tuple | None = None
    replans: int = 0


class _Conflicts:
    """The colliding pairs of the current trajectories with their first collision, a heap of
    them by ``(time, i, k)`` (stale entries skipped when they surface), each robot's colliding
    partners, and the vertex -> robots index that limits the checks after a change: two
    trajectories can collide only if they share a vertex (a swap shares both ends)."""

    def __init__(self, ctx: PathContext, states: Sequence[RobotState],
                 initial_pairs: Sequence[tuple[int, int]] | None):
        self.ctx = ctx
        self.col_of: dict[tuple[int, int], Collision] = {}
        self.partners: dict[int, set[int]] = {}
        self.heap: list[tuple[int, int, int]] = []
        if initial_pairs is None:
            for i, k, c in collisions([s.path for s in states], ctx.semantics):
                self._set((i, k), c)
        else:
            for i, k in initial_pairs:
                c = ctx.first_collision(states[i], states[k])
                if c is not None:
                    self._set((min(i, k), max(i, k)), c)
        self.visitors: dict[int, set[int]] = {}
        self.paths = [s.path for s in states]
        for r, path in enumerate(self.paths):
            for v in set(path or ()):
                self.visitors.setdefault(v, set()).add(r)

    def __bool__(self) -> bool:
        return bool(self.col_of)

    def _set(self, key: tuple[int, int], c: Collision) -> None:
        old = self.col_of.get(key)
        self.col_of[key] = c
        if old is None:
            self.partners.setdefault(key[0], set()).add(key[1])
            self.partners.setdefault(key[1], set()).add(key[0])
        if old is None or old.time != c.time:
            heapq.heappush(self.heap, (c.time, *key))

    def _drop(self, key: tuple[int, int]) -> None:
        if self.col_of.pop(key, None) is not None:
            self.partners[key[0]].discard(key[1])
            self.partners[key[1]].discard(key[0])

    def first(self) -> tuple[tuple[int, int], Collision]:
        """The pair whose first collision is earliest, ties to the lowest ``(i, k)``."""
        while True:
            t, i, k = self.heap[0]
            c = self.col_of.get((i, k))
            if c is not None and c.time == t:
                return (i, k), c
            heapq.heappop(self.heap)

    def update(self, states: Sequence[RobotState], robots: Sequence[int]) -> None:
        """Re-index ``robots`` after their states changed and check them again against the
        robots that share a vertex with their new paths."""
        for r in robots:
            for v in set(self.paths[r] or ()):
                self.visitors[v].discard(r)
            self.paths[r] = states[r].path
            for v in set(self.paths[r] or ()):
                self.visitors.setdefault(v, set()).add(r)
        for r in robots:
            near = set().union(*(self.visitors.get(v, ()) for v in set(self.paths[r] or ())))
            near.discard(r)
            for o in self.partners.get(r, set()) - near:
                self._drop((min(r, o), max(r, o)))
            for o in near:
                key = (min(r, o), max(r, o))
                c = self.ctx.first_collision(states[key[0]], states[key[1]])
                if c is None:
                    self._drop(key)
                else:
                    self._set(key, c)


class _Arrivals:
    """The multiset of the robots' arrival times, for the current latest arrival (the bound
    of :func:`~jaxmrta.paths.avoidance.best_candidate` under the objective ``"makespan"``); a robot without a path
    (``inf``) counts for none."""

    def __init__(self, states: Sequence[RobotState]):
        self.count: dict[float, int] = {}
        for s in states:
            self.count[s.length] = self.count.get(s.length, 0) + 1
        self.latest = self._max()

    def _max(self) -> int:
        return int(max((t for t in self.count if t != float("inf")), default=0))

    def move(self, old: float, new: float) -> None:
        """One robot's arrival time changes from ``old`` to ``new``."""
        self.count[new] = self.count.get(new, 0) + 1
        self.count[old] -= 1
        if not self.count[old]:
            del self.count[old]
        if new != float("inf") and new > self.latest:
            self.latest = int(new)
        elif old == self.latest and old not in self.count:
            self.latest = self._max()


class _SharedReservations(Reservations):
    """A :class:`~jaxmrta.paths.spacetime.Reservations` of trajectories that may still collide
    with each other (graph modification's current ones): each vertex-time and move entry
    counts its holders, so releasing one robot keeps the entries another one holds."""

    def __init__(self, semantics):
        super().__init__(semantics)
        self._holders: dict[tuple, int] = {}

    @staticmethod
    def _entries(path) -> list[tuple]:
        """The vertex-time ``(v, t)`` and move ``(v, w, t)`` entries of ``path``."""
        keys = [(v, t) for t, v in enumerate(path)]
        keys += [(v, path[t + 1], t) for t, v in enumerate(path[:-1]) if path[t + 1] != v]
        return keys

    def add(self, robot, path) -> None:
        path = tuple(int(v) for v in path)
        holders = self._holders
        for key in self._entries(path):
            holders[key] = holders.get(key, 0) + 1
        super().add(robot, path)

    def remove(self, robot):
        path = self._paths[robot]
        holders = self._holders
        keep = {}
        for key in self._entries(path):
            holders[key] -= 1
            if holders[key]:
                keep[key] = (self._vertex if len(key) == 2 else self._edge)[key]
            else:
                del holders[key]
        super().remove(robot)
        for key, r in keep.items():
            if len(key) == 2:
                self._vertex[key] = r
                self._times.setdefault(key[0], {})[key[1]] = r
            else:
                self._edge[key] = r
        return path


class _NeighbourLists:
    """``lists[v]``: the neighbours of ``v`` as a Python list of ints, converted from the
    roadmap's arrays on first use (the searches read a few hundred vertices of a large map)."""

    def __init__(self, neighbours):
        self._arrays, self._lists = neighbours, {}

    def __getitem__(self, v: int) -> list[int]:
        out = self._lists.get(v)
        if out is None:
            out = self._lists[v] = [int(w) for w in self._arrays[v]]
        return out


class _Replanner:
    """Options 9-12 (:data:`SPACE_TIME_OPTIONS`): one robot of the colliding pair, or both one
    after the other, take the earliest-arrival trajectory with waits on the roadmap
    (:func:`~jaxmrta.paths.spacetime.plan_path`) that collides with no other robot's current
    trajectory (nor with the one planned first), their modified graphs reset.

    A search bounded by ``horizon`` steps meets only the robots whose trajectories visit a
    vertex within ``horizon`` of the pair's vertices, so only those are reserved, found from
    the conflicts' vertex -> robots index (``visitors``); without a bound, every robot.
    :func:`modify_graphs` bounds each search by the earlier of one step before the best
    option's later arrival and one step past the current makespan (or the target)."""

    def __init__(self, ctx: PathContext, states: Sequence[RobotState],
                 visitors: dict[int, set[int]]):
        self.ctx, self.states, self.visitors = ctx, states, visitors
        self.neighbours = _NeighbourLists(ctx.neighbours)
        self.count: dict[int, int] = {}  # robot -> how often options 9-12 replanned it

    def allowed(self, i: int, k: int) -> bool:
        """Whether options 9-12 may still be offered for the pair: each robot is replanned
        by them at most :data:`REPLANS_PER_ROBOT` times (a replanned robot avoids the
        others' trajectories of the moment, which may change again)."""
        return max(self.count.get(i, 0), self.count.get(k, 0)) < REPLANS_PER_ROBOT

    def chosen(self, c: Candidate, si: RobotState, sk: RobotState) -> None:
        """Count the robots whose trajectories the chosen option ``c`` replanned."""
        for old, new in ((si, c.state_i), (sk, c.state_k)):
            if new.path != old.path:
                self.count[old.robot] = self.count.get(old.robot, 0) + 1

    def _near(self, sources: Sequence[int], horizon: int | None) -> set[int]:
        """The robots whose trajectories visit a vertex within ``horizon`` of ``sources``."""
        if horizon is None:
            return {s.robot for s in self.states if s.path is not None}
        seen, frontier = set(sources), list(sources)
        for _ in range(horizon):
            nxt = []
            for v in frontier:
                for w in self.neighbours[v]:
                    if w not in seen:
                        seen.add(w)
                        nxt.append(w)
            frontier = nxt
        near: set[int] = set()
        for v in seen:
            near |= self.visitors.get(v, set())
        return near

    def _plan(self, res: Reservations, s: RobotState, horizon: int | None
              ) -> RobotState | None:
        p = plan_path(self.neighbours, s.vertex, self.ctx.goals[s.goal], res,
                      self.ctx.distances(s.goal, frozenset()), max_time=horizon)
        return None if p is None else RobotState(s.robot, s.vertex, s.goal, frozenset(), tuple(p))

    def candidates(self, si: RobotState, sk: RobotState, horizon: int | None
                   ) -> list[Candidate]:
        """The candidates of options 9-12 arriving by ``horizon``: robot ``i`` (9) or ``k``
        (10) replanned against every other robot, or both, ``i`` first (11) or ``k`` first
        (12)."""
        if si.path is None or sk.path is None:
            return []
        others = self._near((si.vertex, sk.vertex), horizon) - {si.robot, sk.robot}
        res = _SharedReservations(self.ctx.semantics)
        for r in sorted(others):
            res.add(r, self.states[r].path)
        out = []
        for option in SPACE_TIME_OPTIONS:
            first, second = (si, sk) if option.modify == PairRobot.I else (sk, si)
            both = option.number in _BOTH
            if not both:
                res.add(second.robot, second.path)
            a = self._plan(res, first, horizon)
            b = second
            if a is not None and both:
                res.add(a.robot, a.path)
                b = self._plan(res, second, horizon)
                res.remove(a.robot)
            if not both:
                res.remove(second.robot)
            if a is None or b is None:
                continue
            pair = (a, b) if option.modify == PairRobot.I else (b, a)
            out.append(Candidate(option, a.length + b.length, *pair))
        return out


def _stuck_reason(i: int, k: int, col: Collision, candidates, waits_allowed: bool) -> str:
    """Why graph modification stops at the pair ``(i, k)`` colliding at ``col``."""
    if waits_allowed:
        return f"robots {i} and {k} collide at {describe(col)} and no option 1-8 resolves it"
    why = ("the only options left are goal exchanges back to assignments already visited "
           "(goal-exchange monitor)" if candidates else
           "every option leaves a robot without a path to its goal (Assumption 1 fails) or "
           "keeps the collision")
    return (f"robots {i} and {k} collide at {describe(col)} and no option of Table 4.1 "
            f"resolves it: {why}")


def modify_graphs(ctx: PathContext, states: Sequence[RobotState], *,
                  initial_pairs: Sequence[tuple[int, int]] | None = None,
                  options: Sequence[Option] = TABLE_4_1, max_iterations: int | None = None,
                  deadline: float | None = None, objective: str = "sum") -> ModifyResult:
    """Algorithm 3: resolve collisions pair by pair with Algorithm 4 until none is left.

    Args:
      ctx: the :class:`PathContext`.
      states: initial state of every robot (goal, removed edges, path).
      initial_pairs: the colliding pairs of ``states`` if known (for example from the
        conflict graph ``A``); found with the occupancy check when ``None``.
      options: the candidate moves: :data:`~jaxmrta.paths.avoidance.TABLE_4_1` (the default), or
        ``TABLE_4_1 + WAIT_OPTIONS`` to allow waits.
      max_iterations: a bound on iterations; ``None``: none for Table 4.1 alone (the loop
        ends anyway, see the module docstring), ``10 N`` with a wait option.
      deadline: ``time.perf_counter()`` value after which it stops with ``TIME_LIMIT``.
      objective: ``"sum"`` (the thesis's ``J``) or ``"makespan"``: each choice first keeps
        the pair within the current latest arrival of all robots, then minimizes ``J``
        (:func:`~jaxmrta.paths.avoidance.best_candidate`).  The loop, its options and its termination are the same.
    """
    if objective not in OBJECTIVES:
        raise SolverError(f"unknown objective {objective!r}: use one of {', '.join(OBJECTIVES)}")
    states = list(states)
    waits_allowed = any(o.wait for o in options)
    if max_iterations is None and waits_allowed:
        max_iterations = 10 * len(states)
    conflicts = _Conflicts(ctx, states, initial_pairs)
    arrivals = _Arrivals(states) if objective == "makespan" else None
    target = None if arrivals is None else arrivals.latest
    replanner = (_Replanner(ctx, states, conflicts.visitors)
                 if arrivals is not None and waits_allowed else None)
    visited = VisitedAssignments([s.goal for s in states])
    n = dict(iterations=0, edge_removals=0, goal_exchanges=0, waits=0, replans=0)
    status, reason, stuck = Status.OK, "", None
    while conflicts:
        if deadline is not None and time.perf_counter() > deadline:
            status, reason = Status.TIME_LIMIT, "time limit reached during graph modification"
            break
        if max_iterations is not None and n["iterations"] >= max_iterations:
            status = Status.NO_COLLISION_FREE_PLAN
            reason = f"graph modification stopped after {n['iterations']} iterations"
            break
        (i, k), col = conflicts.first()
        best, candidates = choose_option(ctx, states[i], states[k], col, options, visited,
                                         None if arrivals is None else arrivals.latest)
        if replanner is not None and replanner.allowed(i, k):
            later = None if best is None else max(best.state_i.length, best.state_k.length)
            if later is None or later > target:
                reach = max(target, arrivals.latest) + 1
                alts = replanner.candidates(states[i], states[k],
                                            reach if later is None else min(later - 1, reach))
                best = best_candidate([c for c in (best, *alts) if c is not None], target)
        if best is None:
            status, stuck = Status.NO_COLLISION_FREE_PLAN, (i, k, col)
            reason = _stuck_reason(i, k, col, candidates, waits_allowed)
            break
        n["iterations"] += 1
        replan = best.option in SPACE_TIME_OPTIONS
        if replan:
            replanner.chosen(best, states[i], states[k])
        n["replans"] += replan
        n["waits"] += best.option.wait and not replan
        n["goal_exchanges"] += best.exchanges_goals
        n["edge_removals"] += best.removes_edge
        if arrivals is not None:
            arrivals.move(states[i].length, best.state_i.length)
            arrivals.move(states[k].length, best.state_k.length)
        states[i], states[k] = best.state_i, best.state_k
        visited.move(i, best.state_i.goal, k, best.state_k.goal, best.removes_edge)
        conflicts.update(states, (i, k))
    final = tuple(states)
    pairs = tuple((a, b) for a, b, _ in collisions([s.path for s in final], ctx.semantics))
    if pairs and status == Status.OK:  # cannot happen; never claim collision-free falsely
        status = Status.NO_COLLISION_FREE_PLAN
        reason = "collisions remain after graph modification"
    return ModifyResult(final, status, reason, pairs, stuck=stuck, **n)
