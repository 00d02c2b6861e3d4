"""paths/waiting.py: the space-time repair of given trajectories and space-time planning,
plan_with_waits (layers 2 and 3 of planning with waits); every plan checked by
jaxmrta.check_plan."""

import itertools
import random
import time

import pytest
from cases import STAR, assert_valid, random_instance

from jaxmrta import reference, solve
from jaxmrta.inputs.gridmap import from_movingai
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.paths import waiting
from jaxmrta.paths.collisions import first_collision
from jaxmrta.paths.fields import neighbour_lists
from jaxmrta.paths.graphs import distances_from_goals


def test_star_under_stay_the_centre_robot_must_arrive_last():
    """Under "stay" a robot parked on the centre blocks the other for ever: for either
    assignment the plan has the centre's robot arrive after the other has crossed it."""
    nbrs = neighbour_lists(STAR)
    dist = distances_from_goals(STAR, [0, 3])
    for phi in ([0, 1], [1, 0]):
        phi, paths, how, _, _ = waiting.plan_with_waits(nbrs, [1, 2], [0, 3], phi, dist, "stay")
        centre = phi.index(0)
        assert paths[centre][-1] == 0
        assert len(paths[centre]) - 1 > paths[1 - centre].index(0)
        assert not reference.collide(paths[0], paths[1], "stay")


def test_repair_replans_only_the_colliding_robots():
    rm = grid(3, 3)
    nbrs = neighbour_lists(rm)
    gv = [5, 7, 0]
    dist = distances_from_goals(rm, gv)
    paths = [[3, 4, 5], [1, 4, 7], [2, 1, 0]]  # robots 0 and 1 meet on 4 at t = 1
    fixed = waiting.repair(nbrs, gv, [0, 1, 2], dist, paths, "vanish")
    assert fixed[2] == paths[2]  # robot 2 was not involved: kept
    for i in range(3):
        for k in range(i + 1, 3):
            assert not reference.collide(fixed[i], fixed[k], "vanish")


def _mdta_start(rm, n: int, seed: int):
    """A seeded disjoint instance on ``rm`` and its MDTA assignment, as plan_with_waits takes
    them: ``(neighbours, starts, goal vertices, dist, phi)``."""
    from jaxmrta.assign.hungarian import solve_mdta

    inst = random_instance(rm, n, seed, disjoint=True)
    starts, gv = inst.starts.tolist(), inst.goals.tolist()
    dist = distances_from_goals(rm, gv)
    return neighbour_lists(rm), starts, gv, dist, solve_mdta(dist[:, starts].T).tolist()


def test_plan_with_waits_budgeted_search_only_lowers_the_sum_of_costs():
    """The second search phase (patience and iteration budget) starts from the first phase's
    plan, which is deterministic: the default never ends above ``lns_budget=0``."""
    nbrs, starts, gv, dist, phi = _mdta_start(grid(7, 7), 24, 2)
    runs = [waiting.plan_with_waits(nbrs, starts, gv, phi, dist, "stay", lns_budget=0) for _ in range(2)]
    assert runs[0] == runs[1]
    events = {}
    phi2, paths, *_ = waiting.plan_with_waits(nbrs, starts, gv, phi, dist, "stay", events=events)
    assert sum(len(p) - 1 for p in paths) <= sum(len(p) - 1 for p in runs[0][1])
    assert events["lns_iterations"] >= 60 or all(
        len(p) - 1 == dist[phi2[i]][starts[i]] for i, p in enumerate(paths))
    assert reference.count_collisions([list(p) for p in paths], "stay") == 0


def _racing_clock(monkeypatch):
    """``time.perf_counter`` that advances 10 ms at every reading."""
    ticks = itertools.count()
    monkeypatch.setattr(time, "perf_counter", lambda: next(ticks) * 0.01)


@pytest.mark.parametrize("objective", ["sum", "makespan"])
def test_plan_with_waits_is_a_function_of_its_input(monkeypatch, objective):
    """The second search phase stops on its iteration budget or its patience, never on a
    clock: it runs past the first phase's 60 iterations here, and a clock racing 10 ms a
    reading (a time budget of 2 ms per robot would stop it at once) gives the same plan."""
    nbrs, starts, gv, dist, phi = _mdta_start(grid(8, 8), 28, 3)
    events = {}
    first = waiting.plan_with_waits(nbrs, starts, gv, phi, dist, "stay", events=events,
                                   objective=objective)
    assert events["lns_iterations"] > 60 and first.status == "ok"
    _racing_clock(monkeypatch)
    assert waiting.plan_with_waits(nbrs, starts, gv, phi, dist, "stay", objective=objective) == first


def test_plan_with_waits_past_its_deadline_says_time_limit():
    """A deadline already passed stops the searches: the completion says ``time_limit`` and
    its trajectories are still collision-free."""
    from jaxmrta.assign.hungarian import solve_mdta

    rm = grid(8, 8)
    inst = random_instance(rm, 28, 3, disjoint=True)
    starts, gv = inst.starts.tolist(), inst.goals.tolist()
    dist = distances_from_goals(rm, gv)
    phi = solve_mdta(dist[:, starts].T).tolist()
    done = waiting.plan_with_waits(neighbour_lists(rm), starts, gv, phi, dist, "stay",
                                  deadline=time.perf_counter() - 1.0)
    assert done.status == "time_limit" and done.reason
    assert reference.count_collisions([list(p) for p in done.paths], "stay") == 0


def test_mdta_gm_falling_back_gives_the_same_plan_twice(monkeypatch):
    """mdta+gm stopped at once (``max_iterations=0``) falls back to the space-time layer:
    its plan is the same in two runs, the second under a racing clock."""
    inst = random_instance(grid(8, 8), 28, 3, disjoint=True)
    runs = []
    for racing in (False, True):
        if racing:
            _racing_clock(monkeypatch)
        plan = solve(inst, "mdta+gm", semantics="stay", allow_wait=True, max_iterations=0)
        assert plan.status == "ok" and plan.stats["fallback"] != "none"
        runs.append((plan.assignment, [tuple(p) for p in plan.paths]))
    assert runs[0] == runs[1]
    assert_valid(inst, plan)


def test_plan_with_waits_on_a_benchmark_map_is_valid():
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
    phi, paths, how, _, _ = waiting.plan_with_waits(nbrs, starts, gv, phi, dist, "stay",
                                          max_expansions=5000)
    assert paths is not None and sorted(phi) == list(range(150))
    for i, p in enumerate(paths):
        assert p[0] == starts[i] and p[-1] == gv[phi[i]]
        assert all(b == a or b in nbrs[a] for a, b in zip(p, p[1:], strict=False))
    assert all(not reference.collide(paths[i], paths[k], "stay")
               for i in range(150) for k in range(i + 1, 150))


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
        assert waiting.colliding(paths, semantics) == pairs
        assert waiting._colliding_robots(paths, semantics) == {r for pair in pairs for r in pair}


def test_one_robot_gets_its_shortest_path():
    rm = grid(3, 4)
    nbrs = neighbour_lists(rm)
    dist = distances_from_goals(rm, [11])
    done = waiting.plan_with_waits(nbrs, [0], [11], [0], dist, "stay")
    assert done.status == "ok" and done.reason == "" and done.phi == [0]
    assert len(done.paths) == 1 and len(done.paths[0]) - 1 == dist[0][0] == 5
    assert done.paths[0][0] == 0 and done.paths[0][-1] == 11


def test_repair_keeps_collision_free_trajectories():
    rm = grid(3, 3)
    gv = [2, 8]
    paths = [[0, 1, 2], [6, 7, 8]]
    assert waiting.repair(neighbour_lists(rm), gv, [0, 1], distances_from_goals(rm, gv), paths,
                           "stay") == paths


def test_repair_gives_none_when_a_robot_finds_no_trajectory():
    """Under "stay" robot 1 parked on the line's middle vertex for ever blocks robot 0, whose
    goal lies beyond it: the repair cannot replan it."""
    rm = from_edges(5, [(v, v + 1) for v in range(4)])
    gv = [4, 2]
    dist = distances_from_goals(rm, gv)
    paths = [[0, 1, 2, 3, 4], [2]]
    assert waiting.repair(neighbour_lists(rm), gv, [0, 1], dist, paths, "stay",
                           max_expansions=2000) is None


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_plan_with_waits_from_colliding_trajectories_repairs_them(semantics):
    rm = grid(3, 3)
    nbrs = neighbour_lists(rm)
    gv = [5, 7, 0]
    dist = distances_from_goals(rm, gv)
    initial = [[3, 4, 5], [1, 4, 7], [2, 1, 0]]  # robots 0 and 1 meet on 4 at t = 1
    done = waiting.plan_with_waits(nbrs, [3, 1, 2], gv, [0, 1, 2], dist, semantics, initial=initial,
                                   exchange=False)
    assert done.planner == "repair" and done.status == "ok"
    assert reference.count_collisions([list(p) for p in done.paths], semantics) == 0
    assert all(p[0] == s and p[-1] == gv[j] for p, s, j in zip(done.paths, [3, 1, 2], done.phi,
                                                                  strict=True))
    assert sum(len(p) - 1 for p in done.paths) >= sum(int(dist[j][s]) for s, j in zip(
        [3, 1, 2], done.phi, strict=True))
