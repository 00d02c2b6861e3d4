"""paths/tswap.py: TSWAP is complete on dense instances under "stay"."""

import random

import pytest

from jaxmrta import reference
from jaxmrta.paths import tswap
from jaxmrta.paths.fields import neighbour_lists
from jaxmrta.paths.graphs import distances_from_goals
from jaxmrta.roadmap import from_edges, grid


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
