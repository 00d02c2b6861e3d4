"""Instances and checks shared by the planner tests (the space-time layer and the centralized
methods): a star roadmap, a small maze, random instances and the plan check both ways."""

import random

from jaxmrta import check_plan, make_instance
from jaxmrta.roadmap import from_edges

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
