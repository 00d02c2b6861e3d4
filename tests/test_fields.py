"""paths/fields.py and the goal-rooted distances: neighbour lists and distance fields agree
with breadth-first search."""

import random

import numpy as np
import pytest

from jaxmrta.constants import UNREACHABLE
from jaxmrta.errors import SolverError
from jaxmrta.inputs.roadmap import from_edges
from jaxmrta.paths import fields
from jaxmrta.paths.graphs import distances_from_goals, distances_to
from jaxmrta.paths.tables import goal_tables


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
    assert fields.neighbour_lists(rm) == [a.tolist() for a in rm.neighbours]


@pytest.mark.parametrize("seed", range(20))
def test_the_narrow_table_holds_the_same_distances(seed):
    """``narrow=True``: the same entries as the int32 table; int16 exactly when the roadmap
    is connected (a random graph of several components keeps int32 and its UNREACHABLE)."""
    rng = random.Random(seed)
    V = rng.randint(2, 40)
    edges = {(rng.randrange(V), rng.randrange(V)) for _ in range(rng.randint(0, 2 * V))}
    if seed % 2:  # a spanning path makes it connected
        edges |= {(v, v + 1) for v in range(V - 1)}
    rm = from_edges(V, sorted((u, v) for u, v in edges if u != v))
    goals = rng.sample(range(V), min(V, 6))
    wide, narrow = distances_from_goals(rm, goals), distances_from_goals(rm, goals, narrow=True)
    connected = bool((wide < UNREACHABLE).all())
    assert narrow.dtype == (np.int16 if connected else np.int32)
    assert narrow.tolist() == wide.tolist()
    tables = goal_tables(rm, goals[::-1], goals)
    assert tables.dist.dtype == narrow.dtype and tables.D.dtype == np.int32
    for j in range(len(goals)):
        row = tables.goal_distances(j)
        assert row.dtype == np.int32 and row.tolist() == wide[j].tolist()


def test_the_narrow_table_is_int32_when_twice_a_distance_would_not_fit_int16():
    """A path of 8,200 vertices from its end: four times the first search's depth is 32,796 >=
    2**15, so the table stays int32 (every entry exact); one of 8,000 (31,996) is int16."""
    for V, dtype in ((8200, np.int32), (8000, np.int16)):
        rm = from_edges(V, [(v, v + 1) for v in range(V - 1)])
        dist = distances_from_goals(rm, [0, V - 1], narrow=True)
        assert dist.dtype == dtype
        assert dist[0, -1] == dist[1, 0] == V - 1


@pytest.mark.parametrize("seed", range(20))
def test_next_vertex_and_shortest_path_are_the_canonical_rule(seed):
    """Against the plain-Python reference (Algorithm 9 with the lowest-index neighbour) and
    :func:`jaxmrta.paths.graphs.canonical_path`, from every vertex that reaches the goal, on
    random connected roadmaps and on goal-rooted tables."""
    from jaxmrta import reference
    from jaxmrta.paths.graphs import canonical_path

    rng = random.Random(seed)
    V = rng.randint(1, 30)
    edges = {(rng.randrange(v), v) for v in range(1, V)}  # a spanning tree, then chords
    edges |= {tuple(sorted(rng.sample(range(V), 2))) for _ in range(rng.randint(0, V)) if V > 1}
    rm = from_edges(V, sorted(edges))
    nbrs = fields.neighbour_lists(rm)
    ref_nbrs = reference.adjacency_lists(rm.adjacency.tolist())
    goals = rng.sample(range(V), min(V, 3))
    dist = distances_from_goals(rm, goals)
    for j, g in enumerate(goals):
        ref_dist = reference.dijkstra(ref_nbrs, g)[0]
        for v in range(V):
            path = fields.shortest_path(nbrs, dist[j], v)
            assert path == reference.canonical_path(ref_nbrs, ref_dist, v)
            assert path == canonical_path(nbrs, dist[j], v)
            step = fields.next_vertex(nbrs, dist[j], v)
            assert step == (path[1] if len(path) > 1 else v)


def test_on_the_goal_the_path_is_the_goal_alone():
    rm = from_edges(3, [(0, 1), (1, 2)])
    dist = distances_from_goals(rm, [1])[0]
    nbrs = fields.neighbour_lists(rm)
    assert fields.shortest_path(nbrs, dist, 1) == [1]
    assert fields.next_vertex(nbrs, dist, 1) == 1
    assert fields.shortest_path(nbrs, [1, 0], 0) == [0, 1]  # any sequence of distances


def test_an_unreachable_goal_is_refused_not_looped_on():
    rm = from_edges(4, [(0, 1), (2, 3)])  # two components
    dist = distances_from_goals(rm, [3])[0]
    with pytest.raises(SolverError, match="no path from vertex 0"):
        fields.shortest_path(fields.neighbour_lists(rm), dist, 0)
    assert fields.shortest_path(fields.neighbour_lists(rm), dist, 2) == [2, 3]


def test_ties_go_to_the_lowest_index_neighbour():
    """On a 4-cycle 0-1-3-2-0 both ways from 0 to 3 are shortest: via 1, the lower index."""
    rm = from_edges(4, [(0, 1), (1, 3), (0, 2), (2, 3)])
    dist = distances_from_goals(rm, [3])[0]
    assert fields.shortest_path(fields.neighbour_lists(rm), dist, 0) == [0, 1, 3]
