"""The method registry: ``jaxmrta.solve(instance, "mdta+gm", ...) -> Plan``.

Each name is an alias for a :class:`Method`, a pair of stages: an assignment
(:mod:`jaxmrta.methods.assignment`: ``MDTA()``, ``MCTA()``, ``DecentralMCTA()``, ...) and a
planning stage (:mod:`jaxmrta.methods.planning`: ``NoPlanning()``, ``GraphModification()``,
``SpaceTime()``, ``DecentralExecution()``), with a label and a colour for figures.  What a
caller would otherwise parse from the name follows from the stages: what the method needs,
which options it takes, its kind (centralized or decentralized), whether it takes waits and
what a worker imports to warm up.  The built-in aliases are registered in
:mod:`jaxmrta.methods.builtin`; a new method is one :func:`register` (a pair of stages) or
:func:`register_method` (one function).

Methods (Section 4.4, Figure 4.4, Chapter 5):

==================  =========================================================================
``"mdta"``          MDTA (Hungarian, eq. B.1); the trajectories may collide.
``"mcta"``          MCTA (Section 4.2) on HiGHS; may collide when no assignment avoids it.
``"mdta+gm"``       MDTA, then local graph modification (Algorithms 3, 4).
``"mcta+gm"``       MCTA, then local graph modification.
``"brute-force"``   exact Problem 2 for tiny instances (Algorithm 2's goal).
``"rmcta"``         relaxed MCTA (:mod:`jaxmrta.kernels.relaxed`); ``"rmcta+gm"`` then
                    graph modification.
``"mdta+st"``       MDTA, then space-time planning with waits (:mod:`jaxmrta.paths.waiting`);
                    complete under ``"stay"``.  ``allow_wait=True`` on the ``+gm`` methods
                    adds wait options and, where graph modification gives up, a fallback
                    that is complete under ``"stay"``: planning with waits on the
                    centralized ones, the TSWAP handover on the decentralized ones.
``"dec-mdta+gm"``   decentralized methods (Chapter 5), from :mod:`jaxmrta.methods.decentralized`;
``"dec-mcta+gm"``   they need ``rcom=``.
``"dec-random+gm"``
==================  =========================================================================

``"dec-auction+relay"`` is the decentralized configuration for large teams (beyond the
thesis): ``dec-mdta+gm`` with ``assignment="auction"`` (``auction_epsilon=0.25``,
``balance=0.05``), ``balance_exchanges=True``, ``resolution="relay"`` (``"local"`` under
``"vanish"``) and waits (:data:`FIELD_PRESET`); options given override it.

``objective=`` (``"sum"``, the default, or ``"makespan"``; ``slack=`` with the latter, see
:mod:`jaxmrta.assign.objectives`) picks the initial assignment of ``mdta``, ``mdta+gm``,
``mdta+st``, ``mcta`` and ``mcta+gm``; the decentralized methods take only ``"sum"`` (their
CBAA bids, 5.7 and 5.6, are the thesis's); ``rmcta`` and ``brute-force`` take none.

A method runs as ``Method.fn(instance, evaluation, options) -> Plan`` (``evaluation`` a
:class:`~jaxmrta.source.TrajectorySource`, or ``None``); ``options`` is a dict
holding ``semantics``, ``time_limit``, ``formulation`` and the keyword options given to
:func:`solve`.  It accepts the options of its stages (:func:`solve` rejects any other with
:class:`SolverError`) and needs what its stages need (:data:`NEEDS`):

``"conflicts"``
    (``rmcta``, ``brute-force``, MCTA with a full-graph formulation) the full conflict graph:
    a host :class:`~jaxmrta.types.Evaluation` with ``D``, ``paths`` and the packed ``A`` from
    the kernels.  Refused when ``A`` (``N^4`` bytes) would exceed
    :data:`jaxmrta.limits.CONFLICT_GRAPH_BUDGET`.
``"trajectories"``
    (``mdta``, ``mdta+gm``, ``mdta+st``, MCTA with the lazy formulation) only ``D`` and the
    chosen canonical trajectories: a
    :class:`~jaxmrta.paths.tables.GoalTables` from one breadth-first search per goal
    (``N x V`` distances, trajectories on demand); no kernel runs, no ``A`` and no ``V x V``
    table is built; the lazy MCTA finds the conflicts among the trajectories each of its
    programs uses by the occupancy check.  A caller's Evaluation serves as well (its
    ``D`` and ``paths``).
``"nothing"``
    (the decentralized methods) ``evaluation`` stays ``None`` unless the caller passes one:
    each robot computes its own distances, trajectories and conflict rows (Chapter 5).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

import numpy as np

from .. import deadline, limits
from ..assign.objectives import check_objective
from ..deadline import before
from ..errors import SolverError, TimeLimitError
from ..inputs.instance import Instance
from ..paths.tables import goal_tables
from ..plan import Plan
from ..semantics import Semantics
from ..source import TrajectorySource
from . import centralized
from .assignment import NEEDS, OBJECTIVE_OPTIONS, Declared
from .catalog import (
    METHODS,
    Method,
    MethodFn,
    _check_name,
    is_decentralized,
    method_label,
    register,
)
from .planning import DECENTRAL_OPTIONS, FIELD_PRESET, KINDS, PLANNING, Function

__all__ = ["DECENTRAL_OPTIONS", "FIELD_PRESET", "GRACE", "KINDS", "METHODS", "MIN_TIME_LEFT",
           "NEEDS", "OBJECTIVE_OPTIONS", "PLANNING", "Method", "is_decentralized",
           "mdta_conflicts", "method_label", "method_needs", "register", "register_method",
           "solve", "trajectory_source"]

#: Seconds a method still gets under ``time_limit`` when computing the evaluation used it up:
#: enough for MCTA to return its best incumbent or for graph modification to stop cleanly.
MIN_TIME_LEFT: float = 0.05

#: Seconds past ``time_limit`` that :func:`solve` waits for a method that has not returned
#: (its stages stop at the limit and build their plan) before it answers with the method's
#: best plan so far (:func:`jaxmrta.deadline.offer`), built in the remaining time.
GRACE: float = 0.5


def register_method(name: str, fn: MethodFn, options=(), *, formulation: bool = False,
                    needs: str | Callable[[dict], str] = "conflicts",
                    kind: str = "centralized", waits: bool = False, label: str | None = None,
                    colour: str | None = None, initial: str = "",
                    planning: str = "none", replace: bool = False) -> Method:
    """Register a method given as one function (or, with ``replace=True``, replace one) and
    return its :class:`Method`: a :class:`~jaxmrta.methods.assignment.Declared` assignment
    and a :class:`~jaxmrta.methods.planning.Function` planner holding what it declares.

    ``name`` is a non-empty string, ``fn`` a callable ``(instance, evaluation, options) ->
    Plan``; ``options`` the keyword options it accepts; ``formulation`` whether it takes
    ``formulation=``; ``needs`` is one of :data:`NEEDS` or a function of the options dict
    that returns one; ``kind`` one of :data:`KINDS`; ``planning`` one of :data:`PLANNING`;
    ``waits`` adds ``allow_wait`` to the accepted options; ``initial`` defaults to ``name``.

    Raises:
      SolverError: one line: an empty or non-string name, a name already registered without
        ``replace=True``, an ``fn`` that is not callable, an unknown need, kind or planning.
    """
    _check_name(name, replace)
    if not callable(fn):
        raise SolverError(f"method {name!r}: fn must be callable (instance, evaluation, "
                          f"options) -> Plan, got {type(fn).__name__}")
    if isinstance(needs, str) and needs not in NEEDS:
        raise SolverError(f"unknown need {needs!r}: use one of {', '.join(NEEDS)}")
    if kind not in KINDS:
        raise SolverError(f"unknown method kind {kind!r}: use one of {', '.join(KINDS)}")
    if planning not in PLANNING:
        raise SolverError(f"unknown planning {planning!r}: use one of {', '.join(PLANNING)}")
    return register(name, Declared(initial or name, needs, formulation),
                    Function(fn, planning, kind, waits, frozenset(options)),
                    label=label, colour=colour, replace=replace)


def _check_evaluation(instance: Instance, evaluation: TrajectorySource,
                      needs: str) -> TrajectorySource:
    """A caller's trajectory source (a host :class:`~jaxmrta.types.Evaluation` or
    :class:`~jaxmrta.paths.tables.GoalTables`), checked against the instance: ``D`` of
    ``N x N`` (of :class:`~jaxmrta.paths.tables.LazyGoalTables`, its robots and goals,
    without building ``D``), the robots' starts, and the conflict graph when the method needs
    it."""
    N = instance.n_robots
    try:
        if hasattr(evaluation, "entries_within"):  # distances served near the goals
            shape = (evaluation.n_robots, len(evaluation.goals))  # (its D stays unbuilt)
        else:
            shape = np.shape(evaluation.D)
        starts, full = np.asarray(evaluation.starts), evaluation.has_conflict_graph
    except AttributeError:
        raise SolverError("evaluation must be a TrajectorySource of this instance (an "
                          "Evaluation or GoalTables), got "
                          f"{type(evaluation).__name__}") from None
    if tuple(shape) != (N, N):
        raise SolverError(f"evaluation D {list(shape)} does not fit an instance of {N} robots "
                          "(pass one deployment, not a batch)")
    if needs == "conflicts" and not full:
        raise SolverError("this method needs the conflict graph: the evaluation has no A")
    if not np.array_equal(starts, instance.starts):
        raise SolverError("evaluation does not belong to this instance: its paths start elsewhere")
    return evaluation


def method_needs(method: str, options: dict | None = None) -> str:
    """What ``method`` needs (one of :data:`NEEDS`) with these options (``formulation`` among
    them for MCTA); :class:`SolverError` for an unknown method."""
    if method not in METHODS:
        raise SolverError(f"unknown method {method!r}: use one of {', '.join(METHODS)}")
    return METHODS[method].needs_for(dict(options or {}))


def trajectory_source(instance: Instance, needs: str, semantics: str = "vanish",
                      deadline: float | None = None, *,
                      needed_by: str = "this computation") -> TrajectorySource | None:
    """What a method that needs ``needs`` (one of :data:`NEEDS`) reads, computed: nothing
    (``None``) for ``"nothing"``; :class:`~jaxmrta.paths.tables.GoalTables` on the host for
    ``"trajectories"``; the kernels' host :class:`~jaxmrta.types.Evaluation` (``D``, paths,
    packed ``A``) for ``"conflicts"``, refused above
    :data:`jaxmrta.limits.CONFLICT_GRAPH_BUDGET` (``needed_by`` names the asker in the
    refusal).  :func:`solve` and the study runner compute every source here.

    ``deadline`` (``time.perf_counter()``): the goal tables stop with
    :class:`~jaxmrta.errors.TimeLimitError` past it (nothing to plan from); the kernels'
    evaluation is ``None`` when it has not finished by then (:func:`jaxmrta.deadline.before`).
    """
    if needs == "nothing":
        return None
    if needs == "trajectories":
        return goal_tables(instance.roadmap, instance.starts, instance.goals, deadline, lazy=True)
    if needs != "conflicts":
        raise SolverError(f"unknown need {needs!r}: use one of {', '.join(NEEDS)}")
    limits.check_conflict_graph(instance.n_robots, needed_by=needed_by)

    def work() -> TrajectorySource:
        from ..evaluation import evaluate  # imports JAX: part of the evaluation's time

        return evaluate(instance.roadmap, instance.starts, instance.goals, semantics).to_numpy()

    return before(deadline, work)


def solve(instance: Instance, method: str, *, semantics: str = "vanish",
          time_limit: float | None = None, evaluation: TrajectorySource | None = None,
          formulation: str | None = None, **options) -> Plan:
    """Plan with ``method`` (see the module docstring) under ``semantics``.

    Args:
      instance: the :class:`~jaxmrta.inputs.instance.Instance`.
      method: a name in :data:`METHODS`.
      semantics: ``"vanish"`` (Algorithm 1 as written) or ``"stay"``.
      time_limit: seconds for the whole call, evaluation included (MCTA's integer program
        and graph modification get what computing the evaluation left, at least
        :data:`MIN_TIME_LEFT`).  Each stage that looks at the clock stops at the limit: the
        distance tables, HiGHS, graph modification, the fallback.  The call itself runs in a
        worker thread (:func:`jaxmrta.deadline.within`) and returns by the limit plus
        :data:`GRACE` and the time to build a plan, whatever stage it is in (compiling the
        kernels, a dense assignment, HiGHS between its checks, passing a large model): with
        the method's plan when it has ended, else with its best plan so far, status
        ``"time_limit"`` (the trajectories of the assignment it had: MDTA's while MCTA ran,
        the initial assignment's while graph modification ran), else
        :class:`~jaxmrta.errors.TimeLimitError` naming the stage.  When the kernels'
        conflict graph is not ready by the limit, the plan is MDTA's canonical trajectories
        (:func:`jaxmrta.methods.centralized.evaluation_timed_out`).  Abandoned work finishes in the
        background (:mod:`jaxmrta.deadline`).  ``None``: no limit, no thread.
      evaluation: a :class:`~jaxmrta.source.TrajectorySource` of this instance under this
        semantics: a host :class:`~jaxmrta.types.Evaluation` (``D``, ``paths``, ``A``) or
        :class:`~jaxmrta.paths.tables.GoalTables`; when ``None`` only what the method needs
        is computed (module docstring).
      formulation: MCTA formulation (``"lazy-cliques"`` default, ``"lazy"``, ``"adjacency"``,
        ``"incidence"``, ``"product"``, ``"conflict-free"``), for the MCTA methods only.
      objective, slack (in ``options``): the assignment objective (module docstring).
      **options: method options, e.g. ``max_iterations=`` (graph modification), ``rcom=``
        (decentralized methods).

    Returns:
      A :class:`~jaxmrta.plan.Plan`; ``stats["wall_time"]`` covers the whole call except
      computing ``evaluation``; when :func:`solve` computed it, ``stats["evaluation_time"]``
      gives that time (the decentralized methods, which compute their own, count it in
      ``wall_time``: each robot's share is part of the thesis's execution time).
      ``stats["total_time"]`` is the whole call's wall-clock time, ``stats["cpu_time"]`` its
      processor time (all threads).

    Raises:
      TimeLimitError: the time limit passed before the method had a plan (the distance
        tables or the first assignment not computed yet).
      SolverError: unknown method (the message lists them), an MCTA method above
        :data:`jaxmrta.assign.mcta.MAX_N` robots, unknown option, unknown
        objective (the message lists them), bad evaluation, a conflict graph above
        :data:`jaxmrta.limits.CONFLICT_GRAPH_BUDGET`.
      SemanticsError: unknown semantics.
    """
    if not isinstance(instance, Instance):
        raise SolverError(f"solve takes an Instance (jaxmrta.make_instance, load_instance), "
                          f"got {type(instance).__name__}")
    entry = _check_call(method, semantics, time_limit, formulation, options)
    entry.check(instance)  # MCTA: refused above its size before any work
    opts = dict(options, semantics=Semantics.parse(semantics), time_limit=time_limit,
                formulation=formulation)
    needs = entry.needs_for(opts)
    if evaluation is not None:
        evaluation = _check_evaluation(instance, evaluation, needs)
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    extra: dict = {}
    if time_limit is None:
        return _run(instance, method, entry, evaluation, opts, needs, t0, cpu0, extra)
    call = deadline.within(t0 + time_limit + GRACE, lambda: _run(
        instance, method, entry, evaluation, opts, needs, t0, cpu0, extra))
    if call.finished:
        return call.result()
    if call.best is None:
        raise TimeLimitError(f"the time limit passed {call.stage} (limit {time_limit:g} s): "
                             "no plan")
    plan = call.best()
    stats = dict(plan.stats, **extra)
    stats["wall_time"] = time.perf_counter() - t0 - stats.get("evaluation_time", 0.0)
    return dataclasses.replace(plan, stats=_with_totals(stats, t0, cpu0))


def _run(instance: Instance, method: str, entry: Method, evaluation, opts: dict, needs: str,
         t0: float, cpu0: float, extra: dict) -> Plan:
    """:func:`solve` from its checked arguments; ``t0`` and ``cpu0`` the call's start (wall
    clock and processor time), from which ``opts["time_limit"]`` counts; ``extra`` receives
    the ``evaluation_time`` stat."""
    time_limit = opts["time_limit"]
    if evaluation is None:
        deadline.stage("while the distance tables were computed" if needs == "trajectories"
                       else "while the kernels computed the conflict graph")
        limit_at = None if time_limit is None else t0 + time_limit
        evaluation = trajectory_source(instance, needs, opts["semantics"], limit_at,
                                       needed_by=f"method {method!r}")
        extra["evaluation_time"] = time.perf_counter() - t0
        if time_limit is not None:  # the limit bounds the whole call, evaluation included
            opts["time_limit"] = max(time_limit - extra["evaluation_time"], MIN_TIME_LEFT)
        if evaluation is None and needs == "conflicts":
            plan = centralized.evaluation_timed_out(instance, method, opts, time_limit,
                                                    entry.assignment.objective_of(opts))
            stats = dict(plan.stats, **extra, wall_time=time.perf_counter() - t0)
            return dataclasses.replace(plan, stats=_with_totals(stats, t0, cpu0))
    t1 = time.perf_counter()
    deadline.stage("while the initial assignment was computed")
    plan = entry.fn(instance, evaluation, opts)
    stats = dict(plan.stats, **extra)
    stats["wall_time"] = time.perf_counter() - t1
    return dataclasses.replace(plan, stats=_with_totals(stats, t0, cpu0))


def _with_totals(stats: dict, start: float, cpu0: float) -> dict:
    """``stats`` with the whole call's ``total_time`` (wall clock: the evaluation or distance
    tables, which ``wall_time`` leaves out, and the method) and ``cpu_time`` (this process's
    processor seconds over the call, every thread counted: the tables' searches run on several
    cores at once)."""
    return dict(stats, total_time=time.perf_counter() - start,
                cpu_time=time.process_time() - cpu0)


def _check_call(method: str, semantics: str, time_limit, formulation, options) -> Method:
    """The :class:`Method` of a :func:`solve` call whose arguments it takes; else
    :class:`SolverError` (or :class:`SemanticsError`) naming what is wrong."""
    if method not in METHODS:
        raise SolverError(f"unknown method {method!r}: use one of {', '.join(METHODS)}")
    Semantics.parse(semantics)
    entry = METHODS[method]
    if formulation is not None and not entry.formulation:
        raise SolverError(f"method {method!r} takes no formulation (only the MCTA methods do)")
    unknown = sorted(k for k in options if k not in entry.options)
    if options.get("allow_wait") and not entry.waits:
        takers = ", ".join(m for m, e in METHODS.items() if e.waits and not e.decentralized)
        raise SolverError(f"allow_wait is not implemented for {method!r} (use {takers})")
    for flag in ("allow_wait", "unsafe_rcom"):
        if flag in options and not isinstance(options[flag], bool | np.bool_):
            raise SolverError(f"{flag} must be True or False, got {options[flag]!r:.40}")
    if "objective" in options or "slack" in options:
        check_objective(options.get("objective", "sum"), options.get("slack"))
    unknown = [k for k in unknown if not ((k == "allow_wait" and not options[k])
                                          or (k == "objective" and options[k] == "sum"))]
    if unknown:
        accepted = entry.options | ({"formulation"} if entry.formulation else set())
        accepted = ", ".join(sorted(accepted)) or "none"
        raise SolverError(f"method {method!r} does not take option(s) {', '.join(unknown)} "
                          f"(accepted: {accepted})")
    if time_limit is not None and (isinstance(time_limit, bool)
                                   or not isinstance(time_limit, int | float | np.number)
                                   or not 0 < time_limit < float("inf")):
        raise SolverError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
    return entry


def mdta_conflicts(instance: Instance, semantics: str = "vanish") -> tuple[dict, list]:
    """The conflict summary of an instance and the MDTA trajectories: ``(summary, paths)``.

    ``summary`` holds ``robots``, ``semantics``, ``conflict_edges`` (edges of the conflict
    graph, Section 4.2), and the MDTA assignment (eq. B.1) with its total distance and
    colliding pairs (eq. 4.20): ``mdta_assignment``, ``mdta_total_distance``,
    ``mdta_collisions``, ``mdta_colliding_pairs``.  ``paths`` are the canonical trajectories
    ``xi_{i, phi_i}``.  The conflict graph comes from the kernels, refused like a method's above
    :data:`jaxmrta.limits.CONFLICT_GRAPH_BUDGET`; its edges are counted on the packed bits.

    Raises:
      SolverError: the conflict graph above the budget; SemanticsError: unknown semantics.
    """
    from ..assign.hungarian import solve_mdta, total_distance
    from ..paths.collisions import chosen_conflicts, conflict_pairs

    semantics = Semantics.parse(semantics)
    ev = trajectory_source(instance, "conflicts", semantics, needed_by="the conflict summary")
    D = np.asarray(ev.D)
    phi = solve_mdta(D)
    pairs = conflict_pairs(chosen_conflicts(ev, phi, semantics))
    summary = {
        "robots": instance.n_robots,
        "semantics": semantics,
        "conflict_edges": sum(int(np.unpackbits(row.view(np.uint8)).sum())
                              for row in np.asarray(ev.bits)) // 2,
        "mdta_assignment": phi.tolist(),
        "mdta_total_distance": total_distance(D, phi),
        "mdta_collisions": len(pairs),
        "mdta_colliding_pairs": [[i, k] for i, k in pairs],
    }
    return summary, [list(ev.path(i, int(j))) for i, j in enumerate(phi)]
