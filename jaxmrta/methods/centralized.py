"""The centralized methods (Section 4.4, Figure 4.4): an assignment, then graph modification
or space-time planning; each returns its :class:`~jaxmrta.plan.Plan` through
:func:`jaxmrta.plan.make_plan`.

A method receives the instance, a :class:`~jaxmrta.source.TrajectorySource` holding what it
declared it needs (see :mod:`jaxmrta.methods.registry`) and its options:

* ``"conflicts"``: a host :class:`~jaxmrta.types.Evaluation` with the conflict graph;
* ``"trajectories"``: ``D`` and ``path(i, j)``, the canonical trajectory ``xi_ij``
  (:class:`~jaxmrta.paths.graphs.GoalTables`, or a given Evaluation).

Each stage ends with an :class:`~jaxmrta.status.Outcome`; :meth:`Outcome.then
<jaxmrta.status.Outcome.then>` combines them into the plan's status.

``objective=`` (:mod:`jaxmrta.assign.objectives`; ``slack=`` with it) picks the initial
assignment of the MDTA methods: ``"sum"``, the Hungarian (eq. B.1, the thesis), or
``"makespan"``, the lexicographic bottleneck assignment.  For the MCTA methods ``"makespan"``
restricts the program to the assignments whose every distance is at most ``b + slack``
(fewest collisions, then least total, among those).  Every plan states both bounds,
``lower_bound`` and ``makespan_lower_bound``, computed once with the assignment.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..assign.hungarian import solve_mdta, total_distance
from ..assign.objectives import assign, bounds, restrict
from ..assign.transshipment import Network
from ..deadline import offer, stage
from ..paths.collisions import chosen_conflicts, conflict_pairs
from ..paths.graphs import GoalTables, distances_from_goals, goal_tables
from ..paths.modify import modify_graphs
from ..paths.pair import TABLE_4_1, WAIT_OPTIONS, PathContext
from ..plan import Plan, default_stats, make_plan
from ..source import TrajectorySource
from ..status import MctaOutcome, Outcome, Status


def _goal_table(instance, source: TrajectorySource | None) -> np.ndarray:
    """``int32[N, V]`` distances rooted at the goals for the space-time layer: the table that
    ``source`` holds when it is :class:`~jaxmrta.paths.graphs.GoalTables` (widened when it is
    narrow), else one breadth-first search per goal."""
    if isinstance(source, GoalTables):
        return source.dist.astype(np.int32, copy=False)
    return distances_from_goals(instance.roadmap, instance.goals)


def _canonical_paths(source: TrajectorySource, phi) -> list[tuple[int, ...]]:
    """``xi_{i, phi_i}`` for every robot."""
    return [source.path(i, int(j)) for i, j in enumerate(phi)]


def _mcta_given(source: TrajectorySource, options) -> dict:
    """What MCTA reads, with the ``formulation`` that runs
    (:func:`jaxmrta.assign.mcta.default_formulation`): the lazy formulations'
    ``conflicts(phi)`` (from the conflict graph when held, else from the chosen trajectories;
    ``"lazy-cliques"`` also every trajectory, ``paths``), or ``A`` for the full-graph ones."""
    from ..assign.mcta import default_formulation

    formulation = default_formulation(source.D, options.get("formulation"))
    if formulation not in ("lazy", "lazy-cliques"):
        return dict(A=np.asarray(source.A, dtype=bool), formulation=formulation)
    given = {"formulation": formulation}
    if formulation == "lazy-cliques":
        given["paths"] = source.trajectory_table(range(np.asarray(source.D).shape[0]))
    return dict(given, conflicts=lambda phi: chosen_conflicts(source, phi, options["semantics"]))


#: The share of a time limit that MCTA's program gets when graph modification follows it
#: (``mcta+gm``): the rest is graph modification's, so that a program stopped at its limit
#: leaves time to resolve the collisions of its best assignment.
MCTA_SHARE: float = 0.5


def assignment_outcome(mcta: MctaOutcome | None, *, planned: bool) -> Outcome:
    """The plan-level :class:`Outcome` of the initial assignment: MCTA at its time limit is a
    ``TIME_LIMIT``; an infeasible conflict-free program (B.6) fails the assignment alone, but
    not a method that plans after it (graph modification resolves the collisions)."""
    if mcta == MctaOutcome.TIME_LIMIT:
        return Outcome(Status.TIME_LIMIT, mcta.message)
    if mcta == MctaOutcome.INFEASIBLE and not planned:
        return Outcome(Status.NO_COLLISION_FREE_PLAN, mcta.message)
    return Outcome()


def _objective(options) -> tuple[str, int | None]:
    """``(objective, slack)`` of the options (validated by :func:`jaxmrta.solve`)."""
    return options.get("objective") or "sum", options.get("slack")


def offer_trajectories(name: str, source: TrajectorySource, phi, plan_bounds: tuple[int, int],
                       options, reason: str, paths=None) -> None:
    """Offer (:func:`jaxmrta.deadline.offer`) the canonical trajectories of ``phi`` (or the
    given ``paths``, vertex tuples, waits allowed where ``options`` allow them) as
    ``name``'s plan should the time limit pass before the method returns: status
    ``"time_limit"`` with ``reason``.  The plan is built only then."""
    phi = np.array(phi, dtype=np.int64)
    semantics = options["semantics"]
    paths = None if paths is None else list(paths)

    def build() -> Plan:
        D = np.asarray(source.D)
        plan = make_plan(name, semantics, phi,
                         _canonical_paths(source, phi) if paths is None else paths,
                         lower_bound=plan_bounds[0], makespan_lower_bound=plan_bounds[1],
                         status=Status.TIME_LIMIT, reason=reason,
                         allow_wait=paths is not None and bool(options.get("allow_wait")))
        stats = default_stats(initial_total_distance=total_distance(D, phi),
                              initial_collisions=len(plan.collisions))
        return dataclasses.replace(plan, stats=stats)

    offer(build)


def _initial(method: str, source: TrajectorySource, options, network: Network,
             name: str | None = None) -> tuple[np.ndarray, dict, MctaOutcome | None,
                                              tuple[int, int]]:
    """The initial assignment: ``(phi, stats, mcta, (lower_bound, makespan_lower_bound))``
    (``mcta`` the program's outcome, for the MCTA methods); ``network`` the instance's, for
    the size rule of :func:`jaxmrta.assign.objectives.mdta`.  Before MCTA's program, the
    trajectories of the objective's assignment (MDTA for ``"sum"``; for ``"makespan"`` one
    within ``b + slack``, as MCTA's) are offered as the plan of ``name``
    (:func:`offer_trajectories`)."""
    D = np.asarray(source.D)
    t0 = time.perf_counter()
    stats = {}
    mcta = None
    objective, slack = _objective(options)
    if method == "mdta":
        a = assign(D, objective, slack, network)
        phi, plan_bounds = a.phi, (a.lower_bound, a.makespan_lower_bound)
    elif method == "rmcta":
        from ..kernels.relaxed import max_conflict_pairs, relaxed_mcta

        A = np.asarray(source.A, dtype=bool)
        phi0 = solve_mdta(D)
        phi, n_collisions, _ = relaxed_mcta(D, A, phi0.astype(np.int32),
                                            max_pairs=max_conflict_pairs(A),
                                            steps=int(options.get("relaxed_steps") or 150))
        phi = np.asarray(phi, dtype=np.int64)
        stats.update(relaxed_collisions=int(n_collisions))
    else:
        from ..assign.mcta import solve_mcta

        first = assign(D, objective, slack, network)  # where MCTA's programs start
        plan_bounds = (first.lower_bound, first.makespan_lower_bound)
        offer_trajectories(name or method, source, first.phi, plan_bounds, options,
                           "the time limit passed while MCTA's program was solved: the "
                           f"trajectories of the {objective} assignment")
        stage("while MCTA's program was solved")
        r = solve_mcta(restrict(D, objective, slack, plan_bounds[1]),
                       time_limit=options.get("time_limit"), **_mcta_given(source, options))
        phi, mcta = r.phi, r.outcome
        stats.update(ilp_build_time=r.build_time, ilp_solve_time=r.solve_time,
                     mip_gap=r.mip_gap, ilp_rounds=r.rounds, mcta_status=str(r.outcome),
                     formulation=r.formulation)
    if method == "rmcta":
        plan_bounds = bounds(D, network)
    stats["assign_time"] = time.perf_counter() - t0
    return phi, stats, mcta, plan_bounds


def evaluation_timed_out(instance, method: str, options, time_limit: float) -> Plan:
    """The plan of ``method`` when the time limit passed before the kernels' conflict graph
    was ready: the canonical trajectories of the assignment of ``objective=`` (MDTA by
    default: where MCTA and its relatives start, eq. B.1) from the host distance tables, with
    status ``"time_limit"``; their collisions are the plan's, as for a method stopped at its
    limit."""
    tables = goal_tables(instance.roadmap, instance.starts, instance.goals)
    D = np.asarray(tables.D)
    a = assign(D, *_objective(options))
    paths = _canonical_paths(tables, a.phi)
    stats = default_stats(initial_total_distance=total_distance(D, a.phi))
    return make_plan(method, options["semantics"], a.phi, paths, lower_bound=a.lower_bound,
                     makespan_lower_bound=a.makespan_lower_bound, status=Status.TIME_LIMIT,
                     reason=f"the time limit ({time_limit:g} s) passed while the kernels "
                            "computed the conflict graph: the trajectories of the "
                            f"{_objective(options)[0]} assignment", stats=stats)


def assignment_method(name: str):
    """``"mdta"``, ``"mcta"``, ``"rmcta"``: the assignment's canonical trajectories, which
    may collide."""

    def run(instance, evaluation: TrajectorySource, options) -> Plan:
        D = np.asarray(evaluation.D)
        phi, stats, mcta, (lower, b) = _initial(name, evaluation, options,
                                                Network.of(instance), name)
        paths = _canonical_paths(evaluation, phi)
        pairs = conflict_pairs(chosen_conflicts(evaluation, phi, options["semantics"], paths))
        stats = default_stats(initial_total_distance=total_distance(D, phi),
                              initial_collisions=len(pairs), **stats)
        outcome = assignment_outcome(mcta, planned=False)
        return make_plan(name, options["semantics"], phi, paths, lower_bound=lower,
                         makespan_lower_bound=b, status=outcome.status, reason=outcome.reason,
                         stats=stats)

    return run


def gm_method(name: str, initial: str):
    """``"<initial>+gm"``: the initial assignment, then Algorithm 3 (:func:`modify_graphs`);
    with ``allow_wait`` options 7 and 8 too, and the complete fallback
    (:func:`jaxmrta.paths.complete.plan_complete`) when graph modification stops short."""

    def run(instance, evaluation: TrajectorySource, options) -> Plan:
        D = np.asarray(evaluation.D)
        t_start = time.perf_counter()
        semantics = options["semantics"]
        time_limit = options.get("time_limit")
        given = options if time_limit is None else dict(options,
                                                        time_limit=MCTA_SHARE * time_limit)
        phi, stats, mcta, (lower, b) = _initial(initial, evaluation, given,
                                                Network.of(instance), name)
        offer_trajectories(name, evaluation, phi, (lower, b), options,
                           "the time limit passed during graph modification: the initial "
                           "assignment's trajectories")
        stage("during graph modification")
        ctx = PathContext(instance.roadmap.neighbours, instance.starts, instance.goals,
                          evaluation, semantics)
        states = [ctx.state(i, int(j)) for i, j in enumerate(phi)]
        pairs = conflict_pairs(chosen_conflicts(evaluation, phi, semantics, [s.path for s in states]))
        stats = default_stats(initial_total_distance=total_distance(D, phi),
                              initial_collisions=len(pairs), **stats)
        deadline = None if time_limit is None else t_start + time_limit
        allow_wait = bool(options.get("allow_wait"))
        objective = _objective(options)[0]
        t0 = time.perf_counter()
        res = modify_graphs(ctx, states, initial_pairs=pairs,
                            options=TABLE_4_1 + WAIT_OPTIONS if allow_wait else TABLE_4_1,
                            max_iterations=options.get("max_iterations"), deadline=deadline,
                            objective=objective)
        stats.update(gm_time=time.perf_counter() - t0, gm_iterations=res.iterations,
                     edge_removals=res.edge_removals, goal_exchanges=res.goal_exchanges)
        if allow_wait:
            stats["waits"] = res.waits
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
        outcome = assignment_outcome(mcta, planned=True).then(planned)
        return make_plan(name, semantics, phi, paths, lower_bound=lower,
                         makespan_lower_bound=b, status=outcome.status, reason=outcome.reason,
                         stats=stats, allow_wait=allow_wait, require_collision_free=True)

    return run


def _fallback(instance, source: TrajectorySource, phi, paths, stuck: str, semantics: str,
              stats: dict, objective: str = "sum", deadline: float | None = None):
    """The complete fallback after graph modification stopped (``stuck`` says why), keeping
    ``objective`` and the method's ``deadline``, on the goal distances of ``source``
    (:func:`_goal_table`): returns ``(phi, paths, outcome)`` and records ``fallback``
    (``"failed"`` when it failed), ``fallback_time``, ``stuck``."""
    from ..paths.complete import neighbour_lists, plan_complete

    t1 = time.perf_counter()
    gv = instance.goals.tolist()
    dist = _goal_table(instance, source)
    done = plan_complete(neighbour_lists(instance.roadmap), instance.starts.tolist(), gv, phi,
                         dist, semantics, initial=paths, objective=objective, deadline=deadline)
    if done.paths is None:
        stats["fallback"] = "failed"
        return (done.phi, paths,
                Outcome(done.status, f"{stuck}; the space-time fallback failed"))
    stats["fallback"] = done.how
    stats["fallback_time"] = time.perf_counter() - t1
    stats["stuck"] = stuck
    return done.phi, done.paths, Outcome(done.status, done.reason)


def spacetime_method(instance, evaluation: TrajectorySource | None, options) -> Plan:
    """``"mdta+st"``: MDTA (or the assignment of ``objective=``), then layer 3 of
    :mod:`jaxmrta.paths.complete` from the canonical trajectories (space-time repair, else
    prioritized planning with restarts, else TSWAP; then LNS with goal exchanges).  Complete
    under ``"stay"`` on a connected roadmap.

    ``evaluation`` needs ``D`` and ``path(i, j)`` only (``None``: computed here from the
    distances rooted at the goals)."""
    from ..paths.complete import neighbour_lists, plan_complete

    semantics = options.get("semantics", "stay")
    t0 = time.perf_counter()
    if evaluation is None:
        evaluation = goal_tables(instance.roadmap, instance.starts, instance.goals)
    D = np.asarray(evaluation.D)
    a = assign(D, *_objective(options), Network.of(instance))
    phi, lower, b = a.phi.tolist(), a.lower_bound, a.makespan_lower_bound
    offer_trajectories("mdta+st", evaluation, phi, (lower, b), options,
                       "the time limit passed during space-time planning: the assignment's "
                       "trajectories")
    initial = _canonical_paths(evaluation, phi)
    t1 = time.perf_counter()
    gv, starts = instance.goals.tolist(), instance.starts.tolist()
    dist = _goal_table(instance, evaluation)
    time_limit = options.get("time_limit")
    deadline = None if time_limit is None else t0 + time_limit
    done = plan_complete(neighbour_lists(instance.roadmap), starts, gv, phi, dist, semantics,
                         initial=initial, restarts=options.get("restarts", 8),
                         lns_iterations=options.get("lns_iterations", 60), deadline=deadline,
                         objective=_objective(options)[0])
    ok = done.paths is not None
    stats = default_stats(assign_time=t1 - t0, initial_total_distance=total_distance(D, a.phi),
                          planner=done.how if ok else "failed",
                          plan_time=time.perf_counter() - t1)
    paths = done.paths if ok else [[s] for s in starts]
    return make_plan("mdta+st", semantics, done.phi, paths, lower_bound=lower,
                     makespan_lower_bound=b, status=done.status, reason=done.reason,
                     stats=stats, allow_wait=True, require_collision_free=True)


def brute_force_method(instance, evaluation: TrajectorySource, options) -> Plan:
    """``"brute-force"``: exact Problem 2 by exhaustive search (tiny instances)."""
    from ..assign.brute_force import solve_brute_force
    from ..paths.collisions import first_collision

    semantics = options["semantics"]
    D = np.asarray(evaluation.D)
    a = assign(D)
    phi0, lower, b = a.phi, a.lower_bound, a.makespan_lower_bound
    t0 = time.perf_counter()
    r = solve_brute_force(instance.roadmap, instance.starts.tolist(), instance.goals.tolist(),
                          lambda p, q: first_collision(p, q, semantics) is not None)
    paths0 = _canonical_paths(evaluation, phi0)
    pairs0 = conflict_pairs(chosen_conflicts(evaluation, phi0, semantics, paths0))
    stats = default_stats(assign_time=time.perf_counter() - t0, initial_total_distance=lower,
                          initial_collisions=len(pairs0), search_nodes=r.nodes,
                          simple_paths=r.n_paths)
    if r.phi is None:
        return make_plan("brute-force", semantics, phi0, paths0, lower_bound=lower,
                         makespan_lower_bound=b, status=Status.NO_COLLISION_FREE_PLAN,
                         reason="exhaustive search: no assignment and simple paths (no waiting) "
                                "are pairwise collision-free", stats=stats)
    return make_plan("brute-force", semantics, r.phi, r.paths, lower_bound=lower,
                     makespan_lower_bound=b, stats=stats,
                     require_collision_free=True)
