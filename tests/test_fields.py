"""paths/fields.py and the goal-rooted distances: neighbour lists and distance fields agree
with breadth-first search."""

import random

import numpy as np
import pytest

from jaxmrta.paths.complete import (
    neighbour_lists,
)
from jaxmrta.paths.graphs import distances_from_goals, distances_to
from jaxmrta.roadmap import from_edges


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
