"""Collision avoidance with graph modification between ``xi_i`` and ``xi_k`` (Algorithm 4,
Section 4.3): Table 4.1's options for one colliding pair and Algorithm 4's choice.

Each robot keeps a :class:`RobotState`: its goal ``f_i``, its modified graph ``gamma_i`` (the
roadmap less a set of removed undirected edges) and its canonical path on ``gamma_i`` (the
project's tie-break rule, :mod:`jaxmrta.paths.graphs`); a :class:`PathContext` replans it.  The
six options of Table 4.1 are data (:data:`TABLE_4_1`), evaluated by one function
(:func:`apply_option`); the pairwise core of Algorithm 4 is :func:`score_options` (reused by the
decentralized Algorithm 7, :mod:`jaxmrta.decentral.pairwise`) and :func:`choose_option`.  The
loop of Algorithm 3 over the pairs is :func:`jaxmrta.paths.modify.modify_graphs`.

Two more rows, :data:`WAIT_OPTIONS`, let a robot wait (``Option.wait``):

* option 7: robot ``i`` waits one step before ``p_col``;
* option 8: robot ``k`` waits one step before ``p_col``.

For a first collision at time ``t`` "wait before p_col" repeats ``xi^{t-1}``
(:func:`wait_before`): the robot stays on the vertex it holds at ``t - 1`` for one step and goes
on along its path one step later (a robot already parked at ``t`` cannot take it).  Like options
1 and 2 (no edge removed) a wait is a candidate only if the pair no longer collides at
``p_col``; ``J`` is the sum of the two arrival times, waits included, so a wait (``+1``) beats a
detour (``+2`` on a grid), and ties go to the lower option number.  An edge removal or a goal
exchange replans a robot canonically on its modified graph, dropping its waits.

Choices where the thesis is silent or vague
-------------------------------------------
* **p_col** is the *first* collision of the pair (:func:`jaxmrta.paths.collisions.first_collision`): a
  vertex at a time ``t`` or an edge crossed during ``(t-1, t)``; "collide at p_col"
  (Algorithm 4, line 8) means the same place at the same time
  (:func:`jaxmrta.paths.collisions.collides_at`).
* **"Remove the edge before or on p_col"**: for a collision at time ``t`` the edge
  ``(xi^{t-1}, xi^t)`` of the robot's path: the edge entering the collision vertex, or the
  swapped edge itself.  Under ``"stay"`` a robot already parked at its goal at ``t`` has no
  edge at ``t``: we remove its *last* edge (the one it arrived by), the edge before p_col on its
  trajectory; a robot whose path has no edge (it starts on its goal) cannot take the option,
  nor can a robot that waits during ``(t-1, t)`` (``xi^{t-1} = xi^t``: no edge is crossed there,
  and removing none would change no graph).
* **Which options compete** (Algorithm 4): an option without edge removal (1, 2) is a
  candidate only if its pair of trajectories does not collide at p_col; an option with edge
  removal (3 to 6) only if the pair it modifies does collide at p_col (lines 8-16).  Option 1
  is thus never a candidate in Algorithm 3 (``J(1) = inf``).  ``J`` is the sum of the two path
  lengths; the best is the lowest ``J``, ties to the lowest option number (line 17).
* **Assumption 1** may fail: an option whose modified graph leaves a robot without a path to
  its goal is infeasible (``J = inf``).
* **The goal-exchange monitor** (the endless loop of Section 4.3): between two edge removals
  the graphs do not change, so the global state is the assignment; we remember the
  assignments visited since the last removal (by a 64-bit hash,
  :class:`VisitedAssignments`) and refuse an exchange (option 2) that returns to one of them,
  falling back to the next best option.

Beyond the thesis: the objective ``"makespan"``
-----------------------------------------------
From an assignment that minimizes the longest distance first (the lexicographic bottleneck
assignment), the thesis's score ``J`` would undo it: it is blind to *which* robot arrives
later, so a tie between "the latest robot waits" and "a robot with slack waits" goes to the
lower option number, and a detour of the latest robot beats a goal exchange that costs one
step more.  :func:`best_candidate` with a ``bound`` scores each candidate by
``(excess, J, number)``, ``excess`` the steps by which the later of the pair's two new arrival
times passes ``bound`` (the current latest arrival of all robots): a resolution that keeps
both robots within it always wins, and among those (or among those that pass it by as little
as possible) ``J`` decides as in the thesis.  Without a bound (``objective="sum"``, the
default) it is the thesis's score unchanged.
"""

from __future__ import annotations

import dataclasses
import enum
from collections import OrderedDict
from collections.abc import Sequence

import numpy as np

from ..source import TrajectorySource
from .collisions import Collision, collides_at, first_collision
from .graphs import (
    Edge,
    PathSearch,
    canonical_path,
    csr_arrays,
    distances_after_removal,
    distances_to,
    edge_key,
)
from .tables import GoalTables, LazyGoalTables

#: Bytes of modified graphs' distance arrays (``int32[V]`` each) that a :class:`PathContext`
#: keeps (least recently used first out); the unmodified graphs' come from the tables.
DISTANCE_CACHE_BYTES: int = 1 << 28


#: States on modified graphs that a :class:`PathContext` keeps (least recently used first
#: out): a state is a function of its robot, goal, removed edges and vertex, and Algorithm 4
#: asks for the same goal exchange on the same graphs several times per collision.
STATE_CACHE_SIZE: int = 1 << 15


@dataclasses.dataclass(frozen=True)
class RobotState:
    """One robot's plan state.

    Attributes:
      robot: ``i``.
      vertex: the vertex the path starts from: ``x_i(0)`` when planning, the robot's current
        vertex ``x_i(t)`` during a simulation.
      goal: ``f_i``, a goal index (not a vertex).
      removed: ``gamma_i`` as the set of removed undirected edges (:func:`edge_key` pairs).
      path: the trajectory from ``vertex`` to ``g_{f_i}``: the canonical path on ``gamma_i``,
        possibly with waits (a repeated vertex, options 7 and 8); ``None`` when the goal is
        unreachable on ``gamma_i`` (Assumption 1 fails).
    """

    robot: int
    vertex: int
    goal: int
    removed: frozenset = frozenset()
    path: tuple[int, ...] | None = None

    @property
    def length(self) -> float:
        """Arrival time on ``path`` (``D_{i, f_i}(gamma_i)`` without waits); ``inf`` without a
        path."""
        return float("inf") if self.path is None else len(self.path) - 1


class PathContext:
    """Computes paths on modified graphs for one instance, with caches.

    Unmodified graphs (no removed edge) from the robot's instance start take their canonical
    trajectory from ``tables`` (never re-derived).  The canonical path on a modified graph
    comes from the bounded C search (:class:`~jaxmrta.paths.graphs.PathSearch`: the ball
    around the goal that the walk reads) where it is built and :meth:`distances` is this
    class's own; else, and for :meth:`distances` itself, from the distances of a breadth-first
    search per (goal, removed set).  Both give the same path.

    Args:
      neighbours: :attr:`Roadmap.neighbours`.
      starts: ``int[N]`` robot start vertices.
      goals: ``int[N]`` goal vertices.
      tables: the instance's :class:`~jaxmrta.source.TrajectorySource` (a
        :class:`~jaxmrta.paths.tables.GoalTables` or a host
        :class:`~jaxmrta.types.Evaluation`), or ``None`` (paths computed here).
      semantics: ``"vanish"`` or ``"stay"``.
    """

    def __init__(self, neighbours, starts, goals, tables: TrajectorySource | None = None,
                 semantics: str = "vanish"):
        self.neighbours = neighbours
        self._csr = csr_arrays(neighbours)
        self._search = PathSearch(*self._csr)
        self.starts = [int(s) for s in starts]
        self.goals = [int(g) for g in goals]
        self.semantics = semantics
        self._tables = tables
        self._dist: OrderedDict = OrderedDict()  # (goal, removed) -> distances, LRU order
        self._capacity = max(16, DISTANCE_CACHE_BYTES // (4 * max(1, len(neighbours))))
        self._states: OrderedDict = OrderedDict()  # (robot, goal, removed, vertex) -> state

    def distances(self, goal: int, removed: frozenset) -> np.ndarray:
        """``int[V]`` distances to goal ``goal`` on the roadmap less ``removed``: from a
        cached graph with one removed edge fewer by the decremental search
        (:func:`~jaxmrta.paths.graphs.distances_after_removal`) when there is one and few
        vertices are affected, else by a breadth-first search.  Modified graphs' distances
        are kept in a least-recently-used cache of :data:`DISTANCE_CACHE_BYTES`."""
        if not removed and (d := self._base(goal)) is not None:
            return d
        key = (goal, removed)
        d = self._dist.get(key)
        if d is not None:
            self._dist.move_to_end(key)
            return d
        for e in removed:
            parent = self._cached(goal, removed - {e})
            if parent is not None:
                d = distances_after_removal(self.neighbours, parent, removed, e)
                break
        if d is None:
            d = distances_to(self.neighbours, self.goals[goal], removed, self._csr)
        self._dist[key] = d
        if len(self._dist) > self._capacity:
            self._dist.popitem(last=False)
        return d

    def _base(self, goal: int) -> np.ndarray | None:
        """The unmodified graph's distances to ``goal`` from ``tables``, or ``None`` where they
        hold none: the row of :class:`~jaxmrta.paths.tables.GoalTables` or
        :class:`~jaxmrta.paths.tables.LazyGoalTables` as stored (``int16`` or ``int32``;
        its readers here only compare distances, and the decremental search writes an
        ``int32`` copy), else their ``goal_distances``."""
        if isinstance(self._tables, GoalTables | LazyGoalTables):
            return self._tables.row(goal)
        return None if self._tables is None else self._tables.goal_distances(goal)

    def _cached(self, goal: int, removed: frozenset) -> np.ndarray | None:
        if not removed and (d := self._base(goal)) is not None:
            return d
        return self._dist.get((goal, removed))

    def state(self, robot: int, goal: int, removed: frozenset = frozenset(),
              vertex: int | None = None) -> RobotState:
        """The :class:`RobotState` of ``robot`` heading to ``goal`` on the roadmap less
        ``removed``, from ``vertex`` (default: its instance start)."""
        vertex = self.starts[robot] if vertex is None else int(vertex)
        if not removed and self._tables is not None and vertex == self.starts[robot]:
            return RobotState(robot, vertex, goal, frozenset(), self._tables.path(robot, goal))
        key = (robot, goal, removed, vertex)
        s = self._states.get(key)
        if s is not None:
            self._states.move_to_end(key)
            return s
        if PathSearch.built() and type(self).distances is PathContext.distances:
            p = self._search(self.goals[goal], vertex, removed)
        else:
            p = canonical_path(self.neighbours, self.distances(goal, removed), vertex, removed)
        s = RobotState(robot, vertex, goal, frozenset(removed), None if p is None else tuple(p))
        self._states[key] = s
        if len(self._states) > STATE_CACHE_SIZE:
            self._states.popitem(last=False)
        return s

    def replan(self, s: RobotState, *, goal: int | None = None,
               removed: frozenset | None = None) -> RobotState:
        """``s`` with another goal and/or removed-edge set, its path recomputed (canonical)."""
        return self.state(s.robot, s.goal if goal is None else goal,
                          s.removed if removed is None else removed, s.vertex)

    def first_collision(self, a: RobotState, b: RobotState) -> Collision | None:
        """The first collision ``p_col`` of two states' paths under :attr:`semantics`
        (:func:`jaxmrta.paths.collisions.first_collision`), ``None`` when they do not collide."""
        return first_collision(a.path, b.path, self.semantics)


class PairRobot(enum.IntEnum):
    """Which robot of the colliding pair an option changes: ``I`` (robot ``i``, the first of
    the pair) or ``K`` (robot ``k``).  Its value indexes the pair's ``(i, k)`` tuples."""

    I = 0  # noqa: E741
    K = 1


@dataclasses.dataclass(frozen=True)
class Option:
    """One row of Table 4.1 (or a wait option): exchange the goals or not, then change robot
    ``i`` (``modify = PairRobot.I``), robot ``k`` (``PairRobot.K``) or neither (``None``); the
    change is the removal of an edge from its graph, or with ``wait`` one wait before
    ``p_col``."""

    number: int
    swap: bool
    modify: PairRobot | None
    wait: bool = False


#: Table 4.1, in the thesis's order (ties go to the lowest number).
TABLE_4_1: tuple[Option, ...] = (
    Option(1, swap=False, modify=None),
    Option(2, swap=True, modify=None),
    Option(3, swap=False, modify=PairRobot.I),
    Option(4, swap=False, modify=PairRobot.K),
    Option(5, swap=True, modify=PairRobot.I),
    Option(6, swap=True, modify=PairRobot.K),
)

#: The wait options beside Table 4.1: robot ``i`` (7) or ``k`` (8) waits one step before p_col.
WAIT_OPTIONS: tuple[Option, ...] = (
    Option(7, swap=False, modify=PairRobot.I, wait=True),
    Option(8, swap=False, modify=PairRobot.K, wait=True),
)


@dataclasses.dataclass(frozen=True)
class Candidate:
    """A feasible option with its cost ``J(p)`` and the resulting states of robots i, k."""

    option: Option
    J: float
    state_i: RobotState
    state_k: RobotState

    @property
    def removes_edge(self) -> bool:
        """Whether the option removes an edge from a robot's graph (options 3 to 6)."""
        return self.option.modify is not None and not self.option.wait

    @property
    def exchanges_goals(self) -> bool:
        """Whether the option exchanges the pair's goals (options 2, 5 and 6)."""
        return self.option.swap


def edge_before_or_on(path: Sequence[int], col: Collision) -> Edge | None:
    """The edge of ``path`` "before or on" ``p_col``: ``(xi^{t-1}, xi^t)`` for a collision at
    time ``t``; for a robot already at the end of its path at ``t`` (parked, ``"stay"``) its last
    edge; ``None`` for a path without edges, or when ``xi^{t-1} = xi^t`` (the robot waits
    there and crosses no edge)."""
    t = min(col.time, len(path) - 1)
    if t < 1 or path[t - 1] == path[t]:
        return None
    return edge_key(path[t - 1], path[t])


def wait_before(path: Sequence[int], t: int) -> tuple[int, ...] | None:
    """``path`` with one wait on ``xi^{t-1}`` (reaching ``xi^t`` one step later); ``None``
    when the robot has arrived by ``t`` (nothing to delay) or ``t < 1``."""
    if t < 1 or t > len(path) - 1:
        return None
    return (*path[:t], path[t - 1], *path[t:])


def _blocked(ctx: PathContext, a: RobotState, b: RobotState, col: Collision | None) -> bool:
    """Whether ``a`` and ``b`` collide at ``col`` (at all, when ``col`` is ``None``)."""
    if col is None:
        return ctx.first_collision(a, b) is not None
    return collides_at(a.path, b.path, col, ctx.semantics)


def apply_option(ctx: PathContext, option: Option, si: RobotState, sk: RobotState,
                 col: Collision | None) -> Candidate | None:
    """Evaluate one option for the pair ``(si, sk)`` and collision ``col``.

    Returns the :class:`Candidate`, or ``None`` when the option is not a candidate (see the
    module docstring: its precondition fails, or Assumption 1 fails on a modified graph).
    ``col = None`` means the pair does not collide (Algorithm 7's first branch): then only
    options 1 and 2 can be candidates.
    """
    if option.wait:
        if col is None or si.path is None or sk.path is None:
            return None
        target = si if option.modify == PairRobot.I else sk
        p = wait_before(target.path, col.time)
        if p is None:
            return None
        new = dataclasses.replace(target, path=p)
        a, b = (new, sk) if option.modify == PairRobot.I else (si, new)
        if collides_at(a.path, b.path, col, ctx.semantics):
            return None
        return Candidate(option, a.length + b.length, a, b)
    if option.swap:
        a, b = ctx.replan(si, goal=sk.goal), ctx.replan(sk, goal=si.goal)
    else:
        a, b = si, sk
    if a.path is None or b.path is None:
        return None
    blocked = _blocked(ctx, a, b, col)
    if option.modify is None:
        if blocked:
            return None
    else:
        if col is None or not blocked:
            return None
        target = a if option.modify == PairRobot.I else b
        e = edge_before_or_on(target.path, col)
        if e is None:
            return None
        new = ctx.replan(target, removed=target.removed | {e})
        if new.path is None:
            return None
        a, b = (new, b) if option.modify == PairRobot.I else (a, new)
    return Candidate(option, a.length + b.length, a, b)


def score_options(ctx: PathContext, si: RobotState, sk: RobotState, col: Collision | None,
                  options: Sequence[Option] = TABLE_4_1) -> list[Candidate]:
    """Algorithm 4's core: every candidate option for robots ``i, k`` colliding at ``col``,
    with ``J(p)`` and the resulting states, in option order (choose ``min J``, then the lowest
    number: :func:`best_candidate`)."""
    out = []
    for option in options:
        c = apply_option(ctx, option, si, sk, col)
        if c is not None:
            out.append(c)
    return out


def _score(c: Candidate, bound: int | None) -> tuple:
    """The key :func:`best_candidate` minimizes."""
    if bound is None:
        return (c.J, c.option.number)
    return (max(0, max(c.state_i.length, c.state_k.length) - bound), c.J, c.option.number)


def best_candidate(candidates: Sequence[Candidate], bound: int | None = None
                   ) -> Candidate | None:
    """``p* = min(argmin_p J(p))`` (Algorithm 4, line 17).

    With ``bound`` (the objective ``"makespan"``: the current latest arrival of all robots)
    the score is lexicographic, ``(excess, J, number)`` with ``excess = max(0, max(l_i, l_k)
    - bound)`` the steps by which the pair's later arrival would pass the bound: a resolution
    that keeps both robots within the bound beats any that pushes one past it, and among
    those the thesis's ``J`` decides.  ``bound = None`` is the thesis's score unchanged.
    """
    if not candidates:
        return None
    return min(candidates, key=lambda c: _score(c, bound))


_MASK = (1 << 64) - 1


def _zobrist(i: int, j: int) -> int:
    """A 64-bit hash of "robot ``i`` holds goal ``j``" (splitmix64 of the pair)."""
    x = (i * 0x9E3779B97F4A7C15 + (j + 1) * 0xD1B54A32D192ED03) & _MASK
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK
    return x ^ (x >> 31)


class VisitedAssignments:
    """The goal-exchange monitor's memory (Section 4.3): the assignments visited since the last
    edge removal, each kept as its 64-bit Zobrist hash (the XOR of :func:`_zobrist` over the
    robots), updated in ``O(1)`` per exchange instead of an ``N``-tuple per assignment.  Two
    distinct assignments share a hash with probability ``2^-64``; that could only refuse an
    exchange, never let the loop return to an assignment it has seen."""

    def __init__(self, goals: Sequence[int]):
        self.goals = [int(j) for j in goals]
        self.key = 0
        for i, j in enumerate(self.goals):
            self.key ^= _zobrist(i, j)
        self.seen = {self.key}

    def key_after(self, i: int, gi: int, k: int, gk: int) -> int:
        """The hash of the assignment with robot ``i`` on goal ``gi`` and ``k`` on ``gk``."""
        g = self.goals
        return (self.key ^ _zobrist(i, g[i]) ^ _zobrist(i, gi) ^ _zobrist(k, g[k])
                ^ _zobrist(k, gk))

    def move(self, i: int, gi: int, k: int, gk: int, removed_edge: bool) -> None:
        """Robots ``i`` and ``k`` now hold ``gi`` and ``gk``; an edge removal forgets the past."""
        self.key = self.key_after(i, gi, k, gk)
        self.goals[i], self.goals[k] = gi, gk
        if removed_edge:
            self.seen = set()
        self.seen.add(self.key)


def monitor_goal_exchanges(candidates: Sequence[Candidate], visited: VisitedAssignments,
                           i: int, k: int) -> list[Candidate]:
    """The goal-exchange monitor (Section 4.3): drop the candidates that exchange goals without
    removing an edge and so return to an assignment in ``visited``."""
    return [c for c in candidates
            if not (c.exchanges_goals and not c.removes_edge)
            or visited.key_after(i, c.state_i.goal, k, c.state_k.goal) not in visited.seen]


def choose_option(ctx: PathContext, si: RobotState, sk: RobotState, col: Collision,
                  options: Sequence[Option], visited: VisitedAssignments,
                  bound: int | None = None) -> tuple[Candidate | None, list[Candidate]]:
    """Algorithm 4 inside Algorithm 3's loop: :func:`best_candidate` among the candidates the
    goal-exchange monitor allows, and every candidate found.

    The options without an edge removal (1, 2, 7, 8) are evaluated first.  Removing an edge
    never shortens a path, so options 3 and 4 score at least ``(0, l_i + l_k, 3)`` and 5 and 6
    at least ``(0, l'_i + l'_k, 5)`` (``l'`` the lengths after the goal exchange; without
    the leading ``0`` under the thesis's score); when the best so far scores below both,
    options 3-6 cannot be chosen and their modified graphs are not computed.  The choice is
    the one :func:`score_options` over all options would give.
    """
    i, k = si.robot, sk.robot
    cheap = [o for o in options if o.modify is None or o.wait]
    removals = [o for o in options if not (o.modify is None or o.wait)]
    candidates = score_options(ctx, si, sk, col, cheap)
    best = best_candidate(monitor_goal_exchanges(candidates, visited, i, k), bound)
    if removals and best is not None:
        lead = () if bound is None else (0,)
        floor = [(*lead, si.length + sk.length, 3)]
        if any(o.swap for o in removals):
            a, b = ctx.replan(si, goal=sk.goal), ctx.replan(sk, goal=si.goal)
            floor.append((*lead, a.length + b.length, 5))
        if _score(best, bound) < min(floor):
            return best, candidates
    if removals:
        candidates += score_options(ctx, si, sk, col, removals)
        best = best_candidate(monitor_goal_exchanges(candidates, visited, i, k), bound)
    return best, candidates
