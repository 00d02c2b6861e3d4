"""Pairwise resolution: Algorithm 7, local graph modification of two neighbours (Section 5.3).

Robot ``i`` runs :func:`modify_pair` on itself and a neighbour ``k``: the options of Table 4.1
(:data:`jaxmrta.paths.avoidance.TABLE_4_1`), evaluated by the centralized Algorithm 4's core
(:func:`jaxmrta.paths.avoidance.score_options`), so both algorithms share one reading of
Table 4.1 and of "the edge before or on ``p_col``".  Pure logic on two
:class:`~jaxmrta.paths.avoidance.RobotState`: no messages, no timing (the execution loop,
:mod:`.execution`, does those).

Rules beside the listing, each where the thesis leaves a choice:

* **Allowed options**: an option that would change a robot that may not change (a robot
  parked at its goal, :func:`allowed_options`) is not offered.
* **The exchange monitor**: during one step a robot never takes, through an exchange
  (options 2, 5, 6), a goal it already held during this step on the same modified graph (its
  graph only grows, so ``(goal, |gamma_i|)``, :func:`monitor_key`, names that state).  Every
  change then moves a robot to a state it has not held this step, so a step always ends.
* **Waits** (``allow_wait``): the wait options of the centralized method
  (:data:`jaxmrta.paths.avoidance.WAIT_OPTIONS`): 7, robot ``i`` waits one step before
  ``p_col``; 8, robot ``k`` does (:func:`jaxmrta.paths.avoidance.score_options` over them: a candidate
  when the pair no longer collides at ``p_col``, ``J`` the sum of arrival times, ties to the
  lower option number), for a movable robot with wait budget left, each use spending one.
  A wait that only *postpones* the conflict (:func:`postpones`: the pair then first collides
  one step after ``p_col``, a robot waiting in front of one coming head-on or of one parked
  in its way) is not offered: it would be taken again at every iteration until the budget
  ran out.  An edge removal or an exchange replans a robot canonically, dropping its waits.
* **Deferral** (``allow_wait``): a pair that Algorithm 7 cannot resolve but whose plans first
  collide two or more steps ahead (:func:`deferrable`) may keep its plans until the next step,
  when other changes may resolve it; the coming move stays collision-free.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from typing import NamedTuple

from ..paths.avoidance import (
    TABLE_4_1,
    WAIT_OPTIONS,
    Option,
    PairRobot,
    PathContext,
    RobotState,
    best_candidate,
    score_options,
)
from ..paths.collisions import describe
from ..status import Outcome, Status
from .planning import field_key


class StepContext(PathContext):
    """A :class:`~jaxmrta.paths.avoidance.PathContext` that memoises paths and collision checks
    within one step, reads the unmodified graphs' trajectories from the robots' own planning, and
    bills the robots for the planning they use.

    Within one step the robots' vertices are fixed and Algorithm 7 re-derives the same paths
    many times (every option replans both robots); :meth:`new_step` clears the memo.  The
    robot doing the work is :attr:`actor` (``None``: nobody is billed); every distance field
    (a breadth-first search, on the roadmap or a modified graph) and every trajectory it uses
    is billed to it once through ``own.charges``
    (:class:`~jaxmrta.decentral.planning.PlanningCharges`): a piece first computed while
    it was the actor is already in its timed work; one computed by the simulator or another
    robot is charged at the piece's measured cost.

    Args:
      neighbours, starts, goals, semantics: as :class:`~jaxmrta.paths.avoidance.PathContext`.
      own: a :class:`~jaxmrta.decentral.planning.OwnPlanning` of the instance (the
        unmodified roadmap's fields and trajectories, and the charges), or ``None``: every
        path by breadth-first search, nobody billed.
    """

    def __init__(self, neighbours, starts, goals, semantics: str = "vanish", own=None):
        super().__init__(neighbours, starts, goals, None, semantics)
        self._own = own
        self.charges = None if own is None else own.charges
        self.actor: int | None = None
        self.t = 0
        self._states: OrderedDict = OrderedDict()  # the base class's LRU, cleared each step
        self._collisions: dict = {}

    def new_step(self, t: int = 0) -> None:
        """Clear the memo at the start of step ``t`` (:attr:`t`)."""
        self.t = t
        self._states.clear()
        self._collisions.clear()

    def distances(self, goal: int, removed: frozenset):
        """:meth:`PathContext.distances <jaxmrta.paths.avoidance.PathContext.distances>`, the unmodified
        roadmap's fields read from ``own``; the field ``field_key(goal, removed)`` is billed to
        :attr:`actor` (a search timed here when nobody has computed it yet, as done by the actor).
        """
        key = field_key(goal, removed)
        if not removed and self._own is not None:
            d = self._own.goal_distances(goal)
        elif self.charges is None or self.charges.known(key):
            d = super().distances(goal, removed)
        else:
            t0 = time.perf_counter()
            d = super().distances(goal, removed)
            self.charges.record(key, time.perf_counter() - t0, by=self.actor)
        if self.charges is not None:
            self.charges.bill(self.actor, key)
        return d

    def _from_own(self, robot: int, removed: frozenset, vertex: int | None) -> bool:
        return (self._own is not None and not removed
                and (vertex is None or int(vertex) == self.starts[robot]))

    def state(self, robot: int, goal: int, removed: frozenset = frozenset(),
              vertex: int | None = None) -> RobotState:
        """:meth:`PathContext.state <jaxmrta.paths.avoidance.PathContext.state>`, memoised within
        the step: a robot at its instance start on the unmodified roadmap takes its trajectory
        from ``own`` (billed to :attr:`actor`); a memoised state on a modified graph bills the
        actor for the field behind its path."""
        key = (robot, goal, removed, vertex)
        s = self._states.get(key)
        if self._from_own(robot, removed, vertex):
            path = self._own.bill_path(self.actor, robot, goal)
            if s is None:
                s = RobotState(robot, self.starts[robot], goal, frozenset(), path)
        elif s is None:
            s = super().state(robot, goal, removed, vertex)
        else:
            self.distances(goal, removed)  # the field behind a memoised path: billed
        self._states[key] = s
        return s

    def first_collision(self, a: RobotState, b: RobotState):
        """:meth:`PathContext.first_collision <jaxmrta.paths.avoidance.PathContext.first_collision>`,
        memoised within the step by the pair of paths."""
        key = (a.path, b.path)
        if key not in self._collisions:
            self._collisions[key] = super().first_collision(a, b)
        return self._collisions[key]


def allowed_options(movable_i: bool, movable_k: bool) -> tuple[Option, ...]:
    """Table 4.1 less the options that would change a robot that may not change."""
    return tuple(
        o for o in TABLE_4_1
        if not (o.swap and not (movable_i and movable_k))
        and not (o.modify == PairRobot.I and not movable_i)
        and not (o.modify == PairRobot.K and not movable_k)
    )


def monitor_key(s: RobotState) -> tuple[int, int]:
    """What the exchange monitor remembers of a state: ``(f_i, |gamma_i|)``."""
    return (s.goal, len(s.removed))


class PairOutcome(NamedTuple):
    """Result of :func:`modify_pair`.

    Attributes:
      i, k: the pair's new :class:`~jaxmrta.paths.avoidance.RobotState`.
      held_i, held_k: the monitor's ``(goal, |gamma|)`` states of each, updated.
      applied: the :class:`~jaxmrta.paths.avoidance.Option` ``p*`` of every iteration of
        Algorithm 7's loop, in order.
      outcome: ``OK``, or ``NO_COLLISION_FREE_PLAN`` with why no option could be applied
        (:class:`~jaxmrta.status.Outcome`).
      waits_i, waits_k: wait options (7, 8) applied to each.
    """

    i: RobotState
    k: RobotState
    held_i: frozenset
    held_k: frozenset
    applied: tuple[Option, ...]
    outcome: Outcome = Outcome()
    waits_i: int = 0
    waits_k: int = 0

    @property
    def ok(self) -> bool:
        """Whether Algorithm 7 ended with the pair resolved (:attr:`outcome` is ``OK``)."""
        return self.outcome.ok

    @property
    def numbers(self) -> tuple[int, ...]:
        """The option numbers of :attr:`applied`."""
        return tuple(o.number for o in self.applied)

    @property
    def changed(self) -> bool:
        """``p* != 1`` (Algorithm 5, line 7): the last option applied changed a goal or graph."""
        return bool(self.applied) and self.applied[-1].number != 1


def postpones(ctx: PathContext, c, col) -> bool:
    """Whether a wait candidate only postpones the conflict: the pair then first collides one
    step after ``p_col``."""
    nxt = ctx.first_collision(c.state_i, c.state_k)
    return nxt is not None and nxt.time <= col.time + 1


def improving_exchange(ctx: PathContext, si: RobotState, sk: RobotState,
                       held: tuple[frozenset, frozenset], *, allow_equal: bool = False
                       ) -> tuple[RobotState, RobotState] | None:
    """The exchange of ``resolution="swap"`` (beyond the thesis): robots ``i`` and ``k``
    exchange goals when that strictly lowers ``d(x_i, g_(f_i)) + d(x_k, g_(f_k))`` on the
    unmodified roadmap (a 2-opt step of the assignment, decided by robot ``i`` from the state
    it received), each replanned canonically on the roadmap (its removed edges served its old
    goal).  Returns the exchanged states, or ``None`` when the exchange is not shorter, leaves
    a robot without a path, or would return a robot to a state held earlier in this step
    (the exchange monitor, so a step still ends: every exchange lowers the summed distance or
    moves a robot to a state it has not held).

    With ``allow_equal`` (``resolution="local"``, for a pair whose plans collide) an exchange
    that keeps the summed distance is taken too when one robot is parked on its goal on the
    other's path: TSWAP's target swap (Okumura and Défago, Artificial Intelligence 2023),
    where the moving robot takes that goal and sends the parked robot on to its own; the
    monitor still bounds the exchanges of a step.
    """
    if si.path is None or sk.path is None:
        return None
    d = _roadmap_distance(ctx)
    after, before = d(si, sk.goal) + d(sk, si.goal), d(si, si.goal) + d(sk, sk.goal)
    if after > before or (after == before and not (allow_equal and _in_the_way(si, sk))):
        return None
    if (sk.goal, 0) in held[0] or (si.goal, 0) in held[1]:
        return None
    return _exchanged(ctx, si, sk)


def balancing_exchange(ctx: PathContext, si: RobotState, sk: RobotState
                       ) -> tuple[RobotState, RobotState] | None:
    """The exchange of ``balance_exchanges`` (beyond the thesis; before the first move):
    robots ``i`` and ``k`` exchange goals when that lowers ``d(x_i, g_(f_i)) + d(x_k,
    g_(f_k))`` on the unmodified roadmap, or keeps it and lowers the sum of the squared
    distances (the longer move shortened).  Each lowers ``(sum d, sum d^2)`` over all robots,
    so a sequence of them ends.  Returns the exchanged states (canonical paths on the
    roadmap), or ``None``."""
    if si.path is None or sk.path is None:
        return None
    d = _roadmap_distance(ctx)
    before, after = (d(si, si.goal), d(sk, sk.goal)), (d(si, sk.goal), d(sk, si.goal))
    if sum(after) > sum(before) or (sum(after) == sum(before)
                                    and after[0] ** 2 + after[1] ** 2
                                    >= before[0] ** 2 + before[1] ** 2):
        return None
    return _exchanged(ctx, si, sk)


def _roadmap_distance(ctx: PathContext):
    """``d(state, goal)``: the robot's hop distance from its vertex to ``goal`` on the
    unmodified roadmap (what both goal exchanges compare)."""
    def d(s: RobotState, goal: int) -> int:
        return int(ctx.distances(goal, frozenset())[s.vertex])

    return d


def _exchanged(ctx: PathContext, si: RobotState, sk: RobotState
               ) -> tuple[RobotState, RobotState] | None:
    """Robots ``i`` and ``k`` with their goals exchanged, each replanned canonically on the
    unmodified roadmap from its vertex; ``None`` when either has no path."""
    a = ctx.state(si.robot, sk.goal, frozenset(), si.vertex)
    b = ctx.state(sk.robot, si.goal, frozenset(), sk.vertex)
    if a.path is None or b.path is None:
        return None
    return a, b


def _in_the_way(si: RobotState, sk: RobotState) -> bool:
    """Whether one robot of the pair is parked on its goal on the other's path (TSWAP's
    target-swap case)."""
    return ((len(sk.path) == 1 and sk.vertex in si.path)
            or (len(si.path) == 1 and si.vertex in sk.path))


def pair_waits(ctx: PathContext, si: RobotState, sk: RobotState, *,
               movable: tuple[bool, bool], held: tuple[frozenset, frozenset],
               waits: tuple[int, int]) -> PairOutcome | None:
    """The waits of ``resolution="swap"`` when Algorithm 7 gives up (beyond the thesis): one
    robot of the pair waits ``w`` steps on the vertex it holds just before the pair's first
    collision, the smallest ``w`` (within its wait budget) after which the pair's plans do not
    collide at all; of the two robots the one whose waits give the lower ``J`` (summed arrival
    times; ties to robot ``i``).  Decided by robot ``i`` from the states it holds; ``None``
    when neither robot can.
    """
    col = ctx.first_collision(si, sk)
    if col is None or si.path is None or sk.path is None:
        return None
    best = None
    for who, (s, other) in enumerate(((si, sk), (sk, si))):
        t = col.time
        if not movable[who] or t < 1 or t > len(s.path) - 1:
            continue
        for w in range(1, min(waits[who], len(s.path) + len(other.path)) + 1):
            p = (*s.path[:t], *[s.path[t - 1]] * w, *s.path[t:])
            new = RobotState(s.robot, s.vertex, s.goal, s.removed, p)
            a, b = (new, sk) if who == 0 else (si, new)
            if ctx.first_collision(a, b) is None:
                if best is None or a.length + b.length < best[0]:
                    best = (a.length + b.length, who, w, a, b)
                break
    if best is None:
        return None
    _, who, w, a, b = best
    return PairOutcome(a, b, held[0] | {monitor_key(a)}, held[1] | {monitor_key(b)},
                       (WAIT_OPTIONS[who],) * w, Outcome(), w if who == 0 else 0, w if who == 1 else 0)


def deferrable(si: RobotState, sk: RobotState, ctx: PathContext) -> bool:
    """Whether a pair that Algorithm 7 could not resolve may wait for the next step: its plans
    (unchanged by the failed run) first collide two or more steps ahead, so not during the
    coming move."""
    if si.path is None or sk.path is None:
        return False
    col = ctx.first_collision(si, sk)
    return col is not None and col.time >= 2


def modify_pair(ctx: PathContext, si: RobotState, sk: RobotState, *,
                movable: tuple[bool, bool] = (True, True),
                held: tuple[frozenset, frozenset] = (frozenset(), frozenset()),
                waits: tuple[int, int] = (0, 0)) -> PairOutcome:
    """Algorithm 7: local graph modification of robot ``i`` with robot ``k``.

    Each iteration: if ``xi_i`` and ``xi_k`` do not collide, keep them (option 1) or exchange
    goals when that is strictly shorter and the exchanged trajectories do not collide at all
    (option 2); if they collide at ``p_col``, the options of Algorithm 4 (3 and 4; 5 and 6 when
    the exchanged trajectories still collide at ``p_col``, else 2).  ``p* = min argmin_p J(p)``
    is applied and the loop repeats until the pair does not collide.

    Where the listing is ambiguous: ``J`` is reset at every iteration (the listing initialises
    it once, outside the loop, so stale values could win); line 5 tests the *exchanged*
    trajectories (the listing repeats line 3's test); the allowed options, the exchange
    monitor and the waits follow the module docstring.

    Args:
      ctx: a :class:`~jaxmrta.paths.avoidance.PathContext`.
      si, sk: the pair's states (``start`` is the robot's current vertex).
      movable: whether robot ``i``, ``k`` may change goal or graph.
      held: the monitor's sets of each; their current states are added.
      waits: how many more waits robot ``i``, ``k`` may take (``(0, 0)``: Table 4.1 only).

    Returns:
      :class:`PairOutcome`; on failure the states are those of the failing iteration.
    """
    options = allowed_options(*movable)
    held_i, held_k = set(held[0]) | {monitor_key(si)}, set(held[1]) | {monitor_key(sk)}
    budget = list(waits)
    applied: list[Option] = []
    outcome = Outcome()
    while True:
        if si.path is None or sk.path is None:
            outcome = Outcome(Status.NO_COLLISION_FREE_PLAN,
                              "a robot has no path to its goal (Assumption 1 fails)")
            break
        col = ctx.first_collision(si, sk)
        candidates = score_options(ctx, si, sk, col, options)
        if col is not None and any(budget):
            candidates += [c for c in score_options(ctx, si, sk, col, WAIT_OPTIONS)
                           if movable[c.option.modify] and budget[c.option.modify] > 0
                           and not postpones(ctx, c, col)]
        allowed = [c for c in candidates
                   if not (c.exchanges_goals and (monitor_key(c.state_i) in held_i
                                                  or monitor_key(c.state_k) in held_k))]
        best = best_candidate(allowed)
        if best is None:
            why = ("the only options left are goal exchanges back to states held earlier in "
                   "this step (goal-exchange monitor)" if candidates else
                   "every option leaves a robot without a path to its goal (Assumption 1 "
                   "fails) or keeps the collision")
            outcome = Outcome(Status.NO_COLLISION_FREE_PLAN, f"they collide at {describe(col)} "
                              f"and no option of Algorithm 7 resolves it: {why}")
            break
        applied.append(best.option)
        if best.option.number == 1:
            break
        if best.option.wait:
            budget[best.option.modify] -= 1
        si, sk = best.state_i, best.state_k
        held_i.add(monitor_key(si))
        held_k.add(monitor_key(sk))
        if ctx.first_collision(si, sk) is None:
            break
    return PairOutcome(si, sk, frozenset(held_i), frozenset(held_k), tuple(applied), outcome,
                       waits[0] - budget[0], waits[1] - budget[1])


def hold_pair(ctx: PathContext, si: RobotState, sk: RobotState, *,
              movable: tuple[bool, bool], held: tuple[frozenset, frozenset],
              waits: tuple[int, int]) -> PairOutcome | None:
    """The last resort of ``resolution="local"`` (beyond the thesis) for a pair that collides
    in the coming move: one robot, else both, stays one step on its current vertex (a wait
    before ``xi^1``), so that the pair's first collision is two or more steps ahead and the
    pair may be deferred (:func:`deferrable`) to the next step, when the exchange monitor
    starts afresh.  Of one robot's holds the one with the lower ``J`` (ties to robot ``i``).
    Both robots stand on distinct vertices, so holding both always makes the pair
    deferrable; ``None`` only when a robot lacks a path, a movable robot or the wait budget.
    Each hold spends one wait, so a step still ends.
    """
    if si.path is None or sk.path is None:
        return None

    def hold(s: RobotState) -> RobotState:
        return RobotState(s.robot, s.vertex, s.goal, s.removed, (s.path[0], *s.path))

    free = [movable[w] and waits[w] > 0 for w in (0, 1)]
    tries = [((0,), (hold(si), sk)), ((1,), (si, hold(sk))), ((0, 1), (hold(si), hold(sk)))]
    best = None
    for who, (a, b) in tries:
        if not all(free[w] for w in who):
            continue
        col = ctx.first_collision(a, b)
        if col is not None and col.time < 2:
            continue
        score = (len(who), a.length + b.length)
        if best is None or score < best[0]:
            best = (score, who, a, b)
    if best is None:
        return None
    _, who, a, b = best
    return PairOutcome(a, b, held[0] | {monitor_key(a)}, held[1] | {monitor_key(b)},
                       tuple(WAIT_OPTIONS[w] for w in who), Outcome(), int(0 in who), int(1 in who))
