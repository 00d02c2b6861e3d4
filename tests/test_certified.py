"""jaxmrta.certified: the validator's sparse bounds against scipy's dense assignment and an
independent breadth-first search, on random roadmaps with ties, unreachable goals and
instances without any finite assignment."""

import itertools
import random

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from jaxmrta import certified
from jaxmrta.check import goal_distances
from jaxmrta.errors import CertificateError
from jaxmrta.inputs.instance import make_instance
from jaxmrta.inputs.roadmap import from_edges, grid


def random_case(seed: int, connected: bool = False):
    """A random roadmap (often disconnected unless ``connected``) and distinct starts and
    goals; ``D`` the dense distances with ``inf`` where there is no path."""
    rng = random.Random(seed)
    V = rng.randint(1, 30)
    pairs = {(min(u, v), max(u, v)) for u, v in
             ((rng.randrange(V), rng.randrange(V)) for _ in range(rng.randint(0, 2 * V)))}
    if connected:
        pairs |= {(v, v + 1) for v in range(V - 1)}
    edges = sorted(pairs - {(v, v) for v in range(V)})
    R = from_edges(V, edges)
    n = rng.randint(1, V)
    starts, goals = rng.sample(range(V), n), rng.sample(range(V), n)
    return R, starts, goals, bfs_distances(R, starts, goals)


def bfs_distances(R, starts, goals) -> np.ndarray:
    """``D[i, j] = d(starts[i], goals[j])`` by plain breadth-first search, ``inf`` without path."""
    nb = [list(map(int, a)) for a in R.neighbours]
    D = np.full((len(starts), len(goals)), np.inf)
    for j, g in enumerate(goals):
        dist, level = {g: 0}, [g]
        while level:
            nxt = []
            for v in level:
                for w in nb[v]:
                    if w not in dist:
                        dist[w] = dist[v] + 1
                        nxt.append(w)
            level = nxt
        for i, s in enumerate(starts):
            D[i, j] = dist.get(s, np.inf)
    return D


def dense_total(D: np.ndarray):
    try:
        rows, cols = linear_sum_assignment(D)
    except ValueError:  # no assignment of finite total
        return None
    return int(D[rows, cols].sum())


@pytest.mark.parametrize("seed", range(150))
def test_least_total_equals_the_dense_hungarian(seed):
    R, starts, goals, D = random_case(seed)
    assert certified.least_total(R, starts, goals) == dense_total(D)


@pytest.mark.parametrize("seed", range(20))
def test_least_total_with_ties_on_grids(seed):
    """Grids: many assignments of the same total."""
    rng = np.random.default_rng(seed)
    R = grid(int(rng.integers(2, 7)), int(rng.integers(2, 7)))
    n = int(rng.integers(1, R.n_vertices + 1))
    starts = rng.choice(R.n_vertices, n, replace=False)
    goals = rng.choice(R.n_vertices, n, replace=False)
    D = bfs_distances(R, starts.tolist(), goals.tolist())
    assert certified.least_total(R, starts, goals) == dense_total(D)
    if n == R.n_vertices:  # every vertex a start and a goal
        assert certified.least_total(R, starts, starts) == 0


def test_no_finite_assignment_is_none():
    R = from_edges(4, [(0, 1), (2, 3)])
    assert certified.least_total(R, [0, 1], [2, 3]) is None
    assert certified.least_total(R, [0, 2], [3, 1]) == 2
    assert certified.least_total(from_edges(2, []), [0], [1]) is None


@pytest.mark.parametrize("seed", range(60))
def test_pairs_within_and_within(seed):
    R, starts, goals, D = random_case(seed, connected=seed % 2 == 0)
    n = len(starts)
    for t in (0, 1, 2, 4, 40):
        i, j, d = certified.pairs_within(R, starts, goals, t)
        got = sorted(zip(i.tolist(), j.tolist(), d.tolist(), strict=True))
        want = sorted((a, b, int(D[a, b])) for a, b in zip(*np.nonzero(D <= t), strict=True))
        assert got == want
        brute = n <= 7 and any(all(D[a, p[a]] <= t for a in range(n))
                               for p in itertools.permutations(range(n)))
        if n <= 7:
            assert certified.within(n, i, j) == brute


def test_the_certificate_refuses_a_wrong_flow_or_potentials():
    tail, head = np.array([0, 1]), np.array([1, 0])
    supply = np.array([1, -1])
    certified._certify(tail, head, np.array([1, 0]), np.array([0, 1]), supply)
    with pytest.raises(CertificateError, match="route"):
        certified._certify(tail, head, np.array([0, 0]), np.array([0, 1]), supply)
    with pytest.raises(CertificateError, match="potentials"):
        certified._certify(tail, head, np.array([1, 0]), np.array([0, 0]), supply)


def test_check_uses_the_same_total_as_its_dense_path():
    """check's MDTA total (certified flow) equals its own dense Hungarian on goal_distances."""
    for seed in range(10):
        rng = np.random.default_rng(seed)
        R = grid(5, 6)
        s = rng.choice(30, 8, replace=False)
        g = rng.choice(30, 8, replace=False)
        inst = make_instance(R, s, g)
        D = goal_distances(inst)
        assert certified.least_total(R, s, g) == dense_total(D.astype(float))
