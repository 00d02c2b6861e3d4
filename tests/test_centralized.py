"""centralized.py: the centralized methods' stages and how their outcomes combine, and
planning with waits through them: the star instance, completeness under "stay" on connected
roadmaps (hypothesis, seeded grids, MovingAI maps with obstacles), the space-time fallback after
graph modification.  Every plan is validated by the independent checker (jaxmrta.check_plan)."""

import random

import numpy as np
import pytest
from cases import MAZE, STAR, assert_valid, random_instance
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxmrta import check_plan, make_instance, reference, solve
from jaxmrta.inputs.gridmap import from_movingai
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.methods.centralized import assignment_outcome
from jaxmrta.methods.planning import spacetime_method as solve_spacetime
from jaxmrta.paths.graphs import canonical_path, distances_to
from jaxmrta.status import MctaOutcome, Outcome, Status
from jaxmrta.types import Evaluation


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




# ---------------------------------------------------------------------------------------------
# Completeness under "stay"


def random_connected(seed, V):
    rng = random.Random(seed)
    edges = {(rng.randrange(v), v) for v in range(1, V)}  # a random spanning tree
    for _ in range(rng.randrange(V)):
        u, v = rng.sample(range(V), 2)
        edges.add((min(u, v), max(u, v)))
    return from_edges(V, sorted(edges))


@pytest.mark.slow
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


@pytest.mark.slow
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














# ---------------------------------------------------------------------------------------------
# Plan JSON, check and the CLI


# ---------------------------------------------------------------------------------------------
# The planners' sparse tables and exchanges


# ---------------------------------------------------------------------------------------------
# The stages' outcomes


def test_assignment_outcome_of_the_mcta_program():
    assert assignment_outcome(None, planned=False) == Outcome()
    assert assignment_outcome(MctaOutcome.OPTIMAL, planned=True) == Outcome()
    limit = assignment_outcome(MctaOutcome.TIME_LIMIT, planned=True)
    assert limit.status == Status.TIME_LIMIT and "time limit" in limit.reason
    alone = assignment_outcome(MctaOutcome.INFEASIBLE, planned=False)
    assert alone.status == Status.NO_COLLISION_FREE_PLAN and "(B.6)" in alone.reason
    # graph modification follows: an infeasible (B.6) does not fail the method
    assert assignment_outcome(MctaOutcome.INFEASIBLE, planned=True) == Outcome()


def test_infeasible_conflict_free_program_then_graph_modification():
    """Figure B.1: (B.6) is infeasible; MCTA alone says so, MCTA+GM resolves the collision."""
    inst = make_instance(grid(2, 3), [4, 2], [1, 0])
    alone = solve(inst, "mcta", formulation="conflict-free")
    assert alone.status == Status.NO_COLLISION_FREE_PLAN and "(B.6)" in alone.reason
    assert alone.stats["mcta_status"] == "infeasible"
    gm = solve(inst, "mcta+gm", formulation="conflict-free")
    assert gm.status == Status.OK and gm.reason == "" and gm.stats["mcta_status"] == "infeasible"
    assert check_plan(inst, gm) == (True, "")


def test_plan_status_is_a_status_and_stats_are_read_only():
    plan = solve(make_instance(STAR, [1, 2], [0, 3]), "mdta")
    assert plan.status is Status.COLLISIONS
    with pytest.raises(TypeError):
        plan.stats["wall_time"] = 0.0  # a plan is built once, by make_plan


def test_mcta_gm_lazy_cliques_through_solve():
    """``formulation="lazy-cliques"`` through ``solve``: from the trajectories alone (no
    conflict graph) and from a given evaluation, the same optimum as the default, checked."""
    from jaxmrta import evaluate

    rng = np.random.default_rng(19)  # MDTA collides: five programs solved
    rm = grid(6, 6)
    inst = make_instance(rm, rng.permutation(36)[:12].tolist(), rng.permutation(36)[:12].tolist())
    default = solve(inst, "mcta+gm")
    ev = evaluate(rm, inst.starts, inst.goals)
    for source in (None, ev):
        plan = solve(inst, "mcta+gm", formulation="lazy-cliques", evaluation=source)
        assert plan.stats["formulation"] == "lazy-cliques"
        assert plan.stats["mcta_status"] == "optimal" and plan.stats["ilp_rounds"] >= 1
        assert (plan.stats["initial_collisions"], plan.stats["initial_total_distance"]) == \
            (default.stats["initial_collisions"], default.stats["initial_total_distance"])
        assert check_plan(inst, plan) == (True, "")
    assert default.stats["formulation"] == "lazy-cliques"  # the default


def test_mcta_gm_runs_lazy_above_the_clique_table_budget(monkeypatch):
    """Above :data:`CLIQUE_TABLE_BUDGET` the default runs ``"lazy"`` and says so; the same
    optimum."""
    import jaxmrta.assign.mcta as mcta

    rng = np.random.default_rng(19)
    inst = make_instance(grid(6, 6), rng.permutation(36)[:12].tolist(),
                         rng.permutation(36)[:12].tolist())
    fast = solve(inst, "mcta+gm")
    monkeypatch.setattr(mcta, "CLIQUE_TABLE_BUDGET", 0)
    lazy = solve(inst, "mcta+gm")
    assert (fast.stats["formulation"], lazy.stats["formulation"]) == ("lazy-cliques", "lazy")
    assert (lazy.stats["initial_collisions"], lazy.stats["initial_total_distance"]) == \
        (fast.stats["initial_collisions"], fast.stats["initial_total_distance"])
