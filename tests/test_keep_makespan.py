"""Planning that keeps the makespan: graph modification, its wait options and the space-time
layer under the objective "makespan" prefer resolutions that keep every robot within the
current latest arrival; under "sum" they are the thesis's choices unchanged."""

import numpy as np
import pytest

from jaxmrta.errors import SolverError
from jaxmrta.inputs.roadmap import from_edges
from jaxmrta.paths.avoidance import TABLE_4_1, WAIT_OPTIONS, PathContext, best_candidate, score_options
from jaxmrta.paths.collisions import collisions
from jaxmrta.paths.modify import modify_graphs

# A plus-shaped tree: centre 0; arms 1-2-3 (left), 4-5-6 (right), 7-8-9 (top), 10 (bottom).
PLUS = from_edges(11, [(0, 1), (1, 2), (2, 3), (0, 4), (4, 5), (5, 6), (0, 7), (7, 8), (8, 9),
                       (0, 10)])
# Robot 0 crosses left to right (6 steps, the latest arrival); robot 1 comes down from the top
# to the bottom (4 steps); both reach the centre at t = 3.  On a tree no edge removal leaves a
# path and the goal exchange keeps the collision, so only the waits resolve it, at equal J.
STARTS, GOALS = [3, 9], [6, 10]


def plus_states(semantics):
    ctx = PathContext(PLUS.neighbours, STARTS, GOALS, None, semantics)
    return ctx, [ctx.state(0, 0), ctx.state(1, 1)]


@pytest.mark.parametrize("semantics", ["stay", "vanish"])
def test_the_wait_goes_to_the_robot_with_slack(semantics):
    ctx, states = plus_states(semantics)
    assert [s.length for s in states] == [6, 4]
    (_, _, col), = collisions([s.path for s in states], semantics)
    cands = score_options(ctx, states[0], states[1], col, TABLE_4_1 + WAIT_OPTIONS)
    assert sorted(c.option.number for c in cands) == [7, 8]
    assert cands[0].J == cands[1].J == 11
    # The thesis's score: ties to the lower number, robot 0 (the latest) waits.
    assert best_candidate(cands).option.number == 7
    # Kept within the latest arrival (6): robot 1 waits instead.
    assert best_candidate(cands, bound=6).option.number == 8
    by_objective = {}
    for objective in ("sum", "makespan"):
        res = modify_graphs(ctx, states, options=TABLE_4_1 + WAIT_OPTIONS, objective=objective)
        assert res.status == "ok" and not res.collisions
        assert not collisions([s.path for s in res.states], semantics)
        by_objective[objective] = [s.length for s in res.states]
    assert by_objective["sum"] == [7, 4]
    assert by_objective["makespan"] == [6, 5]
    assert sum(by_objective["sum"]) == sum(by_objective["makespan"])


def test_an_unknown_objective_is_refused():
    ctx, states = plus_states("stay")
    with pytest.raises(SolverError, match="unknown objective 'latest': use one of sum, makespan"):
        modify_graphs(ctx, states, objective="latest")


@pytest.mark.parametrize("seed", range(6))
def test_decremental_distances_match_a_fresh_search(seed):
    """distances_after_removal against distances_to on random removal sequences."""
    from jaxmrta.inputs.roadmap import obstacle_grid
    from jaxmrta.paths.graphs import distances_after_removal, distances_to, edge_key

    rng = np.random.default_rng(seed)
    rm = obstacle_grid(9, 9, 0.2, rng)
    nb = rm.neighbours
    edges = [edge_key(int(u), int(v)) for u, v in np.asarray(rm.edges)]
    for goal in rng.choice(rm.n_vertices, 3, replace=False).tolist():
        removed = frozenset()
        dist = distances_to(nb, goal)
        order = rng.permutation(len(edges))[: len(edges) // 2]
        for idx in order.tolist():
            removed = removed | {edges[idx]}
            dist = distances_after_removal(nb, dist, removed, edges[idx], limit=rm.n_vertices)
            assert dist.dtype == np.int32
            np.testing.assert_array_equal(dist, distances_to(nb, goal, removed))


# ---------------------------------------------------------------------------------------------
# Plans under the objective "makespan": valid under both semantics, never past what they keep


def bottleneck_phi(D):
    """The lexicographic bottleneck assignment by brute threshold scan (tests only): the least
    b with a perfect matching among the entries <= b, then the least sum among them."""
    from scipy.optimize import linear_sum_assignment

    for b in np.unique(D):
        C = np.where(D <= b, D, 10**6)
        r, c = linear_sum_assignment(C)
        if C[r, c].max() < 10**6:
            return c.tolist(), int(b)
    raise AssertionError("no assignment")


def seeded_instances(count=12):
    from jaxmrta.inputs.roadmap import obstacle_grid
    from jaxmrta.paths.graphs import distances_from_goals

    out = []
    for seed in range(60):
        rng = np.random.default_rng(seed)
        rm = obstacle_grid(8, 8, 0.15, rng)
        if rm.n_vertices < 30:
            continue
        N = 6 + seed % 7
        starts = rng.choice(rm.n_vertices, N, replace=False).tolist()
        goals = rng.choice(rm.n_vertices, N, replace=False).tolist()
        dist = distances_from_goals(rm, goals)
        out.append((rm, starts, goals, dist))
        if len(out) == count:
            break
    return out


def assert_valid(paths, starts, goal_vertices, phi, rm, semantics):
    from jaxmrta import reference

    edges = {tuple(e) for e in rm.edges.tolist()}
    edges |= {(v, u) for u, v in edges}
    assert sorted(phi) == list(range(len(phi)))
    for i, p in enumerate(paths):
        assert p[0] == starts[i] and p[-1] == goal_vertices[phi[i]]
        assert all(a == b or (a, b) in edges for a, b in zip(p, p[1:], strict=False))
    for i in range(len(paths)):
        for k in range(i + 1, len(paths)):
            assert not reference.collide(list(paths[i]), list(paths[k]), semantics), (i, k)


@pytest.mark.parametrize("semantics", ["stay", "vanish"])
def test_graph_modification_from_the_bottleneck_assignment_is_valid(semantics):
    from jaxmrta.paths.tables import GoalTables

    options = TABLE_4_1 + WAIT_OPTIONS if semantics == "stay" else TABLE_4_1
    solved = 0
    for rm, starts, goals, dist in seeded_instances():
        tables = GoalTables(rm.neighbours, np.asarray(starts),
                            np.asarray(goals), dist)
        phi, b = bottleneck_phi(tables.D)
        ctx = PathContext(rm.neighbours, starts, goals, tables, semantics)
        res = modify_graphs(ctx, [ctx.state(i, j) for i, j in enumerate(phi)],
                            options=options, objective="makespan")
        if res.status != "ok":
            continue
        solved += 1
        paths = [s.path for s in res.states]
        assert_valid(paths, starts, goals, [s.goal for s in res.states], rm, semantics)
        assert max(len(p) - 1 for p in paths) >= b  # no plan finishes before b
    assert solved >= 6


@pytest.mark.parametrize("semantics", ["stay", "vanish"])
def test_the_space_time_layer_keeps_the_makespan(semantics):
    """plan_with_waits and improve under "makespan": valid plans; LNS never raises the makespan
    nor the sum of costs of the plan it is given; untangle keeps the longest distance."""
    from jaxmrta.paths.fields import neighbour_lists
    from jaxmrta.paths.lns import improve
    from jaxmrta.paths.prioritized import untangle
    from jaxmrta.paths.tables import GoalTables
    from jaxmrta.paths.waiting import plan_with_waits

    for rm, starts, goals, dist in seeded_instances(8):
        nbrs = neighbour_lists(rm)
        D = GoalTables(rm.neighbours, np.asarray(starts),
                       np.asarray(goals), dist).D
        phi, b = bottleneck_phi(D)
        new = untangle(nbrs, starts, goals, phi, dist, "makespan")
        assert max(int(D[i, j]) for i, j in enumerate(new)) <= b
        done = plan_with_waits(nbrs, starts, goals, phi, dist, semantics, lns_iterations=0,
                               lns_budget=0, objective="makespan")
        assert done.paths is not None
        assert_valid(done.paths, starts, goals, done.phi, rm, semantics)
        before = (max(len(p) - 1 for p in done.paths), sum(len(p) - 1 for p in done.paths))
        phi2, paths2 = improve(nbrs, starts, goals, done.phi, dist, done.paths, semantics,
                               iterations=40, objective="makespan")
        assert_valid(paths2, starts, goals, phi2, rm, semantics)
        assert max(len(p) - 1 for p in paths2) <= before[0]
        assert sum(len(p) - 1 for p in paths2) <= before[1]


def dense_instance(seed):
    """A 7 x 7 obstacle grid with robots on two fifths of its cells (tests only)."""
    from jaxmrta.inputs.roadmap import obstacle_grid
    from jaxmrta.paths.graphs import distances_from_goals
    from jaxmrta.paths.tables import GoalTables

    rng = np.random.default_rng(seed)
    rm = obstacle_grid(7, 7, 0.25, rng)
    N = rm.n_vertices * 2 // 5
    starts = rng.choice(rm.n_vertices, N, replace=False).tolist()
    goals = rng.choice(rm.n_vertices, N, replace=False).tolist()
    dist = distances_from_goals(rm, goals)
    return rm, starts, goals, GoalTables(rm.neighbours, np.asarray(starts), np.asarray(goals),
                                         dist)


@pytest.mark.parametrize(("seed", "without", "with_"), [(102, 10, 8), (129, 5, 4)])
def test_space_time_options_keep_arrivals_near_the_assignment(seed, without, with_,
                                                                monkeypatch):
    """Under "makespan" with waits, when Table 4.1 and the waits would push a robot past the
    assignment's longest distance, options 9-12 replan one or both robots in space-time
    against all others: on these dense grids the makespan falls (10 -> 8, 5 -> 4), the
    plan valid; "sum" never uses them."""
    from jaxmrta.paths import modify

    rm, starts, goals, tables = dense_instance(seed)
    phi, _ = bottleneck_phi(tables.D)
    found = {}
    for use in (False, True):
        if not use:
            monkeypatch.setattr(modify._Replanner, "candidates", lambda *a: [])
        else:
            monkeypatch.undo()
        ctx = PathContext(rm.neighbours, starts, goals, tables, "stay")
        res = modify_graphs(ctx, [ctx.state(i, j) for i, j in enumerate(phi)],
                            options=TABLE_4_1 + WAIT_OPTIONS, objective="makespan")
        assert res.status == "ok"
        paths = [s.path for s in res.states]
        assert_valid(paths, starts, goals, [s.goal for s in res.states], rm, "stay")
        found[use] = max(len(p) - 1 for p in paths)
    assert (found[False], found[True]) == (without, with_)
    monkeypatch.setattr(modify, "REPLANS_PER_ROBOT", 0)  # no robot may be replanned
    ctx = PathContext(rm.neighbours, starts, goals, tables, "stay")
    res = modify_graphs(ctx, [ctx.state(i, j) for i, j in enumerate(phi)],
                        options=TABLE_4_1 + WAIT_OPTIONS, objective="makespan")
    assert res.replans == 0 and max(s.length for s in res.states) == without
    monkeypatch.undo()
    calls = []
    monkeypatch.setattr(modify._Replanner, "candidates", lambda *a: calls.append(a) or [])
    ctx = PathContext(rm.neighbours, starts, goals, tables, "stay")
    modify_graphs(ctx, [ctx.state(i, j) for i, j in enumerate(phi)],
                  options=TABLE_4_1 + WAIT_OPTIONS, objective="sum")
    assert not calls


def test_shared_reservations_keep_what_another_robot_holds():
    """Graph modification's trajectories may collide: releasing one keeps the other's
    entries (vertex, move, goal visits)."""
    from jaxmrta.paths.modify import _SharedReservations

    res = _SharedReservations("stay")
    res.add(0, (1, 2, 3))
    res.add(1, (5, 2, 3, 4))  # shares (2, 1) and the move 2 -> 3 at t = 1
    res.remove(0)
    assert not res.vertex_free(2, 1) and not res.move_free(3, 2, 1)
    assert not res.can_end(3, 2) and res.vertex_free(3, 0)
    res.add(0, (1, 2, 3))
    res.remove(1)
    assert not res.vertex_free(2, 1) and res.vertex_free(4, 3)
    res.remove(0)
    assert res.vertex_free(2, 1) and res.can_end(3, 0)


def test_prioritized_order_by_slack():
    """Among robots whose goals no canonical path crosses, "sum" plans the shortest distance
    first and "makespan" the least slack (longest distance) first."""
    from jaxmrta.inputs.roadmap import grid
    from jaxmrta.paths.fields import neighbour_lists
    from jaxmrta.paths.graphs import distances_from_goals
    from jaxmrta.paths.prioritized import _priority_order

    rm = grid(1, 9)  # a line 0 - 8
    starts, goals = [0, 8], [1, 4]  # robot 0: 1 step, robot 1: 4 steps; no goal crossed
    nbrs = neighbour_lists(rm)
    dist = distances_from_goals(rm, goals)
    assert _priority_order(nbrs, starts, goals, [0, 1], dist) == [0, 1]
    assert _priority_order(nbrs, starts, goals, [0, 1], dist, "makespan") == [1, 0]


def test_the_last_pass_lowers_the_latest_arrival(monkeypatch):
    """mdta+gm under "makespan" with waits: where graph modification leaves the makespan
    more than a step past the assignment's longest distance, the last pass (lns.shorten)
    brings it down (13 -> 10 on this dense grid, b = 7) in a valid plan; without waits, or
    under "sum", it does not run."""
    import jaxmrta
    from jaxmrta.inputs.instance import make_instance
    from jaxmrta.inputs.roadmap import obstacle_grid
    from jaxmrta.methods import planning

    rng = np.random.default_rng(116)
    rm = obstacle_grid(12, 12, 0.25, rng)
    N = int(rm.n_vertices * 0.5)
    starts = rng.choice(rm.n_vertices, N, replace=False).tolist()
    goals = rng.choice(rm.n_vertices, N, replace=False).tolist()
    inst = make_instance(rm, starts, goals)
    found = {}
    for budget in (planning.SHORTEN_ITERATIONS_PER_LATE_ROBOT, 0):
        monkeypatch.setattr(planning, "SHORTEN_ITERATIONS_PER_LATE_ROBOT", budget)
        plan = jaxmrta.solve(inst, "mdta+gm", semantics="stay", allow_wait=True,
                             objective="makespan")
        assert plan.status == "ok" and jaxmrta.check_plan(inst, plan) == (True, "")
        found[budget] = (plan.extras["makespan"], plan.stats["shorten_accepted"] > 0)
    assert plan.makespan_lower_bound == 7
    assert found == {32: (10, True), 0: (13, False)}
    for options in ({"allow_wait": True}, {"objective": "makespan"}):
        plan = jaxmrta.solve(inst, "mdta+gm", semantics="stay", **options)
        assert "shorten_iterations" not in plan.stats


@pytest.mark.parametrize("semantics", ["stay", "vanish"])
def test_dense_plans_with_the_new_options_are_valid(semantics):
    """mdta+gm under "makespan" with waits on dense grids (options 9-12 and the last pass
    at work): every plan passes check_plan and the independent checker, and none ends
    before b."""
    import jaxmrta
    from jaxmrta.inputs.instance import make_instance

    replanned = 0
    for seed in range(100, 130):
        rm, starts, goals, _ = dense_instance(seed)
        if len(starts) < 2:  # an obstacle grid left with too few cells
            continue
        inst = make_instance(rm, starts, goals)
        plan = jaxmrta.solve(inst, "mdta+gm", semantics=semantics, allow_wait=True,
                             objective="makespan")
        assert plan.status == "ok"
        assert jaxmrta.check_plan(inst, plan) == (True, "")
        assert_valid(plan.paths, starts, goals, list(plan.assignment), rm, semantics)
        assert plan.extras["makespan"] >= plan.makespan_lower_bound
        replanned += plan.stats["space_time_replans"]
    assert semantics == "vanish" or replanned > 0  # under "vanish" the waits suffice here
