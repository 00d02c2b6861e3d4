"""Instances and checks shared by the planner tests (the space-time layer and the centralized
methods): a star roadmap, a small maze, random instances and the plan check both ways."""

import random

from jaxmrta import check_plan, make_instance
from jaxmrta.inputs.roadmap import from_edges, grid, obstacle_grid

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


def grid_instances(seed, count, *, density, max_robots, share):
    """``count`` seeded instances, alternately on the 6x6 grid and on a 7x7 obstacle grid of
    ``density``: ``N`` in ``[3, min(max_robots, V // share)]`` distinct starts and distinct
    goals, disjoint."""
    import numpy as np

    rng = np.random.default_rng(seed)
    for trial in range(count):
        r = obstacle_grid(7, 7, density, rng) if trial % 2 else grid(6, 6)
        N = int(rng.integers(3, min(max_robots, r.n_vertices // share) + 1))
        v = rng.permutation(r.n_vertices)
        yield make_instance(r, v[:N].tolist(), v[N:2 * N].tolist())


def assert_counted_stay_plan(instance, plan) -> dict:
    """A decentralized plan with status ``"ok"``, valid under ``"stay"``, whose message total
    is the sum of the kinds not carried on another and whose state requests are all replied;
    its stats."""
    from jaxmrta.decentral import CARRIED, MESSAGE_KINDS

    ok, problem = check_plan(instance, plan, "stay")
    assert plan.status == "ok" and ok, problem
    s = plan.stats
    assert s["messages"] == sum(s[f"messages_{k}"] for k in MESSAGE_KINDS if k not in CARRIED)
    assert s["messages_state_request"] == s["messages_state_reply"]
    return s
