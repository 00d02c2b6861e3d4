"""Planning with waits (issue 6): graph modification with a wait option, a space-time
fallback, and a method complete for ``semantics="stay"`` on connected roadmaps.

Three layers, each used when the one before cannot finish:

1. **Graph modification with waits** (:func:`modify_with_waits`, methods ``"mdta+gm"`` and
   ``"mcta+gm"`` with ``allow_wait=True``).  Algorithm 3's loop over colliding pairs, with
   the six options of Table 4.1 (:func:`jaxmrta.paths.modify.evaluate_options`) and two more:

   * option 7: robot ``i`` waits one step before ``p_col``;
   * option 8: robot ``k`` waits one step before ``p_col``.

   For a first collision at time ``t`` "wait before p_col" repeats ``xi^{t-1}``: the robot
   stays on the vertex it holds at ``t - 1`` for one step and goes on along its path one step
   later (a robot already parked at ``t`` cannot take it).  Like options 1 and 2 (no edge
   removed) a wait is a candidate only if the pair no longer collides at ``p_col``; its cost
   ``J`` is the sum of the two arrival times, waits included, so a wait (``+1``) beats a
   detour (``+2`` on a grid), and ties go to the lower option number.  An edge removal or a
   goal exchange replans a robot canonically on its modified graph, dropping its waits.
   Waits do not make the loop monotone, so it is bounded by ``max_iterations``
   (default ``10 N``).

2. **Space-time repair** (:func:`repair`): when no option resolves a collision, or the bound is
   reached, the robots involved in a remaining collision are released and replanned one by one
   with :func:`jaxmrta.paths.spacetime.plan_path` (A* on (vertex, time) with waits) against every
   other robot's fixed trajectory (the first step of :func:`plan_complete`).

3. **The complete fallback** (:func:`plan_complete`): a space-time repair of given
   trajectories if any; else prioritized planning in space-time from the assignment, with
   restarts that move a failing robot to the front of the order; and if that fails, TSWAP
   (:func:`tswap`), target swapping for unlabeled path finding (Okumura and Défago, "Solving
   simultaneously target assignment and path planning efficiently with time-independent
   execution", ICAPS 2022 / AIJ 2023).  Whichever succeeds, a seeded
   large-neighbourhood search (:func:`improve`, with goal exchanges inside each group) then
   lowers the sum of costs, never raising it and never introducing a collision: a fixed
   number of iterations, then on while it keeps improving, within a time budget.  The
   planners live in :mod:`jaxmrta.paths.fallback` (repair, :func:`plan_complete`),
   :mod:`~jaxmrta.paths.prioritized`, :mod:`~jaxmrta.paths.tswap`, :mod:`~jaxmrta.paths.lns`
   and :mod:`~jaxmrta.paths.fields` (goal distances, canonical paths); their names are
   importable from here too.

Why the fallback is complete (``"stay"``, connected roadmap, distinct starts and goals):
TSWAP is (:mod:`jaxmrta.paths.tswap`, after Okumura and Défago); :func:`tswap` still bounds the
steps and :func:`plan_complete` then says so in the plan's status (never observed in the
tests).  A plan collision-free under ``"stay"`` is collision-free under ``"vanish"``, so the
fallback serves both semantics.

The method ``"mdta+st"`` is layer 3 alone from the MDTA assignment and its canonical
trajectories (``allow_wait`` implied): a space-time planner without graph modification,
complete under ``"stay"`` (``experiments/BENCHMARKS.md``, "Waiting", compares it with the
``+gm`` methods).

Plans with waits declare ``allow_wait = True`` and carry ``"sum_of_costs"`` (arrival times,
waits included) and ``"makespan"`` beside ``total_distance`` (edges travelled).  Host code
only: no JAX.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from .fallback import _colliding_robots, colliding, plan_complete, repair
from .fields import goal_distances, neighbour_lists
from .fields import shortest_path as _shortest
from .graphs import collides_at, first_collision
from .lns import improve
from .modify import (
    Candidate,
    Option,
    PathContext,
    RobotState,
    best_candidate,
    describe,
    evaluate_options,
    monitor_goal_exchanges,
)
from ..plan import Plan, default_stats
from .prioritized import _priority_order, prioritized, untangle
from .spacetime import makespan, sum_of_costs, travelled
from .tswap import tswap

__all__ = [  # the planners live in their own modules; their names stay importable here
    "WAIT_OPTIONS", "colliding", "finish_gm_with_waits", "goal_distances", "improve",
    "modify_with_waits", "neighbour_lists", "plan_complete", "prioritized", "repair",
    "solve_spacetime", "tswap", "untangle", "wait_before", "wait_candidates", "wait_plan",
    "_colliding_robots", "_priority_order", "_shortest",
]

#: The wait options beside Table 4.1: robot i (``modify = 0``) or k (``1``) waits before p_col.
WAIT_OPTIONS: tuple[Option, ...] = (
    Option(7, swap=False, modify=0),
    Option(8, swap=False, modify=1),
)


# ---------------------------------------------------------------------------------------------
# Layers 1 and 2: graph modification with a wait option, and space-time repair


def wait_before(path: Sequence[int], t: int) -> tuple[int, ...] | None:
    """``path`` with one wait on ``xi^{t-1}`` (reaching ``xi^t`` one step later); ``None``
    when the robot has arrived by ``t`` (nothing to delay) or ``t < 1``."""
    if t < 1 or t > len(path) - 1:
        return None
    return (*path[:t], path[t - 1], *path[t:])


def wait_candidates(ctx: PathContext, si: RobotState, sk: RobotState, col) -> list[Candidate]:
    """Options 7 and 8: the robot waits before ``p_col``; a candidate when the pair then no
    longer collides at ``p_col``.  ``J`` is the sum of arrival times."""
    out = []
    for option in WAIT_OPTIONS:
        target = si if option.modify == 0 else sk
        p = wait_before(target.path, col.time)
        if p is None:
            continue
        new = RobotState(target.robot, target.start, target.goal, target.removed, p)
        a, b = (new, sk) if option.modify == 0 else (si, new)
        if not collides_at(a.path, b.path, col, ctx.semantics):
            out.append(Candidate(option, a.length + b.length, a, b))
    return out


def modify_with_waits(ctx: PathContext, states: Sequence[RobotState], *,
                      initial_pairs=None, max_iterations: int | None = None,
                      deadline: float | None = None):
    """Layer 1: Algorithm 3 with options 1-8 (Table 4.1 and the two waits).

    Returns:
      ``(states, stuck, counters)``: ``stuck`` is ``None`` when no collision is left, else the
      reason it stopped; ``counters`` has ``gm_iterations``, ``edge_removals``,
      ``goal_exchanges`` and ``waits``.
    """
    states = list(states)
    N = len(states)
    max_iterations = 10 * N if max_iterations is None else max_iterations
    sem = ctx.semantics
    col_of = {}
    pairs = (initial_pairs if initial_pairs is not None
             else [(i, k) for i in range(N) for k in range(i + 1, N)])
    for i, k in pairs:
        c = first_collision(states[i].path, states[k].path, sem)
        if c is not None:
            col_of[(min(i, k), max(i, k))] = c
    visited = {tuple(s.goal for s in states)}
    n = dict(gm_iterations=0, edge_removals=0, goal_exchanges=0, waits=0)
    stuck = None
    while col_of:
        if deadline is not None and time.perf_counter() > deadline:
            stuck = "time limit reached during graph modification"
            break
        if n["gm_iterations"] >= max_iterations:
            stuck = f"graph modification stopped after {n['gm_iterations']} iterations"
            break
        (i, k), col = min(col_of.items(), key=lambda item: (item[1].time, item[0]))
        candidates = [c for c in evaluate_options(ctx, states[i], states[k], col)
                      if not any(u == v for u, v in c.state_i.removed | c.state_k.removed)]
        candidates += wait_candidates(ctx, states[i], states[k], col)
        best = best_candidate(monitor_goal_exchanges(candidates, states, i, k, visited))
        if best is None:
            stuck = f"robots {i} and {k} collide at {describe(col)} and no option 1-8 resolves it"
            break
        n["gm_iterations"] += 1
        states[i], states[k] = best.state_i, best.state_k
        if best.option.number >= 7:
            n["waits"] += 1
        elif best.removes_edge:
            n["edge_removals"] += 1
            visited = set()
        if best.exchanges_goals:
            n["goal_exchanges"] += 1
        visited.add(tuple(s.goal for s in states))
        for r in (i, k):
            for o in range(N):
                if o != r:
                    key = (min(r, o), max(r, o))
                    c = first_collision(states[key[0]].path, states[key[1]].path, sem)
                    if c is None:
                        col_of.pop(key, None)
                    else:
                        col_of[key] = c
    return states, stuck, n



# ---------------------------------------------------------------------------------------------
# Plans


def wait_plan(method: str, semantics: str, phi, paths, lower_bound: int, stats: dict, *,
              status: str = "ok", reason: str = "") -> Plan:
    """A :class:`Plan` with ``allow_wait`` and the ``sum_of_costs`` / ``makespan`` extras."""
    paths = tuple(tuple(int(v) for v in p) for p in paths)
    pairs = tuple(colliding(paths, semantics))
    if pairs and status == "ok":  # never claim collision-free falsely
        status, reason = "no_collision_free_plan", "collisions remain"
    return Plan(method=method, semantics=semantics, assignment=tuple(int(j) for j in phi),
                paths=paths, total_distance=sum(travelled(p) for p in paths), collisions=pairs,
                lower_bound=int(lower_bound), status=status, reason=reason, stats=stats,
                allow_wait=True,
                extras={"sum_of_costs": sum_of_costs(paths), "makespan": makespan(paths)})


def finish_gm_with_waits(method: str, instance, ctx: PathContext, states, *, initial_pairs,
                         lower_bound: int, stats: dict, options: dict,
                         deadline: float | None = None) -> Plan:
    """Layers 1, 2 and 3 after an initial assignment (``states`` from ``ctx``): the body of
    ``"mdta+gm"`` / ``"mcta+gm"`` with ``allow_wait=True``."""
    semantics = ctx.semantics
    t0 = time.perf_counter()
    states, stuck, counters = modify_with_waits(
        ctx, states, initial_pairs=initial_pairs, max_iterations=options.get("max_iterations"),
        deadline=deadline)
    stats = dict(stats, gm_time=time.perf_counter() - t0, **counters,
                 removed_edges=sum(len(s.removed) for s in states), fallback="none")
    phi = [s.goal for s in states]
    paths = [s.path for s in states]
    if stuck is not None:
        t1 = time.perf_counter()
        nbrs = neighbour_lists(instance.roadmap)
        gv = instance.goals.tolist()
        dist = goal_distances(instance.roadmap, gv)
        phi, full, how = plan_complete(nbrs, instance.starts.tolist(), gv, phi, dist,
                                       semantics, initial=paths)
        stats["fallback"] = how
        if full is None:
            return wait_plan(method, semantics, phi, paths, lower_bound, stats,
                             status="no_collision_free_plan",
                             reason=f"{stuck}; the space-time fallback failed")
        paths = full
        stats["fallback_time"] = time.perf_counter() - t1
        stats["stuck"] = stuck
    return wait_plan(method, semantics, phi, paths, lower_bound, stats)


def solve_spacetime(instance, evaluation, options) -> Plan:
    """Method ``"mdta+st"``: MDTA, then layer 3 from the canonical trajectories (space-time
    repair, else prioritized planning with restarts, else TSWAP; then LNS with goal
    exchanges).  Complete under ``"stay"`` on a connected roadmap (module docstring).
    ``evaluation`` is not used (it may be ``None``): distances come from the host."""
    from ..assign.hungarian import solve_mdta

    semantics = options.get("semantics", "stay")
    t0 = time.perf_counter()
    gv = instance.goals.tolist()
    starts = instance.starts.tolist()
    dist = goal_distances(instance.roadmap, gv)
    D = np.asarray(dist, dtype=np.int64)[:, starts].T  # D[i, j] = d(x_i, g_j)
    phi = solve_mdta(D).tolist()
    lower = int(D[np.arange(len(phi)), phi].sum())
    t1 = time.perf_counter()
    nbrs = neighbour_lists(instance.roadmap)
    time_limit = options.get("time_limit")
    deadline = None if time_limit is None else t0 + time_limit
    initial = [_shortest(nbrs, dist[j], s) for s, j in zip(starts, phi, strict=True)]
    phi, paths, how = plan_complete(nbrs, starts, gv, phi, dist, semantics, initial=initial,
                                    restarts=options.get("restarts", 8),
                                    lns_iterations=options.get("lns_iterations", 60),
                                    deadline=deadline)
    stats = default_stats(assign_time=t1 - t0, initial_total_distance=lower,
                          planner=how, plan_time=time.perf_counter() - t1)
    if paths is None:
        base = [[s] for s in starts]  # nothing better to show
        return wait_plan("mdta+st", semantics, phi, base, lower, stats,
                         status="no_collision_free_plan",
                         reason="TSWAP exceeded its step bound")
    return wait_plan("mdta+st", semantics, phi, paths, lower, stats)
