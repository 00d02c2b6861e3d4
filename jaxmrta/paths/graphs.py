"""Host-side (NumPy, no JAX) graph primitives: distances rooted at the goals and the canonical
path (the one host collision check is :mod:`jaxmrta.paths.collisions`).

The solvers work on each robot's *modified graph* ``gamma_i`` (Section 4.3): the roadmap less
a set of removed undirected edges.  Distances and the canonical shortest path on such a graph
follow exactly the rule of the kernels: from ``u`` toward ``g`` step to the lowest-index
neighbour ``w`` with ``d(w, g) = d(u, g) - 1``.

Distances are rooted at the goals: ``dist[j, v] = d(v, g_j)``, an ``int32[N, V]`` table
(``int16`` where it fits) from one breadth-first search per goal (:func:`distances_from_goals`),
never a ``V x V`` table.
The trajectory sources of a deployment built on them, :class:`~jaxmrta.paths.tables.GoalTables`
and, for large deployments, :class:`~jaxmrta.paths.tables.LazyGoalTables`, are in
:mod:`jaxmrta.paths.tables`; :class:`PathSearch` here is the bounded search of one canonical
path, also on a modified graph.
"""

from __future__ import annotations

import concurrent.futures
import functools
import heapq
import mmap
import os
import threading
import time

import numpy as np

from ..constants import UNREACHABLE
from ..errors import TimeLimitError

try:  # the C searches (setup.py builds them where a compiler is found)
    from . import _bfs
except ImportError:  # pragma: no cover - a build without a C compiler
    _bfs = None

Edge = tuple[int, int]


def edge_key(u: int, v: int) -> Edge:
    """The undirected edge ``{u, v}`` as the ordered pair ``(min, max)``."""
    return (u, v) if u < v else (v, u)


# ---------------------------------------------------------------------------------------------
# Distances and canonical paths


#: Searches of :func:`distances_from_goals` between two looks at its deadline: the block of
#: goals one thread searches at a time.
_DEADLINE_STRIDE = 64


def distances_from_goals(roadmap, goal_vertices, deadline: float | None = None,
                         narrow: bool = False) -> np.ndarray:
    """``int32[N, V]`` (``narrow``: ``int16[N, V]`` where it fits): ``dist[j, v] = d(v,
    g_j)``, ``UNREACHABLE`` where there is no path.

    One breadth-first search per goal on the roadmap's CSR arrays (:func:`fill_depths`; with
    unit weights this is Algorithm 8 with the same result), blocks of
    :data:`_DEADLINE_STRIDE` goals on :func:`search_threads` threads at once.  Memory ``O(N
    V)`` for the table and ``O(V)`` per thread; no ``V x V`` table is built.  Past the
    wall-clock ``deadline`` (``time.perf_counter()``, looked at before each block, so a
    deployment of at most that many goals always gets its tables) it stops with
    :class:`~jaxmrta.errors.TimeLimitError`.

    With ``narrow`` the table is ``int16`` when the first goal's search reaches every vertex
    (the roadmap is connected, so no entry is ``UNREACHABLE``) and four times that search's
    depth ``e`` is below ``2**15``: every distance is at most ``2 e`` (``d(u, v) <= d(u, g_0)
    + d(g_0, v)``), so a distance and the sum of two fit; ``int32`` otherwise.  Half the
    memory written and read.
    """
    V = roadmap.n_vertices
    goals = np.asarray(goal_vertices, dtype=np.int32).reshape(-1)
    csr = (np.asarray(roadmap.indptr, dtype=np.int32), np.asarray(roadmap.indices, dtype=np.int32))
    first = np.empty((1, V), dtype=np.int32)
    if len(goals):
        fill_depths(*csr, goals[:1], first)
    out = large_empty((len(goals), V), _table_dtype(first[0]) if narrow else np.int32)
    if not len(goals):
        return out
    out[0] = first[0]
    blocks = range(0, len(goals), _DEADLINE_STRIDE)

    def search(lo: int) -> None:
        if deadline is not None and lo and time.perf_counter() > deadline:
            raise TimeLimitError(f"the time limit passed after the distance tables of {lo} of "
                                 f"{len(goals)} goals: no plan")
        lo, hi = max(lo, 1), lo + _DEADLINE_STRIDE  # goal 0's row is written
        fill_depths(*csr, goals[lo:hi], out[lo:hi])

    threads = search_threads() if len(blocks) > 1 else 1
    if threads == 1:
        for lo in blocks:
            search(lo)
        return out
    with concurrent.futures.ThreadPoolExecutor(threads) as pool:
        pending = [pool.submit(search, lo) for lo in blocks]
        try:
            for f in pending:
                f.result()
        finally:
            for f in pending:
                f.cancel()
    return out


def search_threads() -> int:
    """Threads for the breadth-first searches: the cores this process may run on when the C
    searches (which release the GIL) are built, else 1."""
    if _bfs is None:
        return 1
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def fill_depths(indptr: np.ndarray, indices: np.ndarray, sources: np.ndarray,
                out: np.ndarray) -> None:
    """``out[s, v] = d(sources[s], v)`` on the directed arcs of the CSR arrays ``indptr``
    (``int32[V + 1]``) and ``indices`` (``int32[E]``), ``UNREACHABLE`` where no path; ``out``
    is a C-contiguous ``int16[S, V]`` or ``int32[S, V]`` (``int16`` only where every vertex is
    reached) and needs no initial value.

    The C search (``jaxmrta.paths._bfs``: first-in first-out, the GIL released) where it is
    built, else scipy's ``breadth_first_order`` turned into depths (:func:`_fill_depths`):
    the same numbers."""
    sources = np.ascontiguousarray(sources, dtype=np.int32).reshape(-1)
    if _bfs is not None and out.flags.c_contiguous and out.dtype in (np.int16, np.int32):
        _bfs.fill(np.ascontiguousarray(indptr, dtype=np.int32),
                  np.ascontiguousarray(indices, dtype=np.int32), sources, out, UNREACHABLE)
        return
    graph = _csr_graph(indptr, indices)
    for s, row in zip(sources.tolist(), out, strict=True):
        _fill_depths(graph, s, row)


def _table_dtype(first: np.ndarray) -> type:
    """``int16`` when the distances ``first`` from one vertex reach every vertex and four
    times their largest value is below ``2**15`` (the rule of :func:`distances_from_goals`),
    else ``int32``."""
    if first.size == 0 or int(first.max()) >= UNREACHABLE or 4 * int(first.max()) >= 1 << 15:
        return np.int32
    return np.int16


def large_empty(shape: tuple[int, ...], dtype) -> np.ndarray:
    """An uninitialised array on an anonymous memory map, for the tables of many robots.

    numpy's allocator asks the kernel for transparent huge pages on large arrays; where the
    kernel then compacts memory to find them at first touch (``transparent_hugepage/defrag``
    ``madvise``), writing a table of a gigabyte or more stalls for seconds (on the
    development VM the 10,000 x 38,756 distance table took 19-21 s to fill against 16 s on a
    plain map).  A plain anonymous map gets the kernel's default pages."""
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape, dtype=np.int64)) * dtype.itemsize
    if nbytes < 64 << 20:
        return np.empty(shape, dtype=dtype)
    return np.frombuffer(mmap.mmap(-1, nbytes), dtype=dtype).reshape(shape)


def _csr_graph(indptr: np.ndarray, indices: np.ndarray):
    """The unweighted graph of CSR arrays for scipy's searches (their weights unread)."""
    from scipy.sparse import csr_matrix

    V = len(indptr) - 1
    graph = csr_matrix((_ones(indices.shape[0]), indices, indptr), shape=(V, V))
    graph.has_canonical_format = True  # no duplicates: scipy need not copy it
    return graph


@functools.lru_cache(maxsize=4)
def _ones(n: int) -> np.ndarray:
    """A read-only ``float64[n]`` of ones, shared by the graphs of one size."""
    out = np.ones(n)
    out.flags.writeable = False
    return out


def _fill_depths(graph, source: int, out: np.ndarray) -> None:
    """``out[v] = d(v, source)`` for every ``v`` the breadth-first search from ``source``
    reaches, ``UNREACHABLE`` for the others (``out`` needs no initial value).

    The search lists the ``n`` reached vertices level by level, and the children of each
    level follow it in the order of their parents.  With ``c[k]`` the number of children of
    the ``k``-th listed vertex (one ``bincount`` of the predecessors) and ``C`` its prefix
    sum, level ``l`` holding positions ``[b_l, b_{l+1})`` gives ``b_{l+2} = 1 + C[b_{l+1} -
    1]`` (the source, then every child of levels ``0..l``): one scalar step per level, then
    one run-length fill of the depths in search order.  ``O(V)`` vectorised work besides the
    search itself.
    """
    from scipy.sparse.csgraph import breadth_first_order

    order, pred = breadth_first_order(graph, source, directed=True, return_predecessors=True)
    V = graph.shape[0]
    order = order.astype(np.intp)
    # scipy's "no predecessor" (negative), at the source and at every unreached vertex
    none = int(pred[source])
    children = np.bincount(pred - none, minlength=V - none)[-none:]
    C = np.cumsum(children[order]).data  # a memoryview: its items are Python ints
    n = order.shape[0]
    bounds, b = [0, 1], 1  # level l holds order[bounds[l]:bounds[l + 1]]
    while b < n:
        b = 1 + C[b - 1]
        bounds.append(b)
    if n < V:
        out.fill(UNREACHABLE)
    out[order] = np.repeat(np.arange(len(bounds) - 1, dtype=out.dtype), np.diff(bounds))


def csr_arrays(neighbours) -> tuple[np.ndarray, np.ndarray]:
    """``(indptr, indices)`` (``int32``, scipy's index type) of the sorted neighbour lists
    ``neighbours`` (arrays or lists)."""
    lengths = np.fromiter((len(a) for a in neighbours), dtype=np.int64, count=len(neighbours))
    indptr = np.zeros(len(neighbours) + 1, dtype=np.int32)
    np.cumsum(lengths, out=indptr[1:])
    indices = (np.concatenate([np.asarray(a, dtype=np.int32) for a in neighbours])
               if indptr[-1] else np.zeros(0, dtype=np.int32))
    return indptr, indices


def distances_to(neighbours, target: int, removed=frozenset(), csr=None) -> np.ndarray:
    """``int32[V]``: hop distance from every vertex to ``target`` on the roadmap less ``removed``.

    ``neighbours`` is :attr:`Roadmap.neighbours` (or the same as lists); ``csr`` its
    :func:`csr_arrays`, computed here when not given; ``removed`` a set of :func:`edge_key`
    edges.  Unreachable vertices get ``UNREACHABLE``.  Breadth-first search (:func:`fill_depths`,
    as :func:`distances_from_goals`): with unit weights this is Algorithm 8 (Dijkstra) with the
    same result.  A removed edge's two arcs become self-loops in a copy of ``indices`` (a
    self-loop never reaches a new vertex), so the search runs on the roadmap's own ``indptr``.
    """
    indptr, indices = csr_arrays(neighbours) if csr is None else csr
    if removed:
        sorted_indices, indices = indices, np.array(indices, dtype=np.int32)
        for u, v in removed:
            for a, b in ((u, v), (v, u)):
                lo, hi = int(indptr[a]), int(indptr[a + 1])
                k = lo + int(np.searchsorted(sorted_indices[lo:hi], b))
                if k < hi and sorted_indices[k] == b:
                    indices[k] = a
    dist = np.empty((1, len(indptr) - 1), dtype=np.int32)
    fill_depths(indptr, indices, np.array([target], dtype=np.int32), dist)
    return dist[0]


#: The most affected vertices :func:`distances_after_removal` repairs itself; beyond, one
#: breadth-first search (:func:`fill_depths`) is faster than the per-vertex Python work.
DECREMENTAL_LIMIT: int = 32


def distances_after_removal(neighbours, dist: np.ndarray, removed: frozenset, edge: Edge,
                            limit: int = DECREMENTAL_LIMIT) -> np.ndarray | None:
    """``int32[V]`` distances to the same goal as ``dist`` once ``edge`` is removed too, or
    ``None`` when more than ``limit`` vertices are affected (the caller searches afresh).

    ``dist`` (``int16`` or ``int32``; returned itself when nothing changes) holds the
    distances on the roadmap less ``removed - {edge}`` (``removed`` contains ``edge``).
    Decremental breadth-first search: removing an edge can only raise distances, and only at
    the vertices all of whose shortest paths used it.  If the edge
    joins two vertices of equal distance, or its farther end ``a`` keeps another neighbour one
    step closer, nothing changes and ``dist`` itself is returned.  Otherwise the *affected*
    vertices are found level by level from ``a``: a vertex one level further than an affected
    one is affected when none of its neighbours one step closer is unaffected.  Every other
    vertex keeps a shortest path of the same length; the affected ones get their distance
    from a search seeded at their unaffected neighbours (``UNREACHABLE`` where there is none
    left).  The result equals :func:`distances_to` on the roadmap less ``removed``, in time
    proportional to the affected region rather than ``V``.  A single corridor's cut can
    affect most of a map, hence ``limit``.
    """
    a, b = edge
    da, db = int(dist[a]), int(dist[b])
    if da == db or min(da, db) >= UNREACHABLE:
        return dist
    if da < db:
        a, b, da = b, a, db

    def valid(v: int, w: int) -> bool:
        return edge_key(v, w) not in removed

    def keeps_parent(v: int, dv: int, affected) -> bool:
        return any(dist[w] == dv - 1 and w not in affected and valid(v, w)
                   for w in neighbours[v])

    if keeps_parent(a, da, ()):
        return dist
    affected, level, d = {a}, [a], da
    while level:
        children = sorted({int(x) for v in level for x in neighbours[v]
                           if dist[x] == d + 1 and x not in affected and valid(v, int(x))})
        d += 1
        level = [x for x in children if not keeps_parent(x, d, affected)]
        affected.update(level)
        if len(affected) > limit:
            return None
    out = dist.astype(np.int32)  # a copy, wide enough for UNREACHABLE
    heap = []
    for v in affected:
        best = min((int(dist[w]) + 1 for w in neighbours[v]
                    if w not in affected and valid(v, int(w)) and dist[w] < UNREACHABLE),
                   default=UNREACHABLE)
        out[v] = best
        if best < UNREACHABLE:
            heap.append((best, v))
    heapq.heapify(heap)
    while heap:
        dv, v = heapq.heappop(heap)
        if dv > out[v]:
            continue
        for w in neighbours[v]:
            w = int(w)
            if w in affected and dv + 1 < out[w] and valid(v, w):
                out[w] = dv + 1
                heapq.heappush(heap, (dv + 1, w))
    return out


def next_vertex(neighbours, dist_to_goal, v: int, removed=frozenset()) -> int:
    """The canonical next hop from ``v`` toward the goal of ``dist_to_goal``: the lowest-index
    neighbour one step closer, along no edge of ``removed`` (``v`` itself on the goal).  The
    project's tie-break rule, the one place it is written on the host."""
    d = dist_to_goal[v] - 1
    for w in neighbours[v]:
        if dist_to_goal[w] == d and (not removed or edge_key(v, int(w)) not in removed):
            return int(w)
    return v


def canonical_path(neighbours, dist_to_goal: np.ndarray, start: int, removed=frozenset()):
    """The canonical shortest path from ``start`` as a list of vertices (:func:`next_vertex`
    at every step), or ``None``.

    ``dist_to_goal`` must come from :func:`distances_to` (or :func:`distances_from_goals`
    when nothing is removed) with the same ``removed`` set.  ``None`` when the goal is
    unreachable (Assumption 1 fails on this modified graph).
    """
    dist = _items(dist_to_goal)
    d = int(dist[start])
    if d >= UNREACHABLE:
        return None
    path = [start]
    for _ in range(d):
        path.append(next_vertex(neighbours, dist, path[-1], removed))
    return path


_NO_EDGES = np.zeros(0, dtype=np.int32)


class PathSearch:
    """Canonical paths on a roadmap less removed edges by the bounded C search
    (``jaxmrta.paths._bfs.path``): from the goal, breadth first, until every vertex within
    ``d(start, goal)`` is labelled, then the walk of :func:`canonical_path` on those labels.
    The same path as :func:`canonical_path` on :func:`distances_to` with the same removed
    edges, in time proportional to the ball of radius ``d(start, goal)`` around the goal
    rather than to ``V``.  Its scratch row is per thread.  Needs the C searches
    (:meth:`built`)."""

    @staticmethod
    def built() -> bool:
        """Whether the C searches are built (``jaxmrta.paths._bfs`` imported)."""
        return _bfs is not None

    def __init__(self, indptr: np.ndarray, indices: np.ndarray):
        self.indptr = np.ascontiguousarray(indptr, dtype=np.int32)
        self.indices = np.ascontiguousarray(indices, dtype=np.int32)
        self._local = threading.local()

    def __call__(self, goal: int, start: int, removed=frozenset()) -> tuple[int, ...] | None:
        """The canonical path from vertex ``start`` to vertex ``goal`` on the roadmap less
        ``removed`` (:func:`edge_key` pairs), or ``None`` when there is none."""
        scratch = getattr(self._local, "scratch", None)
        if scratch is None:
            scratch = self._local.scratch = np.full(len(self.indptr) - 1, -1, dtype=np.int32)
        rm = (np.array([x for e in removed for x in e], dtype=np.int32) if removed
              else _NO_EDGES)
        return _bfs.path(self.indptr, self.indices, int(goal), int(start), scratch, rm)


def _items(row):
    """``row`` read as Python ints: a memoryview of a contiguous NumPy row (its items are
    Python ints, faster to compare than NumPy scalars), else ``row`` itself."""
    if isinstance(row, np.ndarray) and row.ndim == 1 and row.flags.c_contiguous:
        return memoryview(row)
    return row
