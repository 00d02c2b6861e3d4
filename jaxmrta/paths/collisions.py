"""The one host collision check (Definition 1, Algorithm 1), NumPy only.

Two trajectories collide on a shared vertex at the same time, or by swapping along one edge
during one step (Definition 1).  Collisions are found two ways that agree exactly:
:func:`first_collision` compares two trajectories (Algorithm 4's ``p_col``), and
:func:`collisions` finds every colliding pair with its first collision from a space-time
occupancy table in ``O(N T log(N T))``: robots on one vertex at one time share a sorted
``(t, v)`` key, and a swap is a pair of moves with the same ``(t, edge)`` key in opposite
directions.  Where a robot is at time ``t`` and how long two trajectories are compared are the
:class:`~jaxmrta.semantics.Semantics`'s: under ``"vanish"`` a robot is on the roadmap for
``t < len(path)``; under ``"stay"`` it stays on its last vertex until the longest trajectory
ends.  Every function taking ``semantics`` takes the member or its name.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..constants import NO_VERTEX
from ..semantics import Semantics
from .graphs import Edge, edge_key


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
        """Whether this is an edge collision (a swap along :attr:`edge`), not a vertex collision."""
        return self.edge is not None


def describe(col: Collision) -> str:
    """``p_col`` in words: ``"vertex 5 at t = 3"`` or ``"edge 4-5 during t = 2..3"`` (the
    solvers' reasons)."""
    if col.edge is not None:
        return f"edge {col.edge[0]}-{col.edge[1]} during t = {col.time - 1}..{col.time}"
    return f"vertex {col.vertex} at t = {col.time}"


def describe_pair(i: int, k: int, col: Collision, name=str) -> str:
    """One line: where and when robots ``i`` and ``k`` first collide (Definition 1), each
    vertex named by ``name(v)`` (the command line's collision lines)."""
    if col.edge is not None:
        u, v = col.edge
        where = f"swap along edge {name(u)} - {name(v)}"
    else:
        where = f"meet at vertex {name(col.vertex)}"
    return f"robots {i} and {k} {where} at t = {col.time}"


def first_collision(p, q, semantics: Semantics | str = "vanish") -> Collision | None:
    """The earliest collision between trajectories ``p`` and ``q`` (Definition 1, Algorithm 1),
    over :meth:`Semantics.horizon <jaxmrta.semantics.Semantics.horizon>` time steps.

    ``"vanish"`` compares times up to the shorter trajectory's length (Algorithm 1 as written);
    ``"stay"`` extends each trajectory at its goal until the longer one ends.
    """
    horizon = Semantics.parse(semantics).horizon(len(p), len(q))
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


def collides_at(p, q, col: Collision, semantics: Semantics | str = "vanish") -> bool:
    """Whether trajectories ``p`` and ``q`` collide exactly at ``col`` (same time and place),
    each robot where :meth:`Semantics.position <jaxmrta.semantics.Semantics.position>` puts
    it."""
    position = Semantics.parse(semantics).position
    t = col.time
    if col.edge is None:
        a, b = position(p, t), position(q, t)
        return a != NO_VERTEX and a == b == col.vertex
    a0, b0 = position(p, t - 1), position(q, t - 1)
    a1, b1 = position(p, t), position(q, t)
    return NO_VERTEX not in (a0, a1) and a1 == b0 and a0 == b1 and edge_key(a0, a1) == col.edge


def _occupancy(paths, semantics: Semantics, times=None):
    """The space-time occupancy table: ``(robot, t, vertex, previous vertex)`` for every
    robot present at ``t`` (previous ``-1`` at ``t = 0``), as int64 arrays; only the times in
    ``times`` (an iterable of ``t``) when given.  A missing path (``None``) is never present."""
    paths = [() if p is None else p for p in paths]
    lengths = np.array([len(p) for p in paths], dtype=np.int64)
    if len(paths) == 0 or lengths.max(initial=0) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, empty, empty
    T1 = int(lengths.max())
    if times is not None and semantics.parks:  # parked robots stay on after T1
        T1 = max(T1, max(times, default=0) + 1)
    padded = np.full((len(paths), T1 + 1), -1, dtype=np.int64)
    for r, p in enumerate(paths):
        if len(p):
            padded[r, : len(p)] = p
            if semantics.parks:
                padded[r, len(p): T1] = p[-1]
    prev = np.concatenate([np.full((len(paths), 1), -1), padded[:, :-1]], axis=1)
    present = padded[:, :T1] >= 0
    if times is not None:
        keep = np.zeros(T1, dtype=bool)
        keep[[t for t in times if 0 <= t < T1]] = True
        present &= keep[None, :]
    robot, t = np.nonzero(present)
    return robot, t, padded[robot, t], prev[robot, t]


def _group_pairs(keys: np.ndarray, anchor_mask: np.ndarray, partner_mask: np.ndarray):
    """Positions ``(a, b)`` into ``keys`` with ``keys[a] == keys[b]``, ``a != b``, ``a`` an
    anchor and ``b`` a partner, for every such combination (vectorised)."""
    order = np.argsort(keys, kind="stable")
    k = keys[order]
    if len(k) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    starts = np.flatnonzero(np.concatenate([[True], k[1:] != k[:-1]]))
    sizes = np.diff(np.append(starts, len(k)))
    group = np.repeat(np.arange(len(starts)), sizes)
    a_pos = np.flatnonzero(anchor_mask[order] & (sizes[group] > 1))
    if len(a_pos) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    g = group[a_pos]
    reps = sizes[g]
    first = np.repeat(starts[g], reps)
    offset = np.arange(reps.sum()) - np.repeat(np.cumsum(reps) - reps, reps)
    a = np.repeat(a_pos, reps)
    b = first + offset
    ok = (a != b) & partner_mask[order][b]
    return order[a[ok]], order[b[ok]]


def _events(paths, semantics: Semantics | str, times=None, first_only: bool = True):
    """Collision events ``(i, k, rank, t, vertex, u, w)`` as arrays, ``i < k``: a vertex
    collision at ``t`` (``u = w = -1``) or a swap of edge ``{u, w}`` arriving at ``t``
    (``vertex = -1``); ``rank = 2 t`` for a swap, ``2 t + 1`` for a vertex collision, the
    order of Algorithm 1.  With ``first_only`` a vertex event is kept only when one of the
    two robots arrived at the vertex at ``t`` (else they already shared it at ``t - 1``)."""
    robot, t, v, u = _occupancy(paths, Semantics.parse(semantics), times)
    V = int(max(v.max(initial=0), u.max(initial=0))) + 2
    # Vertex collisions: same (t, v).
    entering = (u != v) if first_only else np.ones(len(v), dtype=bool)
    a, b = _group_pairs(t * V + v, entering, np.ones(len(v), dtype=bool))
    vi, vk = np.minimum(robot[a], robot[b]), np.maximum(robot[a], robot[b])
    vt, vv = t[a], v[a]
    # Swaps: moves u -> v during (t-1, t) with the same undirected edge, opposite directions.
    mv = np.flatnonzero((u >= 0) & (u != v))
    if times is not None:
        mv = mv[np.isin(t[mv] - 1, np.asarray(list(times), dtype=np.int64))]
    lo, hi = np.minimum(u[mv], v[mv]), np.maximum(u[mv], v[mv])
    forward = u[mv] < v[mv]
    sa, sb = _group_pairs((t[mv] * V + lo) * V + hi, ~forward, forward)
    si, sk = np.minimum(robot[mv][sa], robot[mv][sb]), np.maximum(robot[mv][sa], robot[mv][sb])
    st = t[mv][sa]
    none = np.full(len(st), -1, dtype=np.int64)
    return (np.concatenate([vi, si]), np.concatenate([vk, sk]),
            np.concatenate([2 * vt + 1, 2 * st]), np.concatenate([vt, st]),
            np.concatenate([vv, none]),
            np.concatenate([np.full(len(vt), -1, dtype=np.int64), lo[sa]]),
            np.concatenate([np.full(len(vt), -1, dtype=np.int64), hi[sa]]))


def collisions(paths, semantics: Semantics | str = "vanish") -> list[tuple[int, int, Collision]]:
    """Every colliding pair ``(i, k)``, ``i < k``, with its first collision point (Definition 1
    under ``semantics``), in order of ``(i, k)``.

    Exactly :func:`first_collision` on every pair, from the space-time occupancy table
    (module docstring): ``O(N T)`` entries sorted once, instead of ``N^2 / 2`` comparisons.
    """
    i, k, rank, t, v, u, w = _events(paths, semantics)
    if len(i) == 0:
        return []
    N = len(paths)
    order = np.lexsort((rank, k, i))
    pair = i[order] * N + k[order]
    first = order[np.concatenate([[True], pair[1:] != pair[:-1]])]
    return [(a, b, Collision(tt, vv, None) if vv >= 0 else Collision(tt, -1, (uu, ww)))
            for a, b, tt, vv, uu, ww in zip(*(x[first].tolist() for x in (i, k, t, v, u, w)),
                                            strict=True)]


def collisions_at(paths, t: int, semantics: Semantics | str = "vanish") -> tuple[set[int], set[Edge]]:
    """``(vertices, edges)`` where trajectories collide at step ``t``: vertices shared at
    ``t`` and edges swapped during ``(t-1, t)`` (Definition 1), from the same occupancy table
    as :func:`collisions`."""
    i, _, _, tt, v, u, w = _events(paths, semantics, times=(t - 1, t), first_only=False)
    at = tt == t
    vertices = {int(x) for x in v[at & (v >= 0)]}
    edges = {(int(a), int(b)) for a, b in zip(u[at & (v < 0)], w[at & (v < 0)], strict=True)}
    return vertices, edges


def cross_conflicts(paths_a, paths_b, semantics: Semantics | str = "vanish") -> np.ndarray:
    """``bool[len(paths_a), len(paths_b)]``: whether trajectory ``a`` of ``paths_a`` and ``b``
    of ``paths_b`` collide (Definition 1 under ``semantics``), for every such pair.

    From one occupancy table of both lists (module docstring), forming only the pairs across
    the two lists.  A trajectory is a vertex sequence or an ``int`` row padded with ``-1``
    after arrival (the layout of :meth:`~jaxmrta.source.TrajectorySource.trajectory_table`);
    an empty one is never on the roadmap.
    """
    paths = [_vertices(p) for p in paths_a] + [_vertices(p) for p in paths_b]
    na = len(paths_a)
    out = np.zeros((na, len(paths) - na), dtype=bool)
    robot, t, v, u = _occupancy(paths, Semantics.parse(semantics))
    if len(robot) == 0:
        return out
    V = int(max(v.max(), u.max())) + 2
    side_a = robot < na
    a, b = _group_pairs(t * V + v, side_a, ~side_a)  # the same vertex at the same time
    out[robot[a], robot[b] - na] = True
    mv = np.flatnonzero((u >= 0) & (u != v))  # swaps: one edge, one step, opposite directions
    forward = u[mv] < v[mv]
    key = (t[mv] * V + np.minimum(u[mv], v[mv])) * V + np.maximum(u[mv], v[mv])
    for way in (forward, ~forward):
        a, b = _group_pairs(key, side_a[mv] & way, ~side_a[mv] & ~way)
        out[robot[mv][a], robot[mv][b] - na] = True
    return out


def _vertices(path):
    """``path``'s vertices: a ``-1``-padded row without its padding."""
    if isinstance(path, np.ndarray):
        return path[path >= 0]
    return path


def conflict_pairs(conflicts) -> list[tuple[int, int]]:
    """The robot pairs ``(i, k)``, ``i < k``, marked in ``conflicts``, a symmetric ``bool[N, N]``
    such as ``A[i, phi_i, k, phi_k]`` of an assignment ``phi``: their number is ``h(phi)``
    (eq. 4.20)."""
    i, k = np.nonzero(np.triu(np.asarray(conflicts, dtype=bool), 1))
    return list(zip(i.tolist(), k.tolist(), strict=True))


def chosen_conflicts(source, phi, semantics: Semantics | str = "vanish",
                     paths=None) -> np.ndarray:
    """``bool[N, N]`` ``A[i, phi_i, k, phi_k]`` (eqs. 4.19, 4.20): which robots' chosen
    trajectories ``xi_{i, phi_i}`` collide under the assignment ``phi``.

    Read from the conflict graph when the trajectory source ``source``
    (:class:`~jaxmrta.source.TrajectorySource`) holds it, else by the occupancy check
    (:func:`collisions`) of its trajectories ``source.path(i, phi_i)``, or of ``paths`` when
    the caller holds them already: the same entries (Definition 1; two robots with one goal
    are never adjacent, Section 4.2).  :func:`conflict_pairs` of it are the colliding pairs.
    """
    if source.has_conflict_graph:
        return np.asarray(source.assignment_conflicts(phi), dtype=bool)
    phi = np.asarray(phi)
    if paths is None:
        paths = [source.path(i, int(j)) for i, j in enumerate(phi)]
    out = np.zeros((len(phi), len(phi)), dtype=bool)
    for i, k, _ in collisions(paths, semantics):
        if phi[i] != phi[k]:
            out[i, k] = out[k, i] = True
    return out
