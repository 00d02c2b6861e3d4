import networkx as nx
import numpy as np
import pytest

import jaxmrta
from jaxmrta.errors import RoadmapError
from jaxmrta.inputs import gridmap, specs
from jaxmrta.inputs import roadmap as rm


def test_grid_indexing_and_coordinates():
    R = rm.grid(3, 4)  # 3 rows, 4 columns
    assert R.n_vertices == 12 and R.n_edges == 3 * 3 + 2 * 4
    v = 2 * 4 + 1  # y = 2, x = 1
    assert tuple(R.coords[v]) == (1.0, 2.0)
    assert set(R.neighbours[v].tolist()) == {v - 1, v + 1, v - 4}
    assert np.array_equal(R.adjacency, R.adjacency.T) and not R.adjacency.diagonal().any()


def test_hexagonal_8x8_has_the_thesis_160_vertices():
    R = rm.hexagonal(8, 8)
    assert R.n_vertices == 160
    lengths = np.linalg.norm(R.coords[R.edges[:, 0]] - R.coords[R.edges[:, 1]], axis=1)
    np.testing.assert_allclose(lengths, 1.0, atol=1e-5)
    assert int(R.adjacency.sum(axis=1).max()) == 3


def test_networkx_round_trip():
    G = nx.random_geometric_graph(30, 0.4, seed=3)
    R = rm.from_networkx(G)
    H = R.to_networkx()
    assert nx.is_isomorphic(G, H)
    assert rm.from_networkx(H) == R


def test_movingai_map(tmp_path):
    text = "type octile\nheight 3\nwidth 4\nmap\n..@.\n.TG.\nS..W\n"
    path = tmp_path / "m.map"
    path.write_text(text)
    R = gridmap.from_movingai(path)
    # passable: (0,0) (1,0) (3,0) | (0,1) (2,1) (3,1) | (0,2) (1,2) (2,2)
    assert R.n_vertices == 9
    G = R.to_networkx()
    assert nx.is_connected(G)
    pos = {tuple(p) for p in R.coords.tolist()}
    assert (2.0, 0.0) not in pos and (1.0, 1.0) not in pos and (3.0, 2.0) not in pos


@pytest.mark.parametrize(
    "edges, coords, message",
    [
        ([(0, 0)], None, "self-loop"),
        ([(0, 5)], None, "out of range"),
        ([(0, 1)], [[0, 0], [float("nan"), 1], [2, 2]], "not finite"),
        ([(0, 1)], [[0, 0]], "shape"),
        # coordinates beyond float32: refused, never turned into infinities
        ([(0, 1)], [[0, 0], [1e308, 1], [2, 2]], r"vertex 1 are \[1e\+308, 1.0\]: not finite float32"),
        ([(0, 1)], [[0, 0], [1, -4e38], [2, 2]], "not finite float32"),
        ([(0, 1)], [[0, 0], [10**400, 1], [2, 2]], "an integer beyond float64"),
    ],
)
def test_bad_roadmaps_raise_clear_errors(edges, coords, message):
    with pytest.raises(RoadmapError, match=message):
        rm.from_edges(3, edges, coords)


def test_empty_roadmap_is_an_error():
    with pytest.raises(RoadmapError, match="empty"):
        rm.from_edges(0, [])
    with pytest.raises(RoadmapError, match="empty"):
        rm.from_networkx(nx.Graph())
    assert issubclass(RoadmapError, ValueError)


def test_spec_parsing():
    assert specs.parse_spec("grid:10x10").n_vertices == 100
    assert specs.parse_spec("hex:8x8").n_vertices == 160
    with pytest.raises(RoadmapError, match="unknown roadmap spec"):
        specs.parse_spec("torus:3")
    with pytest.raises(RoadmapError, match="grid:ROWSxCOLS"):
        specs.parse_spec("grid:ten")
    assert jaxmrta.grid(2, 2) == rm.grid(2, 2)


def test_obstacle_grid_connected_reproducible_and_validated():
    from jaxmrta.inputs.roadmap import obstacle_grid

    assert obstacle_grid(4, 5, 0.0, 0) == rm.grid(4, 5)  # nothing blocked: the grid itself
    for seed in range(20):
        r = obstacle_grid(7, 7, 0.3, seed)
        assert r == obstacle_grid(7, 7, 0.3, np.random.default_rng(seed))
        assert nx.is_connected(r.to_networkx()) and 1 <= r.n_vertices < 49
        cells = {tuple(c) for c in r.coords.tolist()}
        assert len(cells) == r.n_vertices  # distinct grid cells, unit edges between them
        for u, v in r.edges.tolist():
            assert np.abs(r.coords[u] - r.coords[v]).sum() == 1
    for bad in (-0.1, 1.0):
        with pytest.raises(RoadmapError, match="obstacle density"):
            obstacle_grid(3, 3, bad, 0)


def test_csr_neighbour_table_and_lazy_adjacency_agree():
    R = rm.from_edges(6, np.asarray([[4, 1], [1, 4], [0, 5], [2, 1], [5, 3], [1, 0]]))
    assert R.edges.tolist() == [[0, 1], [0, 5], [1, 2], [1, 4], [3, 5]]  # sorted, once
    assert R.indptr.tolist() == [0, 2, 5, 6, 7, 8, 10]
    assert [n.tolist() for n in R.neighbours] == [[1, 5], [0, 2, 4], [1], [5], [1], [0, 3]]
    assert R.neighbour_table.tolist() == [[1, 5, -1], [0, 2, 4], [1, -1, -1], [5, -1, -1],
                                          [1, -1, -1], [0, 3, -1]]
    assert "adjacency" not in R.__dict__  # not built until asked for
    A = R.adjacency
    assert np.array_equal(A, A.T) and not A.diagonal().any() and A.sum() == 2 * R.n_edges
    assert [np.flatnonzero(row).tolist() for row in A] == [n.tolist() for n in R.neighbours]
    assert rm.from_adjacency(A, R.coords) == R


@pytest.mark.parametrize("edges, message", [
    ([(0, True)], r"\[0, True\] is not a pair"),
    ([(0, 1.0)], r"\[0, 1.0\] is not a pair"),
    ([(0, 1, 2)], "is not a pair"),
    ([0], "0 is not a pair"),
    ([(0, 1), (2, -1)], r"\(2, -1\) is out of range"),
    (np.asarray([[0, 1], [2, 2]]), r"\(2, 2\) is a self-loop"),
    (np.asarray([[0.0, 1.0]]), "is not a pair"),
])
def test_malformed_edges_name_the_first_bad_one(edges, message):
    with pytest.raises(RoadmapError, match=message):
        rm.from_edges(3, edges)


def test_large_roadmaps_build_without_dense_tables():
    R = rm.grid(300, 1000)  # 300k vertices: the dense adjacency would be 90 GB
    assert R.n_vertices == 300_000 and R.neighbour_table.shape == (300_000, 4)
    with pytest.raises(RoadmapError, match="dense adjacency"):
        R.adjacency  # noqa: B018 (the property raises)


@pytest.mark.parametrize("seed", range(12))
def test_components_and_largest_component_match_networkx(seed):
    import networkx as nx

    from jaxmrta.inputs.roadmap import from_networkx, largest_component

    G = nx.gnp_random_graph(14, 0.12, seed=seed)
    R = from_networkx(G)
    comps = list(nx.connected_components(R.to_networkx()))
    labels = R.components
    assert len(set(labels.tolist())) == len(comps)
    for c in comps:
        assert len({int(labels[v]) for v in c}) == 1
    best = max(comps, key=lambda c: (len(c), -min(c)))
    assert largest_component(R).tolist() == sorted(best)


@pytest.mark.parametrize("text, message", [
    # the header must agree with the rows: never read truncated
    ("type octile\nheight 2\nwidth 4\nmap\n....\n....\n....\n....\n", "has 4 rows, its header says height 2"),
    ("type octile\nheight 4\nwidth 2\nmap\n....\n....\n....\n....\n", "row 0 has 4 cells, its header says width 2"),
    ("type octile\nheight 2\nwidth 4\nmap\n....\n...\n", "row 1 has 3 cells"),
    ("type octile\nheight 3\nwidth 4\nmap\n....\n....\n", "has 2 rows, its header says height 3"),
    ("type hexagon\nheight 2\nwidth 2\nmap\n..\n..\n", "of type 'hexagon': only 'type octile'"),
    ("type octile\nheight -2\nwidth 2\nmap\n..\n..\n", "height -2 and width 2 must be positive"),
    ("type octile\nheight 2\nwidth 0\nmap\n\n\n", "must be positive"),
    ("type octile\nheight 99999999999999999999\nwidth 2\nmap\n..\n", "valid height/width"),
])
def test_a_map_whose_header_disagrees_with_its_rows_is_refused(tmp_path, text, message):
    path = tmp_path / "m.map"
    path.write_text(text)
    with pytest.raises(RoadmapError, match=message):
        gridmap.read_movingai(path)


def test_a_map_may_end_in_empty_lines_and_crlf(tmp_path):
    path = tmp_path / "m.map"
    path.write_bytes(b"type octile\r\nheight 2\r\nwidth 3\r\nmap\r\n...\r\n.@.\r\n\r\n\n")
    assert gridmap.read_movingai(path).roadmap.n_vertices == 5


def test_placement_candidates_are_the_largest_component_or_one_line():
    """Random deployments are drawn from the largest component; one that cannot hold N
    distinct starts and N distinct goals (2N vertices when disjoint) is refused in one line."""
    from jaxmrta.errors import InstanceError

    R = rm.from_edges(7, [(0, 1), (1, 2), (2, 3), (4, 5)], np.zeros((7, 2)))
    assert rm.placement_candidates(R, 2).tolist() == [0, 1, 2, 3]
    assert rm.placement_candidates(R, 4, disjoint=False).tolist() == [0, 1, 2, 3]
    for n, disjoint in ((3, True), (5, False), (0, True)):
        with pytest.raises(InstanceError) as err:
            rm.placement_candidates(R, n, disjoint)
        assert "\n" not in str(err.value) and "largest connected component has 4" in str(err.value)
