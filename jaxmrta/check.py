"""An independent plan validator: ``check_plan(instance, plan) -> (ok, first_problem)``.

It shares no code with the solvers: collisions (Definition 1) come from its own space-time
occupancy table, checked against the plain-Python oracle :mod:`jaxmrta.reference` by the tests,
and distances from scipy's breadth-first search.  It reads any plan on our collision model:
ours (plan JSON), a partial one (only ``paths``, or ``assignment`` and ``paths``: the assignment
is then read from the final vertices, and waits are allowed), or the solution text of the MAPF
tools (:func:`jaxmrta.inputs.formats.read_solution`).  In order, it checks that

1. the assignment is a permutation of the goals;
2. there is one path per robot, starting at the robot's start and ending at its goal;
3. consecutive vertices are roadmap edges (a repeated vertex is a wait, allowed only in a plan
   that declares ``"allow_wait": true``, or in a partial plan);
4. every figure the plan states (:data:`FIGURES`, in any format: a partial plan or solution
   text that states one has it checked as our plan JSON has) is an integer and right:
   ``total_distance`` the edges travelled,
   ``lower_bound`` the MDTA total (eq. B.1), ``loss`` their difference, ``sum_of_costs`` and
   ``makespan``, and ``makespan_lower_bound`` (when stated) the least longest distance ``b``
   of any assignment: verified, not searched for, by two feasibility tests (a maximum flow
   on the pairs within a threshold, :mod:`jaxmrta.certified`): an assignment within ``b``
   exists, and none within ``b - 1``; the MDTA total comes from the certified
   minimum-cost flow on the roadmap there (:func:`jaxmrta.certified.least_total`), and from
   the dense Hungarian (:func:`mdta_total`) only when no assignment has a finite total;
5. ``collisions`` (distinct pairs of distinct robots, each named once in either order) and
   ``collision_free`` are exactly what Definition 1 gives under the semantics, and
   ``status`` is a plan status that agrees with them (``"no_collision_free_plan"`` and
   ``"collisions"`` only for a plan that collides);
6. the plan is collision-free.

``ok`` is true when all hold; otherwise ``first_problem`` names the first that fails.  No
all-pairs table, no ``N x N`` matrix (but in the fallback above), no conflict graph.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, maximum_flow

from . import certified
from .errors import PlanError
from .inputs.instance import Instance
from .plan import STATUSES, Plan
from .semantics import Semantics

#: The figures a plan may state, in every format (plan JSON, a partial plan, the solution
#: text's ``soc=`` and ``makespan=`` headers): :func:`check_plan` verifies each one stated.
FIGURES: tuple[str, ...] = ("total_distance", "lower_bound", "makespan_lower_bound", "loss",
                            "sum_of_costs", "makespan", "collisions", "collision_free", "status")

#: The figures that are integers.
_INTEGER_FIGURES = ("total_distance", "lower_bound", "makespan_lower_bound", "loss",
                    "sum_of_costs", "makespan")


def check_plan(instance: Instance, plan: Plan | Mapping, semantics: str | None = None):
    """Validate ``plan`` (a :class:`Plan`, plan JSON, or a partial plan) for ``instance``.

    Every figure of :data:`FIGURES` the plan states is verified, whatever its format: a
    partial plan that states a ``makespan`` has it checked as a full plan has.

    Args:
      semantics: the collision semantics to check under; default: the plan's own, and
        ``"stay"`` (the multi-agent path-finding convention) for a plan that names none.

    Returns:
      ``(ok, first_problem)``: ``first_problem`` is ``""`` when ``ok``.

    Raises:
      PlanError: malformed plan JSON, an unknown semantics, or ``instance`` not an
        :class:`Instance`.
    """
    if not isinstance(instance, Instance):
        raise PlanError(f"check_plan takes an Instance, got {type(instance).__name__}")
    if isinstance(plan, Plan):
        claimed = {k: v for k, v in plan.to_json().items() if k in FIGURES}
        allow_wait = plan.allow_wait
    elif not isinstance(plan, Mapping):
        raise PlanError(f"plan JSON must be an object, got {type(plan).__name__}")
    elif is_partial(plan):
        ends = "" if "assignment" in plan else _unassigned_ends(instance, plan.get("paths"))
        if ends:
            return False, ends
        claimed = {k: plan[k] for k in FIGURES if k in plan}
        plan, allow_wait = _partial_plan(instance, plan), True
    else:
        claimed = {k: plan[k] for k in FIGURES if k in plan}
        plan = Plan.from_json(plan)
        allow_wait = plan.allow_wait
    try:
        semantics = Semantics.parse(plan.semantics if semantics is None else semantics)
    except ValueError as err:
        raise PlanError(str(err)) from None
    problem = (_check_paths(instance, plan, allow_wait)
               or _check_figures(instance, plan, claimed)
               or _check_collisions(plan, claimed, semantics))
    return (not problem), problem


def plan_fits(instance: Instance, plan: Plan | Mapping) -> str:
    """The first reason why ``plan`` (as :func:`check_plan` takes it) does not fit
    ``instance`` (robots, starts, goals, roadmap edges; waits allowed, collisions and stated
    figures not checked), or ``""``: what drawing or exporting a plan needs.

    Raises:
      PlanError: malformed plan JSON.
    """
    if isinstance(plan, Mapping):
        plan = _partial_plan(instance, plan) if is_partial(plan) else Plan.from_json(plan)
    elif not isinstance(plan, Plan):
        raise PlanError("plan JSON must be an object")
    return _check_paths(instance, plan, allow_wait=True)


def is_partial(data: Mapping) -> bool:
    """A plan that is not ours (:func:`check_plan` checks only what it states): no
    ``total_distance``, ``lower_bound``, ``collisions`` or ``collision_free``."""
    return not any(k in data for k in ("total_distance", "lower_bound", "collisions",
                                       "collision_free"))


def _unassigned_ends(instance: Instance, paths) -> str:
    """For paths without an assignment (the MAPF tools' solution text): the first path that
    ends on no goal, or on a goal another path ended on first, in the paths' own terms."""
    if not isinstance(paths, list) or len(paths) != instance.n_robots:
        return ""  # left to the usual checks
    goal_of = {int(g): j for j, g in enumerate(instance.goals.tolist())}
    owner: dict[int, int] = {}
    for i, p in enumerate(paths):
        if not isinstance(p, list):
            return ""
        if not p:
            return f"path of robot {i} is empty"
        v = p[-1]
        if v not in goal_of:
            return f"robot {i} ends at vertex {v} at t = {len(p) - 1}, which is no goal"
        if v in owner:
            return f"robots {owner[v]} and {i} both end at goal vertex {v}"
        owner[v] = i
    return ""


def _partial_plan(instance: Instance, data: Mapping) -> Plan:
    """A :class:`Plan` from ``paths`` (and an optional ``assignment``); the figures it does not
    state are not checked, and ``semantics`` defaults to ``"stay"``."""
    if "paths" not in data:
        raise PlanError("plan JSON lacks 'paths'")
    paths = data["paths"]
    if not isinstance(paths, list) or not all(
            isinstance(p, list) and all(isinstance(v, int) and not isinstance(v, bool) for v in p)
            for p in paths):
        raise PlanError("plan 'paths' must be a list of vertex lists")
    paths = [list(p) for p in paths]
    if "assignment" in data:
        phi = data["assignment"]
        if not isinstance(phi, list) or not all(isinstance(j, int) and not isinstance(j, bool)
                                                for j in phi):
            raise PlanError("plan assignment must be a list of integers")
    else:
        goal_of = {int(g): j for j, g in enumerate(instance.goals.tolist())}
        phi = [goal_of.get(p[-1], -1) if p else -1 for p in paths]
    semantics = data.get("semantics", "stay")
    return Plan(method=str(data.get("method", "unknown")), semantics=semantics,
                assignment=tuple(phi), paths=tuple(tuple(p) for p in paths), total_distance=0,
                collisions=(), lower_bound=0, allow_wait=True)


def _check_paths(instance: Instance, plan: Plan, allow_wait: bool) -> str:
    N = instance.n_robots
    starts, goals = instance.starts.tolist(), instance.goals.tolist()
    V = instance.roadmap.n_vertices
    edges = {(int(u), int(v)) for u, v in instance.roadmap.edges.tolist()}
    phi = list(plan.assignment)
    if len(phi) != N:
        return f"assignment has {len(phi)} entries for {N} robots"
    if sorted(phi) != list(range(N)):
        bad = next((j for j in phi if not 0 <= j < N), None)
        if bad is not None:
            return f"assignment names goal {bad}, out of range 0..{N - 1}"
        dup = next(j for j in phi if phi.count(j) > 1)
        return f"assignment is not a permutation: goal {dup} is assigned twice"
    if len(plan.paths) != N:
        return f"plan has {len(plan.paths)} paths for {N} robots"
    for i, path in enumerate(plan.paths):
        if not path:
            return f"path of robot {i} is empty"
        for v in path:
            if not 0 <= v < V:
                return f"path of robot {i} visits vertex {v}, out of range 0..{V - 1}"
        if path[0] != starts[i]:
            return f"path of robot {i} starts at {path[0]}, not at its start {starts[i]}"
        g = goals[phi[i]]
        if path[-1] != g:
            return f"path of robot {i} ends at {path[-1]}, not at its goal {phi[i]} (vertex {g})"
        for t in range(len(path) - 1):
            u, v = path[t], path[t + 1]
            if u == v:
                if not allow_wait:
                    return (f"robot {i} waits at vertex {u} at t = {t}, but the plan does not "
                            "declare allow_wait")
            elif (min(u, v), max(u, v)) not in edges:
                return f"robot {i} moves {u} -> {v} at t = {t}: not a roadmap edge"
    return ""


def mdta_total(instance: Instance) -> int:
    """The MDTA total distance (eq. B.1), from :func:`goal_distances` and scipy's
    ``linear_sum_assignment``."""
    from scipy.optimize import linear_sum_assignment

    D = goal_distances(instance)
    rows, cols = linear_sum_assignment(D)
    return int(D[rows, cols].sum(dtype=np.int64))


def within(D: np.ndarray, t: int) -> bool:
    """Whether some assignment has every distance ``D_{i, phi_i} <= t``: a perfect matching
    exists on the entries ``D_ij <= t`` exactly when the unit-capacity network source ->
    robot ``i`` -> goal ``j`` (for those entries) -> sink carries ``N`` units (Konig; scipy's
    ``maximum_flow``).  Memory ``O(N + E)`` for the ``E`` entries within ``t``."""
    N = D.shape[0]
    i, j = np.nonzero(D <= t)
    if len(np.unique(i)) < N or len(np.unique(j)) < N:
        return False  # a robot or a goal without an entry
    s, z = 2 * N, 2 * N + 1
    tail = np.concatenate([np.full(N, s), i, np.arange(N, 2 * N)])
    head = np.concatenate([np.arange(N), N + j, np.full(N, z)])
    net = csr_matrix((np.ones(len(tail), dtype=np.int32), (tail, head)), shape=(2 * N + 2,) * 2)
    return maximum_flow(net, s, z).flow_value == N


def goal_distances(instance: Instance) -> np.ndarray:
    """``int32[N, N]``: ``d(x_i, g_j)`` from one breadth-first search per goal (``N x V`` at
    most one row at a time, never ``V x V``); ``2^20`` where there is no path.

    Each search is scipy's ``breadth_first_order`` on the graph of the edge list, both
    directions; the depths of its tree come from :func:`_tree_depths`.  Each goal's
    distances fill a row of the transpose (one contiguous write per goal)."""
    R = instance.roadmap
    V = R.n_vertices
    e = np.asarray(R.edges, dtype=np.int64).reshape(-1, 2)
    both = np.concatenate([e, e[:, ::-1]])
    graph = csr_matrix((np.ones(len(both)), (both[:, 0], both[:, 1])), shape=(V, V))
    graph.sum_duplicates()  # canonical, float64: scipy's searches take it without a copy
    goals, starts = instance.goals, instance.starts
    Dt = np.empty((len(goals), len(starts)), dtype=np.int32)
    for j, g in enumerate(goals.tolist()):
        _, pred = breadth_first_order(graph, g, directed=True, return_predecessors=True)
        d = _tree_depths(pred, g)[starts]
        Dt[j] = np.where(np.isfinite(d), d, 1 << 20)
    return Dt.T


def _tree_depths(pred: np.ndarray, root: int) -> np.ndarray:
    """``float64[V]``: each vertex's depth in the tree of parents ``pred`` (``pred[v] < 0`` at
    the root and off the tree), ``inf`` off the tree: pointer doubling, ``depth(v) +=
    depth(up(v))`` and ``up(v) = up(up(v))`` until every vertex points at the root or at
    itself, in ``O(V log depth)``."""
    V = len(pred)
    on_tree = pred >= 0
    up = np.where(on_tree, pred, np.arange(V))
    depth = on_tree.astype(np.int64)
    while True:
        nxt = up[up]
        if np.array_equal(nxt, up):
            break
        depth += depth[up]
        up = nxt
    on_tree[root] = True
    return np.where(on_tree, depth, np.inf)


def _check_figures(instance: Instance, plan: Plan, claimed: Mapping) -> str:
    """Item 4: every integer figure the plan states, against what its paths give."""
    for key in _INTEGER_FIGURES:
        value = claimed.get(key, 0)
        if isinstance(value, bool) or not isinstance(value, int):
            return f"{key} is {value!r}, not an integer"
    travelled = sum(1 for p in plan.paths for a, b in zip(p, p[1:], strict=False) if a != b)
    soc = sum(len(p) - 1 for p in plan.paths)
    makespan = max((len(p) - 1 for p in plan.paths), default=0)
    if claimed.get("total_distance", travelled) != travelled:
        return f"total_distance is {claimed['total_distance']!r} but the paths travel {travelled} edges"
    if "lower_bound" in claimed or "loss" in claimed:
        mdta = certified.least_total(instance.roadmap, instance.starts, instance.goals)
        if mdta is None:  # no assignment of finite total: the dense one, unreachable as 2^20
            mdta = mdta_total(instance)
        if claimed.get("lower_bound", mdta) != mdta:
            return f"lower_bound is {claimed['lower_bound']!r} but the MDTA total is {mdta}"
        if claimed.get("loss", travelled - mdta) != travelled - mdta:
            return (f"loss is {claimed['loss']!r} but the edges travelled ({travelled}) less the "
                    f"MDTA total ({mdta}) are {travelled - mdta}")
    b = claimed.get("makespan_lower_bound")
    if b is not None:
        N = instance.n_robots
        i, j, d = certified.pairs_within(instance.roadmap, instance.starts, instance.goals, b)
        if not certified.within(N, i, j):
            return f"makespan_lower_bound is {b} but no assignment has every distance <= {b}"
        if certified.within(N, i[d < b], j[d < b]):
            return (f"makespan_lower_bound is {b} but an assignment has every distance "
                    f"<= {b - 1}")
    if claimed.get("sum_of_costs", soc) != soc:
        return f"sum_of_costs is {claimed['sum_of_costs']!r} but the paths' arrival times sum to {soc}"
    if claimed.get("makespan", makespan) != makespan:
        return f"makespan is {claimed['makespan']!r} but the last arrival is at t = {makespan}"
    return ""


def colliding_pairs(paths, semantics: Semantics | str) -> list[tuple[int, int]]:
    """Every colliding robot pair ``(i, k)``, ``i < k``, sorted, by Definition 1 under
    ``semantics``, from a space-time occupancy table (``O(N T)``).

    ``"vanish"``: robot ``i`` is on the roadmap at ``t < len(paths[i])`` only; ``"stay"``: it
    stays at its last vertex forever.  A vertex collision is two robots on one vertex at one
    time; an edge collision two robots swapping the ends of an edge during ``(t, t + 1)``.
    """
    parks = Semantics.parse(semantics).parks
    horizon = max((len(p) for p in paths), default=0)
    pairs = set()
    for t in range(horizon):
        here: dict[int, list[int]] = {}
        moves: dict[tuple[int, int], list[int]] = {}
        for i, p in enumerate(paths):
            if t < len(p):
                v = p[t]
            elif parks:
                v = p[-1]
            else:
                continue
            here.setdefault(v, []).append(i)
            if t + 1 < len(p) and p[t + 1] != v:
                moves.setdefault((v, p[t + 1]), []).append(i)
        for robots in here.values():
            if len(robots) > 1:
                pairs |= {(a, b) for n, a in enumerate(robots) for b in robots[n + 1:]}
        for (u, v), robots in moves.items():
            for k in moves.get((v, u), ()):
                pairs |= {(min(i, k), max(i, k)) for i in robots}
    return sorted(pairs)


def _stated_pairs(collisions, n_robots: int) -> tuple[list[tuple[int, int]], str]:
    """The stated ``collisions`` as sorted pairs ``(i, k)``, ``i < k``, and ``""``; or
    ``[]`` and the first reason they are no list of distinct pairs of distinct robots."""
    if not isinstance(collisions, list | tuple):
        return [], f"collisions is {collisions!r:.60}, not a list of robot pairs"
    seen: dict[tuple[int, int], object] = {}
    for pair in collisions:
        if (not isinstance(pair, list | tuple) or len(pair) != 2
                or not all(isinstance(r, int) and not isinstance(r, bool) for r in pair)):
            return [], f"collisions names {pair!r:.60}, not a pair [i, k] of robots"
        i, k = pair
        if i == k or not (0 <= i < n_robots and 0 <= k < n_robots):
            return [], (f"collisions names the pair {[i, k]}: not two robots of 0..{n_robots - 1}")
        key = (min(i, k), max(i, k))
        if key in seen:
            return [], (f"collisions names robots {key[0]} and {key[1]} twice "
                        f"({list(seen[key])} and {list(pair)})")
        seen[key] = pair
    return sorted(seen), ""


def _check_collisions(plan: Plan, claimed: Mapping, semantics: Semantics) -> str:
    """Item 5: the stated ``collisions``, ``collision_free`` and ``status``, then item 6."""
    actual = colliding_pairs([list(p) for p in plan.paths], semantics)
    if "collisions" in claimed:
        stated, problem = _stated_pairs(claimed["collisions"], len(plan.paths))
        if problem:
            return problem
        missing = sorted(set(actual) - set(stated))
        extra = sorted(set(stated) - set(actual))
        if missing:
            i, k = missing[0]
            return (f"robots {i} and {k} collide (Definition 1, {semantics!r}) but the plan "
                    "does not list them")
        if extra:
            i, k = extra[0]
            return f"the plan lists robots {i} and {k} as colliding, but they do not"
    if "collision_free" in claimed and claimed["collision_free"] is not (not actual):
        return f"collision_free is {claimed['collision_free']!r} but {len(actual)} pairs collide"
    status = claimed.get("status", "ok")
    if status not in STATUSES:
        return f"status is {status!r:.60}, not one of {', '.join(STATUSES)}"
    if actual:
        i, k = actual[0]
        return f"robots {i} and {k} collide (Definition 1, {semantics!r})"
    if status in ("no_collision_free_plan", "collisions"):
        return f"status is {status!r} but the plan is collision-free"
    return ""
