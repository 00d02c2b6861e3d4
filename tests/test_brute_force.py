"""assign/brute_force.py: Problem 2 by exhaustive search, checked against a plainer search (every
assignment and every tuple of simple paths, Definition 1 by the reference) on tiny instances."""

import itertools
import random

import networkx as nx
import numpy as np
import pytest
from cases import STAR

from jaxmrta import reference
from jaxmrta.assign import brute_force
from jaxmrta.assign.hungarian import solve_mdta
from jaxmrta.errors import SolverError
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.paths.graphs import distances_from_goals


def collide_with(semantics):
    return lambda p, q: reference.collide(list(p), list(q), semantics)


def plain_optimum(roadmap, starts, goals, semantics):
    """The least total length over every permutation and every tuple of simple paths that is
    pairwise collision-free (None when there is none)."""
    G = roadmap.to_networkx()
    N = len(starts)

    def paths(s, g):
        return [[s]] if s == g else [list(p) for p in nx.all_simple_paths(G, s, g)]

    P = [[paths(s, g) for g in goals] for s in starts]
    best = None
    for phi in itertools.permutations(range(N)):
        for choice in itertools.product(*(P[i][phi[i]] for i in range(N))):
            if any(reference.collide(choice[i], choice[k], semantics)
                   for i in range(N) for k in range(i + 1, N)):
                continue
            total = sum(len(p) - 1 for p in choice)
            if best is None or total < best:
                best = total
    return best


def tiny_instance(seed: int):
    """Three robots on a random connected roadmap of 6-8 vertices (a spanning tree and a few
    more edges), distinct starts and goals, disjoint: some need detours, some have no plan."""
    rng = random.Random(seed)
    V = rng.randint(6, 8)
    edges = {(rng.randrange(v), v) for v in range(1, V)}
    for _ in range(rng.randint(0, V // 2)):
        u, v = rng.sample(range(V), 2)
        edges.add((min(u, v), max(u, v)))
    vs = rng.sample(range(V), 6)
    return from_edges(V, sorted(edges)), vs[:3], vs[3:]


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
@pytest.mark.parametrize("seed", range(16))
def test_the_optimum_equals_the_plain_search_and_is_a_valid_plan(seed, semantics):
    rm, starts, goals = tiny_instance(seed)
    N = len(starts)
    res = brute_force.solve_brute_force(rm, starts, goals, collide_with(semantics))
    expected = plain_optimum(rm, starts, goals, semantics)
    assert res.total == expected
    assert res.n_paths >= N and res.nodes >= 1
    if expected is None:
        assert res.phi is None and res.paths is None
        return
    assert sorted(res.phi) == list(range(N))
    D = distances_from_goals(rm, goals)[:, starts].T
    assert res.total >= D[np.arange(N), solve_mdta(D)].sum()  # never below MDTA's optimum
    assert res.total == sum(len(p) - 1 for p in res.paths)
    for i, p in enumerate(res.paths):
        assert p[0] == starts[i] and p[-1] == goals[res.phi[i]] and len(set(p)) == len(p)
        assert all(rm.adjacency[a, b] for a, b in itertools.pairwise(p))
    assert reference.count_collisions([list(p) for p in res.paths], semantics) == 0


def test_one_robot_takes_its_shortest_path():
    rm = grid(3, 3)
    res = brute_force.solve_brute_force(rm, [0], [8], collide_with("vanish"))
    assert res.phi == (0,) and res.total == 4 and len(res.paths[0]) == 5


def test_robots_on_their_goals_stay_there():
    res = brute_force.solve_brute_force(grid(2, 3), [1, 4], [4, 1], collide_with("stay"))
    assert res.phi == (1, 0) and res.total == 0 and res.paths == ((1,), (4,))


def test_the_star_has_no_plan_without_waiting():
    """Leaves 1 and 2 to the centre 0 and leaf 3: whoever takes the centre meets the other
    there at time 1, whichever goal each takes, under both semantics."""
    for semantics in ("vanish", "stay"):
        res = brute_force.solve_brute_force(STAR, [1, 2], [0, 3], collide_with(semantics))
        assert res.phi is None and res.paths is None and res.total is None


def test_an_unreachable_goal_means_no_plan():
    rm = from_edges(4, [(0, 1), (2, 3)])  # two components
    res = brute_force.solve_brute_force(rm, [0, 1], [2, 3], collide_with("vanish"))
    assert res.phi is None and res.total is None and res.n_paths == 0


def test_too_many_robots_are_refused():
    rm = grid(3, 3)
    n = brute_force.MAX_ROBOTS + 1
    with pytest.raises(SolverError, match="robots"):
        brute_force.solve_brute_force(rm, list(range(n)), list(range(n)), collide_with("vanish"))


def test_simple_paths_shortest_first_then_lexicographic():
    G = grid(3, 3).to_networkx()
    paths = brute_force.simple_paths(G, 0, 8, budget=1000)
    expected = sorted((tuple(p) for p in nx.all_simple_paths(G, 0, 8)), key=lambda p: (len(p), p))
    assert paths == expected and len(paths) == 12
    assert paths[0] == (0, 1, 2, 5, 8)  # the six shortest, lowest indices first
    assert brute_force.simple_paths(G, 4, 4, budget=0) == [(4,)]
    assert brute_force.simple_paths(nx.Graph([(0, 1), (2, 3)]), 0, 3, budget=10) == []


def test_simple_paths_refuse_past_the_budget():
    G = grid(3, 3).to_networkx()
    assert len(brute_force.simple_paths(G, 0, 8, budget=12)) == 12
    with pytest.raises(SolverError, match="simple paths"):
        brute_force.simple_paths(G, 0, 8, budget=11)
