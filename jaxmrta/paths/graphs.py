"""Host-side (NumPy, no JAX) graph primitives: distances rooted at the goals and the canonical
path (the one host collision check is :mod:`jaxmrta.paths.collisions`).

The solvers work on each robot's *modified graph* ``gamma_i`` (Section 4.3): the roadmap less
a set of removed undirected edges.  Distances and the canonical shortest path on such a graph
follow exactly the rule of the kernels: from ``u`` toward ``g`` step to the lowest-index
neighbour ``w`` with ``d(w, g) = d(u, g) - 1``.

Distances are rooted at the goals: ``dist[j, v] = d(v, g_j)``, an ``int32[N, V]`` table
(``int16`` where it fits) from one breadth-first search per goal (:func:`distances_from_goals`),
never a ``V x V`` table.
:class:`GoalTables` serves a deployment from it: ``D`` (eq. 4.4) and the canonical trajectory
``xi_ij`` on demand, which is all that a method using only the chosen trajectories needs (a
:class:`~jaxmrta.source.TrajectorySource` without the conflict graph).  Above
:data:`LAZY_ABOVE` robots :class:`LazyGoalTables` answers the same questions from searches
that stop where each answer is complete (the entries of ``D`` within a radius, one
trajectory, one row), without the table; :class:`PathSearch` is the bounded search of one
canonical path, also on a modified graph.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import heapq
import mmap
import os
import threading
import time

import numpy as np

from ..constants import UNREACHABLE
from ..errors import JaxmrtaError, TimeLimitError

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


@dataclasses.dataclass(frozen=True, eq=False)
class GoalTables:
    """The host trajectory source of one deployment from distances rooted at its goals: a
    :class:`~jaxmrta.source.TrajectorySource` without the conflict graph.

    It has what the methods that use only the chosen trajectories need: ``D`` and the
    canonical trajectory of any (robot, goal) pair, computed when first asked for.

    Attributes:
      neighbours: :attr:`Roadmap.neighbours` (sorted neighbour arrays).
      starts: ``int32[N]`` robot start vertices ``x_i(0)``.
      goals: ``int32[N]`` goal vertices ``g_j``.
      dist: ``int16[N, V]`` or ``int32[N, V]``, ``dist[j, v] = d(v, g_j)``
        (:func:`distances_from_goals`; :func:`goal_tables` takes the narrow type where it
        fits).  ``D`` and :meth:`goal_distances` are ``int32`` either way.
    """

    neighbours: tuple
    starts: np.ndarray
    goals: np.ndarray
    dist: np.ndarray
    _paths: dict = dataclasses.field(default_factory=dict, repr=False)

    has_conflict_graph = False

    @functools.cached_property
    def D(self) -> np.ndarray:
        """``int32[N, N]``: ``D_ij = d(x_i, g_j) = dist[j, x_i]`` (eq. 4.4), gathered in
        blocks of 64 goals (a transposed copy of ``dist[:, starts]`` in one piece writes
        ``D`` a column at a time, twice as slow at ``N = 10,000``)."""
        starts = self.starts.astype(np.intp)
        D = large_empty((len(starts), self.dist.shape[0]), np.int32)
        for j in range(0, self.dist.shape[0], 64):
            D[:, j:j + 64] = self.dist[j:j + 64][:, starts].T
        return D

    def path(self, i: int, j: int) -> tuple[int, ...] | None:
        """``xi_ij``, the canonical trajectory of robot ``i`` to goal ``j``; ``None`` if the
        goal is unreachable."""
        key = (int(i), int(j))
        if key not in self._paths:
            p = canonical_path(self.neighbours, self.dist[key[1]], int(self.starts[key[0]]))
            self._paths[key] = None if p is None else tuple(p)
        return self._paths[key]

    def trajectory_table(self, robots) -> np.ndarray:
        """``int32[len(robots), N, T+1]`` (:meth:`TrajectorySource.trajectory_table`), all
        at once (:func:`jaxmrta.paths.trajectories.canonical_table`)."""
        from .trajectories import canonical_table

        return canonical_table(self.neighbours, self.dist,
                               self.starts[np.asarray(list(robots), dtype=np.intp)])

    def goal_distances(self, j: int) -> np.ndarray:
        """``int32[V]`` ``dist[j]``, the distances to goal ``j`` (a view of an ``int32``
        table's row, a copy of a narrow one's)."""
        return self.dist[j].astype(np.int32, copy=False)

    def row(self, j: int) -> np.ndarray:
        """``dist[j]`` as stored (``int16`` or ``int32``, a view): the distances to goal
        ``j`` for readers that only compare them."""
        return self.dist[j]

    def assignment_conflicts(self, phi) -> np.ndarray:
        """Raises :class:`~jaxmrta.errors.JaxmrtaError`: goal tables hold no conflict graph
        (:attr:`has_conflict_graph` is false; :class:`~jaxmrta.source.TrajectorySource`)."""
        raise JaxmrtaError("these goal tables hold no conflict graph")

    @property
    def A(self) -> np.ndarray:
        """Raises :class:`~jaxmrta.errors.JaxmrtaError`: goal tables hold no conflict graph ``A``
        (eq. 4.19)."""
        raise JaxmrtaError("these goal tables hold no conflict graph")


class LazyGoalTables:
    """The trajectory source of a large deployment with no ``N x V`` table computed up front:
    what :class:`GoalTables` answers, each answer computed when first asked for, from
    searches that stop where the question is answered (the C searches of
    ``jaxmrta.paths._bfs``).

    * :meth:`entries_within` ``(r)``: the entries ``D_ij <= r`` of ``D`` (eq. 4.4), from one
      search per goal stopped at depth ``r`` (a ball of the roadmap, not all of it): what the
      bottleneck assignment reads (:func:`jaxmrta.assign.objectives.assign`).
    * :meth:`path` ``(i, j)``: ``xi_ij`` from a search from ``g_j`` stopped once every vertex
      within ``d(x_i, g_j)`` is labelled (all that the canonical walk reads), the same
      trajectory as :class:`GoalTables`' (the lowest-index neighbour one step closer).
    * :meth:`row` ``(j)`` and :meth:`goal_distances`: one whole search, kept.
    * :attr:`dist` and :attr:`D`: the whole table and ``D``, computed once when asked for
      (:func:`distances_from_goals`), equal to :class:`GoalTables`'.

    Memory: the rows and trajectories asked for, and the entries of one radius; the methods of
    ``mdta+gm`` ask for neither :attr:`dist` nor :attr:`D`.  :func:`goal_tables` returns it,
    when asked (``lazy``), above :data:`LAZY_ABOVE` robots where the C searches are built.
    """

    has_conflict_graph = False

    def __init__(self, roadmap, starts, goals, deadline: float | None = None):
        self.neighbours = roadmap.neighbours
        self.starts = np.asarray(starts, dtype=np.int32).reshape(-1)
        self.goals = np.asarray(goals, dtype=np.int32).reshape(-1)
        self._roadmap = roadmap
        self._deadline = deadline
        self._csr = (np.ascontiguousarray(roadmap.indptr, dtype=np.int32),
                     np.ascontiguousarray(roadmap.indices, dtype=np.int32))
        V = len(self._csr[0]) - 1
        self._start_at = np.full(V, -1, dtype=np.int32)
        self._start_at[self.starts] = np.arange(len(self.starts), dtype=np.int32)
        self._search = PathSearch(*self._csr)
        self._paths: dict = {}
        self._rows: dict = {}
        self._near: tuple | None = None  # (radius, rows, cols, values)

    @property
    def n_robots(self) -> int:
        """``N``."""
        return len(self.starts)

    @property
    def perfect(self):
        """:func:`has_perfect_matching`: the assignment's feasibility tests on these tables'
        entries."""
        return has_perfect_matching

    def entries_within(self, radius: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, cols, values)`` (``int32``): every entry ``D_ij <= radius`` of ``D``,
        row-major (robot, then goal), as :func:`np.nonzero` of ``D <= radius`` lists them.
        One search per goal stopped at depth ``radius``, blocks of goals on
        :func:`search_threads` threads; the last radius's entries are kept, and a smaller radius
        filters them."""
        radius = int(radius)
        if self._near is not None and self._near[0] >= radius:
            r0, rows, cols, vals = self._near
            if r0 == radius:
                return rows, cols, vals
            keep = vals <= radius
            return rows[keep], cols[keep], vals[keep]
        blocks = list(range(0, len(self.goals), _DEADLINE_STRIDE))

        def search(lo: int):
            if self._deadline is not None and lo and time.perf_counter() > self._deadline:
                raise TimeLimitError(f"the time limit passed after the searches of {lo} of "
                                     f"{len(self.goals)} goals: no plan")
            r, c, d = _bfs.near(*self._csr, self.goals[lo:lo + _DEADLINE_STRIDE],
                                self._start_at, radius)
            return (np.frombuffer(r, dtype=np.int32),
                    np.frombuffer(c, dtype=np.int32) + np.int32(lo),
                    np.frombuffer(d, dtype=np.int32))

        threads = search_threads() if len(blocks) > 1 else 1
        if threads == 1:
            parts = [search(lo) for lo in blocks]
        else:
            with concurrent.futures.ThreadPoolExecutor(threads) as pool:
                parts = list(pool.map(search, blocks))
        rows, cols, vals = (np.concatenate([p[k] for p in parts]) if parts
                            else np.zeros(0, np.int32) for k in range(3))
        order = np.lexsort((cols, rows))
        rows, cols, vals = rows[order], cols[order], vals[order]
        self._near = (radius, rows, cols, vals)
        return rows, cols, vals

    def path(self, i: int, j: int) -> tuple[int, ...] | None:
        """``xi_ij``, the canonical trajectory of robot ``i`` to goal ``j``; ``None`` if the
        goal is unreachable."""
        key = (int(i), int(j))
        p = self._paths.get(key, False)
        if p is False:
            start, goal = int(self.starts[key[0]]), int(self.goals[key[1]])
            if key[1] in self._rows:
                q = canonical_path(self.neighbours, self._rows[key[1]], start)
                p = None if q is None else tuple(q)
            else:
                p = self._search(goal, start)
            self._paths[key] = p
        return p

    def row(self, j: int) -> np.ndarray:
        """``int16[V]`` or ``int32[V]``: the distances to goal ``j`` (one whole search, kept;
        the narrow type where :func:`distances_from_goals` would take it)."""
        j = int(j)
        r = self._rows.get(j)
        if r is None:
            out = np.empty((1, len(self._csr[0]) - 1), dtype=np.int32)
            fill_depths(*self._csr, self.goals[j:j + 1], out)
            r = out[0].astype(_table_dtype(out[0]), copy=False)
            self._rows[j] = r
        return r

    def goal_distances(self, j: int) -> np.ndarray:
        """``int32[V]``, the distances to goal ``j`` (:meth:`row`, widened)."""
        return self.row(j).astype(np.int32, copy=False)

    @functools.cached_property
    def dist(self) -> np.ndarray:
        """The whole ``int16[N, V]`` or ``int32[N, V]`` table of :class:`GoalTables`
        (:func:`distances_from_goals`, narrow), computed when first asked for (without a
        deadline: the readers that ask for it hold a plan to finish)."""
        return distances_from_goals(self._roadmap, self.goals, narrow=True)

    @functools.cached_property
    def D(self) -> np.ndarray:
        """``int32[N, N]``: ``D_ij = d(x_i, g_j)`` (eq. 4.4), from :attr:`dist`."""
        return GoalTables(self.neighbours, self.starts, self.goals, self.dist).D

    def trajectory_table(self, robots) -> np.ndarray:
        """``int32[len(robots), N, T+1]`` (:meth:`GoalTables.trajectory_table`, from
        :attr:`dist`)."""
        return GoalTables(self.neighbours, self.starts, self.goals,
                          self.dist).trajectory_table(robots)

    def assignment_conflicts(self, phi) -> np.ndarray:
        """Raises :class:`~jaxmrta.errors.JaxmrtaError`: these tables hold no conflict graph."""
        raise JaxmrtaError("these goal tables hold no conflict graph")

    @property
    def A(self) -> np.ndarray:
        """Raises :class:`~jaxmrta.errors.JaxmrtaError`: these tables hold no conflict graph
        ``A`` (eq. 4.19)."""
        raise JaxmrtaError("these goal tables hold no conflict graph")


def has_perfect_matching(n: int, rows: np.ndarray, cols: np.ndarray) -> bool:
    """Whether the entries ``(rows[k], cols[k])`` (robots and goals ``0..n-1``) hold a perfect
    matching: the C Hopcroft-Karp's maximum matching (``jaxmrta.paths._bfs.matching_size``,
    the GIL released) has ``n`` pairs."""
    rows = np.asarray(rows, dtype=np.int64)
    if len(np.unique(rows)) < n or len(np.unique(cols)) < n:
        return False
    order = np.argsort(rows, kind="stable")
    indptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return _bfs.matching_size(n, indptr, np.ascontiguousarray(
        np.asarray(cols)[order], dtype=np.int32)) == n


#: Above this many robots (the size from which ``"sum"`` assignments come from the flow on the
#: roadmap, :data:`jaxmrta.assign.objectives.DENSE_LIMIT`) :func:`goal_tables` serves
#: :class:`LazyGoalTables` where the C searches are built.
LAZY_ABOVE: int = 2048


def goal_tables(roadmap, starts, goals, deadline: float | None = None, *,
                lazy: bool = False) -> GoalTables | LazyGoalTables:
    """The trajectory source of ``starts`` and ``goals`` on ``roadmap`` (``deadline``: as
    :func:`distances_from_goals`): :class:`GoalTables`; with ``lazy``, :class:`LazyGoalTables`
    above :data:`LAZY_ABOVE` robots where the C searches are built (what :func:`jaxmrta.solve`
    computes for the methods that need the trajectories)."""
    starts = np.asarray(starts, dtype=np.int32).reshape(-1)
    goals = np.asarray(goals, dtype=np.int32).reshape(-1)
    if lazy and PathSearch.built() and len(goals) > LAZY_ABOVE:
        return LazyGoalTables(roadmap, starts, goals, deadline)
    return GoalTables(roadmap.neighbours, starts, goals,
                      distances_from_goals(roadmap, goals, deadline, narrow=True))
