"""Distance fields rooted at the goals, neighbour lists and canonical shortest paths, for the
planners on large roadmaps (``N x V`` tables; never ``V x V``).

Host code only: no JAX.
"""

from __future__ import annotations

from bisect import bisect_left
from collections.abc import Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order

from ..types import UNREACHABLE

def goal_distances(roadmap, goal_vertices: Sequence[int]) -> np.ndarray:
    """``int32[N, V]``: ``dist[j, v] = d(v, g_j)`` (``UNREACHABLE`` where there is no path).

    One breadth-first search per goal (``scipy.sparse.csgraph.breadth_first_order`` on the
    roadmap's CSR arrays).  A search lists the vertices level by level and the position of
    each vertex's parent never decreases along that order, so level ``l + 1`` ends where the
    first vertex whose parent lies past level ``l`` begins: one bisection per level gives the
    level boundaries, and the depths follow as a run-length fill.  Memory ``O(N V)`` for the
    table and ``O(V + E)`` per search.
    """
    V = roadmap.n_vertices
    goals = [int(g) for g in goal_vertices]
    out = np.full((len(goals), V), UNREACHABLE, dtype=np.int32)
    if not goals:
        return out
    indices = np.asarray(roadmap.indices)
    graph = csr_matrix((np.ones(indices.shape[0]), indices, np.asarray(roadmap.indptr)),
                       shape=(V, V))
    graph.has_canonical_format = True  # sorted, no duplicates: scipy need not copy it
    position = np.empty(V, dtype=np.int64)
    for j, g in enumerate(goals):
        order, pred = breadth_first_order(graph, g, directed=True, return_predecessors=True)
        n = order.shape[0]
        position[order] = np.arange(n)
        parent = position[pred[order[1:]]].tolist()  # nondecreasing
        bounds = [0, 1]  # level l holds order[bounds[l]:bounds[l + 1]]
        while bounds[-1] < n:
            bounds.append(1 + bisect_left(parent, bounds[-1], bounds[-2]))
        out[j, order] = np.repeat(np.arange(len(bounds) - 1, dtype=np.int32), np.diff(bounds))
    return out


def neighbour_lists(roadmap) -> list[list[int]]:
    """``nbrs[u]``: the neighbours of ``u`` in increasing index order, as Python lists (fast
    to iterate), from the roadmap's CSR arrays."""
    ptr, idx = np.asarray(roadmap.indptr).tolist(), np.asarray(roadmap.indices).tolist()
    return [idx[ptr[u]:ptr[u + 1]] for u in range(roadmap.n_vertices)]


def next_vertex(nbrs, dist: Sequence[int], v: int) -> int:
    """The canonical next hop from ``v`` toward the goal of ``dist``: the lowest-index
    neighbour one step closer (``v`` itself on the goal)."""
    d = dist[v] - 1
    for w in nbrs[v]:
        if dist[w] == d:
            return w
    return v


def shortest_path(nbrs, dist: Sequence[int], v: int) -> list[int]:
    """The canonical shortest path from ``v`` to the goal of ``dist`` (:func:`next_vertex`
    at every step)."""
    out = [v]
    while dist[v] > 0:
        v = next_vertex(nbrs, dist, v)
        out.append(v)
    return out
