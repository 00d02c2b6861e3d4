"""The centralized methods (Section 4.4, Figure 4.4): an assignment, then graph modification
or space-time planning; each returns its :class:`~jaxmrta.plan.Plan` through
:func:`jaxmrta.plan.make_plan`.

A method receives the instance, what it declared it needs (see :mod:`jaxmrta.solve`) and its
options:

* ``"conflicts"``: a host :class:`~jaxmrta.types.Evaluation` (``D``, ``paths``, ``A``);
* ``"trajectories"``: an object with ``D`` and ``path(i, j)``, the canonical trajectory
  ``xi_ij`` (:class:`~jaxmrta.paths.graphs.GoalTables`, or
  :class:`~jaxmrta.paths.graphs.EvaluationTables` over a given Evaluation).

Solvers return results with a :class:`~jaxmrta.status.Status` (:class:`MctaResult`,
:class:`ModifyResult`, ...); the plan's status follows from them here.
"""

from __future__ import annotations

import time

import numpy as np

from .assign.hungarian import lower_bound, solve_mdta, total_distance
from .paths.graphs import collisions, goal_tables, trajectory_tables
from .paths.modify import TABLE_4_1, WAIT_OPTIONS, PathContext, modify_graphs
from .plan import Plan, default_stats, make_plan
from .status import Status

#: ``mcta_status`` stat values (as studies have stored them) of each MCTA result status.
MCTA_STATUS_NAMES = {Status.OK: "optimal", Status.TIME_LIMIT: "time_limit",
                     Status.NO_COLLISION_FREE_PLAN: "infeasible"}


def _canonical_paths(tables, phi) -> list[tuple[int, ...]]:
    """``xi_{i, phi_i}`` for every robot."""
    tables = trajectory_tables(tables)
    return [tables.path(i, int(j)) for i, j in enumerate(phi)]


def _initial_pairs(evaluation, phi, paths, semantics: str) -> list[tuple[int, int]]:
    """The colliding pairs of the chosen trajectories: from the conflict graph's bits when the
    evaluation holds them, else by the occupancy check."""
    if hasattr(evaluation, "assignment_conflicts"):
        i, k = np.nonzero(np.triu(np.asarray(evaluation.assignment_conflicts(phi)), 1))
        return list(zip(i.tolist(), k.tolist(), strict=True))
    return [(i, k) for i, k, _ in collisions(paths, semantics)]


def _trajectory_conflicts(tables, semantics: str):
    """``conflicts(phi) -> bool[N, N]``: ``A[i, phi_i, k, phi_k]`` (eq. 4.19) from the
    trajectories ``xi_{i, phi_i}`` by the occupancy check, without the conflict graph."""
    tables = trajectory_tables(tables)

    def conflicts(phi) -> np.ndarray:
        phi = np.asarray(phi)
        out = np.zeros((len(phi), len(phi)), dtype=bool)
        for i, k, _ in collisions(_canonical_paths(tables, phi), semantics):
            if phi[i] != phi[k]:
                out[i, k] = out[k, i] = True
        return out

    return conflicts


def _initial(method: str, evaluation, options) -> tuple[np.ndarray, dict, Status, str]:
    """The initial assignment: ``(phi, stats, status, reason)``."""
    D = np.asarray(evaluation.D)
    t0 = time.perf_counter()
    stats = {}
    status, reason = Status.OK, ""
    if method == "mdta":
        phi = solve_mdta(D)
    elif method == "rmcta":
        from .kernels.relaxed import max_conflict_pairs, relaxed_mcta

        A = np.asarray(evaluation.A, dtype=bool)
        phi0 = solve_mdta(D)
        phi, n_collisions, _ = relaxed_mcta(D, A, phi0.astype(np.int32),
                                            max_pairs=max_conflict_pairs(A),
                                            steps=int(options.get("relaxed_steps") or 150))
        phi = np.asarray(phi, dtype=np.int64)
        stats.update(relaxed_collisions=int(n_collisions))
    else:
        from .assign.mcta import solve_mcta

        lazy = options.get("formulation") in (None, "lazy")
        if lazy and hasattr(evaluation, "assignment_conflicts"):
            given = dict(conflicts=lambda phi: np.asarray(evaluation.assignment_conflicts(phi)))
        elif hasattr(evaluation, "bits"):
            given = dict(A=np.asarray(evaluation.A, dtype=bool))
        else:  # the lazy formulation from the chosen trajectories alone
            given = dict(conflicts=_trajectory_conflicts(evaluation, options["semantics"]))
        r = solve_mcta(D, formulation=options.get("formulation"),
                       time_limit=options.get("time_limit"), **given)
        phi = r.phi
        stats.update(ilp_build_time=r.build_time, ilp_solve_time=r.solve_time,
                     mip_gap=r.mip_gap, ilp_rounds=r.rounds,
                     mcta_status=MCTA_STATUS_NAMES[r.status], formulation=r.formulation)
        if r.status == Status.TIME_LIMIT:
            status, reason = r.status, "MCTA stopped at the time limit (best assignment found)"
        elif r.status == Status.NO_COLLISION_FREE_PLAN:
            status = r.status
            reason = "the conflict-free program (B.6) is infeasible: every assignment collides"
    stats["assign_time"] = time.perf_counter() - t0
    return phi, stats, status, reason


def assignment_method(name: str):
    """``"mdta"``, ``"mcta"``, ``"rmcta"``: the assignment's canonical trajectories, which
    may collide."""

    def run(instance, evaluation, options) -> Plan:
        D = np.asarray(evaluation.D)
        phi, stats, status, reason = _initial(name, evaluation, options)
        paths = _canonical_paths(evaluation, phi)
        pairs = _initial_pairs(evaluation, phi, paths, options["semantics"])
        stats = default_stats(initial_total_distance=total_distance(D, phi),
                              initial_collisions=len(pairs), **stats)
        return make_plan(name, options["semantics"], phi, paths, lower_bound=lower_bound(D),
                         status=status, reason=reason, stats=stats)

    return run


def gm_method(name: str, initial: str):
    """``"<initial>+gm"``: the initial assignment, then Algorithm 3 (:func:`modify_graphs`);
    with ``allow_wait`` options 7 and 8 too, and the complete fallback
    (:func:`jaxmrta.paths.complete.plan_complete`) when graph modification stops short."""

    def run(instance, evaluation, options) -> Plan:
        D = np.asarray(evaluation.D)
        t_start = time.perf_counter()
        semantics = options["semantics"]
        phi, stats, status, reason = _initial(initial, evaluation, options)
        ctx = PathContext(instance.roadmap.neighbours, instance.starts, instance.goals,
                          evaluation, semantics)
        states = [ctx.state(i, int(j)) for i, j in enumerate(phi)]
        pairs = _initial_pairs(evaluation, phi, [s.path for s in states], semantics)
        stats = default_stats(initial_total_distance=total_distance(D, phi),
                              initial_collisions=len(pairs), **stats)
        time_limit = options.get("time_limit")
        deadline = None if time_limit is None else t_start + time_limit
        allow_wait = bool(options.get("allow_wait"))
        objective = options.get("objective") or "sum"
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
        gm_status, gm_reason = res.status, res.reason
        if allow_wait:
            stats["fallback"] = "none"
            if gm_status != Status.OK:
                phi, paths, gm_status, gm_reason = _complete(instance, phi, paths, res.reason,
                                                             semantics, stats, objective)
        if gm_status != Status.OK:
            status, reason = gm_status, gm_reason
        elif status == Status.NO_COLLISION_FREE_PLAN:  # (B.6) infeasible, but GM succeeded
            status, reason = Status.OK, ""
        return make_plan(name, semantics, phi, paths, lower_bound=lower_bound(D),
                         status=status, reason=reason, stats=stats, allow_wait=allow_wait,
                         require_collision_free=True)

    return run


def _complete(instance, phi, paths, stuck: str, semantics: str, stats: dict,
              objective: str = "sum"):
    """The complete fallback after graph modification stopped (``stuck`` says why), keeping
    ``objective``: returns ``(phi, paths, status, reason)`` and records ``fallback``,
    ``fallback_time``, ``stuck``."""
    from .paths.complete import neighbour_lists, plan_complete
    from .paths.graphs import distances_from_goals

    t1 = time.perf_counter()
    gv = instance.goals.tolist()
    dist = distances_from_goals(instance.roadmap, gv)
    phi, full, how = plan_complete(neighbour_lists(instance.roadmap), instance.starts.tolist(),
                                   gv, phi, dist, semantics, initial=paths, objective=objective)
    stats["fallback"] = how
    if full is None:
        return (phi, paths, Status.NO_COLLISION_FREE_PLAN,
                f"{stuck}; the space-time fallback failed")
    stats["fallback_time"] = time.perf_counter() - t1
    stats["stuck"] = stuck
    return phi, full, Status.OK, ""


def spacetime_method(instance, evaluation, options) -> Plan:
    """``"mdta+st"``: MDTA, then layer 3 of :mod:`jaxmrta.paths.complete` from the canonical
    trajectories (space-time repair, else prioritized planning with restarts, else TSWAP; then
    LNS with goal exchanges).  Complete under ``"stay"`` on a connected roadmap.

    ``evaluation`` needs ``D`` and ``path(i, j)`` only (``None``: computed here from the
    distances rooted at the goals)."""
    from .paths.complete import neighbour_lists, plan_complete
    from .paths.graphs import distances_from_goals

    semantics = options.get("semantics", "stay")
    t0 = time.perf_counter()
    if evaluation is None:
        evaluation = goal_tables(instance.roadmap, instance.starts, instance.goals)
    D = np.asarray(evaluation.D)
    phi = solve_mdta(D).tolist()
    lower = total_distance(D, phi)
    initial = _canonical_paths(evaluation, phi)
    t1 = time.perf_counter()
    gv, starts = instance.goals.tolist(), instance.starts.tolist()
    dist = distances_from_goals(instance.roadmap, gv)
    time_limit = options.get("time_limit")
    deadline = None if time_limit is None else t0 + time_limit
    phi, paths, how = plan_complete(neighbour_lists(instance.roadmap), starts, gv, phi, dist,
                                    semantics, initial=initial,
                                    restarts=options.get("restarts", 8),
                                    lns_iterations=options.get("lns_iterations", 60),
                                    deadline=deadline,
                                    objective=options.get("objective") or "sum")
    stats = default_stats(assign_time=t1 - t0, initial_total_distance=lower,
                          planner=how, plan_time=time.perf_counter() - t1)
    if paths is None:
        return make_plan("mdta+st", semantics, phi, [[s] for s in starts], lower_bound=lower,
                         status=Status.NO_COLLISION_FREE_PLAN,
                         reason="TSWAP exceeded its step bound", stats=stats, allow_wait=True)
    return make_plan("mdta+st", semantics, phi, paths, lower_bound=lower, stats=stats,
                     allow_wait=True, require_collision_free=True)


def brute_force_method(instance, evaluation, options) -> Plan:
    """``"brute-force"``: exact Problem 2 by exhaustive search (tiny instances)."""
    from .assign.brute_force import solve_brute_force
    from .paths.graphs import first_collision

    semantics = options["semantics"]
    D = np.asarray(evaluation.D)
    phi0 = solve_mdta(D)
    lower = total_distance(D, phi0)
    t0 = time.perf_counter()
    r = solve_brute_force(instance.roadmap, instance.starts.tolist(), instance.goals.tolist(),
                          lambda p, q: first_collision(p, q, semantics) is not None)
    paths0 = _canonical_paths(evaluation, phi0)
    pairs0 = _initial_pairs(evaluation, phi0, paths0, semantics)
    stats = default_stats(assign_time=time.perf_counter() - t0, initial_total_distance=lower,
                          initial_collisions=len(pairs0), search_nodes=r.nodes,
                          simple_paths=r.n_paths)
    if r.phi is None:
        return make_plan("brute-force", semantics, phi0, paths0, lower_bound=lower,
                         status=Status.NO_COLLISION_FREE_PLAN,
                         reason="exhaustive search: no assignment and simple paths (no waiting) "
                                "are pairwise collision-free", stats=stats)
    return make_plan("brute-force", semantics, r.phi, r.paths, lower_bound=lower, stats=stats,
                     require_collision_free=True)
