"""Planning with waits: the star instance, completeness under "stay" on connected
roadmaps (hypothesis, seeded grids, MovingAI maps with obstacles), the graph-modification wait
options and the space-time fallbacks, TSWAP, plan JSON and the CLI.  Every plan is validated by
the independent checker (jaxmrta.check_plan)."""

import json
import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxmrta import check_plan, make_instance, reference, solve
from jaxmrta.centralized import spacetime_method as solve_spacetime
from jaxmrta.cli import main
from jaxmrta.paths.complete import (
    _colliding_robots,
    colliding,
    improve,
    neighbour_lists,
    plan_complete,
    repair,
    tswap,
    untangle,
)
from jaxmrta.paths.graphs import canonical_path, distances_from_goals, distances_to, first_collision
from jaxmrta.paths.modify import TABLE_4_1, WAIT_OPTIONS, PathContext, modify_graphs, wait_before
from jaxmrta.plan import Plan
from jaxmrta.roadmap import from_edges, from_movingai, grid
from jaxmrta.types import Evaluation

STAR = from_edges(4, [(0, 1), (0, 2), (0, 3)])  # centre 0, leaves 1, 2, 3

MAZE = """type octile
height 8
width 8
map
........
.@@.@@@.
.@......
.@.@@.@.
...@..@.
.@@@.@@.
........
..@...@.
"""


def host_evaluation(instance, semantics):
    """D, canonical paths and the conflict graph A from the host primitives and the oracle
    (no JAX, so no compilation per shape)."""
    nb = instance.roadmap.neighbours
    starts, goals = instance.starts.tolist(), instance.goals.tolist()
    N = len(starts)
    dist = [distances_to(nb, g) for g in goals]
    xi = [[canonical_path(nb, dist[j], s) for j in range(N)] for s in starts]
    T = max(len(p) for row in xi for p in row)
    D = np.array([[len(xi[i][j]) - 1 for j in range(N)] for i in range(N)], dtype=np.int32)
    paths = np.full((N, N, T), -1, dtype=np.int32)
    for i in range(N):
        for j in range(N):
            paths[i, j, : len(xi[i][j])] = xi[i][j]
    A = np.zeros((N, N, N, N), dtype=bool)
    for i in range(N):
        for k in range(N):
            for j in range(N):
                for h in range(N):
                    if i != k and j != h:
                        A[i, j, k, h] = reference.collide(xi[i][j], xi[k][h], semantics)
    return Evaluation(D=D, paths=paths, A=A)


def random_instance(roadmap, n, seed, disjoint=False):
    rng = random.Random(seed)
    V = roadmap.n_vertices
    starts = rng.sample(range(V), n)
    pool = [v for v in range(V) if v not in starts] if disjoint else list(range(V))
    return make_instance(roadmap, starts, rng.sample(pool, n))


def assert_valid(instance, plan):
    ok, problem = check_plan(instance, plan)
    assert ok, problem
    ok, problem = check_plan(instance, plan.to_json())  # the JSON route too
    assert ok, problem


# ---------------------------------------------------------------------------------------------
# The star instance


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
@pytest.mark.parametrize("method", ["mdta+gm", "mcta+gm", "mdta+st"])
def test_star_is_solvable_with_waits(method, semantics):
    inst = make_instance(STAR, [1, 2], [0, 3])
    ev = host_evaluation(inst, semantics)
    assert solve(inst, "mdta+gm", semantics=semantics, evaluation=ev).status == \
        "no_collision_free_plan"  # without waits, issue 3
    plan = solve(inst, method, semantics=semantics, evaluation=ev, allow_wait=True)
    assert plan.status == "ok" and plan.collision_free and plan.allow_wait
    assert_valid(inst, plan)
    # The optimum: three moves and one wait (a robot lets the other cross the centre first).
    assert plan.extras["sum_of_costs"] == 4 and plan.total_distance == 3
    assert any(a == b for p in plan.paths for a, b in zip(p, p[1:], strict=False))
    if method != "mdta+st":  # (its LNS may exchange the goals at equal cost)
        assert plan.extras["makespan"] == 2
        centre = plan.assignment.index(0)
        assert plan.paths[centre] == (plan.paths[centre][0],) * 2 + (0,)  # waits, then enters
        assert plan.paths[1 - centre] == (plan.paths[1 - centre][0], 0, 3)


def test_star_under_stay_the_centre_robot_must_arrive_last():
    """Under "stay" a robot parked on the centre blocks the other for ever: for either
    assignment the plan has the centre's robot arrive after the other has crossed it."""
    nbrs = neighbour_lists(STAR)
    dist = distances_from_goals(STAR, [0, 3])
    for phi in ([0, 1], [1, 0]):
        phi, paths, how, _, _ = plan_complete(nbrs, [1, 2], [0, 3], phi, dist, "stay")
        centre = phi.index(0)
        assert paths[centre][-1] == 0
        assert len(paths[centre]) - 1 > paths[1 - centre].index(0)
        assert not reference.collide(paths[0], paths[1], "stay")


# ---------------------------------------------------------------------------------------------
# Completeness under "stay"


def random_connected(seed, V):
    rng = random.Random(seed)
    edges = {(rng.randrange(v), v) for v in range(1, V)}  # a random spanning tree
    for _ in range(rng.randrange(V)):
        u, v = rng.sample(range(V), 2)
        edges.add((min(u, v), max(u, v)))
    return from_edges(V, sorted(edges))


@settings(max_examples=150)
@given(seed=st.integers(0, 100_000), V=st.integers(2, 24), data=st.data())
def test_stay_with_waits_always_solves_a_connected_roadmap(seed, V, data):
    rm = random_connected(seed, V)
    n = data.draw(st.integers(1, V))  # up to a robot on every vertex
    inst = random_instance(rm, n, seed)
    plan = solve_spacetime(inst, None, {"semantics": "stay"})
    assert plan.status == "ok", plan.reason
    assert_valid(inst, plan)
    assert plan.extras["sum_of_costs"] >= plan.lower_bound  # arrival times >= distances
    ok, _ = check_plan(inst, plan, "vanish")  # collision-free under "stay" => under "vanish"
    assert ok


def random_obstacle_map(seed, size=9, density=0.25):
    """A connected MovingAI map text with random obstacles (re-drawn until connected)."""
    rng = random.Random(seed)
    while True:
        rows = ["".join("@" if rng.random() < density else "." for _ in range(size))
                for _ in range(size)]
        text = f"type octile\nheight {size}\nwidth {size}\nmap\n" + "\n".join(rows) + "\n"
        free = sum(r.count(".") for r in rows)
        if free < 4:
            continue
        cells = {(x, y) for y, r in enumerate(rows) for x, c in enumerate(r) if c == "."}
        seen, todo = set(), [next(iter(cells))]
        while todo:
            x, y = todo.pop()
            if (x, y) in seen:
                continue
            seen.add((x, y))
            todo += [c for c in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)) if c in cells]
        if len(seen) == len(cells):
            return text


@given(seed=st.integers(0, 100_000), V=st.integers(2, 12), data=st.data(),
       semantics=st.sampled_from(["vanish", "stay"]))
def test_gm_with_waits_always_ends_collision_free(seed, V, data, semantics):
    rm = random_connected(seed, V)
    inst = random_instance(rm, data.draw(st.integers(1, min(V, 7))), seed)
    ev = host_evaluation(inst, semantics)
    plan = solve(inst, "mdta+gm", semantics=semantics, evaluation=ev, allow_wait=True)
    assert plan.status == "ok", plan.reason
    assert_valid(inst, plan)


@pytest.mark.parametrize("seed", range(12))
def test_stay_with_waits_on_seeded_grids_and_obstacle_maps(seed, tmp_path):
    maze, rand = tmp_path / "maze.map", tmp_path / "random.map"
    maze.write_text(MAZE)
    rand.write_text(random_obstacle_map(seed))
    rng = random.Random(seed)
    for rm in (grid(10, 10), from_movingai(maze), from_movingai(rand), grid(4, 4)):
        V = rm.n_vertices
        n = 30 if V == 100 else rng.randint(1, V)
        inst = random_instance(rm, n, seed, disjoint=(2 * n <= V))
        plan = solve_spacetime(inst, None, {"semantics": "stay"})
        assert plan.status == "ok", plan.reason
        assert_valid(inst, plan)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_gm_with_waits_on_seeded_grids(seed, semantics, tmp_path):
    path = tmp_path / "maze.map"
    path.write_text(MAZE)
    for rm, n in ((grid(5, 5), 10), (from_movingai(path), 9)):
        inst = random_instance(rm, n, seed)
        ev = host_evaluation(inst, semantics)
        for method in ("mdta+gm", "mcta+gm"):
            plan = solve(inst, method, semantics=semantics, evaluation=ev, allow_wait=True)
            assert plan.status == "ok", plan.reason
            assert_valid(inst, plan)
            assert plan.extras["sum_of_costs"] >= plan.lower_bound


@pytest.mark.parametrize("seed", range(4))
def test_the_space_time_repair_runs_when_graph_modification_stops(seed):
    """max_iterations = 0 stops graph modification at once: the repair (layer 2) or the
    complete fallback (layer 3) must still end collision-free."""
    inst = random_instance(grid(5, 5), 12, seed, disjoint=True)
    ev = host_evaluation(inst, "stay")
    plan = solve(inst, "mdta+gm", semantics="stay", evaluation=ev, allow_wait=True,
                 max_iterations=0)
    if plan.stats["initial_collisions"]:
        assert plan.stats["fallback"] in ("repair", "prioritized", "tswap")
        assert plan.stats["stuck"].startswith("graph modification stopped")
    assert plan.status == "ok"
    assert_valid(inst, plan)


# ---------------------------------------------------------------------------------------------
# The pieces


def test_wait_option_and_loop():
    assert wait_before((5, 6, 7), 2) == (5, 6, 6, 7)
    assert wait_before((5, 6, 7), 3) is None and wait_before((5,), 1) is None
    # A crossing: 3 -> 4 -> 5 and 1 -> 4 -> 7 meet on the centre 4 of a 3x3 grid at t = 1.
    rm = grid(3, 3)
    inst = make_instance(rm, [3, 1], [5, 7])
    ctx = PathContext(rm.neighbours, [3, 1], [5, 7], None, "stay")
    states = [ctx.state(0, 0), ctx.state(1, 1)]
    assert first_collision(states[0].path, states[1].path, "stay") is not None
    res = modify_graphs(ctx, states, options=TABLE_4_1 + WAIT_OPTIONS)
    assert res.status == "ok" and res.stuck is None and res.iterations >= 1
    out = res.states
    assert first_collision(out[0].path, out[1].path, "stay") is None
    del inst


def test_repair_replans_only_the_colliding_robots():
    rm = grid(3, 3)
    nbrs = neighbour_lists(rm)
    gv = [5, 7, 0]
    dist = distances_from_goals(rm, gv)
    paths = [[3, 4, 5], [1, 4, 7], [2, 1, 0]]  # robots 0 and 1 meet on 4 at t = 1
    fixed = repair(nbrs, gv, [0, 1, 2], dist, paths, "vanish")
    assert fixed[2] == paths[2]  # robot 2 was not involved: kept
    for i in range(3):
        for k in range(i + 1, 3):
            assert not reference.collide(fixed[i], fixed[k], "vanish")


@pytest.mark.parametrize("seed", range(20))
def test_tswap_is_complete_on_dense_instances(seed):
    """TSWAP alone from a random (bad) assignment, up to a robot on every vertex."""
    rng = random.Random(seed)
    rm = grid(5, 5) if seed % 2 else random_connected(seed, 20)
    V = rm.n_vertices
    n = rng.randint(1, V)
    starts, gv = rng.sample(range(V), n), rng.sample(range(V), n)
    phi = rng.sample(range(n), n)
    out = tswap(neighbour_lists(rm), starts, gv, phi, distances_from_goals(rm, gv))
    assert out is not None
    phi, paths = out
    assert sorted(phi) == list(range(n))
    for i, p in enumerate(paths):
        assert p[0] == starts[i] and p[-1] == gv[phi[i]]
        assert all(b == a or rm.adjacency[a, b] for a, b in zip(p, p[1:], strict=False))
    assert reference.count_collisions([list(p) for p in paths], "stay") == 0


def test_improve_never_raises_the_sum_of_costs():
    rm = grid(6, 6)
    nbrs = neighbour_lists(rm)
    inst = random_instance(rm, 14, 3, disjoint=True)
    starts, gv = inst.starts.tolist(), inst.goals.tolist()
    dist = distances_from_goals(rm, gv)
    out = tswap(nbrs, starts, gv, list(range(14)), dist)
    phi, paths = out
    before = sum(len(p) - 1 for p in paths)
    for reassign in (False, True):
        phi2, better = improve(nbrs, starts, gv, phi, dist, paths, "stay", iterations=40,
                               reassign=reassign)
        assert sum(len(p) - 1 for p in better) <= before
        assert sorted(phi2) == list(range(14)) and (reassign or phi2 == list(phi))
        assert all(p[-1] == gv[phi2[i]] for i, p in enumerate(better))
        assert reference.count_collisions([list(p) for p in better], "stay") == 0
    assert reference.count_collisions([list(p) for p in better], "stay") == 0


def test_improve_with_patience_stops_and_keeps_the_plan_valid():
    """With no iteration bound the search stops after ``patience`` idle iterations (or when
    no robot is delayed), never raises the sum of costs, and tallies its iterations."""
    rm = grid(6, 6)
    nbrs = neighbour_lists(rm)
    inst = random_instance(rm, 16, 5, disjoint=True)
    starts, gv = inst.starts.tolist(), inst.goals.tolist()
    dist = distances_from_goals(rm, gv)
    phi, paths = tswap(nbrs, starts, gv, list(range(16)), dist)
    before = sum(len(p) - 1 for p in paths)
    events = {}
    phi2, better = improve(nbrs, starts, gv, phi, dist, paths, "stay", iterations=None,
                           patience=10, events=events)
    after = sum(len(p) - 1 for p in better)
    assert after <= before and events["lns_iterations"] >= 1
    assert events["lns_accepted"] <= events["lns_iterations"]
    delayed = [i for i, p in enumerate(better) if len(p) - 1 > dist[phi2[i]][starts[i]]]
    assert not delayed or events["lns_iterations"] >= 10
    assert all(p[-1] == gv[phi2[i]] for i, p in enumerate(better))
    assert reference.count_collisions([list(p) for p in better], "stay") == 0


def test_plan_complete_budgeted_search_only_lowers_the_sum_of_costs():
    """The second search phase (patience and time budget) starts from the first phase's
    plan, which is deterministic: the default never ends above ``lns_time=0``."""
    rm = grid(7, 7)
    nbrs = neighbour_lists(rm)
    inst = random_instance(rm, 24, 2, disjoint=True)
    starts, gv = inst.starts.tolist(), inst.goals.tolist()
    dist = distances_from_goals(rm, gv)
    from jaxmrta.assign.hungarian import solve_mdta

    phi = solve_mdta(dist[:, starts].T).tolist()
    runs = [plan_complete(nbrs, starts, gv, phi, dist, "stay", lns_time=0) for _ in range(2)]
    assert runs[0] == runs[1]
    events = {}
    phi2, paths, *_ = plan_complete(nbrs, starts, gv, phi, dist, "stay", events=events)
    assert sum(len(p) - 1 for p in paths) <= sum(len(p) - 1 for p in runs[0][1])
    assert events["lns_iterations"] >= 60 or all(
        len(p) - 1 == dist[phi2[i]][starts[i]] for i, p in enumerate(paths))
    assert reference.count_collisions([list(p) for p in paths], "stay") == 0


# ---------------------------------------------------------------------------------------------
# Plan JSON, check and the CLI


def test_plan_json_declares_waits_and_check_refuses_undeclared_waits():
    inst = make_instance(STAR, [1, 2], [0, 3])
    plan = solve_spacetime(inst, None, {"semantics": "stay"})
    data = plan.to_json()
    assert data["allow_wait"] is True
    assert (data["sum_of_costs"], data["makespan"], data["total_distance"]) == (4, 2, 3)
    again = Plan.from_json(json.loads(json.dumps(data)))
    assert again.allow_wait and again.extras == plan.extras
    del data["allow_wait"]
    ok, problem = check_plan(inst, data)
    assert not ok and "allow_wait" in problem


def test_cli_solve_allow_wait_then_check(tmp_path, capsys):
    inst = tmp_path / "star.json"
    inst.write_text(json.dumps(make_instance(STAR, [1, 2], [0, 3]).to_json()))
    out = tmp_path / "plan.json"
    code = main(["solve", str(inst), "--method", "mdta+st", "--semantics", "stay",
                 "--allow-wait", "-o", str(out)])
    assert code == 0
    assert json.loads(out.read_text())["allow_wait"] is True
    assert main(["check", str(inst), str(out)]) == 0
    code = main(["solve", str(inst), "--method", "mdta", "--allow-wait"])
    assert code == 2 and "--allow-wait is not an option of mdta" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------
# The planners' sparse tables and exchanges


@pytest.mark.parametrize("seed", range(20))
def test_distances_from_goals_and_neighbour_lists_agree_with_breadth_first_search(seed):
    """The N x V table from scipy's BFS and its level bounds equals the plain BFS, on random
    roadmaps with several components (unreachable vertices included)."""
    rng = random.Random(seed)
    V = rng.randint(1, 40)
    edges = {(rng.randrange(V), rng.randrange(V)) for _ in range(rng.randint(0, 2 * V))}
    rm = from_edges(V, sorted((u, v) for u, v in edges if u != v))
    goals = rng.sample(range(V), min(V, 6))
    dist = distances_from_goals(rm, goals)
    assert dist.dtype == np.int32 and dist.shape == (len(goals), V)
    for j, g in enumerate(goals):
        assert dist[j].tolist() == distances_to(rm.neighbours, g).tolist()
    assert neighbour_lists(rm) == [a.tolist() for a in rm.neighbours]


def crossings(nbrs, starts, gv, phi, dist):
    goal_set = set(gv)
    return sum(v in goal_set for i, s in enumerate(starts)
               for v in canonical_path(nbrs, dist[phi[i]], s)[1:-1])


@pytest.mark.parametrize("seed", range(12))
def test_untangle_keeps_the_total_and_lowers_goal_crossings(seed):
    rm = grid(7, 7)
    inst = random_instance(rm, 20, seed)
    starts, gv = inst.starts.tolist(), inst.goals.tolist()
    nbrs, dist = neighbour_lists(rm), distances_from_goals(rm, gv)
    from jaxmrta.assign.hungarian import solve_mdta

    phi = solve_mdta(dist[:, starts].T).tolist()
    new = untangle(nbrs, starts, gv, phi, dist)
    assert sorted(new) == list(range(20))
    total = lambda f: sum(int(dist[f[i]][s]) for i, s in enumerate(starts))  # noqa: E731
    assert total(new) == total(phi)  # still an MDTA assignment
    assert crossings(nbrs, starts, gv, new, dist) <= crossings(nbrs, starts, gv, phi, dist)
    # No exchange is left that would lower the crossings at equal total.
    assert untangle(nbrs, starts, gv, new, dist) == new


def test_untangle_lets_a_robot_stop_on_the_goal_it_crosses():
    line = from_edges(3, [(0, 1), (1, 2)])  # robot 0 at 0 -> 2 crosses goal 1 of robot 1 at 2
    nbrs, dist = neighbour_lists(line), distances_from_goals(line, [2, 1])
    assert untangle(nbrs, [0, 2], [2, 1], [0, 1], dist) == [1, 0]


@pytest.mark.parametrize("seed", range(200))
def test_occupancy_collision_check_agrees_with_the_pairwise_check(seed):
    rng = random.Random(seed)
    nbrs = neighbour_lists(grid(4, 4))
    paths = []
    for _ in range(rng.randint(1, 6)):
        v = rng.randrange(16)
        p = [v]
        for _ in range(rng.randint(0, 6)):
            v = rng.choice(nbrs[v] + [v])
            p.append(v)
        paths.append(p)
    for semantics in ("vanish", "stay"):
        pairs = [(i, k) for i in range(len(paths)) for k in range(i + 1, len(paths))
                 if first_collision(paths[i], paths[k], semantics) is not None]
        assert colliding(paths, semantics) == pairs
        assert _colliding_robots(paths, semantics) == {r for pair in pairs for r in pair}


def test_plan_complete_on_a_benchmark_map_is_valid():
    """random-32-32-10 with 150 robots under "stay": every plan valid (reference oracle)."""
    import pathlib

    rm = from_movingai(pathlib.Path(__file__).parents[1] / "experiments/maps/random-32-32-10.map")
    rng = random.Random(3)
    nbrs = neighbour_lists(rm)
    reach = [v for v in range(rm.n_vertices) if len(nbrs[v])]
    starts, gv = rng.sample(reach, 150), rng.sample(reach, 150)
    dist = distances_from_goals(rm, gv)
    from jaxmrta.assign.hungarian import solve_mdta

    phi = solve_mdta(dist[:, starts].T).tolist()
    phi, paths, how, _, _ = plan_complete(nbrs, starts, gv, phi, dist, "stay",
                                          max_expansions=5000)
    assert paths is not None and sorted(phi) == list(range(150))
    for i, p in enumerate(paths):
        assert p[0] == starts[i] and p[-1] == gv[phi[i]]
        assert all(b == a or b in nbrs[a] for a, b in zip(p, p[1:], strict=False))
    assert all(not reference.collide(paths[i], paths[k], "stay")
               for i in range(150) for k in range(i + 1, 150))
