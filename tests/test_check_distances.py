"""The validator's own distances (jaxmrta.check.goal_distances, depths by pointer doubling on
scipy's breadth-first tree) against scipy's shortest paths, unreachable goals included."""

import networkx as nx
import numpy as np
import pytest
from scipy.sparse.csgraph import breadth_first_order, shortest_path

from jaxmrta import make_instance
from jaxmrta.check import _tree_depths, goal_distances
from jaxmrta.inputs.roadmap import from_networkx


@pytest.mark.parametrize("seed", range(40))
def test_tree_depths_are_hop_distances(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 50))
    g = nx.gnp_random_graph(n, float(rng.random() * 0.15), seed=seed)
    A = nx.to_scipy_sparse_array(g, nodelist=range(n), format="csr")
    expected = shortest_path(A, unweighted=True)
    for root in range(n):
        _, pred = breadth_first_order(A, root, directed=False, return_predecessors=True)
        assert np.array_equal(_tree_depths(pred, root), expected[root])


def test_goal_distances_of_an_instance():
    g = nx.path_graph(6)
    g.add_edge(0, 5)
    roadmap = from_networkx(g)
    instance = make_instance(roadmap, [0, 2], [3, 5])
    D = goal_distances(instance)
    assert D.tolist() == [[3.0, 1.0], [1.0, 3.0]]


@pytest.mark.parametrize("seed", range(60))
def test_within_agrees_with_brute_force(seed):
    """check.within (a maximum flow on the entries up to t) against every permutation."""
    import itertools

    from jaxmrta.check import within

    rng = np.random.default_rng(seed)
    N = int(rng.integers(1, 6))
    D = rng.integers(0, 6, size=(N, N)).astype(np.int32)
    D[rng.random((N, N)) < 0.2] = 1 << 20  # unreachable entries
    for t in range(7):
        brute = any(all(D[i, p[i]] <= t for i in range(N))
                    for p in itertools.permutations(range(N)))
        assert within(D, t) == brute
