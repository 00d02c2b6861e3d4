"""Decentralized execution with local graph modification (Section 5.3, Algorithms 5, 6, 7).

A time-stepped, synchronous simulation.  At each step ``t``:

1. every present robot senses its neighbourhood ``N_i(t)`` (:mod:`.comm`) and sets its update
   list ``U_i = N_i(t) \\ N_i(t-1)`` (all of ``N_i(0)`` at ``t = 0``; Algorithm 5, line 1);
2. sub-rounds until every update list is empty: in each, every robot with a non-empty ``U_i``,
   in index order, takes the lowest index ``k`` from it, requests ``k``'s state, runs
   Algorithm 7 on the pair (:func:`modify_pair`), and sends ``f_k, gamma_k`` back.  When the
   pair's goals or graphs changed (``p* != 1``) robot ``i`` refills ``U_i = N_i(t) \\ k``
   (Algorithm 5, line 7); robot ``k`` applies what it received and, if it changed, refills
   ``U_k = N_k(t) \\ i``, else drops ``i`` from ``U_k`` (Algorithm 6);
3. every robot that has not arrived moves one edge along its canonical path ``xi_i(gamma_i)``
   (a robot to which an exchange gave the goal it stands on does not move: it arrives now);
   a robot that reaches its goal has arrived: under ``"vanish"`` it leaves the roadmap and
   every neighbourhood, under ``"stay"`` it parks there as a fixed obstacle whose goal and
   graph no longer change (without waiting it could not leave and come back).  A robot that
   starts on its assigned goal has arrived at ``t = 0``.

At the end of step 2 every pair of neighbours has collision-free plans (each pair was checked
after the last change of either robot), and canonical paths on an unchanged graph keep their
suffixes, so with ``R_com`` of at least two hops' distance no collision happens during the
move (Proposition 3).  Algorithm 7 itself is :func:`modify_pair`, on the option evaluation of
the centralized Algorithm 4 (:func:`jaxmrta.paths.modify.evaluate_options`).

The monitor of goal exchanges: during one step a robot never takes, through an exchange
(options 2, 5, 6), a goal it already held during this step on the same modified graph (its
graph only grows, so ``(goal, |gamma_i|)`` names that state).  Every change then moves a robot
to a state it has not held this step, so a step always ends.  A step that returns the whole
system to a state it was in at an earlier step (positions and plans, goals, graphs, and the
neighbourhoods of this step and the one before, which fix the update lists) is a livelock:
the simulation stops and says so (with ``allow_wait`` the complete fallback takes over
instead: end of this docstring), as it does when Algorithm 7 finds no option (Assumption 1
fails on the modified graphs), and after ``max_steps``.

Messages: one ``state_request``, one ``state_reply`` and one ``graph_send`` per run of
Algorithm 7 (sensing the neighbourhood is free).  Processing time: every piece of work is
timed with ``time.perf_counter`` and charged to the robot that does it (sensing and moving to
each robot, Algorithm 7 to the robot that runs it, Algorithm 6 to the robot that receives);
the execution time is the sum over steps and robots (Section 6.2).

Waiting (issue 6, ``allow_wait=True``).  A robot's plan is then a trajectory that may repeat
a vertex: its canonical path with waits inserted.  Algorithm 7 offers, beside Table 4.1, the
wait options of the centralized method (:data:`jaxmrta.paths.modify.WAIT_OPTIONS`): 7, robot ``i``
waits one step before ``p_col``; 8, robot ``k`` does (:func:`jaxmrta.paths.modify.apply_option`:
a candidate when the pair no longer collides at ``p_col``, ``J`` the sum of arrival times,
ties to the lower option number), except a wait that only postpones the conflict, after
which the pair first collides one step after ``p_col`` (:func:`_postpones`: a robot waiting
in front of one coming head-on, or of one parked in its way; it would be taken again at
every iteration until the wait budget ran out: up to 474 waits in one run on the obstacle
maps of ``experiments/DECENTRAL_WAITS.md`` before this rule, at most 24 with it, with the
same runs solved and sums of costs within 1%).  An edge removal or an exchange replans a robot canonically,
dropping its waits; a removal candidate whose "edge before p_col" is a wait (a loop) is not
offered.  At a move a waiting robot keeps its vertex, and its plan's suffix is again its plan,
so Proposition 3's argument is unchanged.  Under ``"stay"`` a parked robot may change again
(:func:`_movable`): an exchange or a removal can send it off its goal; its realized trajectory
records the steps it stood there as waits.  Termination: each robot may take at most
:func:`wait_budget` waits per step (the budget passed to :func:`modify_pair`), so a step still
ends (removals are finite, exchanges are held to new states by the monitor, waits to the
budget); the livelock test compares plans (waits included), and ``max_steps`` bounds the
run.  A pair that Algorithm 7 cannot resolve ends graph modification (the complete fallback
below takes over) only if its plans collide within the coming move; if they first collide two
or more steps ahead the pair is *deferred* (:func:`_deferrable`): both keep their plans, and
the robot that ran Algorithm 7 puts the other back in its update list at the next step (if
still a neighbour), when other changes (and a fresh exchange monitor) may resolve it.  The
coming move stays collision-free: every neighbour pair was, after its last change, either
resolved or deferred with no collision before time 2.  Messages: a ``state_reply`` carries the
sender's wait schedule with its state, and a ``wait_send`` is counted when robot ``i`` tells
``k`` a wait schedule that ``k`` cannot derive from the graph it receives (option 8).

The complete fallback (issue 6, ``allow_wait=True``, both semantics; :func:`_fallback`).
Where the run would stop with ``"no_collision_free_plan"`` (Algorithm 7 resolves a pair
neither now nor by deferral, a livelock, or ``max_steps``) it switches, at that step ``t``,
to TSWAP (:func:`jaxmrta.paths.complete.tswap`; Okumura and Défago, "Solving simultaneously target
assignment and path planning efficiently with time-independent execution", Artificial
Intelligence 2023, 103946) for the rest of the run: from the positions ``x_i(t)`` and the
current goals ``f_i`` (a permutation: exchanges only permute them) of the robots on the
roadmap (under ``"vanish"`` those that have not arrived; under ``"stay"`` all, parked ones
included), with the unmodified roadmap's distances.  Each robot's TSWAP trajectory is appended
to its realized one (a robot parked since an earlier step first records the steps it stood
there), and the final goals are TSWAP's.  Why the result is collision-free, and the run
complete under ``"stay"`` on a connected roadmap: the prefix up to ``t`` was executed
collision-free (Proposition 3; :func:`solve_decentralized` re-checks it), so the positions
at ``t`` are distinct; the junction is at those positions; TSWAP from any state with distinct
positions and a permutation of targets on a connected graph moves robots only into empty
vertices, one at a time (no vertex or edge conflict under ``"stay"``, hence none under
``"vanish"``, where a robot that left only frees a vertex), and reaches all targets in
finitely many steps (Okumura and Défago's completeness theorem; :mod:`jaxmrta.paths.complete`
gives the argument).  TSWAP's own step bound remains: should it pass (never observed), or
should the fallback not apply (two robots on one vertex, possible only below the ``R_com``
guarantee, or a goal unreachable on a disconnected roadmap), the run ends
``"no_collision_free_plan"`` with both reasons.  Without ``allow_wait`` nothing changes.

TSWAP's rules are local (a robot exchanges targets with the robot on the adjacent vertex it
wants, and deadlock detection follows a chain of adjacent robots), so the method stays
decentralized; its messages are counted as their own kinds (:data:`.comm.MESSAGE_KINDS`):
``fallback``, the switch announced to every other robot on the roadmap (``n - 1`` sends; on
a disconnected communication network an idealisation); ``tswap_swap``, 2 per target exchange
(request and reply) and 1 per member of a deadlock rotation; ``tswap_chain``, one per hop of
deadlock detection; ``tswap_move``, one per move to each robot then on a vertex adjacent to
the vertex moved to.  Occupancy of adjacent vertices is sensed for free, as neighbourhoods
are.  TSWAP's processing time is charged evenly to the robots that run it.

Choices where the issue is silent: the fallback also takes over after ``max_steps`` and a
livelock (the run then exceeds ``max_steps``: it bounds graph modification, not the
fallback); it restarts from the current goals, not the initial assignment (they are what
the robots hold); graph modification does not resume after the switch.  A local layer
before it, a space-time replan (:func:`jaxmrta.paths.spacetime.plan_path`) of the failing pair
against its neighbours' plans, was built and measured on the 80 obstacle maps of
``tests/test_decentral_wait.py``: it avoided 3 of the 13 fallbacks of dec-random+gm at
``R_com = 2``, none at 12, and left the sum of costs unchanged (mean ratio to the bound
1.825 against 1.824), so it was left out (``experiments/DECENTRAL_WAITS.md``).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from ..errors import SolverError
from ..paths.graphs import collisions as _collisions
from ..paths.modify import (
    TABLE_4_1,
    WAIT_OPTIONS,
    Option,
    PathContext,
    RobotState,
    best_candidate,
    describe,
    evaluate_options,
)
from ..types import SEMANTICS, UNREACHABLE, Evaluation
from ..paths.complete import goal_distances, neighbour_lists, tswap
from .cbaa import mcta_bids, mdta_bids, random_assignment, run_cbaa
from .comm import RADIUS_SLACK, MessageCounter, check_rcom, neighbourhoods

#: Initial assignments of the decentralized methods (Figure 5.1).
INITIALS: tuple[str, ...] = ("mdta", "mcta", "random")

#: Options of Table 4.1 that exchange goals, and those that remove an edge.
EXCHANGES = frozenset({2, 5, 6})
REMOVALS = frozenset({3, 4, 5, 6})


@dataclasses.dataclass(frozen=True)
class DecentralOptions:
    """Options of the decentralized methods.

    Attributes:
      rcom: communication radius ``R_com`` (Euclidean, in coordinate units).
      semantics: ``"vanish"`` or ``"stay"``.
      allow_wait: a robot may stay on its vertex for a step, and where graph modification
        gives up the complete fallback (TSWAP) finishes the run (issue 6; module docstring).
      unsafe_rcom: run with ``rcom`` below :func:`.comm.required_rcom` (no guarantee;
        realized collisions are then reported in the plan).
      w1, w2: weights of the decentralized MCTA bid (5.6); ``w2=None`` picks
        :func:`.cbaa.default_w2`.
      max_steps: a cap on the time steps of graph modification; ``None`` is ``10 V``.
        Without ``allow_wait`` the run stops there; with it the fallback takes over.
    """

    rcom: float
    semantics: str = "vanish"
    allow_wait: bool = False
    unsafe_rcom: bool = False
    w1: float = 1.0
    w2: float | None = None
    max_steps: int | None = None

    @classmethod
    def from_any(cls, options) -> DecentralOptions:
        """From a :class:`DecentralOptions`, a mapping, or any object with these attributes.

        Unknown keys are ignored (the registry's options carry other methods' settings too).
        """
        if isinstance(options, cls):
            return options
        names = [f.name for f in dataclasses.fields(cls)]
        if isinstance(options, Mapping):
            values = {n: options[n] for n in names if options.get(n) is not None}
        else:
            values = {n: getattr(options, n) for n in names
                      if getattr(options, n, None) is not None}
        if "rcom" not in values:
            raise SolverError("decentralized methods need a communication radius: rcom")
        return cls(**values)


class StepContext(PathContext):
    """A :class:`~jaxmrta.paths.modify.PathContext` that memoises paths and collision checks.

    Within one step the robots' vertices are fixed and Algorithm 7 re-derives the same
    paths many times (every option replans both robots); :meth:`new_step` clears the memo.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._states: dict = {}
        self._collisions: dict = {}

    def new_step(self) -> None:
        self._states.clear()
        self._collisions.clear()

    def state(self, robot: int, goal: int, removed: frozenset = frozenset(),
              vertex: int | None = None) -> RobotState:
        key = (robot, goal, removed, vertex)
        s = self._states.get(key)
        if s is None:
            s = self._states[key] = super().state(robot, goal, removed, vertex)
        return s

    def first_collision(self, a: RobotState, b: RobotState):
        key = (a.path, b.path)
        if key not in self._collisions:
            self._collisions[key] = super().first_collision(a, b)
        return self._collisions[key]


def _allowed_options(movable_i: bool, movable_k: bool) -> tuple[Option, ...]:
    """Table 4.1 less the options that would change a robot that may not change."""
    return tuple(
        o for o in TABLE_4_1
        if not (o.swap and not (movable_i and movable_k))
        and not (o.modify == 0 and not movable_i)
        and not (o.modify == 1 and not movable_k)
    )


def _key(s: RobotState) -> tuple[int, int]:
    """What the exchange monitor remembers of a state: ``(f_i, |gamma_i|)``."""
    return (s.goal, len(s.removed))


def _loop_free(c) -> bool:
    """Whether a candidate removes no loop (the "edge" of a wait: it changes no graph)."""
    return not any(u == v for u, v in c.state_i.removed | c.state_k.removed)


class PairOutcome(NamedTuple):
    """Result of :func:`modify_pair`.

    Attributes:
      i, k: the pair's new :class:`~jaxmrta.paths.modify.RobotState`.
      held_i, held_k: the monitor's ``(goal, |gamma|)`` states of each, updated.
      applied: ``p*`` of every iteration of Algorithm 7's loop, in order.
      reason: why no option could be applied ("" on success).
      waits_i, waits_k: wait options (7, 8) applied to each.
    """

    i: RobotState
    k: RobotState
    held_i: frozenset
    held_k: frozenset
    applied: tuple[int, ...]
    reason: str = ""
    waits_i: int = 0
    waits_k: int = 0

    @property
    def ok(self) -> bool:
        return not self.reason


def _postpones(ctx: PathContext, c, col) -> bool:
    """Whether a wait candidate only postpones the conflict: the pair then first collides one
    step after ``p_col`` (a robot waiting in front of one coming head-on, or of one parked in
    its way, meets it there a step later, and would wait again until its budget is spent)."""
    nxt = ctx.first_collision(c.state_i, c.state_k)
    return nxt is not None and nxt.time <= col.time + 1


def modify_pair(ctx: PathContext, si: RobotState, sk: RobotState, *,
                movable: tuple[bool, bool] = (True, True),
                held: tuple[frozenset, frozenset] = (frozenset(), frozenset()),
                waits: tuple[int, int] = (0, 0)) -> PairOutcome:
    """Algorithm 7: local graph modification of robot ``i`` with robot ``k``.

    Each iteration: if ``xi_i`` and ``xi_k`` do not collide, keep them (option 1) or exchange
    goals when that is strictly shorter and the exchanged trajectories do not collide at all
    (option 2); if they collide at ``p_col``, the options of Algorithm 4 (3 and 4; 5 and 6 when
    the exchanged trajectories still collide at ``p_col``, else 2).  The options are evaluated
    by :func:`jaxmrta.paths.modify.evaluate_options`, the centralized Algorithm 4's core, so both
    algorithms share one reading of Table 4.1 and of "the edge before or on ``p_col``".
    ``p* = min argmin_p J(p)`` is applied and the loop repeats until the pair does not collide.

    Where the listing is ambiguous: ``J`` is reset at every iteration (the listing initialises
    it once, outside the loop, so stale values could win); line 5 tests the *exchanged*
    trajectories (the listing repeats line 3's test); options that would change a robot that
    is not ``movable`` (a parked robot) are not offered; and the exchange monitor drops an
    exchange that would give a robot a ``(goal, |gamma|)`` in its ``held`` set (the states it
    held before during this step).

    With a wait budget (``waits``, issue 6) the loop also offers options 7 and 8 (robot ``i``
    or ``k`` waits before ``p_col``; :data:`jaxmrta.paths.modify.WAIT_OPTIONS`) to a movable
    robot with budget left, each use spending one; removals of a loop (the "edge" of a wait)
    are not offered.

    Args:
      ctx: a :class:`~jaxmrta.paths.modify.PathContext`.
      si, sk: the pair's states (``start`` is the robot's current vertex).
      movable: whether robot ``i``, ``k`` may change goal or graph.
      held: the monitor's sets of each; their current states are added.
      waits: how many more waits robot ``i``, ``k`` may take (``(0, 0)``: Table 4.1 only).

    Returns:
      :class:`PairOutcome`; on failure the states are those of the failing iteration.
    """
    options = _allowed_options(*movable)
    held_i, held_k = set(held[0]) | {_key(si)}, set(held[1]) | {_key(sk)}
    budget = list(waits)
    applied: list[int] = []
    reason = ""
    while True:
        if si.path is None or sk.path is None:
            reason = "a robot has no path to its goal (Assumption 1 fails)"
            break
        col = ctx.first_collision(si, sk)
        candidates = [c for c in evaluate_options(ctx, si, sk, col, options) if _loop_free(c)]
        if col is not None and any(budget):
            candidates += [c for c in evaluate_options(ctx, si, sk, col, WAIT_OPTIONS)
                           if movable[c.option.modify] and budget[c.option.modify] > 0
                           and not _postpones(ctx, c, col)]
        allowed = [c for c in candidates
                   if not (c.exchanges_goals
                           and (_key(c.state_i) in held_i or _key(c.state_k) in held_k))]
        best = best_candidate(allowed)
        if best is None:
            why = ("the only options left are goal exchanges back to states held earlier in "
                   "this step (goal-exchange monitor)" if candidates else
                   "every option leaves a robot without a path to its goal (Assumption 1 "
                   "fails) or keeps the collision")
            reason = f"they collide at {describe(col)} and no option of Algorithm 7 resolves it: {why}"
            break
        p = best.option.number
        applied.append(p)
        if p == 1:
            break
        if best.option in WAIT_OPTIONS:
            budget[best.option.modify] -= 1
        si, sk = best.state_i, best.state_k
        held_i.add(_key(si))
        held_k.add(_key(sk))
        if ctx.first_collision(si, sk) is None:
            break
    return PairOutcome(si, sk, frozenset(held_i), frozenset(held_k), tuple(applied), reason,
                       waits[0] - budget[0], waits[1] - budget[1])


@dataclasses.dataclass(eq=False)
class Robot:
    """The state that robot ``i`` holds during execution.

    Attributes:
      state: its :class:`~jaxmrta.paths.modify.RobotState`: current vertex ``x_i(t)`` (``start``),
        goal ``f_i``, modified graph ``gamma_i`` (cumulative removed edges) and the canonical
        path ``xi_i(gamma_i)`` from ``x_i(t)``.
      trajectory: realized vertices ``x_i(0), ..., x_i(t)``.
      arrived: reached its goal (vanished or parked).
      nbrs: ``N_i(t)``; prev_nbrs: ``N_i(t-1)``.
      update: ``U_i``, the update list.
      held: ``(goal, |gamma_i|)`` held during this step (the exchange monitor).
      waits_left: waits it may still take during this step (``allow_wait``).
      deferred: neighbours with which Algorithm 7 failed this step on a collision two or more
        steps ahead (``allow_wait``): checked again at the next step.
      busy: processing time so far, seconds.
    """

    state: RobotState
    trajectory: list
    arrived: bool = False
    nbrs: frozenset = frozenset()
    prev_nbrs: frozenset = frozenset()
    update: set = dataclasses.field(default_factory=set)
    held: frozenset = frozenset()
    waits_left: int = 0
    deferred: set = dataclasses.field(default_factory=set)
    busy: float = 0.0

    @property
    def index(self) -> int:
        return self.state.robot

    @property
    def x(self) -> int:
        return self.state.vertex

    def at_goal(self) -> bool:
        return len(self.state.path) == 1

    def step(self, t: int) -> None:
        """Go from ``x_i(t)`` to ``xi_i^1``: one edge along the plan, or a wait (the same vertex).

        The plan from the next vertex is the current plan's suffix (on the same graph the
        canonical path's suffix is canonical; waits stay where they were), so nothing is
        recomputed.  A robot parked since an earlier step first records the steps it stood
        there (under ``"stay"`` with waits an exchange or a removal may send it on again).
        """
        self.trajectory.extend([self.x] * (t + 1 - len(self.trajectory)))
        s = self.state
        self.state = dataclasses.replace(s, vertex=s.path[1], path=s.path[1:])
        self.trajectory.append(self.x)


class Execution(NamedTuple):
    """The realized run of :func:`simulate`.

    Attributes:
      assignment: ``int[N]`` final goal of each robot (a permutation).
      paths: realized trajectories (with the fallback's appended when it ran); on failure
        each completed by its remaining plan.
      steps: time steps simulated (the last arrival when the fallback ran).
      status: ``"ok"`` or ``"no_collision_free_plan"``.
      reason: why not ``"ok"``.
      counters: goal_exchanges, edge_removals, gm_iterations, alg7_calls, waits (the wait
        options applied; a later exchange or removal may drop a wait again), deferrals;
        fallback_step (the step at which the complete fallback took over, ``-1`` if it did
        not run), tswap_steps, tswap_swaps, tswap_rotations, tswap_moves (its run).
      busy: ``float[N]`` per-robot processing time of the execution phase, seconds.
      stuck: why graph modification gave up when the fallback ran (``reason`` is then empty
        if the fallback succeeded); ``""`` otherwise.
    """

    assignment: np.ndarray
    paths: list
    steps: int
    status: str
    reason: str
    counters: dict
    busy: np.ndarray
    stuck: str = ""


def _movable(robot: Robot, opts: DecentralOptions) -> bool:
    """Whether a robot's goal, graph and waits may still change: not once it has arrived,
    unless it is parked (``"stay"``) and may wait (it can then leave and come back)."""
    return not robot.arrived or (opts.allow_wait and opts.semantics == "stay")


def wait_budget(roadmap, opts: DecentralOptions) -> int:
    """Waits a robot may take per step: ``V`` with ``allow_wait``, else 0.

    Any finite bound ends every step (module docstring); ``V`` is generous (a robot that lets
    others through a corridor waits about as many steps as the corridor is long), and a robot
    that spends it only loses the wait options for the rest of the step."""
    return roadmap.n_vertices if opts.allow_wait else 0


def _present(robot: Robot, opts: DecentralOptions) -> bool:
    """Whether a robot is on the roadmap (in neighbourhoods): a parked one is, under "stay"."""
    return not robot.arrived or opts.semantics == "stay"


def simulate(instance, assignment, opts: DecentralOptions, evaluation: Evaluation | None = None,
             counter: MessageCounter | None = None) -> Execution:
    """Run the decentralized execution phase (Algorithms 5, 6, 7) from an initial assignment.

    Args:
      instance: the :class:`jaxmrta.Instance`.
      assignment: ``int[N]`` initial goal index of each robot (a permutation).
      opts: :class:`DecentralOptions` (``rcom`` is taken as given; see
        :func:`solve_decentralized` for its validation).
      evaluation: host evaluation, whose paths serve the unmodified graphs at ``t = 0``.
      counter: message counter (``state_request``, ``state_reply``, ``graph_send``,
        ``wait_send``; with the fallback ``fallback`` and ``tswap_*``).

    Returns:
      :class:`Execution`.
    """
    counter = MessageCounter() if counter is None else counter
    roadmap = instance.roadmap
    coords = np.asarray(roadmap.coords, dtype=np.float64)
    ctx = StepContext(roadmap.neighbours, instance.starts, instance.goals, evaluation,
                      opts.semantics)
    robots = [Robot(state=ctx.state(i, int(assignment[i])), trajectory=[int(s)])
              for i, s in enumerate(instance.starts)]
    max_steps = opts.max_steps if opts.max_steps is not None else 10 * roadmap.n_vertices
    counters = dict(goal_exchanges=0, edge_removals=0, gm_iterations=0, alg7_calls=0, waits=0,
                    deferrals=0, fallback_step=-1, tswap_steps=0, tswap_swaps=0,
                    tswap_rotations=0, tswap_moves=0)
    budget = wait_budget(roadmap, opts)
    seen: dict = {}
    status, reason = "ok", ""

    for r in robots:
        if r.state.path is None:
            status = "no_collision_free_plan"
            reason = f"robot {r.index} cannot reach its initial goal {r.state.goal}"
        r.arrived = r.state.path is not None and r.at_goal()
    t = 0
    while status == "ok" and not all(r.arrived for r in robots):
        if t >= max_steps:
            status, reason = "no_collision_free_plan", f"not every robot arrived within {max_steps} steps"
            break
        ctx.new_step()
        # 1. Sense neighbourhoods; set update lists (Algorithm 5, line 1).
        present = np.array([_present(r, opts) for r in robots])
        xy = coords[[r.x for r in robots]]
        for r in robots:
            if not present[r.index]:
                continue
            t0 = time.perf_counter()
            r.prev_nbrs = r.nbrs
            r.nbrs = _neighbourhood(xy, present, opts.rcom, r.index)
            r.held = frozenset({_key(r.state)})
            r.waits_left = budget
            r.update = (set((r.nbrs - r.prev_nbrs) | (r.deferred & r.nbrs))
                        if _movable(r, opts) else set())
            r.deferred = set()
            r.busy += time.perf_counter() - t0
        key = tuple((r.state.path, r.state.goal, len(r.state.removed), r.arrived, r.nbrs,
                     frozenset(r.update)) for r in robots)
        if key in seen:
            status = "no_collision_free_plan"
            reason = f"livelock: at step {t} the system is back in its state of step {seen[key]}"
            break
        seen[key] = t
        # 2. Work through the update lists in synchronous sub-rounds (Algorithms 5, 6, 7).
        while status == "ok" and any(r.update for r in robots):
            for r in robots:
                if not r.update:
                    continue
                k = min(r.update)
                r.update.discard(k)
                failure = _meet(r, robots[k], ctx, opts, counter, counters)
                if failure and opts.allow_wait and _deferrable(r, robots[k], ctx):
                    r.deferred.add(k)
                    counters["deferrals"] += 1
                elif failure:
                    status = "no_collision_free_plan"
                    reason = f"robots {r.index} and {k} at step {t}: {failure}"
                    break
        if status != "ok":
            break
        # 3. Move one step.  An exchange may have given a robot the goal it stands on, or
        #    (parked, with waits) sent it on again.
        for r in robots:
            if r.arrived and r.at_goal():
                continue
            t0 = time.perf_counter()
            if not r.at_goal():
                r.step(t)
            r.arrived = r.at_goal()
            r.busy += time.perf_counter() - t0
        t += 1

    stuck = ""
    if status != "ok" and opts.allow_wait:
        why = _fallback(robots, t, instance, opts, counter, counters)
        if why:
            reason = f"{reason}; the complete fallback did not run or failed: {why}"
        else:
            status, reason, stuck = "ok", "", reason
            t = max([t] + [len(r.trajectory) - 1 for r in robots])
    paths = [list(r.trajectory) for r in robots]
    if status != "ok":
        for r, p in zip(robots, paths, strict=True):
            rest = r.state.path
            if rest is None:
                rest = ctx.state(r.index, r.state.goal, frozenset(), vertex=r.x).path
            if rest is not None and len(rest) > 1:  # else at its goal, or its goal lies in
                p.extend([r.x] * (t + 1 - len(p)))  # another component of the roadmap
                p.extend(rest[1:])
    assignment = np.array([r.state.goal for r in robots], dtype=np.int32)
    return Execution(assignment=assignment, paths=paths, steps=t, status=status, reason=reason,
                     counters=counters, busy=np.array([r.busy for r in robots]), stuck=stuck)


def _fallback(robots: list[Robot], t: int, instance, opts: DecentralOptions,
              counter: MessageCounter, counters: dict) -> str:
    """The complete fallback (module docstring): TSWAP from the state at step ``t``.

    The robots on the roadmap (under ``"vanish"`` those that have not arrived) start from
    ``x_i(t)`` with their current goals; each robot's trajectory gets its TSWAP trajectory
    appended and its state is set to its final goal, arrived.  Counts the messages
    (``fallback``, ``tswap_*``) and charges TSWAP's processing time to its robots evenly.

    Returns:
      ``""`` on success, else why it could not run or failed; the robots' trajectories and
      states are then unchanged (a TSWAP run that failed still counts its messages and
      ``fallback_step``).
    """
    t0 = time.perf_counter()
    members = [r for r in robots if _present(r, opts)]
    starts = [r.x for r in members]
    phi = [r.state.goal for r in members]
    gv = [int(g) for g in instance.goals]
    dist = goal_distances(instance.roadmap, gv)
    if len(set(starts)) < len(starts):
        return f"two robots share a vertex at step {t}"
    if any(dist[j][x] >= UNREACHABLE for j, x in zip(phi, starts, strict=True)):
        return f"a robot's goal is unreachable from its vertex at step {t} (disconnected roadmap)"
    counters["fallback_step"] = t
    counter.send("fallback", len(members) - 1)
    events: dict = {}
    out = tswap(neighbour_lists(instance.roadmap), starts, gv, phi, dist, events=events)
    counter.send("tswap_swap", 2 * events["swaps"] + events["rotated"])
    counter.send("tswap_chain", events["chain_hops"])
    counter.send("tswap_move", events["move_notices"])
    for name in ("steps", "swaps", "rotations", "moves"):
        counters[f"tswap_{name}"] += events[name]
    share = (time.perf_counter() - t0) / max(1, len(members))
    for r in members:
        r.busy += share
    if out is None:
        return f"TSWAP did not finish within its step bound ({events['steps']} steps)"
    for r, j, p in zip(members, *out, strict=True):
        if len(p) > 1:  # moved: record the steps it stood still, then its TSWAP moves
            r.trajectory.extend([r.x] * (t + 1 - len(r.trajectory)))
            r.trajectory.extend(p[1:])
        r.state = dataclasses.replace(r.state, vertex=p[-1], goal=int(j), path=(p[-1],))
        r.arrived = True
    return ""


def _deferrable(ri: Robot, rk: Robot, ctx: PathContext) -> bool:
    """Whether a pair that Algorithm 7 could not resolve may wait for the next step: its plans
    (unchanged by the failed run) first collide two or more steps ahead, so not during the
    coming move."""
    if ri.state.path is None or rk.state.path is None:
        return False
    col = ctx.first_collision(ri.state, rk.state)
    return col is not None and col.time >= 2


def _neighbourhood(xy: np.ndarray, present: np.ndarray, rcom: float, i: int) -> frozenset[int]:
    """``N_i`` for one robot from everyone's coordinates (sensing; each robot its own)."""
    d = np.linalg.norm(xy - xy[i], axis=1)
    mask = (d <= rcom * (1 + RADIUS_SLACK)) & present
    mask[i] = False
    return frozenset(np.flatnonzero(mask).tolist())


def _meet(ri: Robot, rk: Robot, ctx: PathContext, opts: DecentralOptions,
          counter: MessageCounter, counters: dict) -> str:
    """Robot ``i`` works on ``k`` from its update list; returns a failure reason or ``""``."""
    t0 = time.perf_counter()
    counter.send("state_request")
    counter.send("state_reply")
    out = modify_pair(ctx, ri.state, rk.state, movable=(_movable(ri, opts), _movable(rk, opts)),
                      held=(ri.held, rk.held), waits=(ri.waits_left, rk.waits_left))
    counters["alg7_calls"] += 1
    counters["gm_iterations"] += len(out.applied)
    counters["goal_exchanges"] += sum(p in EXCHANGES for p in out.applied)
    counters["edge_removals"] += sum(p in REMOVALS for p in out.applied)
    counters["waits"] += out.waits_i + out.waits_k
    if not out.ok:
        ri.busy += time.perf_counter() - t0
        return out.reason
    counter.send("graph_send")
    if out.waits_k:  # k cannot derive its waits from f_k, gamma_k: tell it (issue 6)
        same_graph = (out.k.goal, out.k.removed) == (rk.state.goal, rk.state.removed)
        derived = rk.state if same_graph else ctx.replan(rk.state, goal=out.k.goal,
                                                         removed=out.k.removed)
        if out.k.path != derived.path:
            counter.send("wait_send")
    ri.state, ri.held = out.i, out.held_i
    ri.waits_left -= out.waits_i
    if out.applied[-1] != 1:  # p* != 1 (Algorithm 5, line 7)
        ri.update = set(ri.nbrs) - {rk.index}
    t1 = time.perf_counter()
    ri.busy += t1 - t0
    # Algorithm 6 at robot k (a change of its waits is a change of its plan).
    if out.k != rk.state:
        rk.state = out.k
        if _movable(rk, opts):
            rk.update = set(rk.nbrs) - {ri.index}
    else:
        rk.update.discard(ri.index)
    rk.held = out.held_k
    rk.waits_left -= out.waits_k
    rk.busy += time.perf_counter() - t1
    return ""


def initial_assignment(initial: str, instance, evaluation: Evaluation, opts: DecentralOptions,
                       counter: MessageCounter):
    """The planning phase (Section 5.2): ``(assignment, rounds, busy[N])``.

    ``"mdta"`` and ``"mcta"`` run CBAA on the neighbourhoods at ``t = 0`` (which must be
    connected: :class:`.cbaa.DisconnectedError` otherwise); ``"random"`` needs no message.
    """
    N = instance.n_robots
    if initial == "random":
        return random_assignment(N), 0, np.zeros(N)
    nbrs = neighbourhoods(instance.roadmap.coords, instance.starts, [True] * N, opts.rcom)
    D = np.asarray(evaluation.D)
    busy = np.zeros(N)
    if initial == "mdta":
        F = mdta_bids(D)
    elif initial == "mcta":
        for i in range(N):
            counter.send("position", len(nbrs[i]))
        F = mcta_bids(D, np.asarray(evaluation.A, dtype=bool), nbrs, opts.w1, opts.w2, busy)
    else:
        raise SolverError(f"unknown initial assignment {initial!r}: use one of {', '.join(INITIALS)}")
    res = run_cbaa(F, nbrs, counter)
    return res.assignment, res.rounds, busy + res.busy


def _evaluate(instance, semantics: str) -> Evaluation:
    """An evaluation for a caller without one: the kernels (imported lazily)."""
    from ..kernels import evaluate

    return evaluate(instance.roadmap, instance.starts, instance.goals, semantics).to_numpy()


def solve_decentralized(instance, evaluation: Evaluation | None = None, options=None,
                        initial: str = "mdta"):
    """A decentralized method of Figure 5.1: CBAA (or Random TA), then Algorithms 5-7.

    Args:
      instance: the :class:`jaxmrta.Instance`.
      evaluation: its :class:`jaxmrta.Evaluation` (host or device arrays) under
        ``options.semantics``; computed with the kernels when ``None``.
      options: :class:`DecentralOptions`, or a mapping / object with ``rcom``, ``semantics``
        and optionally ``allow_wait``, ``unsafe_rcom``, ``w1``, ``w2``, ``max_steps``.
      initial: ``"mdta"`` (bids 5.7), ``"mcta"`` (bids 5.6) or ``"random"`` (robot ``i`` takes
        goal ``i``).

    Returns:
      A :class:`jaxmrta.plan.Plan` named ``"dec-<initial>+gm"`` whose paths are the realized
      trajectories, with the measures of Figures 6.4 to 6.7 in ``stats`` (and
      ``messages_<kind>`` per kind, :class:`Execution`'s counters, and ``stuck`` when the
      fallback ran).

    Raises:
      RcomError: ``rcom`` below the guarantee of Proposition 3 without ``unsafe_rcom``.
      DisconnectedError: CBAA (``"mdta"``, ``"mcta"``) on a disconnected network at ``t = 0``.
      SolverError: unknown ``initial`` or semantics.
    """
    from scipy.optimize import linear_sum_assignment

    from ..plan import Plan, default_stats, make_plan

    wall0 = time.perf_counter()
    opts = DecentralOptions.from_any(options if options is not None else {})
    if opts.semantics not in SEMANTICS:
        raise SolverError(f"unknown semantics {opts.semantics!r}: use 'vanish' or 'stay'")
    if initial not in INITIALS:
        raise SolverError(f"unknown initial assignment {initial!r}: use one of {', '.join(INITIALS)}")
    need = check_rcom(instance.roadmap, opts.rcom, opts.unsafe_rcom)
    if evaluation is None:
        evaluation = _evaluate(instance, opts.semantics)
    evaluation = Evaluation(D=np.asarray(evaluation.D), paths=np.asarray(evaluation.paths),
                            A=np.asarray(evaluation.A, dtype=bool))
    D, A = evaluation.D, evaluation.A
    N = instance.n_robots
    counter = MessageCounter()

    phi0, rounds, busy_assign = initial_assignment(initial, instance, evaluation, opts, counter)
    r = np.arange(N)
    initial_total = int(D[r, phi0].sum())
    initial_collisions = int(A[r[:, None], phi0[:, None], r[None, :], phi0[None, :]].sum() // 2)

    ex = simulate(instance, phi0, opts, evaluation, counter)
    collisions = tuple((i, k) for i, k, _ in _collisions(ex.paths, opts.semantics))
    status, reason = ex.status, ex.reason
    if status == "ok" and collisions:
        status = "no_collision_free_plan"
        reason = (f"realized trajectories collide ({len(collisions)} pairs): R_com {opts.rcom:g} "
                  f"is below the guarantee {need:g}")
    rows, cols = linear_sum_assignment(D)
    lower_bound = int(D[rows, cols].sum())
    assign_time, gm_time = float(busy_assign.sum()), float(ex.busy.sum())
    messages = counter.as_dict()
    stats = default_stats(
        assign_time=assign_time, gm_time=gm_time, execution_time=assign_time + gm_time,
        initial_total_distance=initial_total, initial_collisions=initial_collisions,
        steps=ex.steps, cbaa_rounds=rounds, messages=counter.total,
        **{f"messages_{kind}": n for kind, n in messages.items()},
        rcom=float(opts.rcom), rcom_required=need, **ex.counters,
    )
    if ex.stuck:
        stats["stuck"] = ex.stuck
    stats["wall_time"] = time.perf_counter() - wall0
    if opts.allow_wait:  # allow_wait, sum_of_costs and makespan, as the centralized plans
        return make_plan(f"dec-{initial}+gm", opts.semantics, ex.assignment, ex.paths,
                         lower_bound=lower_bound, stats=stats, status=status, reason=reason,
                         allow_wait=True)
    return Plan(
        method=f"dec-{initial}+gm", semantics=opts.semantics,
        assignment=tuple(int(j) for j in ex.assignment),
        paths=tuple(tuple(int(v) for v in p) for p in ex.paths),
        total_distance=int(sum(len(p) - 1 for p in ex.paths)), collisions=collisions,
        lower_bound=lower_bound, status=status, reason=reason, stats=stats,
    )
