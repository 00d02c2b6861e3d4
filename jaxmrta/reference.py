"""The tests' oracle: slow, plainly correct Python for Definition 1 and Algorithms 1, 8 and 9.

Nothing here is vectorised or shared with the kernels: lists, loops and a heap, written to be
read beside the thesis.  The tie-break rule is the project's canonical one: from ``u`` toward
goal ``g`` step to the lowest-index neighbour ``w`` with ``d(w, g) = d(u, g) - 1``.
"""

from __future__ import annotations

import heapq
import math

from .semantics import Semantics


def adjacency_lists(adjacency) -> list[list[int]]:
    """Sorted neighbour lists from a dense ``[V, V]`` adjacency (any nested sequence)."""
    return [[w for w, a in enumerate(row) if a] for row in adjacency]


def dijkstra(neighbours: list[list[int]], source: int) -> tuple[list[float], list[int]]:
    """Algorithm 8 with unit weights: ``(d(source, u), parent(u))`` for every vertex ``u``."""
    V = len(neighbours)
    dist = [math.inf] * V
    parent = list(range(V))
    dist[source] = 0
    heap = [(0, source)]
    settled = [False] * V
    while heap:
        du, u = heapq.heappop(heap)
        if settled[u]:
            continue
        settled[u] = True
        for w in neighbours[u]:
            if dist[w] > du + 1:
                dist[w] = du + 1
                parent[w] = u
                heapq.heappush(heap, (du + 1, w))
    return dist, parent


def distances(neighbours: list[list[int]]) -> list[list[float]]:
    """All-pairs distances ``d(u, v)`` (``math.inf`` if unreachable)."""
    return [dijkstra(neighbours, s)[0] for s in range(len(neighbours))]


def canonical_path(neighbours: list[list[int]], dist_to_goal: list[float], start: int) -> list[int] | None:
    """Algorithm 9 with the canonical parent: the path from ``start`` to the goal whose
    distances are ``dist_to_goal``; ``None`` if the goal is unreachable."""
    if math.isinf(dist_to_goal[start]):
        return None
    path = [start]
    u = start
    while dist_to_goal[u] > 0:
        u = min(w for w in neighbours[u] if dist_to_goal[w] == dist_to_goal[u] - 1)
        path.append(u)
    return path


def trajectories(neighbours, starts, goals) -> list[list[list[int]]]:
    """``xi[i][j]``, the canonical trajectory of robot ``i`` to goal ``j``."""
    to_goal = [dijkstra(neighbours, g)[0] for g in goals]
    return [[canonical_path(neighbours, to_goal[j], s) for j in range(len(goals))] for s in starts]


def collide(p: list[int], q: list[int], semantics: Semantics | str = "vanish") -> bool:
    """Definition 1 by Algorithm 1.

    ``"vanish"``: ``t_min = min(l(p), l(q))``; (a) ``p^t = q^t`` for some ``t <= t_min``, or
    (b) ``p^{t+1} = q^t`` and ``p^t = q^{t+1}`` for some ``t < t_min``.
    ``"stay"``: each trajectory is extended by waiting at its goal up to the longer length.
    """
    return _collide(p, q, Semantics.parse(semantics).parks)


def _collide(p: list[int], q: list[int], parks: bool) -> bool:
    """:func:`collide` with the semantics read once by the caller (``parks``: ``"stay"``)."""
    if parks:
        n = max(len(p), len(q))
        p = p + [p[-1]] * (n - len(p))
        q = q + [q[-1]] * (n - len(q))
    t_min = min(len(p), len(q)) - 1
    for t in range(t_min + 1):
        if p[t] == q[t]:
            return True
    for t in range(t_min):
        if p[t + 1] == q[t] and p[t] == q[t + 1] and p[t] != p[t + 1]:
            return True
    return False


def conflict_graph(xi, semantics: Semantics | str = "vanish") -> dict:
    """The conflict graph ``S`` as ``{(i, j, k, h): True}`` for every adjacent pair of
    vertices ``v_ij``, ``v_kh`` (``i != k``, ``j != h``, Section 4.2), both orders."""
    N = len(xi)
    parks = Semantics.parse(semantics).parks  # once, not per pair
    edges = {}
    for i in range(N):
        for j in range(N):
            for k in range(N):
                for h in range(N):
                    if i != k and j != h and _collide(xi[i][j], xi[k][h], parks):
                        edges[(i, j, k, h)] = True
    return edges


def count_collisions(paths: list[list[int]], semantics: Semantics | str = "vanish") -> int:
    """Colliding robot pairs among the given trajectories (one per robot)."""
    parks = Semantics.parse(semantics).parks
    return sum(
        _collide(paths[i], paths[k], parks)
        for i in range(len(paths))
        for k in range(i + 1, len(paths))
    )
