"""jaxmrta.paths.graphs: the breadth-first searches (C where built, scipy otherwise) against the
plain-Python Dijkstra of the reference, on random graphs with unreachable vertices and removed
edges, and the goal tables of both paths against each other."""

import math
import random

import numpy as np
import pytest

from jaxmrta import reference
from jaxmrta.constants import UNREACHABLE
from jaxmrta.errors import TimeLimitError
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.paths import graphs
from jaxmrta.paths.graphs import csr_arrays, distances_from_goals, distances_to, edge_key, fill_depths

needs_c = pytest.mark.skipif(graphs._bfs is None, reason="the C searches are not built here")


def random_roadmap(rng: random.Random, V: int):
    """A random graph on ``V`` vertices with about ``V`` edges: often several components."""
    edges = sorted({edge_key(rng.randrange(V), rng.randrange(V)) for _ in range(V)}
                   - {(v, v) for v in range(V)})
    return from_edges(V, edges), edges


def oracle(neighbours, target: int, removed=frozenset()) -> list[int]:
    kept = [[int(w) for w in neighbours[u] if edge_key(u, int(w)) not in removed]
            for u in range(len(neighbours))]
    return [UNREACHABLE if math.isinf(d) else int(d) for d in reference.dijkstra(kept, target)[0]]


def scipy_only(monkeypatch):
    monkeypatch.setattr(graphs, "_bfs", None)


def test_the_c_searches_are_built():
    """setup.py builds them wherever the package is installed with a C compiler (CI too)."""
    assert graphs._bfs is not None
    assert graphs.search_threads() >= 1


@pytest.mark.parametrize("seed", range(40))
def test_fill_depths_matches_the_oracle_and_scipy(seed, monkeypatch):
    rng = random.Random(seed)
    V = rng.randint(1, 40)
    R, edges = random_roadmap(rng, V)
    indptr, indices = csr_arrays(R.neighbours)
    sources = np.array([rng.randrange(V) for _ in range(5)], dtype=np.int32)
    want = np.array([oracle(R.neighbours, int(s)) for s in sources], dtype=np.int32)
    got = np.empty((len(sources), V), dtype=np.int32)
    fill_depths(indptr, indices, sources, got)
    np.testing.assert_array_equal(got, want)
    scipy_only(monkeypatch)
    again = np.full((len(sources), V), -7, dtype=np.int32)
    fill_depths(indptr, indices, sources, again)
    np.testing.assert_array_equal(again, want)


@pytest.mark.parametrize("seed", range(30))
def test_distances_to_with_removed_edges(seed, monkeypatch):
    """Removed edges (self-loops in a copy of the CSR indices), unreachable vertices: both
    search paths equal the oracle on the modified graph."""
    rng = random.Random(100 + seed)
    V = rng.randint(2, 40)
    R, edges = random_roadmap(rng, V)
    removed = frozenset(rng.sample(edges, min(len(edges), rng.randint(1, 6))))
    targets = rng.sample(range(V), min(V, 4))
    want = [oracle(R.neighbours, t, removed) for t in targets]
    got = [distances_to(R.neighbours, t, removed).tolist() for t in targets]
    scipy_only(monkeypatch)
    old = [distances_to(R.neighbours, t, removed).tolist() for t in targets]
    assert got == want and old == want


@pytest.mark.parametrize("seed", range(8))
def test_goal_tables_equal_on_both_paths_and_threads(seed, monkeypatch):
    """distances_from_goals (int16 where it fits, several blocks on several threads) equals
    the one-search-at-a-time scipy table, entry for entry."""
    rng = np.random.default_rng(seed)
    R = grid(9 + seed, 13)
    goals = rng.integers(0, R.n_vertices, size=300)
    monkeypatch.setattr(graphs, "search_threads", lambda: 3)
    narrow = distances_from_goals(R, goals, narrow=True)
    wide = distances_from_goals(R, goals)
    assert narrow.dtype == np.int16 and wide.dtype == np.int32
    scipy_only(monkeypatch)
    np.testing.assert_array_equal(distances_from_goals(R, goals), wide)
    np.testing.assert_array_equal(narrow, wide)


def test_disconnected_roadmap_keeps_the_wide_table():
    R = from_edges(5, [(0, 1), (1, 2), (3, 4)])
    dist = distances_from_goals(R, [0, 4, 2], narrow=True)
    assert dist.dtype == np.int32
    assert dist.tolist() == [[0, 1, 2, UNREACHABLE, UNREACHABLE],
                             [UNREACHABLE, UNREACHABLE, UNREACHABLE, 1, 0],
                             [2, 1, 0, UNREACHABLE, UNREACHABLE]]


@needs_c
def test_c_search_refuses_bad_input():
    indptr, indices = csr_arrays(from_edges(3, [(0, 1)]).neighbours)
    with pytest.raises(ValueError, match="int16"):
        graphs._bfs.fill(indptr, indices, np.array([0], np.int32), np.empty((1, 3), np.int16),
                         UNREACHABLE)
    with pytest.raises(ValueError, match="source"):
        graphs._bfs.fill(indptr, indices, np.array([3], np.int32), np.empty((1, 3), np.int32),
                         UNREACHABLE)
    with pytest.raises(ValueError, match="out"):
        graphs._bfs.fill(indptr, indices, np.array([0], np.int32), np.empty((2, 3), np.int32),
                         UNREACHABLE)
    bad = indices.copy()
    bad[0] = 7
    with pytest.raises(ValueError, match="range"):
        graphs._bfs.fill(indptr, bad, np.array([0], np.int32), np.empty((1, 3), np.int32),
                         UNREACHABLE)


def test_deadline_stops_the_table_but_not_the_first_block():
    """Past the deadline the first block of 64 goals is still searched, the next is not."""
    R = grid(6, 6)
    goals = np.arange(36).repeat(10)
    assert distances_from_goals(R, goals[:64], deadline=0.0).shape == (64, 36)
    with pytest.raises(TimeLimitError, match="distance tables of 64 of 360 goals"):
        distances_from_goals(R, goals, deadline=0.0)
