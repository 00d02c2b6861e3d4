"""The validator's lower bounds without an ``N x N`` matrix: the least total distance of any
assignment (the MDTA total, eq. B.1), exact and certified, and the feasibility tests of the
makespan bound ``b`` on the distances within ``b`` of each goal.

Shares no code with the solvers (the validator, :mod:`jaxmrta.check`, uses it): scipy and the
error types only.

The least total (:func:`least_total`).  With ``D_ij = d(x_i, g_j)`` hop distances on the
roadmap, the least total of any assignment equals the least cost of the transshipment on the
roadmap: one unit of supply at each start, one of demand at each goal, every directed arc of
an edge at cost 1 and unbounded capacity (an assignment routes each robot on a shortest path;
an integral flow splits into start-to-goal walks whose lengths add up to its cost).  So the
bound needs ``V`` potentials and ``2E`` arc flows, not ``N^2`` distances.  The flow comes
from the primal-dual method (each phase: reduced distances from the supplies by scipy's
``dijkstra``, potentials raised by ``min(d, delta)``, a maximum flow, Dinic, on the arcs of
zero reduced cost that lie on a path from a supply to a demand of the phase), and the answer
is checked by its certificate, not trusted
(:func:`_certify`): the flow conserves (supply 1 at each start, demand 1 at each goal), and the
integer potentials ``pi`` have ``pi(v) - pi(u) <= 1`` on every arc ``u -> v`` and ``= 1`` on
every arc with flow, so that no residual cycle is negative (linear programming duality): the
flow's cost is then the least.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra, maximum_flow

from .errors import CertificateError


def roadmap_arcs(roadmap) -> tuple[np.ndarray, np.ndarray]:
    """``(tail, head)``, ``int64[2E]``: both directed arcs of every edge of the roadmap's edge
    list, sorted by ``(tail, head)``, duplicates and self-loops dropped."""
    V = roadmap.n_vertices
    e = np.asarray(roadmap.edges, dtype=np.int64).reshape(-1, 2)
    e = e[e[:, 0] != e[:, 1]]
    key = np.unique(np.concatenate([e[:, 0] * V + e[:, 1], e[:, 1] * V + e[:, 0]]))
    return key // max(V, 1), key % max(V, 1)


def least_total(roadmap, starts, goals) -> int | None:
    """``min_phi sum_i d(x_i, g_{phi_i})`` over the assignments of the robots at ``starts``
    to the ``goals`` (distinct vertices each) on ``roadmap``'s edges (module docstring);
    ``None`` when some goal has no path from any start with supply left (no assignment of
    finite total).

    Raises :class:`CertificateError` when the result fails its certificate."""
    V = roadmap.n_vertices
    tail, head = roadmap_arcs(roadmap)
    key = tail * V + head
    rev = np.searchsorted(key, head * V + tail)  # the arc head -> tail
    supply = (np.bincount(np.asarray(starts, dtype=np.int64), minlength=V)
              - np.bincount(np.asarray(goals, dtype=np.int64), minlength=V))
    excess = supply.copy()
    flow = np.zeros(len(tail), dtype=np.int64)
    pi = np.zeros(V, dtype=np.int64)
    big = max(1, int((supply > 0).sum()))
    indptr = np.searchsorted(tail, np.arange(V + 1))
    limit = np.inf
    S, T = V, V + 1
    while True:
        sources = np.flatnonzero(excess > 0)
        if not len(sources):
            break
        sinks = np.flatnonzero(excess < 0)
        back = flow[rev] > 0  # arc k undoes flow on rev[k], at cost -1
        w = np.where(back, -1, 1) + pi[tail] - pi[head]
        graph = csr_matrix((w.astype(np.float64), head, indptr), shape=(V, V))
        d = dijkstra(graph, indices=sources, min_only=True, limit=limit)
        delta = d[sinks].min()
        if not np.isfinite(delta) and np.isfinite(limit):
            d = dijkstra(graph, indices=sources, min_only=True)
            delta = d[sinks].min()
        if not np.isfinite(delta):
            return None
        limit = 2 * delta + 1
        m = np.minimum(d, delta).astype(np.int64)
        pi += m
        adm = np.flatnonzero((w + m[tail] - m[head] == 0) & (d[head] <= delta)
                             & (d[tail] <= delta))
        near = sinks[d[sinks] == delta]
        adm = adm[_useful(V, tail[adm], head[adm], sources, near)]
        cap = np.where(back[adm], flow[rev[adm]], big)
        rows = np.concatenate([tail[adm], np.full(len(sources), S), near])
        cols = np.concatenate([head[adm], sources, np.full(len(near), T)])
        caps = np.concatenate([cap, excess[sources], -excess[near]]).astype(np.int32)
        net = csr_matrix((caps, (rows, cols)), shape=(V + 2, V + 2))
        sent = maximum_flow(net, S, T, method="dinic").flow.tocoo()
        pos = sent.data > 0
        u, v, x = sent.row[pos], sent.col[pos], sent.data[pos].astype(np.int64)
        inner = (u < V) & (v < V)
        k = np.searchsorted(key, u[inner].astype(np.int64) * V + v[inner])
        kb = back[k]
        np.subtract.at(flow, rev[k[kb]], x[inner][kb])
        np.add.at(flow, k[~kb], x[inner][~kb])
        np.subtract.at(excess, v[u == S], x[u == S])
        np.add.at(excess, u[v == T], x[v == T])
    _certify(tail, head, flow, pi, supply)
    return int(flow.sum())


def _useful(V: int, tail: np.ndarray, head: np.ndarray, sources: np.ndarray,
            sinks: np.ndarray) -> np.ndarray:
    """``bool`` per arc ``tail -> head``: on some path from ``sources`` to ``sinks`` over these
    arcs (reached from a source, and reaching a sink); the other arcs carry no flow."""
    from scipy.sparse.csgraph import breadth_first_order

    S, T = V, V + 1
    rows = np.concatenate([tail, np.full(len(sources), S)])
    cols = np.concatenate([head, sources])
    fwd = csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(V + 2, V + 2))
    seen_f = np.zeros(V + 2, dtype=bool)
    seen_f[breadth_first_order(fwd, S, directed=True, return_predecessors=False)] = True
    rows = np.concatenate([head, np.full(len(sinks), T)])
    cols = np.concatenate([tail, sinks])
    bwd = csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(V + 2, V + 2))
    seen_b = np.zeros(V + 2, dtype=bool)
    seen_b[breadth_first_order(bwd, T, directed=True, return_predecessors=False)] = True
    return seen_f[tail] & seen_b[head]


def _certify(tail, head, flow, pi, supply) -> None:
    """The certificate of :func:`least_total` (module docstring); raises
    :class:`CertificateError` when it fails."""
    V = len(supply)
    net = np.bincount(tail, flow, minlength=V) - np.bincount(head, flow, minlength=V)
    if np.any(flow < 0) or not np.array_equal(net.astype(np.int64), supply):
        raise CertificateError("the flow does not route every supply to a demand")
    rise = pi[head] - pi[tail]
    if np.any(rise > 1) or np.any(rise[flow > 0] != 1):
        raise CertificateError("the potentials do not certify the flow optimal")


def within(n: int, rows: np.ndarray, cols: np.ndarray) -> bool:
    """Whether the entries ``(rows[k], cols[k])`` hold a perfect matching of ``n`` robots and
    ``n`` goals: a maximum flow of ``n`` on the unit network source -> robot -> goal -> sink
    (Konig; scipy's ``maximum_flow``)."""
    if len(np.unique(rows)) < n or len(np.unique(cols)) < n:
        return False
    s, z = 2 * n, 2 * n + 1
    tail = np.concatenate([np.full(n, s), rows, np.arange(n, 2 * n)])
    head = np.concatenate([np.arange(n), n + cols, np.full(n, z)])
    net = csr_matrix((np.ones(len(tail), dtype=np.int32), (tail, head)), shape=(2 * n + 2,) * 2)
    return maximum_flow(net, s, z).flow_value == n


def pairs_within(roadmap, starts, goals, t: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(rows, cols, dist)``: every pair with ``D_ij = d(x_i, g_j) <= t`` (robot ``i`` at
    ``starts[i]``, goal ``j`` at ``goals[j]``; distinct vertices each) and its distance.

    All goals' searches at once, level by level, as sparse products: the ``N x V`` frontier
    of level ``k + 1`` is the level-``k`` frontier times the adjacency of the edge list, less
    what an earlier level reached; ``O(t)`` products on the balls of radius ``t``, never an
    ``N x N`` or ``N x V`` dense array."""
    V = roadmap.n_vertices
    tail, head = roadmap_arcs(roadmap)
    A = csr_matrix((np.ones(len(tail), dtype=np.int32), (tail, head)), shape=(V, V))
    goals = np.asarray(goals, dtype=np.int64)
    n = len(goals)
    robot_at = np.full(V, -1, dtype=np.int64)
    robot_at[np.asarray(starts, dtype=np.int64)] = np.arange(len(starts))
    frontier = csr_matrix((np.ones(n, dtype=np.int32), (np.arange(n), goals)), shape=(n, V))
    seen = frontier
    out_i, out_j, out_d = [], [], []
    for k in range(int(t) + 1):
        if k:
            nxt = frontier @ A
            nxt.data[:] = 1
            nxt = nxt - nxt.multiply(seen)
            nxt.eliminate_zeros()
            if not nxt.nnz:
                break
            seen = seen + nxt
            frontier = nxt
        frontier.sort_indices()
        j = np.repeat(np.arange(n), np.diff(frontier.indptr))
        i = robot_at[frontier.indices]
        hit = i >= 0
        out_i.append(i[hit])
        out_j.append(j[hit])
        out_d.append(np.full(int(hit.sum()), k, dtype=np.int64))
    if not out_i:
        z = np.zeros(0, dtype=np.int64)
        return z, z, z
    return np.concatenate(out_i), np.concatenate(out_j), np.concatenate(out_d)
