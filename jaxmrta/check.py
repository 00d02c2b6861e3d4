"""An independent plan validator: ``check_plan(instance, plan) -> (ok, first_problem)``.

It shares no collision code with the solvers: Definition 1 comes from the plain-Python
oracle :mod:`jaxmrta.reference`, applied to the pairs that a plain-Python space-time
occupancy table (``O(N T)``, written here) names as candidates; distances come from the one
goal-rooted table (:func:`jaxmrta.paths.graphs.distances_from_goals`, ``N x V``), the
assignment bound from scipy.  No ``V x V`` table and no conflict graph is built.  In order, it
checks that

1. the assignment is a permutation of the goals;
2. there is one path per robot, starting at the robot's start and ending at its goal;
3. consecutive vertices are roadmap edges (a repeated vertex is a wait, allowed only in a plan
   that declares ``"allow_wait": true``);
4. ``total_distance`` is the number of edges travelled, ``lower_bound`` the MDTA total and
   ``loss`` their difference;
5. ``collisions`` and ``collision_free`` are exactly what Definition 1 gives under the
   semantics;
6. the plan is collision-free.

``ok`` is true when all hold; otherwise ``first_problem`` names the first that fails.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from . import reference
from .errors import PlanError
from .instance import Instance
from .paths.graphs import distances_from_goals
from .plan import Plan


def check_plan(instance: Instance, plan: Plan | Mapping, semantics: str | None = None):
    """Validate ``plan`` (a :class:`Plan` or plan JSON) for ``instance``.

    Args:
      semantics: the collision semantics to check under; default: the plan's own.

    Returns:
      ``(ok, first_problem)``: ``first_problem`` is ``""`` when ``ok``.

    Raises:
      PlanError: malformed plan JSON, or an unknown semantics.
    """
    if not isinstance(plan, Plan):
        if not isinstance(plan, Mapping):
            raise PlanError("plan JSON must be an object")
        claimed_free = plan.get("collision_free")
        claimed_loss = plan.get("loss")
        plan = Plan.from_json(plan)
    else:
        claimed_free, claimed_loss = plan.collision_free, plan.loss
    semantics = plan.semantics if semantics is None else semantics
    if semantics not in ("vanish", "stay"):
        raise PlanError(f"unknown semantics {semantics!r}: use 'vanish' or 'stay'")
    N = instance.n_robots
    starts = instance.starts.tolist()
    goals = instance.goals.tolist()
    edges = {(int(u), int(v)) for u, v in np.asarray(instance.roadmap.edges).reshape(-1, 2)}
    V = instance.roadmap.n_vertices

    phi = list(plan.assignment)
    if len(phi) != N:
        return False, f"assignment has {len(phi)} entries for {N} robots"
    if sorted(phi) != list(range(N)):
        bad = next((j for j in phi if not 0 <= j < N), None)
        if bad is not None:
            return False, f"assignment names goal {bad}, out of range 0..{N - 1}"
        dup = next(j for j in phi if phi.count(j) > 1)
        return False, f"assignment is not a permutation: goal {dup} is assigned twice"
    if len(plan.paths) != N:
        return False, f"plan has {len(plan.paths)} paths for {N} robots"
    travelled = 0
    for i, path in enumerate(plan.paths):
        if not path:
            return False, f"path of robot {i} is empty"
        for v in path:
            if not 0 <= v < V:
                return False, f"path of robot {i} visits vertex {v}, out of range 0..{V - 1}"
        if path[0] != starts[i]:
            return False, f"path of robot {i} starts at {path[0]}, not at its start {starts[i]}"
        g = goals[phi[i]]
        if path[-1] != g:
            return False, (f"path of robot {i} ends at {path[-1]}, not at its goal {phi[i]} "
                           f"(vertex {g})")
        for t in range(len(path) - 1):
            u, v = path[t], path[t + 1]
            if u == v:
                if not plan.allow_wait:
                    return False, (f"robot {i} waits at vertex {u} at t = {t}, but the plan "
                                   "does not declare allow_wait")
                continue
            if (min(u, v), max(u, v)) not in edges:
                return False, f"robot {i} moves {u} -> {v} at t = {t}: not a roadmap edge"
            travelled += 1
    if plan.total_distance != travelled:
        return False, (f"total_distance is {plan.total_distance} but the paths travel "
                       f"{travelled} edges")
    D = distances_from_goals(instance.roadmap, goals)[:, np.asarray(starts)].T
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(D)
    mdta = int(D[rows, cols].sum())
    if plan.lower_bound != mdta:
        return False, f"lower_bound is {plan.lower_bound} but the MDTA total is {mdta}"
    if claimed_loss is not None and claimed_loss != travelled - mdta:
        return False, f"loss is {claimed_loss} but total_distance - lower_bound is {travelled - mdta}"
    paths = [list(p) for p in plan.paths]
    actual = [(i, k) for i, k in _candidate_pairs(paths, semantics)
              if reference.collide(paths[i], paths[k], semantics)]
    claimed = sorted((min(i, k), max(i, k)) for i, k in plan.collisions)
    if claimed != actual:
        missing = sorted(set(actual) - set(claimed))
        extra = sorted(set(claimed) - set(actual))
        if missing:
            i, k = missing[0]
            return False, (f"robots {i} and {k} collide (Definition 1, {semantics!r}) but the "
                           "plan does not list them")
        i, k = extra[0]
        return False, f"the plan lists robots {i} and {k} as colliding, but they do not"
    if claimed_free != (not actual):
        return False, f"collision_free is {claimed_free!r} but {len(actual)} pairs collide"
    if actual:
        i, k = actual[0]
        return False, f"robots {i} and {k} collide (Definition 1, {semantics!r})"
    return True, ""


def _candidate_pairs(paths: list[list[int]], semantics: str) -> list[tuple[int, int]]:
    """Every pair ``i < k`` that shares a vertex at some time or crosses one edge at the same
    step, from a dict of space-time occupancy (``"stay"``: an arrived robot stays on its last
    vertex until the longest path ends; ``"vanish"``: it leaves).  A superset of the pairs that
    collide by Definition 1, in ``O(N T)`` plus the pairs found; sorted."""
    horizon = max(len(p) for p in paths)
    at: dict = {}
    crossing: dict = {}
    for i, p in enumerate(paths):
        end = horizon if semantics == "stay" else len(p)
        for t in range(end):
            v = p[t] if t < len(p) else p[-1]
            at.setdefault((t, v), []).append(i)
            if t + 1 < end:
                w = p[t + 1] if t + 1 < len(p) else p[-1]
                if v != w:
                    crossing.setdefault((t, min(v, w), max(v, w)), []).append(i)
    out = set()
    for group in (*at.values(), *crossing.values()):
        for a in range(len(group)):
            for b in range(a + 1, len(group)):
                out.add((min(group[a], group[b]), max(group[a], group[b])))
    return sorted(out)


def reference_evaluation(instance: Instance, semantics: str = "vanish"):
    """A host :class:`~jaxmrta.types.Evaluation` computed by the plain-Python oracle
    (:mod:`jaxmrta.reference`), without JAX: ``O(N^4 T)``, for small instances and tests.

    ``paths`` is padded with ``-1`` to the longest trajectory (not the roadmap's diameter).
    """
    from .types import UNREACHABLE, Evaluation

    adjacent = reference.adjacency_lists(instance.roadmap.adjacency)
    starts, goals = instance.starts.tolist(), instance.goals.tolist()
    xi = reference.trajectories(adjacent, starts, goals)
    N = len(starts)
    T = max((len(p) - 1 for row in xi for p in row if p is not None), default=0)
    D = np.full((N, N), UNREACHABLE, dtype=np.int32)
    paths = np.full((N, N, T + 1), -1, dtype=np.int32)
    for i in range(N):
        for j in range(N):
            if xi[i][j] is not None:
                D[i, j] = len(xi[i][j]) - 1
                paths[i, j, : len(xi[i][j])] = xi[i][j]
    A = np.zeros((N, N, N, N), dtype=bool)
    for i in range(N):
        for j in range(N):
            for k in range(N):
                for h in range(N):
                    if (i != k and j != h and xi[i][j] is not None and xi[k][h] is not None
                            and reference.collide(xi[i][j], xi[k][h], semantics)):
                        A[i, j, k, h] = True
    return Evaluation(D=D, paths=paths, A=A)
