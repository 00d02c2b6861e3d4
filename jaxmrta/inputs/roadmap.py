"""Roadmaps: undirected, simple graphs with unit-time edges, held as sorted edge lists.

A robot crosses one edge per time step whatever the edge's drawn length; vertex coordinates
serve only the Euclidean communication radius of the decentralized methods and the figures.

The stored form grows with ``V + E``: the sorted edge list and a compressed sparse row (CSR)
neighbour structure.  No ``V x V`` array is built unless a caller asks for
:attr:`Roadmap.adjacency`.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InstanceError, RoadmapError

if TYPE_CHECKING:  # networkx is imported where a function needs it (its import takes ~0.3 s)
    import networkx as nx

#: The most bytes :attr:`Roadmap.adjacency` may allocate (``V^2`` booleans): 1 GiB.
DENSE_ADJACENCY_BYTES = 1 << 30


@dataclasses.dataclass(frozen=True, eq=False)
class Roadmap:
    """An undirected simple graph on vertices ``0 .. V-1``.

    Attributes:
      coords: ``float32[V, 2]`` vertex positions ``(x, y)``.
      edges: ``int32[E, 2]`` each undirected edge once, ``u < v``, sorted.
      indptr: ``int32[V + 1]`` CSR row pointers: the neighbours of ``u`` are
        ``indices[indptr[u] : indptr[u + 1]]``.
      indices: ``int32[2E]`` CSR column indices, each vertex's neighbours in increasing order.
    """

    coords: np.ndarray
    edges: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray

    @property
    def n_vertices(self) -> int:
        """``V``, the number of vertices."""
        return self.coords.shape[0]

    @property
    def n_edges(self) -> int:
        """``E``, the number of undirected edges."""
        return self.edges.shape[0]

    @functools.cached_property
    def degrees(self) -> np.ndarray:
        """``int32[V]`` the number of neighbours of each vertex."""
        return np.diff(self.indptr).astype(np.int32)

    @functools.cached_property
    def components(self) -> np.ndarray:
        """``int32[V]`` the connected-component label of every vertex, from the CSR arrays
        (scipy's ``connected_components``, ``O(V + E)``, no ``V x V`` table); read-only.
        The one home of the roadmap's connectivity (:func:`largest_component`)."""
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import connected_components

        V = self.n_vertices
        graph = csr_matrix((np.ones(len(self.indices), dtype=np.int8), self.indices,
                            self.indptr), shape=(V, V))
        labels = connected_components(graph, directed=False)[1].astype(np.int32)
        labels.setflags(write=False)
        return labels

    @functools.cached_property
    def neighbours(self) -> tuple[np.ndarray, ...]:
        """``neighbours[u]``: the neighbours of ``u`` in increasing index order (int32)."""
        return tuple(np.split(self.indices, self.indptr[1:-1]))

    @functools.cached_property
    def neighbour_lists(self) -> list[list[int]]:
        """:attr:`neighbours` as Python lists (the host planners iterate them fastest)."""
        ptr, idx = self.indptr.tolist(), self.indices.tolist()
        return [idx[ptr[u]:ptr[u + 1]] for u in range(self.n_vertices)]

    @functools.cached_property
    def neighbour_table(self) -> np.ndarray:
        """``int32[V, K]`` each vertex's neighbours in increasing order, padded with ``-1``
        (``K = max(1, max degree)``): the kernels' form of the graph."""
        degree = self.degrees
        table = np.full((self.n_vertices, max(1, int(degree.max(initial=0)))), -1, np.int32)
        row = np.repeat(np.arange(self.n_vertices), degree)
        table[row, np.arange(self.indices.shape[0]) - self.indptr[row]] = self.indices
        table.setflags(write=False)
        return table

    @functools.cached_property
    def adjacency(self) -> np.ndarray:
        """``bool[V, V]`` the dense adjacency matrix, symmetric with a zero diagonal.

        Built on first use and cached; ``V^2`` bytes, so meant for small roadmaps.

        Raises:
          RoadmapError: when ``V^2`` bytes exceed :data:`DENSE_ADJACENCY_BYTES`.
        """
        V = self.n_vertices
        if V * V > DENSE_ADJACENCY_BYTES:
            raise RoadmapError(
                f"a dense adjacency matrix of {V} vertices needs {V * V / 2**30:.1f} GiB, over "
                f"the {DENSE_ADJACENCY_BYTES / 2**30:.0f} GiB budget: use the roadmap's edges, "
                "indptr/indices or neighbour_table")
        adjacency = np.zeros((V, V), dtype=bool)
        adjacency[self.edges[:, 0], self.edges[:, 1]] = True
        adjacency[self.edges[:, 1], self.edges[:, 0]] = True
        adjacency.setflags(write=False)
        return adjacency

    def to_networkx(self) -> nx.Graph:
        """An ``nx.Graph`` with integer nodes and a ``pos`` attribute per node."""
        import networkx as nx

        G = nx.Graph()
        for v, (x, y) in enumerate(self.coords.tolist()):
            G.add_node(v, pos=(x, y))
        G.add_edges_from(self.edges.tolist())
        return G

    def to_json(self) -> dict:
        """The roadmap part of the instance JSON: ``{"coords": [[x, y], ...], "edges": [[u, v], ...]}``."""
        return {"coords": self.coords.tolist(), "edges": self.edges.tolist()}

    def __eq__(self, other) -> bool:
        if not isinstance(other, Roadmap):
            return NotImplemented
        return bool(
            np.array_equal(self.coords, other.coords) and np.array_equal(self.edges, other.edges)
        )

    def __hash__(self) -> int:
        return hash((self.coords.tobytes(), self.edges.tobytes()))

    def __repr__(self) -> str:
        return f"Roadmap(V={self.n_vertices}, E={self.n_edges})"


def largest_component(roadmap: Roadmap) -> np.ndarray:
    """``int32[C]`` the vertices of the roadmap's largest connected component, sorted (of two
    as large, the one with the lowest vertex)."""
    labels = roadmap.components
    V = len(labels)
    sizes = np.bincount(labels)
    lowest = np.full(len(sizes), V, dtype=np.int64)
    np.minimum.at(lowest, labels, np.arange(V))
    biggest = np.flatnonzero(sizes == sizes.max())
    best = biggest[np.argmin(lowest[biggest])]
    return np.flatnonzero(labels == best).astype(np.int32)


def placement_candidates(roadmap: Roadmap, n_robots: int, disjoint: bool = True) -> np.ndarray:
    """``int32[C]`` the vertices random deployments of ``n_robots`` robots are drawn from:
    :func:`largest_component`, so that every deployment has a finite assignment.

    Raises:
      InstanceError: one line, when the component cannot hold ``n_robots`` distinct starts
        and as many distinct goals (``2 N`` vertices with ``disjoint``, else ``N``), or
        ``n_robots < 1``.
    """
    candidates = largest_component(roadmap)
    need = 2 * n_robots if disjoint else n_robots
    if n_robots < 1 or need > len(candidates):
        raise InstanceError(
            f"cannot place {n_robots} starts and {n_robots} goals"
            f"{' on distinct vertices: they need' if disjoint else ': they need'} {need} "
            f"vertices, the roadmap's largest connected component has {len(candidates)}")
    return candidates


def _first_bad_edge(edge_list: list) -> str:
    """The message for the first malformed entry of an edge list (the slow path of
    :func:`from_edges`, taken only for bad input)."""
    for e in edge_list:
        try:
            pair = tuple(e)
        except TypeError:
            return f"roadmap edge {e!r} is not a pair of integer vertex ids"
        if len(pair) != 2 or not all(isinstance(x, int | np.integer) and not isinstance(x, bool)
                                     for x in pair):
            return f"roadmap edge {list(pair)!r} is not a pair of integer vertex ids"
    return "roadmap edges must be a list of [u, v] integer pairs"


def _edge_array(edges) -> np.ndarray:
    """``int64[E, 2]`` from an array or any iterable of pairs; :class:`RoadmapError` for a
    malformed entry.  Vectorised: the entries' types are collected in C, and only bad input
    walks the list in Python."""
    if isinstance(edges, np.ndarray):
        if edges.size == 0:
            return np.zeros((0, 2), np.int64)
        if edges.dtype.kind not in "iu" or edges.ndim != 2 or edges.shape[1] != 2:
            raise RoadmapError(_first_bad_edge(edges.tolist()))
        return edges.astype(np.int64)
    try:
        edge_list = list(edges)
    except TypeError:
        raise RoadmapError("roadmap edges must be a list of [u, v] pairs") from None
    if not edge_list:
        return np.zeros((0, 2), np.int64)
    try:
        kinds = set(map(type, itertools.chain.from_iterable(edge_list)))
    except TypeError:
        raise RoadmapError(_first_bad_edge(edge_list)) from None
    if not all(issubclass(k, int | np.integer) and k is not bool and k is not np.bool_
               for k in kinds):
        raise RoadmapError(_first_bad_edge(edge_list))
    try:
        arr = np.asarray(edge_list, dtype=np.int64)
    except (ValueError, OverflowError):
        raise RoadmapError(_first_bad_edge(edge_list)) from None
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise RoadmapError(_first_bad_edge(edge_list))
    return arr


def from_edges(n_vertices: int, edges: Iterable, coords=None) -> Roadmap:
    """Build and validate a roadmap from an edge list, in ``O(V + E log E)`` vectorised work.

    Args:
      n_vertices: ``V``.
      edges: pairs ``(u, v)`` of vertex ids in ``[0, V)`` (an ``int[E, 2]`` array or any
        iterable of pairs); each undirected edge may be given once or in both directions, or
        repeated, but never as a self-loop.
      coords: ``[V, 2]`` finite positions; defaults to vertices on a line, ``(v, 0)``.

    Raises:
      RoadmapError: empty roadmap, bad coordinates, a malformed edge, an edge out of range or
        a self-loop (the first such edge in the input's order is named).
    """
    if not isinstance(n_vertices, int | np.integer) or isinstance(n_vertices, bool) or n_vertices <= 0:
        raise RoadmapError(f"roadmap is empty: it needs at least one vertex, got {n_vertices!r}")
    V = int(n_vertices)
    if coords is None:
        coords = np.stack([np.arange(V), np.zeros(V)], axis=1)
    try:
        coords = np.asarray(coords, dtype=np.float64)
    except (TypeError, ValueError):
        raise RoadmapError("roadmap coords must be a list of [x, y] number pairs") from None
    except OverflowError:  # an integer beyond float64
        raise RoadmapError("roadmap coords are not finite float32 numbers: a coordinate is an "
                           "integer beyond float64") from None
    if coords.shape != (V, 2):
        raise RoadmapError(f"roadmap coords must have shape [{V}, 2], got {list(coords.shape)}")
    big = np.finfo(np.float32).max
    if not np.all(np.isfinite(coords) & (np.abs(coords) <= big)):
        bad = int(np.flatnonzero(~(np.isfinite(coords) & (np.abs(coords) <= big)).all(axis=1))[0])
        raise RoadmapError(f"roadmap coords of vertex {bad} are {coords[bad].tolist()}: not "
                           f"finite float32 numbers (|x| <= {big:.4g})")
    arr = _edge_array(edges)
    out = (arr < 0) | (arr >= V)
    loop = arr[:, 0] == arr[:, 1]
    bad = out.any(axis=1) | loop
    if bad.any():
        e = int(np.argmax(bad))
        u, v = int(arr[e, 0]), int(arr[e, 1])
        if out[e].any():
            raise RoadmapError(f"roadmap edge ({u}, {v}) is out of range: vertex ids are 0..{V - 1}")
        raise RoadmapError(f"roadmap edge ({u}, {v}) is a self-loop")
    return _from_edge_array(V, arr, coords)


def _from_edge_array(V: int, arr: np.ndarray, coords: np.ndarray) -> Roadmap:
    """The :class:`Roadmap` of validated ``int[E', 2]`` edges (any order, duplicates allowed)."""
    lo, hi = np.minimum(arr[:, 0], arr[:, 1]), np.maximum(arr[:, 0], arr[:, 1])
    key = np.sort(lo.astype(np.int64) * V + hi)
    key = key[np.concatenate([key[:1] == key[:1], key[1:] != key[:-1]])]  # each undirected edge once
    edges = np.stack([key // V, key % V], axis=1).astype(np.int32).reshape(-1, 2)
    src = np.concatenate([edges[:, 0], edges[:, 1]])
    dst = np.concatenate([edges[:, 1], edges[:, 0]])
    order = np.argsort(src.astype(np.int64) * V + dst, kind="stable")
    indices = dst[order].astype(np.int32)
    indptr = np.zeros(V + 1, np.int64)
    np.cumsum(np.bincount(src, minlength=V), out=indptr[1:])
    coords = np.ascontiguousarray(coords, dtype=np.float32)
    indptr = indptr.astype(np.int32)
    for a in (coords, edges, indptr, indices):
        a.setflags(write=False)
    return Roadmap(coords=coords, edges=edges, indptr=indptr, indices=indices)


def from_adjacency(adjacency, coords=None) -> Roadmap:
    """Build and validate a roadmap from a dense ``bool[V, V]`` adjacency matrix."""
    adjacency = np.asarray(adjacency)
    if adjacency.ndim != 2 or adjacency.shape[0] != adjacency.shape[1]:
        raise RoadmapError(f"adjacency must be square [V, V], got {list(adjacency.shape)}")
    us, vs = np.nonzero(adjacency)
    return from_edges(adjacency.shape[0], np.stack([us, vs], axis=1), coords)


def _check_size(rows, cols, what: str) -> None:
    """Refuse a lattice size that is not two positive integers, or of more than
    :data:`jaxmrta.limits.MAX_CELLS` cells, before anything is allocated."""
    from ..limits import check_cells

    for value in (rows, cols):
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise RoadmapError(f"{what} size must be integers (rows x columns), got "
                               f"{rows!r} x {cols!r}")
    if rows < 1 or cols < 1:
        raise RoadmapError(f"{what} size must be at least 1x1, got {rows}x{cols}")
    check_cells(int(rows) * int(cols), f"a {rows} x {cols} {what}", RoadmapError)


def grid(n: int, m: int) -> Roadmap:
    """The ``n x m`` 4-connected grid (n rows, m columns, Figure 2.1).

    Vertex ``y * m + x`` sits at coordinates ``(x, y)``, ``0 <= x < m``, ``0 <= y < n``.

    Raises:
      RoadmapError: ``n`` or ``m`` not a positive integer, or more than
        :data:`jaxmrta.limits.MAX_CELLS` cells.
    """
    _check_size(n, m, "grid")
    n, m = int(n), int(m)
    ys, xs = np.divmod(np.arange(n * m), m)
    edges = [(v, v + 1) for v in range(n * m) if xs[v] + 1 < m]
    edges += [(v, v + m) for v in range(n * m) if ys[v] + 1 < n]
    return from_edges(n * m, edges, np.stack([xs, ys], axis=1))


def obstacle_grid(rows: int, cols: int, density: float, rng) -> Roadmap:
    """A ``rows x cols`` grid with random blocked cells, kept connected.

    Each cell is blocked with probability ``density`` (one ``rng.random(rows * cols)`` draw);
    the roadmap is the 4-connected component of the free cells that holds the first free one
    (the first cell is freed if every cell was drawn blocked), numbered in grid order, with the
    grid's coordinates.

    Args:
      rows, cols: grid size.
      density: blocking probability in ``[0, 1)``.
      rng: a ``numpy.random.Generator`` or an int seed.
    """
    import networkx as nx

    if not 0 <= density < 1:
        raise RoadmapError(f"obstacle density must be in [0, 1), got {density}")
    full = grid(rows, cols)
    rng = np.random.default_rng(rng)
    keep = rng.random(rows * cols) > density
    first = int(np.argmax(keep))  # 0 when no cell is free: it is freed
    keep[first] = True
    G = full.to_networkx().subgraph(np.flatnonzero(keep).tolist())
    cells = sorted(nx.node_connected_component(G, first))
    index = {v: n for n, v in enumerate(cells)}
    edges = [(index[u], index[w]) for u, w in G.subgraph(cells).edges]
    return from_edges(len(cells), edges, coords=np.asarray(full.coords)[cells])


def hexagonal(rows: int, cols: int) -> Roadmap:
    """networkx's hexagonal lattice of ``rows x cols`` hexagons with unit edges.

    ``hexagonal(8, 8)`` has the thesis's 160 vertices (Figure 6.1).  Vertices are numbered in
    the sorted order of networkx's ``(column, row)`` node labels.
    """
    import networkx as nx

    _check_size(rows, cols, "hexagonal lattice")
    return from_networkx(nx.hexagonal_lattice_graph(rows, cols, with_positions=True))


def from_networkx(G: nx.Graph, pos=None) -> Roadmap:
    """Import an undirected networkx graph.

    Nodes are numbered in sorted order when they are sortable (insertion order otherwise).
    Positions come from ``pos`` (a mapping node -> (x, y)), else the nodes' ``pos``
    attribute, else a spring layout with a fixed seed.  A multigraph's parallel edges are
    collapsed into one (a roadmap is a simple graph).
    """
    import networkx as nx

    if not isinstance(G, nx.Graph):
        raise RoadmapError(f"roadmap must be a networkx graph, got {type(G).__name__}")
    if G.is_directed():
        raise RoadmapError("roadmap must be an undirected graph")
    if G.is_multigraph():
        G = nx.Graph(G)
    nodes = list(G.nodes)
    if not nodes:
        raise RoadmapError("roadmap is empty: it needs at least one vertex, got 0")
    try:
        nodes = sorted(nodes)
    except TypeError:
        pass
    index = {node: v for v, node in enumerate(nodes)}
    if pos is None:
        attrs = nx.get_node_attributes(G, "pos")
        pos = attrs if len(attrs) == len(nodes) else nx.spring_layout(G, seed=0)
    try:
        coords = [tuple(pos[node]) for node in nodes]
    except KeyError as missing:
        raise RoadmapError(f"no position given for node {missing.args[0]!r}") from None
    for u, v in G.edges:
        if u == v:
            raise RoadmapError(f"roadmap edge ({index[u]}, {index[v]}) is a self-loop")
    edges = [(index[u], index[v]) for u, v in G.edges]
    return from_edges(len(nodes), edges, coords)


def from_json(data) -> Roadmap:
    """The roadmap part of the instance JSON (see :meth:`Roadmap.to_json`)."""
    if not isinstance(data, dict) or "coords" not in data or "edges" not in data:
        raise RoadmapError('roadmap JSON must be an object with "coords" and "edges"')
    coords, edges = data["coords"], data["edges"]
    if not isinstance(coords, list) or not isinstance(edges, list):
        raise RoadmapError('roadmap "coords" and "edges" must be lists')
    if not all(isinstance(c, list) and len(c) == 2 for c in coords):
        raise RoadmapError("roadmap coords must be a list of [x, y] number pairs")
    if not all(isinstance(e, list) for e in edges):
        raise RoadmapError("roadmap edges must be a list of [u, v] pairs")
    return from_edges(len(coords), edges, coords if coords else None)
