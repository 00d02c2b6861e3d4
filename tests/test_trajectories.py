"""The whole canonical trajectory table at once against the per-pair canonical paths (the
oracle: ``table_from_paths`` over ``canonical_path``) and against the kernels' trajectories."""

import networkx as nx
import numpy as np
import pytest

from jaxmrta.inputs.roadmap import from_networkx, grid
from jaxmrta.paths.tables import goal_tables
from jaxmrta.paths.trajectories import canonical_table
from jaxmrta.source import table_from_paths


def _roadmaps():
    yield grid(5, 7)
    g = nx.grid_2d_graph(6, 6)
    g.remove_nodes_from([(1, 1), (1, 2), (3, 3), (4, 1)])
    yield from_networkx(nx.convert_node_labels_to_integers(g))
    # two components: some goals are unreachable from some starts
    yield from_networkx(nx.disjoint_union(nx.path_graph(5), nx.cycle_graph(6)))
    yield from_networkx(nx.random_labeled_tree(12, seed=4))


@pytest.mark.parametrize("seed", range(3))
def test_canonical_table_equals_the_per_pair_paths(seed):
    rng = np.random.default_rng(seed)
    for rm in _roadmaps():
        V = rm.n_vertices
        N = min(5, V // 2)
        order = rng.permutation(V)
        tables = goal_tables(rm, order[:N], order[N:2 * N])
        for robots in (range(N), [N - 1, 0], []):
            fast = tables.trajectory_table(robots)
            slow = table_from_paths(tables, robots)
            assert fast.dtype == np.int32 and fast.shape == slow.shape
            assert np.array_equal(fast, slow), (seed, V, list(robots))


def test_canonical_table_equals_the_kernels_trajectories():
    from jaxmrta import evaluate, sample_deployments

    rm = grid(6, 6)
    S, G = sample_deployments(2, rm, 8, 1)
    ev = evaluate(rm, S, G)[0].to_numpy()
    tables = goal_tables(rm, S[0], G[0])
    fast = canonical_table(rm.neighbours, tables.dist, S[0])
    width = fast.shape[2]
    assert np.array_equal(fast, np.asarray(ev.paths)[:, :, :width])
    assert (np.asarray(ev.paths)[:, :, width:] == -1).all()
