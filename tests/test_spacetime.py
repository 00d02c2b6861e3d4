"""Space-time search with waits (jaxmrta.paths.spacetime): the reservation table, A* against a
brute-force breadth-first search of the time-expanded graph, and Definition 1 on its output."""

import random

import networkx as nx
import pytest
from hypothesis import given
from hypothesis import strategies as st

from jaxmrta import reference
from jaxmrta.errors import SemanticsError
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.paths.graphs import distances_to
from jaxmrta.paths.spacetime import Reservations, makespan, plan_path, sum_of_costs, travelled, trim


def nbrs_of(roadmap):
    return [a.tolist() for a in roadmap.neighbours]


def dist_to(roadmap, goal):
    return distances_to(roadmap.neighbours, goal).tolist()


def valid_moves(nbrs, path):
    return all(b == a or b in nbrs[a] for a, b in zip(path, path[1:], strict=False))


def brute_force_arrival(nbrs, start, goal, res, horizon):
    """Breadth-first search over (vertex, time) up to ``horizon``: the earliest arrival."""
    if not res.vertex_free(start, 0):
        return None
    frontier = {start}
    for t in range(horizon + 1):
        if goal in frontier and res.can_end(goal, t):
            return t
        frontier = {w for v in frontier for w in (v, *nbrs[v]) if res.move_free(v, w, t)}
        if not frontier:
            return None
    return None


def test_empty_table_gives_shortest_distance():
    rm = grid(5, 5)
    nbrs = nbrs_of(rm)
    for goal in (0, 12, 24):
        d = dist_to(rm, goal)
        for start in range(25):
            p = plan_path(nbrs, start, goal, Reservations("stay"), d)
            assert p[0] == start and p[-1] == goal and len(p) - 1 == d[start]
            assert valid_moves(nbrs, p)


def test_waits_for_a_crossing_robot():
    # A corridor 0-1-2 with a side vertex 3 off 1: robot A goes 3 -> 1 -> 0 while B, reserved,
    # goes 0 -> 1 -> 2.  Under "vanish" B leaves at 2; A must let B pass through 1 first.
    rm = from_edges(4, [(0, 1), (1, 2), (1, 3)])
    nbrs = nbrs_of(rm)
    for semantics in ("vanish", "stay"):
        res = Reservations(semantics)
        res.add(0, [0, 1, 2])
        p = plan_path(nbrs, 3, 0, res, dist_to(rm, 0))
        assert p is not None and p[0] == 3 and p[-1] == 0
        assert not reference.collide(p, [0, 1, 2], semantics)
        assert len(p) - 1 > 2  # it waited


def test_edge_swaps_are_refused():
    rm = from_edges(3, [(0, 1), (1, 2)])  # a line: a swap is the only way past, so no path
    res = Reservations("vanish")
    res.add(0, [1, 0])
    assert plan_path(nbrs_of(rm), 0, 1, res, dist_to(rm, 1)) is None


def test_stay_parked_robot_blocks_and_goal_must_stay_free():
    rm = from_edges(3, [(0, 1), (1, 2)])
    nbrs = nbrs_of(rm)
    res = Reservations("stay")
    res.add(0, [1])  # parked on the middle vertex from t = 0
    assert plan_path(nbrs, 0, 2, res, dist_to(rm, 2)) is None
    res = Reservations("vanish")
    res.add(0, [1])  # under "vanish" it leaves after t = 0
    assert plan_path(nbrs, 0, 2, res, dist_to(rm, 2)) == [0, 1, 2]
    # "stay": the goal 1 is crossed at t = 3 by another robot: arrive only after that.
    rm = grid(3, 3)
    res = Reservations("stay")
    res.add(0, [3, 6, 7, 4, 5])  # through vertex 4 at t = 3
    p = plan_path(nbrs_of(rm), 1, 4, res, dist_to(rm, 4))
    assert p[-1] == 4 and len(p) - 1 >= 4
    assert not reference.collide(p, [3, 6, 7, 4, 5], "stay")


def test_reservations_add_remove_roundtrip():
    res = Reservations("stay")
    res.add(0, [0, 1, 1, 2])
    assert not res.vertex_free(1, 2) and not res.vertex_free(2, 10) and res.last_time == 3
    assert not res.move_free(2, 1, 2)  # a swap with robot 0's move 1 -> 2 during (2, 3)
    assert res.move_free(3, 0, 0)  # following robot 0 onto vertex 0, which it left at t = 1
    assert not res.move_free(3, 1, 1)  # robot 0 waits on 1 at t = 2
    assert not res.can_end(1, 2) and res.can_end(1, 3) is True and not res.can_end(2, 9)
    assert res.remove(0) == (0, 1, 1, 2)
    assert res.vertex_free(2, 10) and res.last_time == 0 and 0 not in res
    with pytest.raises(SemanticsError):
        Reservations("park")


def test_helpers():
    assert trim([1, 2, 2, 2]) == [1, 2] and trim([3]) == [3]
    paths = [[0, 0, 1], [5, 6]]
    assert sum_of_costs(paths) == 3 and makespan(paths) == 2 and travelled(paths[0]) == 1


def random_connected(seed, V):
    rng = random.Random(seed)
    edges = {(rng.randrange(v), v) for v in range(1, V)}  # a random tree
    for _ in range(V // 2):
        u, v = rng.sample(range(V), 2)
        edges.add((min(u, v), max(u, v)))
    return from_edges(V, sorted(edges))


@given(seed=st.integers(0, 10_000), V=st.integers(3, 14), semantics=st.sampled_from(["vanish", "stay"]))
def test_sequential_planning_is_collision_free_and_optimal(seed, V, semantics):
    """Robots planned one after another: each trajectory is valid, collision-free with all the
    earlier ones (reference oracle), and arrives exactly when brute-force BFS says it can."""
    rm = random_connected(seed, V)
    nbrs = nbrs_of(rm)
    rng = random.Random(seed)
    n = rng.randint(1, max(1, V // 2))
    starts = rng.sample(range(V), n)
    goals = rng.sample(range(V), n)
    res = Reservations(semantics)
    planned = []
    for i in range(n):
        d = dist_to(rm, goals[i])
        horizon = res.last_time + V
        p = plan_path(nbrs, starts[i], goals[i], res, d)
        expected = brute_force_arrival(nbrs, starts[i], goals[i], res, horizon)
        if p is None:
            assert expected is None
            continue
        assert len(p) - 1 == expected
        assert p[0] == starts[i] and p[-1] == goals[i] and valid_moves(nbrs, p)
        assert len(p) - 1 >= d[starts[i]]
        for q in planned:
            assert not reference.collide(p, q, semantics)
        res.add(i, p)
        planned.append(p)


def test_networkx_distance_agrees_on_a_random_graph():
    rm = random_connected(7, 30)
    G = rm.to_networkx()
    nbrs = nbrs_of(rm)
    for goal in (0, 17):
        lengths = nx.single_source_shortest_path_length(G, goal)
        d = dist_to(rm, goal)
        for s, L in lengths.items():
            assert len(plan_path(nbrs, s, goal, Reservations("vanish"), d)) - 1 == L


def test_a_sealed_goal_is_refused_and_max_expansions_bounds_the_search():
    """Two parked robots wall off the goal of a 6x6 grid's corner while a reserved robot moves
    for 60 steps: the search (static after the last reservation) still ends with None; a
    solvable search with too small a budget also returns None, and with enough, the path."""
    rm = grid(6, 6)
    nbrs = nbrs_of(rm)
    res = Reservations("stay")
    res.add(0, [1])
    res.add(1, [6])  # corner 0 is cut off
    res.add(2, [35] + [34, 35] * 30)
    assert plan_path(nbrs, 20, 0, res, dist_to(rm, 0)) is None
    free = Reservations("stay")
    assert plan_path(nbrs, 35, 0, free, dist_to(rm, 0), max_expansions=3) is None
    assert len(plan_path(nbrs, 35, 0, free, dist_to(rm, 0), max_expansions=100)) == 11
