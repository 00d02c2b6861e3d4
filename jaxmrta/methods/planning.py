"""Planning stages: what follows the initial assignment (Section 4.4, Chapter 5).

A stage is a frozen dataclass; a :class:`~jaxmrta.methods.registry.Method` pairs one with an
assignment stage (:mod:`jaxmrta.methods.assignment`).  Each has

* ``name``: ``"none"``, ``"gm"`` (local graph modification, centralized or per time step)
  or ``"st"`` (space-time planning), :data:`PLANNING` (``Method.planning``);
* ``kind``: ``"centralized"`` or ``"decentralized"`` (:data:`KINDS`);
* ``waits``: whether it plans with waits on ``allow_wait=True``;
* ``options``: the keyword options of :func:`jaxmrta.solve` it reads;
* ``needs(assignment, options)``: what the method reads (the assignment's needs, or
  ``"nothing"`` when the robots compute their own);
* ``modules(options)``: the modules it imports on first use with these options;
* ``run(name, assignment, instance, evaluation, options) -> Plan``: the plan of method
  ``name``, whose initial assignment the stage ``assignment`` computes.

:class:`NoPlanning`, :class:`GraphModification` (Algorithms 3, 4; with ``allow_wait`` options
7 and 8 and planning with waits), :class:`SpaceTime` (:mod:`jaxmrta.paths.waiting`),
:class:`DecentralExecution` (Algorithms 5-7, :mod:`jaxmrta.methods.decentralized`), and
:class:`Function`, a method registered as one function.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import ClassVar

import numpy as np

from ..assign.hungarian import total_distance
from ..assign.transshipment import Network
from ..deadline import stage
from ..errors import SolverError
from ..paths.avoidance import TABLE_4_1, WAIT_OPTIONS, PathContext
from ..paths.collisions import chosen_conflicts, conflict_pairs
from ..paths.modify import modify_graphs
from ..paths.tables import goal_tables
from ..plan import Plan, default_stats, make_plan
from ..semantics import Semantics
from ..source import TrajectorySource
from ..status import Outcome
from .assignment import MDTA
from .centralized import (
    MCTA_SHARE,
    _canonical_paths,
    _goal_table,
    assignment_outcome,
    offer_trajectories,
)

#: How a method plans: one planner for all robots (Chapter 4) or each robot on its own with
#: its neighbours (Chapter 5).
KINDS: tuple[str, ...] = ("centralized", "decentralized")

#: What follows the initial assignment: nothing, local graph modification (Algorithms 3-7),
#: or space-time planning with waits (:mod:`jaxmrta.paths.waiting`).
PLANNING: tuple[str, ...] = ("none", "gm", "st")

#: Options of the decentralized execution (see ``jaxmrta.decentral.DecentralOptions``).
DECENTRAL_OPTIONS = ("rcom", "allow_wait", "unsafe_rcom", "w1", "w2", "max_steps", "objective",
                     "diameter_bound", "assignment", "auction_epsilon", "resolution",
                     "relay_hops", "balance", "balance_exchanges", "bid", "loss", "loss_seed",
                     "loss_timeout")

#: The decentralized configuration for large teams (beyond the thesis), registered as
#: ``"dec-auction+relay"``: the distributed auction on the distances (5.7) with a convex term
#: that prefers short moves (``balance``, ``epsilon = 0.25``), the neighbours' balancing
#: exchanges before the first move, then ``resolution="relay"`` with waits under ``"stay"``
#: (``"local"`` under ``"vanish"``, where no robot parks on a plan); the measurements behind
#: it are in experiments/DECENTRAL.md.
FIELD_PRESET = {"assignment": "auction", "auction_epsilon": 0.25, "balance": 0.05,
                "balance_exchanges": True, "resolution": "relay", "allow_wait": True}

#: Planning with waits: the space-time planner and the fallback of graph modification.
_WAITING = "jaxmrta.paths.waiting"


class Planning:
    """The base of the planning stages (module docstring)."""

    name: ClassVar[str] = "none"
    kind: ClassVar[str] = "centralized"
    waits: ClassVar[bool] = False
    options: ClassVar[tuple[str, ...]] = ()

    def needs(self, assignment, options: dict) -> str:
        """What the method reads: its assignment's needs."""
        return assignment.needs(options)

    def modules(self, options: dict) -> tuple[str, ...]:
        """The modules the stage imports on first use with these options."""
        return ()

    def run(self, name: str, assignment, instance, evaluation: TrajectorySource | None,
            options: dict) -> Plan:
        """The plan of method ``name``, from the initial assignment of ``assignment``."""
        raise NotImplementedError


@dataclasses.dataclass(frozen=True)
class NoPlanning(Planning):
    """Nothing follows: the plan of the assignment alone (its canonical trajectories, which
    may collide; the exhaustive search's paths for
    :class:`~jaxmrta.methods.assignment.BruteForce`)."""

    def run(self, name, assignment, instance, evaluation, options) -> Plan:
        """The assignment's own plan (:meth:`~jaxmrta.methods.assignment.Assignment.plan`)."""
        return assignment.plan(name, instance, evaluation, options)


@dataclasses.dataclass(frozen=True)
class GraphModification(Planning):
    """Local graph modification (Algorithm 3, :func:`~jaxmrta.paths.modify.modify_graphs`)
    from the initial assignment's trajectories, ``max_iterations=`` at most; with
    ``allow_wait`` options 7 and 8 too, and planning with waits
    (:func:`jaxmrta.paths.waiting.plan_with_waits`) when graph modification stops short.
    With ``allow_wait`` and the objective ``"makespan"``, when the collision-free plan's
    makespan passes the initial assignment's longest distance by more than
    :data:`SHORTEN_MARGIN`, a last pass
    (:func:`jaxmrta.paths.lns.shorten`, :data:`SHORTEN_ITERATIONS_PER_LATE_ROBOT`,
    :data:`SHORTEN_PATIENCE`) lowers the
    latest arrivals towards it.  Under a time limit the assignment gets
    :data:`~jaxmrta.methods.centralized.MCTA_SHARE` of it."""

    name: ClassVar[str] = "gm"
    waits: ClassVar[bool] = True
    options: ClassVar[tuple[str, ...]] = ("max_iterations",)

    def modules(self, options: dict) -> tuple[str, ...]:
        """The space-time planner's module when ``allow_wait`` (for the fallback), else none."""
        return (_WAITING,) if options.get("allow_wait") else ()

    def run(self, name, assignment, instance, evaluation, options) -> Plan:
        """The initial assignment (with its share of the time limit), then Algorithm 3
        (:func:`~jaxmrta.paths.modify.modify_graphs`) from its canonical trajectories with Table
        4.1's options (and the wait options 7, 8 with ``allow_wait``); with ``allow_wait``,
        planning with waits from where graph modification stopped short.  The plan must be
        collision-free unless its status says otherwise."""
        t_start = time.perf_counter()
        semantics = options["semantics"]
        time_limit = options.get("time_limit")
        initial_options = (options if time_limit is None
                           else dict(options, time_limit=MCTA_SHARE * time_limit))
        a = assignment.assign(evaluation, initial_options, Network.of(instance), name)
        phi, stats, (lower, b) = a.phi, dict(a.stats), a.bounds
        offer_trajectories(name, evaluation, phi, (lower, b), options,
                           "the time limit passed during graph modification: the initial "
                           "assignment's trajectories")
        stage("during graph modification")
        ctx = PathContext(instance.roadmap.neighbours, instance.starts, instance.goals,
                          evaluation, semantics)
        states = [ctx.state(i, int(j)) for i, j in enumerate(phi)]
        pairs = conflict_pairs(chosen_conflicts(evaluation, phi, semantics,
                                               [s.path for s in states]))
        # sum_i D_{i, phi_i}: the canonical trajectories are shortest paths
        initial = (sum(len(s.path) - 1 for s in states) if all(s.path for s in states)
                   else total_distance(np.asarray(evaluation.D), phi))
        stats = default_stats(initial_total_distance=initial, initial_collisions=len(pairs),
                              **stats)
        deadline = None if time_limit is None else t_start + time_limit
        allow_wait = bool(options.get("allow_wait"))
        objective = assignment.objective_of(options)[0]
        t0 = time.perf_counter()
        res = modify_graphs(ctx, states, initial_pairs=pairs,
                            options=TABLE_4_1 + WAIT_OPTIONS if allow_wait else TABLE_4_1,
                            max_iterations=options.get("max_iterations"), deadline=deadline,
                            objective=objective)
        stats.update(gm_time=time.perf_counter() - t0, gm_iterations=res.iterations,
                     edge_removals=res.edge_removals, goal_exchanges=res.goal_exchanges)
        if allow_wait:
            stats["waits"] = res.waits
            if objective == "makespan":
                stats["space_time_replans"] = res.replans
        stats["removed_edges"] = sum(len(s.removed) for s in res.states)
        phi = [s.goal for s in res.states]
        paths = [s.path for s in res.states]
        planned = Outcome(res.status, res.reason)
        if allow_wait:
            stats["fallback"] = "none"
            if not planned.ok:  # the fallback retries what graph modification could not
                offer_trajectories(name, evaluation, phi, (lower, b), options,
                                   "the time limit passed during the space-time fallback: "
                                   "graph modification's trajectories", paths)
                stage("during the space-time fallback")
                phi, paths, planned = _fallback(instance, evaluation, phi, paths, res.reason,
                                                semantics, stats, objective, deadline)
        if allow_wait and objective == "makespan" and planned.ok:
            phi, paths = _shorten(instance, ctx, phi, paths, max(s.length for s in states),
                                  semantics, stats, deadline)
        outcome = assignment_outcome(a.mcta, planned=True).then(planned)
        return make_plan(name, semantics, phi, paths, lower_bound=lower,
                         makespan_lower_bound=b, status=outcome.status, reason=outcome.reason,
                         stats=stats, allow_wait=allow_wait, require_collision_free=True)


#: The iteration budget of the last pass under the objective "makespan"
#: (:func:`jaxmrta.paths.lns.shorten`), per robot arriving after the assignment's longest
#: distance, and the consecutive fruitless iterations after which it stops.
SHORTEN_ITERATIONS_PER_LATE_ROBOT = 32
SHORTEN_PATIENCE = 128

#: The last pass runs when the makespan passes the assignment's longest distance by more than
#: this many steps (one step past it is what a single wait costs).
SHORTEN_MARGIN = 1


class _GoalRows:
    """``rows[j]``: the distances to goal ``j`` on the roadmap, read on demand from a
    :class:`~jaxmrta.paths.avoidance.PathContext` (its tables' rows, no copy)."""

    def __init__(self, ctx: PathContext):
        self.ctx = ctx

    def __getitem__(self, j) -> np.ndarray:
        return self.ctx.distances(int(j), frozenset())


def _shorten(instance, ctx: PathContext, phi, paths, target: int, semantics: str,
             stats: dict, deadline: float | None = None):
    """The last pass of graph modification under the objective "makespan" with waits: when
    the makespan passes ``target`` (the initial assignment's longest distance) by more than
    :data:`SHORTEN_MARGIN`, :func:`jaxmrta.paths.lns.shorten` lowers the latest arrivals
    towards it; records ``shorten_time`` and its counters."""
    if max(len(p) - 1 for p in paths) <= target + SHORTEN_MARGIN:
        return phi, paths
    late = sum(1 for p in paths if len(p) - 1 > target)
    from ..paths.lns import shorten

    t0 = time.perf_counter()
    phi, paths = shorten(instance.roadmap.neighbour_lists, instance.starts.tolist(),
                         instance.goals.tolist(), phi, _GoalRows(ctx), paths, semantics,
                         target=target, iterations=SHORTEN_ITERATIONS_PER_LATE_ROBOT * late,
                         patience=SHORTEN_PATIENCE, deadline=deadline, events=stats)
    stats["shorten_time"] = time.perf_counter() - t0
    return phi, paths


def _fallback(instance, source: TrajectorySource, phi, paths, stuck: str, semantics: str,
              stats: dict, objective: str = "sum", deadline: float | None = None):
    """Planning with waits after graph modification stopped (``stuck`` says why), keeping
    ``objective`` and the method's ``deadline``, on the goal distances of ``source``
    (:func:`~jaxmrta.methods.centralized._goal_table`): returns ``(phi, paths, outcome)`` and
    records ``fallback`` (``"failed"`` when it failed), ``fallback_time``, ``stuck``."""
    from ..paths.fields import neighbour_lists
    from ..paths.waiting import plan_with_waits

    t1 = time.perf_counter()
    goal_vertices = instance.goals.tolist()
    dist = _goal_table(instance, source)
    completion = plan_with_waits(neighbour_lists(instance.roadmap), instance.starts.tolist(),
                                 goal_vertices, phi, dist, semantics, initial=paths,
                                 objective=objective, deadline=deadline)
    if completion.paths is None:
        stats["fallback"] = "failed"
        return (completion.phi, paths,
                Outcome(completion.status, f"{stuck}; the space-time fallback failed"))
    stats["fallback"] = completion.planner
    stats["fallback_time"] = time.perf_counter() - t1
    stats["stuck"] = stuck
    return completion.phi, completion.paths, Outcome(completion.status, completion.reason)


@dataclasses.dataclass(frozen=True)
class SpaceTime(Planning):
    """Layer 3 of :mod:`jaxmrta.paths.waiting` from the assignment's canonical trajectories
    (space-time repair, else prioritized planning with ``restarts=`` restarts, else TSWAP;
    then ``lns_iterations=`` of LNS with goal exchanges), with waits.  Complete under
    ``"stay"`` on a connected roadmap.  Reads ``D`` and ``path(i, j)`` only (``evaluation``
    ``None``: computed here from the distances rooted at the goals)."""

    restarts: int = 8
    lns_iterations: int = 60
    name: ClassVar[str] = "st"
    waits: ClassVar[bool] = True
    options: ClassVar[tuple[str, ...]] = ("restarts", "lns_iterations")

    def modules(self, options: dict) -> tuple[str, ...]:
        """The space-time planner's module."""
        return (_WAITING,)

    def run(self, name, assignment, instance, evaluation, options) -> Plan:
        """The initial assignment, then planning with waits from its canonical trajectories (class
        docstring), within the method's time limit; the plan must be collision-free unless its
        status says otherwise."""
        from ..paths.fields import neighbour_lists
        from ..paths.waiting import plan_with_waits

        semantics = options.get("semantics", "stay")
        t0 = time.perf_counter()
        if evaluation is None:
            evaluation = goal_tables(instance.roadmap, instance.starts, instance.goals)
        D = np.asarray(evaluation.D)
        a = assignment.assign(evaluation, options, Network.of(instance), name)
        phi, (lower, b) = a.phi.tolist(), a.bounds
        offer_trajectories(name, evaluation, phi, (lower, b), options,
                           "the time limit passed during space-time planning: the "
                           "assignment's trajectories")
        initial = _canonical_paths(evaluation, phi)
        t1 = time.perf_counter()
        goal_vertices, starts = instance.goals.tolist(), instance.starts.tolist()
        dist = _goal_table(instance, evaluation)
        time_limit = options.get("time_limit")
        deadline = None if time_limit is None else t0 + time_limit
        completion = plan_with_waits(neighbour_lists(instance.roadmap), starts, goal_vertices, phi,
                                     dist, semantics, initial=initial,
                                     restarts=options.get("restarts", self.restarts),
                                     lns_iterations=options.get("lns_iterations", self.lns_iterations),
                                     deadline=deadline,
                                     objective=assignment.objective_of(options)[0])
        ok = completion.paths is not None
        stats = default_stats(assign_time=t1 - t0,
                              initial_total_distance=total_distance(D, a.phi),
                              planner=completion.planner if ok else "failed",
                              plan_time=time.perf_counter() - t1)
        paths = completion.paths if ok else [[s] for s in starts]
        return make_plan(name, semantics, completion.phi, paths, lower_bound=lower,
                         makespan_lower_bound=b, status=completion.status, reason=completion.reason,
                         stats=stats, allow_wait=True, require_collision_free=True)


def spacetime_method(instance, evaluation: TrajectorySource | None, options) -> Plan:
    """``"mdta+st"``: :class:`~jaxmrta.methods.assignment.MDTA` (or the assignment of
    ``objective=``), then :class:`SpaceTime`."""
    return SpaceTime().run("mdta+st", MDTA(), instance, evaluation, options)


@dataclasses.dataclass(frozen=True)
class DecentralExecution(Planning):
    """The decentralized execution (Figure 5.1): Algorithms 5-7 per time step with the
    TSWAP handover (:func:`jaxmrta.methods.decentralized.solve_decentralized`), after the
    robots' initial assignment (a
    :class:`~jaxmrta.methods.assignment.DecentralAssignment`); the robots compute their own
    distances, trajectories and conflict rows.  Options of
    :class:`~jaxmrta.decentral.options.DecentralOptions`; ``preset``: ``(option, value)`` pairs
    used where the caller gives none (``resolution="relay"`` becomes ``"local"`` under
    ``"vanish"``, where no robot parks on a plan)."""

    preset: tuple[tuple[str, object], ...] = ()
    name: ClassVar[str] = "gm"
    kind: ClassVar[str] = "decentralized"
    waits: ClassVar[bool] = True
    options: ClassVar[tuple[str, ...]] = DECENTRAL_OPTIONS

    def needs(self, assignment, options: dict) -> str:
        """``"nothing"``: the robots compute their own distances, trajectories and rows."""
        return "nothing"

    def modules(self, options: dict) -> tuple[str, ...]:
        """The decentralized methods' module, and the space-time planner's with ``allow_wait``."""
        return ("jaxmrta.methods.decentralized",
                *((_WAITING,) if options.get("allow_wait") else ()))

    def run(self, name, assignment, instance, evaluation, options) -> Plan:
        """Refuse an objective other than ``"sum"`` (CBAA's bids minimize the sum), apply the
        ``preset`` where the options give nothing, then
        :func:`~jaxmrta.methods.decentralized.solve_decentralized`."""
        from .decentralized import solve_decentralized

        if options.get("objective", "sum") != "sum":
            raise SolverError(f"objective {options['objective']!r} is not available for "
                              f"{name}: its assignment is CBAA with the thesis's "
                              "bids (5.7, 5.6), which minimize the sum; use mdta+gm, mdta+st "
                              "or mcta+gm")
        options = {k: v for k, v in options.items() if k != "objective"}
        if self.preset:
            stated = {k: v for k, v in options.items() if v is not None}
            options = {**dict(self.preset), **stated}
            if "resolution" not in stated and options.get("semantics") is Semantics.VANISH:
                options["resolution"] = "local"
        return solve_decentralized(instance, evaluation, options, assignment, name)


@dataclasses.dataclass(frozen=True)
class Function(Planning):
    """A method registered as one function ``fn(instance, evaluation, options) -> Plan``
    (:func:`~jaxmrta.methods.registry.register_method`), with what it declares: its
    ``planning`` (one of :data:`PLANNING`), its ``method_kind`` (one of :data:`KINDS`),
    whether it ``plans_waits`` and the ``accepted`` options."""

    fn: Callable
    planning: str = "none"
    method_kind: str = "centralized"
    plans_waits: bool = False
    accepted: frozenset = frozenset()

    @property
    def name(self) -> str:
        """The declared ``planning``."""
        return self.planning

    @property
    def kind(self) -> str:
        """The declared ``method_kind``."""
        return self.method_kind

    @property
    def waits(self) -> bool:
        """Whether the method was declared to plan waits."""
        return self.plans_waits

    @property
    def options(self) -> tuple[str, ...]:
        """The declared ``accepted`` options, sorted."""
        return tuple(sorted(self.accepted))

    def run(self, name, assignment, instance, evaluation, options) -> Plan:
        """``fn(instance, evaluation, options)``: the registered function's plan."""
        return self.fn(instance, evaluation, options)
