"""Host-side (NumPy, no JAX) graph primitives for the CPU solvers.

The solvers work on each robot's *modified graph* ``gamma_i`` (Section 4.3): the roadmap less
a set of removed undirected edges.  Distances and the canonical shortest path on such a graph
follow exactly the rule of the kernels: from ``u`` toward ``g`` step to the lowest-index
neighbour ``w`` with ``d(w, g) = d(u, g) - 1``.
"""

from __future__ import annotations

from collections import deque
from typing import NamedTuple

import numpy as np

from ..types import UNREACHABLE

Edge = tuple[int, int]


def edge_key(u: int, v: int) -> Edge:
    """The undirected edge ``{u, v}`` as the ordered pair ``(min, max)``."""
    return (u, v) if u < v else (v, u)


def distances_to(neighbours, target: int, removed=frozenset()) -> np.ndarray:
    """``int32[V]``: hop distance from every vertex to ``target`` on the roadmap less ``removed``.

    ``neighbours`` is :attr:`Roadmap.neighbours`; ``removed`` a set of :func:`edge_key` edges.
    Unreachable vertices get ``UNREACHABLE``.  Breadth-first search: with unit weights this is
    Algorithm 8 (Dijkstra) with the same result.
    """
    dist = np.full(len(neighbours), UNREACHABLE, dtype=np.int32)
    dist[target] = 0
    queue = deque([target])
    while queue:
        u = queue.popleft()
        du = dist[u] + 1
        for w in neighbours[u]:
            if dist[w] == UNREACHABLE and (not removed or edge_key(u, int(w)) not in removed):
                dist[w] = du
                queue.append(int(w))
    return dist


def canonical_path(neighbours, dist_to_goal: np.ndarray, start: int, removed=frozenset()):
    """The canonical shortest path from ``start`` as a list of vertices, or ``None``.

    ``dist_to_goal`` must come from :func:`distances_to` with the same ``removed`` set.
    ``None`` when the goal is unreachable (Assumption 1 fails on this modified graph).
    """
    d = int(dist_to_goal[start])
    if d >= UNREACHABLE:
        return None
    path = [start]
    u = start
    while d > 0:
        for w in neighbours[u]:
            w = int(w)
            if dist_to_goal[w] == d - 1 and (not removed or edge_key(u, w) not in removed):
                u = w
                break
        path.append(u)
        d -= 1
    return path


class Collision(NamedTuple):
    """The first collision point ``p_col`` of two trajectories.

    ``time`` is ``t`` for a vertex collision at ``xi^t``; for an edge collision (a swap during
    the step ``t -> t+1``), ``time`` is ``t + 1``, the time of arrival, so that "the edge
    before or on ``p_col``" is ``(xi^{time-1}, xi^time)`` in both cases.  ``vertex`` is the
    shared vertex (vertex collision) or ``-1``; ``edge`` the undirected edge (edge collision).
    A swap arriving at ``t`` happens during ``(t-1, t)``, so it is ordered before a vertex
    collision at ``t``.
    """

    time: int
    vertex: int
    edge: Edge | None

    @property
    def is_edge(self) -> bool:
        return self.edge is not None


def position(path, t: int, semantics: str) -> int:
    """Where a robot on ``path`` is at time ``t``: ``-1`` once arrived under ``"vanish"``."""
    if t < len(path):
        return path[t]
    return path[-1] if semantics == "stay" else -1


def first_collision(p, q, semantics: str = "vanish") -> Collision | None:
    """The earliest collision between trajectories ``p`` and ``q`` (Definition 1, Algorithm 1).

    ``"vanish"`` compares times up to the shorter trajectory's length (Algorithm 1 as written);
    ``"stay"`` extends each trajectory at its goal until the longer one ends.
    """
    if semantics == "vanish":
        horizon = min(len(p), len(q))
    else:
        horizon = max(len(p), len(q))
    prev_p, prev_q = p[0], q[0]
    if prev_p == prev_q:
        return Collision(0, prev_p, None)
    for t in range(1, horizon):
        a = p[t] if t < len(p) else p[-1]
        b = q[t] if t < len(q) else q[-1]
        if a == prev_q and b == prev_p and a != prev_p:
            return Collision(t, -1, edge_key(a, b))
        if a == b:
            return Collision(t, a, None)
        prev_p, prev_q = a, b
    return None


def collides_at(p, q, col: Collision, semantics: str = "vanish") -> bool:
    """Whether trajectories ``p`` and ``q`` collide exactly at ``col`` (same time and place)."""
    t = col.time
    if col.edge is None:
        a, b = position(p, t, semantics), position(q, t, semantics)
        return a != -1 and a == b == col.vertex
    a0, b0 = position(p, t - 1, semantics), position(q, t - 1, semantics)
    a1, b1 = position(p, t, semantics), position(q, t, semantics)
    return -1 not in (a0, a1) and a1 == b0 and a0 == b1 and edge_key(a0, a1) == col.edge


def colliding_pairs(paths, semantics: str = "vanish") -> list[tuple[int, int, Collision]]:
    """Every colliding pair ``(i, k)``, ``i < k``, with its first collision point."""
    out = []
    for i in range(len(paths)):
        for k in range(i + 1, len(paths)):
            col = first_collision(paths[i], paths[k], semantics)
            if col is not None:
                out.append((i, k, col))
    return out
