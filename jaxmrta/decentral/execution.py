"""Decentralized execution: Algorithms 5 and 6 (Section 5.3) and the TSWAP handover.

A time-stepped, synchronous simulation.  At each step ``t``:

1. every present robot senses its neighbourhood ``N_i(t)`` (:mod:`.comm`) and sets its update
   list ``U_i = N_i(t) \\ N_i(t-1)`` (all of ``N_i(0)`` at ``t = 0``; Algorithm 5, line 1);
2. sub-rounds until every update list is empty: in each, every robot with a non-empty ``U_i``,
   in index order, takes the lowest index ``k`` from it, requests ``k``'s state, runs
   Algorithm 7 on the pair (:func:`.pairwise.modify_pair`), and sends ``f_k, gamma_k`` back.
   When the pair's goals or graphs changed (``p* != 1``) robot ``i`` refills
   ``U_i = N_i(t) \\ k`` (Algorithm 5, line 7); robot ``k`` applies what it received and, if it
   changed, refills ``U_k = N_k(t) \\ i``, else drops ``i`` from ``U_k`` (Algorithm 6);
3. every robot that has not arrived moves one edge along its plan (a robot to which an
   exchange gave the goal it stands on does not move: it arrives now); a robot that reaches
   its goal has arrived: under ``"vanish"`` it leaves the roadmap and every neighbourhood,
   under ``"stay"`` it parks there as a fixed obstacle whose goal and graph no longer change
   (without waiting it could not leave and come back).  A robot that starts on its assigned
   goal has arrived at ``t = 0``.

At the end of step 2 every pair of neighbours has collision-free plans (each pair was checked
after the last change of either robot), and canonical paths on an unchanged graph keep their
suffixes, so with ``R_com`` of at least two hops' distance no collision happens during the
move (Proposition 3).

Termination.  The exchange monitor (:mod:`.pairwise`) makes every step end.  A step that
returns the whole system to a state it was in at an earlier step (positions and plans, goals,
graphs, and the neighbourhoods of this step and the one before, which fix the update lists)
is a livelock (without message loss, whose draws make the next step differ): the run stops
and says so, as it does when Algorithm 7 finds no option
(Assumption 1 fails on the modified graphs), and after ``max_steps``.

Messages (the rule at :data:`.comm.MESSAGE_KINDS`): one ``state_request``, one
``state_reply`` and one ``graph_send`` per run of Algorithm 7 (sensing the neighbourhood is
free).  Processing time: every piece of work is timed with ``time.perf_counter`` and charged
to the robot that does it (Algorithm 7 to the robot that runs it, Algorithm 6 to the robot
that receives, moving to each robot; sensing, one KD-tree query for all robots, in equal
shares); the execution time is the sum over steps and robots (Section 6.2).

Waiting (``allow_wait=True``).  A robot's plan is then a trajectory that may repeat a vertex:
its canonical path with waits inserted (options 7, 8 of :mod:`.pairwise`).  At a move a
waiting robot keeps its vertex, and its plan's suffix is again its plan, so Proposition 3's
argument is unchanged.  Under ``"stay"`` a parked robot may change again
(:func:`.meeting.movable`): an exchange or a removal can send it off its goal; its realized
trajectory records the steps it stood there as waits.  Each robot may take at most
:func:`wait_budget` waits per step, so a step still ends; the livelock test compares plans
(waits included).  A pair that Algorithm 7 cannot resolve ends graph modification only if
its plans collide within the coming move; otherwise it is deferred (:func:`.pairwise.deferrable`): the robot that ran
Algorithm 7 puts the other back in its update list at the next step (if still a neighbour).
A ``state_reply`` carries the sender's wait schedule with its state, and a ``wait_send`` the
schedule that robot ``i`` decided for ``k`` (option 8) when ``k`` cannot derive it.

Beyond the thesis, ``resolution="swap"`` (:func:`.resolution.resolve`): before Algorithm 7 robot ``i``
exchanges goals with ``k`` when that strictly lowers their summed distance on the roadmap
(:func:`.pairwise.improving_exchange`, a 2-opt step of the assignment; the exchanged pair then
goes through Algorithm 7, and the exchange is kept only if that resolves it), and where
Algorithm 7 gives up, one of the pair waits until the other has passed
(:func:`.pairwise.pair_waits`).  Both are decided by robot ``i`` from the state it received and
travel on the same ``graph_send`` (and ``wait_send``): no new message kind.  Both keep a step
finite: an improving exchange lowers the summed distance and is refused by the exchange
monitor when it would return a robot to a state held earlier in the step; pair waits spend
the wait budget.

Beyond the thesis, ``resolution="local"`` (:mod:`.resolution`, for ``allow_wait``):
robot ``i`` resolves now only what collides in the coming move and defers the rest.

* A pair whose plans collide first exchanges goals when that does not lengthen their summed
  distance (:func:`.pairwise.improving_exchange` with ``allow_equal``: TSWAP's target swap
  with a robot parked on the way, and head-on pairs, which an exchange always shortens),
  at any horizon; the exchange is kept if the exchanged pair then collides two or more steps
  ahead or not at all, or Algorithm 7 resolves it.
* A collision two or more steps ahead is otherwise left alone: ``k`` goes back on ``i``'s
  update list at the next step, as a deferred pair does (the coming move stays
  collision-free, so Proposition 3's argument holds).  With ``R_com`` of a few hops the
  neighbourhood changes every step, and resolving far conflicts now sets off chains of
  exchanges and removals through the crowd that the next steps undo.
* A collision in the coming move: of the exchange, the pair's waits
  (:func:`.pairwise.pair_waits`) and Algorithm 7's outcome, the one that adds least to the
  pair's sum of arrival times counted from ``t = 0`` (:func:`.resolution.arrival`: a robot parked since
  step ``a`` that is sent on arrives at ``t + |xi|``, not ``a``, so pushing it costs
  ``t - a``); ties to that order.  If none applies, or the exchange is refused only by the
  exchange monitor (the pair would return to goals held earlier in this step, as when a
  robot pushed off its goal meets the robot that pushed it head-on), the hold
  (:func:`.pairwise.hold_pair`): one robot, else both, stays one step where it is, and the
  pair is deferred to the next step, whose monitor starts afresh.

A robot's realized trajectory ends at its last arrival (a hold on its goal at the end adds
no wait).  Robot ``i`` decides all of this from the state it received; the ``state_reply``
carries the step at which ``k`` arrived with its state, and the outcome travels on the
``graph_send`` (and ``wait_send``): no new message kind.  A step still ends: exchanges are
bounded by the monitor and the summed distance, holds and waits by the wait budget.

Beyond the thesis, ``resolution="relay"`` (``"stay"`` with waits; :mod:`.relay`,
:func:`_relay`): ``"local"``, and at the start of every step (after sensing) each moving
robot's plan is relayed ``relay_hops`` hops over the communication graph; a robot
parked on the plan of a robot that is no neighbour takes it into its update list as a relayed
meeting (``Robot.remote``, its sends forwarded along the hops) and sends itself on by the
target swap.  A relayed meeting that resolves nothing ends nothing: the pair is not within
``R_com``, so it cannot collide in the coming move.

Beyond the thesis, ``balance_exchanges`` (:func:`_balance`): before the first move, neighbours
exchange goals where that shortens their summed distance, or keeps it and shortens the longer
move (:func:`.pairwise.balancing_exchange`); lossless runs only (it would need each exchange
acknowledged).

The TSWAP handover (``allow_wait=True``, both semantics; :mod:`.handover`): where the run
would stop with ``"no_collision_free_plan"`` it switches to TSWAP from the state it reached
(not under message loss, which needs it to arrive).

Lost messages (``loss > 0``, :mod:`.loss`): a meeting is acknowledged (``graph_ack``); robot
``k`` applies the ``graph_send`` it received, robot ``i`` its part on the ack; a lost send times
out after ``loss_timeout`` sub-rounds, in which ``i`` waits (:attr:`Robot.blocked`), and ``i``
asks again.  A pair left unchecked after :data:`.loss.MAX_ATTEMPTS` attempts ends the run: it
is never deferred, since whether it may be depends on the state that did not arrive.
``subrounds`` counts the sub-rounds of every step, time-outs included.
"""

from __future__ import annotations

import dataclasses
import time
from typing import NamedTuple

import numpy as np

from ..paths.avoidance import RobotState
from ..paths.fields import neighbour_lists
from ..paths.spacetime import trim
from ..status import Outcome, Status
from . import pairwise
from .comm import MessageCounter, neighbourhoods
from .handover import hand_over_to_tswap
from .loss import Channel
from .meeting import Unchecked, movable
from .meeting import meet as _meet
from .options import DecentralOptions
from .pairwise import StepContext, monitor_key
from .planning import OwnPlanning
from .relay import relay_pairs


@dataclasses.dataclass(eq=False)
class Robot:
    """The state that robot ``i`` holds during execution.

    Attributes:
      state: its :class:`~jaxmrta.paths.avoidance.RobotState`: current vertex ``x_i(t)`` (``start``),
        goal ``f_i``, modified graph ``gamma_i`` (cumulative removed edges) and the canonical
        path ``xi_i(gamma_i)`` from ``x_i(t)``.
      trajectory: realized vertices ``x_i(0), ..., x_i(t)``.
      arrived: reached its goal (vanished or parked).
      comm_nbrs: ``N_i(t)``, its communication neighbourhood; prev_comm_nbrs: ``N_i(t-1)``.
      update: ``U_i``, the update list.
      held: ``(goal, |gamma_i|)`` held during this step (the exchange monitor).
      waits_left: waits it may still take during this step (``allow_wait``).
      deferred: neighbours with which Algorithm 7 failed this step on a collision two or more
        steps ahead (``allow_wait``): checked again at the next step.
      remote: robots in ``update`` that are no neighbours, with their hop distance: relayed
        meetings (``resolution="relay"``, :mod:`.relay`).
      blocked: sub-rounds it still waits for an answer that will not come (message loss).
      attempts: meetings with each robot this step that timed out (message loss).
      pending: ``(k, token, outcome, exchanged)``, an outcome sent to ``k`` and not yet
        acknowledged (message loss, :mod:`.meeting`); applied: the token of the last outcome
        it applied from each robot.
      busy: processing time so far, seconds.
    """

    state: RobotState
    trajectory: list
    arrived: bool = False
    comm_nbrs: frozenset = frozenset()
    prev_comm_nbrs: frozenset = frozenset()
    update: set = dataclasses.field(default_factory=set)
    held: frozenset = frozenset()
    waits_left: int = 0
    deferred: set = dataclasses.field(default_factory=set)
    remote: dict = dataclasses.field(default_factory=dict)
    blocked: int = 0
    attempts: dict = dataclasses.field(default_factory=dict)
    pending: tuple | None = None
    applied: dict = dataclasses.field(default_factory=dict)
    busy: float = 0.0

    @property
    def index(self) -> int:
        """``i``, the robot's index (its state's ``robot``)."""
        return self.state.robot

    @property
    def x(self) -> int:
        """``x_i(t)``, the vertex the robot is on now (its state's ``vertex``)."""
        return self.state.vertex

    def at_goal(self) -> bool:
        """Whether the robot's plan has no step left: it stands on its goal ``g_{f_i}``."""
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
      status: :class:`~jaxmrta.status.Status` ``OK`` or ``NO_COLLISION_FREE_PLAN``.
      reason: why not ``OK``.
      counters: goal_exchanges, edge_removals, gm_iterations, alg7_calls, waits (the wait
        options applied; a later exchange or removal may drop a wait again), deferrals;
        fallback_step (the step at which the TSWAP handover took over, ``-1`` if it did
        not run), tswap_steps, tswap_swaps, tswap_rotations, tswap_moves (its run).
      busy: ``float[N]`` per-robot processing time of the execution phase, seconds.
      stuck: why graph modification gave up when the fallback ran (``reason`` is then empty
        if the fallback succeeded); ``""`` otherwise.
    """

    assignment: np.ndarray
    paths: list
    steps: int
    status: Status
    reason: str
    counters: dict
    busy: np.ndarray
    stuck: str = ""


def wait_budget(roadmap, opts: DecentralOptions) -> int:
    """Waits a robot may take per step: ``V`` with ``allow_wait``, else 0.

    Any finite bound ends every step (module docstring); a robot that spends it only loses
    the wait options for the rest of the step."""
    return roadmap.n_vertices if opts.allow_wait else 0


def _present(robot: Robot, opts: DecentralOptions) -> bool:
    """Whether a robot is on the roadmap (in neighbourhoods): a parked one is, under "stay"."""
    return not robot.arrived or opts.semantics.parks


def simulate(instance, assignment, opts: DecentralOptions, evaluation=None,
             counter: MessageCounter | None = None, channel: Channel | None = None) -> Execution:
    """Run the decentralized execution phase (Algorithms 5, 6, 7) from an initial assignment.

    Args:
      instance: the :class:`jaxmrta.Instance`.
      assignment: ``int[N]`` initial goal index of each robot (a permutation).
      opts: :class:`DecentralOptions` (``rcom`` is taken as given; see
        :func:`solve_decentralized` for its validation).
      evaluation: the robots' own planning on the unmodified roadmap, a
        :class:`.planning.OwnPlanning` (its charges bill each robot for the fields
        and trajectories it uses); ``None`` builds one.
      counter: message counter (``state_request``, ``state_reply``, ``graph_send``,
        ``wait_send``; with the fallback ``fallback`` and ``tswap_*``).
      channel: the sends' :class:`.loss.Channel`; ``None`` makes one from ``opts``
        (``loss``, ``loss_seed``, ``loss_timeout``).  Its tallies end in the counters.

    Returns:
      :class:`Execution`.
    """
    counter = MessageCounter() if counter is None else counter
    if channel is None:
        channel = Channel(opts.loss, opts.loss_seed, opts.loss_timeout)
    roadmap = instance.roadmap
    if evaluation is None:
        evaluation = OwnPlanning(roadmap, instance.starts, instance.goals)
    ctx = StepContext(neighbour_lists(roadmap), instance.starts, instance.goals, opts.semantics,
                      evaluation)
    billed_before = ctx.charges.charges.copy()
    robots = []
    for i, s in enumerate(instance.starts):
        ctx.actor = i  # each robot plans its own initial trajectory
        robots.append(Robot(state=ctx.state(i, int(assignment[i])), trajectory=[int(s)]))
    ctx.actor = None
    counters = dict.fromkeys(COUNTERS, 0)
    counters["fallback_step"] = -1
    if opts.balance_exchanges and not channel.lossy:
        _balance(robots, ctx, instance, opts, counter, counters)
    t, outcome = _run_steps(robots, ctx, instance, opts, counter, counters, channel)
    status, reason = outcome.status, outcome.reason
    for r in robots:  # a run that gave up under loss: the outcomes the partners applied
        if r.pending is not None and robots[r.pending[0]].applied.get(r.index) == r.pending[1]:
            r.state = r.pending[2].i
    stuck = ""
    if status != Status.OK and opts.allow_wait and channel.lossy:
        reason = (f"{reason}; the complete fallback did not run: its TSWAP exchanges need "
                  "every message to arrive (loss > 0)")
    elif status != Status.OK and opts.allow_wait:
        fallen_back = _fallback(robots, t, instance, opts, counter, counters)
        if not fallen_back.ok:
            reason = (f"{reason}; the complete fallback did not run or failed: "
                      f"{fallen_back.reason}")
        else:
            status, reason, stuck = Status.OK, "", reason
            t = max([t] + [len(r.trajectory) - 1 for r in robots])
    paths = _realized_paths(robots, ctx, t, completed=status != Status.OK)
    if opts.local:  # a hold on the goal at the end is no part of the arrival
        paths = [trim(p) for p in paths]
    assignment = np.array([r.state.goal for r in robots], dtype=np.int32)
    busy = np.array([r.busy for r in robots]) + (ctx.charges.charges - billed_before)
    counters.update(channel.stats())
    return Execution(assignment=assignment, paths=paths, steps=t, status=status, reason=reason,
                     counters=counters, busy=busy, stuck=stuck)


#: The counters of :attr:`Execution.counters`.
COUNTERS: tuple[str, ...] = (
    "goal_exchanges", "improving_exchanges", "pair_waits", "edge_removals", "gm_iterations",
    "alg7_calls", "waits", "deferrals", "ahead_deferrals", "holds", "alg7_resolved",
    "relayed_meetings", "balancing_exchanges", "subrounds", "lost_sends", "timeouts", "busy_replies",
    "fallback_step", "tswap_steps", "tswap_swaps", "tswap_rotations", "tswap_moves",
)


def _run_steps(robots: list[Robot], ctx: StepContext, instance, opts: DecentralOptions,
               counter: MessageCounter, counters: dict,
               channel: Channel) -> tuple[int, Outcome]:
    """The time steps of graph modification (the module docstring's 1-3) until every robot
    has arrived or the run stops; returns ``(t, outcome)``, ``outcome`` ``OK`` or
    ``NO_COLLISION_FREE_PLAN`` with its reason."""
    max_steps = opts.max_steps if opts.max_steps is not None else 10 * instance.roadmap.n_vertices
    seen: dict = {}
    for r in robots:
        r.arrived = r.state.path is not None and r.at_goal()
    for r in robots:
        if r.state.path is None:
            return 0, Outcome(Status.NO_COLLISION_FREE_PLAN,
                              f"robot {r.index} cannot reach its initial goal {r.state.goal}")
    t = 0
    while not all(r.arrived for r in robots):
        if t >= max_steps:
            return t, Outcome(Status.NO_COLLISION_FREE_PLAN,
                              f"not every robot arrived within {max_steps} steps")
        ctx.new_step(t)
        _sense(robots, instance.roadmap, opts)
        key = tuple((r.state.path, r.state.goal, len(r.state.removed), r.arrived, r.comm_nbrs,
                     frozenset(r.update)) for r in robots)
        if key in seen and not channel.lossy:  # under loss the next step may differ
            return t, Outcome(Status.NO_COLLISION_FREE_PLAN, f"livelock: at step {t} the system "
                              f"is back in its state of step {seen[key]}")
        seen[key] = t
        if opts.resolution == "relay":
            _relay(robots, opts, counter, counters, channel)
        failure = _work_update_lists(robots, ctx, opts, counter, counters, channel)
        if failure:
            pair, failed = failure
            return t, Outcome(Status.NO_COLLISION_FREE_PLAN,
                              f"{pair} at step {t}: {failed.reason}")
        _move(robots, t)
        t += 1
    return t, Outcome()


def _balance(robots: list[Robot], ctx: StepContext, instance, opts: DecentralOptions,
             counter: MessageCounter, counters: dict) -> None:
    """``balance_exchanges`` (beyond the thesis): before the first move, passes over the
    robots in index order, each asking its neighbours of higher index (``N_i(0)``) for their
    goal (``state_request``, ``state_reply``) and exchanging with one when
    :func:`.pairwise.balancing_exchange` says so (``graph_send``), until a pass changes
    nothing.  Each exchange is billed to the robot that decides it."""
    sensed = neighbourhoods(instance.roadmap.coords, [r.x for r in robots],
                            [True] * len(robots), opts.rcom)
    changed = True
    while changed:
        changed = False
        for r in robots:
            t0 = time.perf_counter()
            ctx.actor = r.index
            for k in sorted(sensed[r.index]):
                if k <= r.index:
                    continue
                counter.send("state_request")
                counter.send("state_reply")
                swapped = pairwise.balancing_exchange(ctx, r.state, robots[k].state)
                if swapped is None:
                    continue
                counter.send("graph_send")
                r.state, robots[k].state = swapped
                counters["balancing_exchanges"] += 1
                changed = True
            ctx.actor = None
            r.busy += time.perf_counter() - t0


def _sense(robots: list[Robot], roadmap, opts: DecentralOptions) -> None:
    """Step 1: every present robot senses ``N_i(t)`` and sets its update list (Algorithm 5,
    line 1); one KD-tree query for all, its time shared equally."""
    t0 = time.perf_counter()
    present = [_present(r, opts) for r in robots]
    sensed = neighbourhoods(roadmap.coords, [r.x for r in robots], present, opts.rcom)
    share = (time.perf_counter() - t0) / max(1, sum(present))
    budget = wait_budget(roadmap, opts)
    for r in robots:
        if not present[r.index]:
            continue
        t0 = time.perf_counter() - share
        r.prev_comm_nbrs = r.comm_nbrs
        r.comm_nbrs = sensed[r.index]
        r.held = frozenset({monitor_key(r.state)})
        r.waits_left = budget
        r.update = (set((r.comm_nbrs - r.prev_comm_nbrs) | (r.deferred & r.comm_nbrs))
                    if movable(r, opts) else set())
        r.deferred = set()
        r.remote = {}
        r.attempts = {}
        r.applied = {}
        r.busy += time.perf_counter() - t0


def _work_update_lists(robots: list[Robot], ctx: StepContext, opts: DecentralOptions,
                       counter: MessageCounter, counters: dict,
                       channel: Channel) -> tuple | None:
    """Step 2: synchronous sub-rounds until every update list is empty and no robot waits
    for an answer (Algorithms 5, 6, 7); ``None``, or ``("robots i and k", outcome)`` for the
    pair that ends the run (its :class:`~jaxmrta.status.Outcome` says why)."""
    while any(r.update or r.blocked for r in robots):
        counters["subrounds"] += 1
        for r in robots:
            if r.blocked:
                r.blocked -= 1
                continue
            if not r.update:
                continue
            k = r.pending[0] if r.pending is not None else min(r.update)
            r.update.discard(k)
            hops = r.remote.pop(k, 1)
            failure = _meet(r, robots[k], ctx, opts, counter, counters, hops, channel)
            if isinstance(failure, Unchecked):
                return (f"robots {r.index} and {k}", failure)
            if not failure.ok and hops > 1:  # no neighbours: nothing to resolve now
                continue
            if not failure.ok and opts.allow_wait and pairwise.deferrable(
                    r.state, robots[k].state, ctx):
                r.deferred.add(k)
                counters["deferrals"] += 1
            elif not failure.ok:
                return (f"robots {r.index} and {k}", failure)
    return None


def _relay(robots: list[Robot], opts: DecentralOptions, counter: MessageCounter,
           counters: dict, channel: Channel) -> None:
    """The relay of ``resolution="relay"`` (:mod:`.relay`): each parked robot on the path of
    a robot a few hops away takes it into its update list as a relayed meeting; the flood's
    messages are counted and its time shared equally among the robots on the roadmap."""
    t0 = time.perf_counter()
    present = [r for r in robots if _present(r, opts)]
    out = relay_pairs([r.comm_nbrs for r in robots], [r.x for r in robots],
                      [r.state.path for r in robots],
                      [_present(r, opts) and not r.arrived for r in robots],
                      [r.arrived and r.at_goal() and movable(r, opts) for r in robots],
                      opts.relay_hops, channel)
    counter.send("relay", out.messages)
    counter.send("relay_path", out.parts)
    for p, a, hops in out.pairs:
        if a in robots[p].comm_nbrs:  # a lost relay message made a neighbour look far
            continue
        robots[p].update.add(a)
        robots[p].remote[a] = hops
        counters["relayed_meetings"] += 1
    share = (time.perf_counter() - t0) / max(1, len(present))
    for r in present:
        r.busy += share


def _move(robots: list[Robot], t: int) -> None:
    """Step 3: every robot not at its goal moves one step.  An exchange may have given a
    robot the goal it stands on, or (parked, with waits) sent it on again."""
    for r in robots:
        if r.arrived and r.at_goal():
            continue
        t0 = time.perf_counter()
        if not r.at_goal():
            r.step(t)
        r.arrived = r.at_goal()
        r.busy += time.perf_counter() - t0


def _realized_paths(robots: list[Robot], ctx: StepContext, t: int, completed: bool) -> list:
    """The realized trajectories; when the run failed (``completed``) each is completed by its
    remaining plan (or its canonical path from where it stands)."""
    paths = [list(r.trajectory) for r in robots]
    if not completed:
        return paths
    for r, p in zip(robots, paths, strict=True):
        rest = r.state.path
        if rest is None:
            rest = ctx.state(r.index, r.state.goal, frozenset(), vertex=r.x).path
        if rest is not None and len(rest) > 1:  # else at its goal, or its goal lies in
            p.extend([r.x] * (t + 1 - len(p)))  # another component of the roadmap
            p.extend(rest[1:])
    return paths


def _fallback(robots: list[Robot], t: int, instance, opts: DecentralOptions,
              counter: MessageCounter, counters: dict) -> Outcome:
    """The TSWAP handover (:func:`.handover.hand_over_to_tswap`) of the robots on the roadmap."""
    return hand_over_to_tswap([r for r in robots if _present(r, opts)], t, instance, counter,
                              counters)
