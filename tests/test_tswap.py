"""paths/tswap.py: TSWAP is complete on dense instances under "stay"."""

import random

import pytest

from jaxmrta import reference
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.paths import tswap
from jaxmrta.paths.fields import neighbour_lists
from jaxmrta.paths.graphs import distances_from_goals


def random_connected(seed, V):
    rng = random.Random(seed)
    edges = {(rng.randrange(v), v) for v in range(1, V)}  # a random spanning tree
    for _ in range(rng.randrange(V)):
        u, v = rng.sample(range(V), 2)
        edges.add((min(u, v), max(u, v)))
    return from_edges(V, sorted(edges))


@pytest.mark.parametrize("seed", range(20))
def test_tswap_is_complete_on_dense_instances(seed):
    """TSWAP alone from a random (bad) assignment, up to a robot on every vertex."""
    rng = random.Random(seed)
    rm = grid(5, 5) if seed % 2 else random_connected(seed, 20)
    V = rm.n_vertices
    n = rng.randint(1, V)
    starts, gv = rng.sample(range(V), n), rng.sample(range(V), n)
    phi = rng.sample(range(n), n)
    out = tswap.tswap(neighbour_lists(rm), starts, gv, phi, distances_from_goals(rm, gv))
    assert out is not None
    phi, paths = out
    assert sorted(phi) == list(range(n))
    for i, p in enumerate(paths):
        assert p[0] == starts[i] and p[-1] == gv[phi[i]]
        assert all(b == a or rm.adjacency[a, b] for a, b in zip(p, p[1:], strict=False))
    assert reference.count_collisions([list(p) for p in paths], "stay") == 0


def run(rm, starts, gv, phi, **kw):
    return tswap.tswap(neighbour_lists(rm), starts, gv, phi, distances_from_goals(rm, gv), **kw)


def test_one_robot_takes_its_canonical_shortest_path():
    from jaxmrta.paths.fields import shortest_path

    rm = grid(4, 4)
    events = {}
    phi, paths = run(rm, [0], [15], [0], events=events)
    assert phi == [0]
    assert paths == [shortest_path(neighbour_lists(rm), distances_from_goals(rm, [15])[0], 0)]
    assert events["steps"] == events["moves"] == 6 and events["swaps"] == events["rotations"] == 0


def test_robots_on_their_targets_do_nothing():
    events = {"steps": 5}  # added to what is there
    phi, paths = run(grid(3, 3), [0, 4], [4, 0], [1, 0], events=events)
    assert phi == [1, 0] and paths == [[0], [4]]
    assert events["steps"] == 5 and events["moves"] == 0


def test_the_step_bound_is_reported_as_none():
    assert run(grid(3, 3), [0], [8], [0], max_steps=3) is None  # needs 4
    assert run(grid(3, 3), [0], [8], [0], max_steps=4) == ([0], [[0, 1, 2, 5, 8]])  # exactly 4
    assert run(grid(3, 3), [0], [8], [0], max_steps=8) is not None


def test_a_zero_step_bound_checks_the_starts():
    assert run(grid(3, 3), [0, 4], [4, 0], [1, 0], max_steps=0) == ([1, 0], [[0], [4]])
    assert run(grid(3, 3), [0], [8], [0], max_steps=0) is None


def test_a_robot_in_the_way_on_its_target_swaps_targets():
    """On a line robot 0 at 0 for 2 meets robot 1 parked on its target 1: they swap targets
    (robot 1 goes on to 2, robot 0 takes 1); robots move in index order into vertices empty
    at that moment, so robot 0 waits one step while robot 1 leaves."""
    rm = from_edges(3, [(0, 1), (1, 2)])
    events = {}
    phi, paths = run(rm, [0, 1], [2, 1], [0, 1], events=events)
    assert events["swaps"] >= 1 and sorted(phi) == [0, 1]
    assert phi == [1, 0] and paths == [[0, 0, 1], [1, 2]]
    assert reference.count_collisions(paths, "stay") == 0


def test_a_deadlock_cycle_rotates_targets():
    """Three robots on a triangle, each with the next robot's vertex as its target: the
    cycle of who-wants-whose-vertex is rotated, and every robot ends on a target."""
    rm = from_edges(3, [(0, 1), (1, 2), (0, 2)])
    events = {}
    phi, paths = run(rm, [0, 1, 2], [1, 2, 0], [0, 1, 2], events=events)
    assert events["rotations"] >= 1 and events["rotated"] >= 3
    assert sorted(phi) == [0, 1, 2]
    assert [p[-1] for p in paths] == [[1, 2, 0][j] for j in phi]
    assert reference.count_collisions(paths, "stay") == 0


@pytest.mark.parametrize("seed", range(5))
def test_events_count_the_moves_of_the_trajectories(seed):
    rng = random.Random(seed)
    rm = grid(4, 4)
    n = rng.randint(2, 12)
    starts, gv = rng.sample(range(16), n), rng.sample(range(16), n)
    events = {}
    phi, paths = run(rm, starts, gv, rng.sample(range(n), n), events=events)
    moves = sum(a != b for p in paths for a, b in zip(p, p[1:], strict=False))
    assert events["moves"] == moves
    assert events["steps"] >= max(len(p) - 1 for p in paths)
