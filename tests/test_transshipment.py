"""MDTA as a minimum-cost flow on the roadmap (jaxmrta.assign.transshipment) against the
Hungarian on many seeded instances, the size rule of jaxmrta.assign.objectives, the depth fill
of the breadth-first searches against scipy's shortest paths, and bad input."""

import networkx as nx
import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from jaxmrta import SolverError, make_instance, solve
from jaxmrta.assign import objectives
from jaxmrta.assign.hungarian import solve_mdta, total_distance
from jaxmrta.assign.transshipment import Network, min_cost_flow, transshipment_assignment
from jaxmrta.constants import UNREACHABLE
from jaxmrta.inputs.roadmap import from_networkx, grid
from jaxmrta.paths.graphs import _csr_graph, _fill_depths


def random_graph(rng):
    """A random undirected graph as sorted CSR arrays: a grid with holes, or G(n, p)."""
    if rng.random() < 0.5:
        g = nx.grid_2d_graph(int(rng.integers(1, 9)), int(rng.integers(1, 9)))
        g = nx.convert_node_labels_to_integers(g)
        g.remove_nodes_from([v for v in list(g) if rng.random() < 0.2])
        g = nx.convert_node_labels_to_integers(g)
    else:
        g = nx.gnp_random_graph(int(rng.integers(1, 40)), float(rng.random() * 0.2),
                                seed=int(rng.integers(1 << 30)))
    A = nx.to_scipy_sparse_array(g, nodelist=range(g.number_of_nodes()), format="csr")
    A.sort_indices()
    return A.indptr.astype(np.int64), A.indices.astype(np.int64), g.number_of_nodes()


def hop_distances(indptr, indices, V):
    """``float[V, V]`` hop distances by scipy (the oracle)."""
    A = csr_matrix((np.ones(len(indices)), indices, indptr), shape=(V, V))
    return shortest_path(A, unweighted=True)


@pytest.mark.parametrize("seed", range(60))
def test_the_flow_assignment_is_optimal_like_the_hungarian(seed):
    rng = np.random.default_rng(seed)
    indptr, indices, V = random_graph(rng)
    if V == 0:
        return
    dist = hop_distances(indptr, indices, V)
    # a random deployment inside one component, starts and goals overlapping at times
    comp = np.flatnonzero(np.isfinite(dist[int(rng.integers(V))]))
    N = int(rng.integers(1, len(comp) + 1))
    starts = rng.choice(comp, N, replace=False)
    goals = rng.choice(comp, N, replace=False)
    D = dist[np.ix_(starts, goals)].astype(np.int64)
    phi, total = transshipment_assignment(indptr, indices, starts, goals)
    assert sorted(phi.tolist()) == list(range(N))
    assert total == total_distance(D, solve_mdta(D)) == total_distance(D, phi)
    flow = min_cost_flow(indptr, indices, starts, goals)
    assert flow.min(initial=0) >= 0 and int(flow.sum()) == total


def test_robots_on_goals_and_a_line():
    # a path 0-1-2-3-4: robots at 0, 2; goals at 2, 4: the robot on goal 2 keeps it or not,
    # the total is 4 either way; the flow may not count the shared vertex twice
    g = nx.path_graph(5)
    A = nx.to_scipy_sparse_array(g, format="csr")
    phi, total = transshipment_assignment(A.indptr, A.indices, [0, 2], [2, 4])
    assert total == 4
    assert sorted(phi.tolist()) == [0, 1]


def test_no_path_to_a_goal_is_refused():
    g = nx.Graph([(0, 1), (2, 3)])
    A = nx.to_scipy_sparse_array(g, nodelist=range(4), format="csr")
    with pytest.raises(SolverError, match="no assignment reaches every goal"):
        transshipment_assignment(A.indptr, A.indices, [0, 1], [2, 3])


def test_an_asymmetric_adjacency_is_refused():
    with pytest.raises(SolverError, match="not symmetric"):
        min_cost_flow(np.array([0, 1, 1]), np.array([1]), [0], [1])


@pytest.mark.parametrize("seed", range(6))
def test_the_size_rule_keeps_the_bound_and_gives_an_optimal_assignment(seed, monkeypatch):
    rng = np.random.default_rng(100 + seed)
    roadmap = grid(6, 7)
    V = roadmap.n_vertices
    starts, goals = rng.choice(V, 20, replace=False), rng.choice(V, 20, replace=False)
    instance = make_instance(roadmap, starts.tolist(), goals.tolist())
    D = hop_distances(np.asarray(roadmap.indptr), np.asarray(roadmap.indices), V)
    D = D[np.ix_(starts, goals)].astype(np.int64)
    net = Network.of(instance)
    dense = objectives.assign(D, "sum", network=net)
    assert np.array_equal(dense.phi, solve_mdta(D))  # at or below the limit: the Hungarian
    monkeypatch.setattr(objectives, "DENSE_LIMIT", 5)
    for objective in ("sum", "makespan"):
        flow = objectives.assign(D, objective, network=net)
        assert flow.lower_bound == dense.lower_bound
        assert flow.makespan_lower_bound == dense.makespan_lower_bound
    assert total_distance(D, objectives.assign(D, "sum", network=net).phi) == dense.lower_bound
    plan = solve(instance, "mdta+gm", semantics="stay", allow_wait=True)
    assert plan.lower_bound == dense.lower_bound


def test_a_distance_matrix_of_another_deployment_is_refused(monkeypatch):
    roadmap = grid(3, 3)
    instance = make_instance(roadmap, [0, 1, 2], [6, 7, 8])
    monkeypatch.setattr(objectives, "DENSE_LIMIT", 1)
    with pytest.raises(SolverError, match="disagrees with D"):
        objectives.assign(np.ones((3, 3), dtype=np.int64), network=Network.of(instance))


@pytest.mark.parametrize("seed", range(30))
def test_the_depth_fill_matches_scipy_shortest_paths(seed):
    rng = np.random.default_rng(200 + seed)
    indptr, indices, V = random_graph(rng)
    if V == 0:
        return
    dist = hop_distances(indptr, indices, V)
    graph = _csr_graph(indptr.astype(np.int32), indices.astype(np.int32))
    for s in range(V):
        out = np.full(V, -7, dtype=np.int32)
        _fill_depths(graph, s, out)
        expected = np.where(np.isfinite(dist[s]), dist[s], UNREACHABLE).astype(np.int32)
        assert np.array_equal(out, expected)


def test_a_plan_from_networkx_states_the_flow_bound(monkeypatch):
    g = nx.cycle_graph(12)
    roadmap = from_networkx(g)
    instance = make_instance(roadmap, [0, 3, 6, 9], [1, 4, 7, 10])
    monkeypatch.setattr(objectives, "DENSE_LIMIT", 2)
    plan = solve(instance, "mdta+gm", semantics="stay", allow_wait=True, objective="makespan")
    assert plan.lower_bound == 4 and plan.makespan_lower_bound == 1
