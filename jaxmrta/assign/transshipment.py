"""MDTA (eq. B.1) as a minimum-cost flow on the roadmap: the exact assignment of many robots
without the ``N x N`` Hungarian.

When ``D_ij = d(x_i, g_j)`` are hop distances on the roadmap, the least total of any
assignment equals the least cost of the *transshipment* on the roadmap itself: supply 1 at
every start, demand 1 at every goal, every directed arc ``u -> v`` of an undirected edge of
cost 1 and unbounded capacity.  An assignment ``phi`` gives a flow of cost ``sum_i D_{i,
phi_i}`` (one shortest path per robot); conversely an integral flow splits into ``N``
start-to-goal walks whose lengths add up to its cost, so the assignment they pair has a total
at most that cost.  The flow problem has ``V`` nodes and ``2 E`` arcs, against the
assignment's ``N^2`` entries.

:func:`min_cost_flow` solves it by the primal-dual method (successive shortest paths with
blocking flows): with vertex potentials ``pi`` every residual arc keeps a non-negative reduced
cost ``c(u, v) + pi(u) - pi(v)``; each phase finds the reduced distances ``d`` from every
start with supply left (``scipy.sparse.csgraph.dijkstra``, ``min_only``, within twice the
last phase's ``delta`` and searched again without bound when no goal lies within), raises
``pi`` by ``min(d, delta)`` (``delta`` the distance of the nearest goal with demand left), and
sends a maximum flow (``scipy.sparse.csgraph.maximum_flow``, Dinic) along the arcs of zero
reduced cost that lie on shortest paths and on some path from a source to a sink
(:func:`_on_paths`), on those arcs' vertices only.  Every augmenting
path of a phase is a cheapest one, and the next phase's are dearer, so there are at most as
many phases as distinct augmenting-path costs; the flow stays integral, and it is optimal
when every supply is routed (a flow with potentials of non-negative reduced cost on every
residual arc has no negative cycle).

:func:`transshipment_assignment` splits the optimal flow into start-to-goal walks, robots in
index order, each walk taking the lowest-index arc with flow left and ending at the first goal
with demand left; a robot that starts on a goal takes that goal (distance 0).  Its total is
the flow's cost, hence the MDTA optimum, and every robot's walk is a shortest path.  Among
optimal assignments it may pick another than the Hungarian's; :mod:`jaxmrta.assign.objectives`
says where each is used.

CPU only; imports no JAX.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, dijkstra, maximum_flow

from ..errors import SolverError


class Network(NamedTuple):
    """The roadmap and the deployment that a distance matrix ``D`` measures: the roadmap's
    CSR adjacency (``indptr``, ``indices``; :attr:`Roadmap.indptr`) and the ``int[N]`` start
    and goal vertices (distinct each)."""

    indptr: np.ndarray
    indices: np.ndarray
    starts: np.ndarray
    goals: np.ndarray

    @classmethod
    def of(cls, instance) -> Network:
        """The network of an :class:`~jaxmrta.inputs.instance.Instance`."""
        r = instance.roadmap
        return cls(np.asarray(r.indptr), np.asarray(r.indices), np.asarray(instance.starts),
                   np.asarray(instance.goals))


def _arcs(indptr: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(tail, head, rev)`` of the roadmap's directed arcs in CSR order (``int64[2E]``):
    arc ``k`` is ``tail[k] -> head[k]`` and ``rev[k]`` is the arc ``head[k] -> tail[k]``.
    :class:`SolverError` when the neighbour lists are not sorted or the adjacency is not
    symmetric."""
    V = len(indptr) - 1
    tail = np.repeat(np.arange(V, dtype=np.int64), np.diff(indptr))
    head = np.asarray(indices, dtype=np.int64)
    key = tail * V + head
    if np.any(np.diff(key) <= 0):
        raise SolverError("the roadmap's neighbour lists are not sorted and distinct")
    rev = np.minimum(np.searchsorted(key, head * V + tail), max(len(key) - 1, 0))
    if len(key) and not np.array_equal(key[rev], head * V + tail):
        raise SolverError("the roadmap's adjacency is not symmetric")
    return tail, head, rev


def _on_paths(V: int, tail: np.ndarray, head: np.ndarray, sources: np.ndarray,
              sinks: np.ndarray) -> np.ndarray:
    """``bool`` per arc ``tail -> head``: whether it lies on a path over these arcs from a
    vertex of ``sources`` to one of ``sinks`` (its tail reached from a source, its head
    reaching a sink).  The maximum flow of a phase uses no other arc, and Dinic's search finds
    the same augmenting paths without them (a vertex off every such path is a dead end it
    backs out of, or one it never reaches), on a graph a fraction of the size."""
    ones = np.ones(len(tail) + max(len(sources), len(sinks)), dtype=np.int8)

    def reached(a, b, roots):
        # breadth first from an extra vertex V joined to the roots
        g = csr_matrix((ones[:len(a) + len(roots)], (np.concatenate([a, np.full(len(roots), V)]),
                                                     np.concatenate([b, roots]))),
                       shape=(V + 1, V + 1))
        seen = np.zeros(V + 1, dtype=bool)
        seen[breadth_first_order(g, V, directed=True, return_predecessors=False)] = True
        return seen

    return reached(tail, head, sources)[tail] & reached(head, tail, sinks)[head]


def min_cost_flow(indptr, indices, starts, goals) -> np.ndarray:
    """``int64[2E]``: a least-cost integral flow on the roadmap's arcs (CSR order of
    ``indptr``, ``indices``) from one unit at each of ``starts`` to one unit at each of
    ``goals`` (distinct vertices each), unit arc costs (module docstring).

    Raises :class:`SolverError` when some goal cannot be supplied (no finite assignment)."""
    indptr = np.asarray(indptr, dtype=np.int64)
    V = len(indptr) - 1
    tail, head, rev = _arcs(indptr, indices)
    key = tail * V + head  # increasing: arc k is the k-th (tail, head) pair
    excess = (np.bincount(np.asarray(starts, dtype=np.int64), minlength=V)
              - np.bincount(np.asarray(goals, dtype=np.int64), minlength=V))
    flow = np.zeros(len(head), dtype=np.int64)
    pi = np.zeros(V, dtype=np.int64)
    big = int(max(1, (excess > 0).sum()))
    limit = np.inf
    for _ in range(2 * V + 2):  # phases: distinct augmenting-path costs, at most 2V - 1
        sources = np.flatnonzero(excess > 0)
        if len(sources) == 0:
            return flow
        sinks = np.flatnonzero(excess < 0)
        backward = flow[rev] > 0  # arc k cancels flow on rev[k] (cost -1), else cost +1
        w = np.where(backward, -1, 1) + pi[tail] - pi[head]
        graph = csr_matrix((w.astype(np.float64), head, indptr), shape=(V, V))
        d = dijkstra(graph, indices=sources, min_only=True, limit=limit)
        delta = d[sinks].min()
        if not np.isfinite(delta) and np.isfinite(limit):
            d = dijkstra(graph, indices=sources, min_only=True)
            delta = d[sinks].min()
        if not np.isfinite(delta):
            raise SolverError("no assignment reaches every goal: some goal has no path from "
                              "any start")
        limit = 2 * delta + 1  # the next phase's search radius, widened when it falls short
        m = np.minimum(d, delta).astype(np.int64)
        pi += m
        # zero reduced cost after the update, on a shortest path (d <= delta at both ends)
        admissible = np.flatnonzero((w + m[tail] - m[head] == 0) & (d[head] <= delta))
        sinks = sinks[d[sinks] == delta]
        admissible = admissible[_on_paths(V, tail[admissible], head[admissible], sources, sinks)]
        cap = np.where(backward[admissible], flow[rev[admissible]], big)
        # the maximum flow on the vertices it can use, renumbered 0..n-1, then S = n, T = n + 1
        ends = np.concatenate([tail[admissible], head[admissible], sources, sinks])
        mark = np.zeros(V, dtype=bool)
        mark[ends] = True
        used = np.flatnonzero(mark)  # new number -> vertex
        n = len(used)
        ids = (np.cumsum(mark) - 1)[ends]
        a_tail, a_head, src, snk = np.split(ids, np.cumsum([len(admissible), len(admissible),
                                                            len(sources)]))
        rows = np.concatenate([a_tail, np.full(len(src), n), snk])
        cols = np.concatenate([a_head, src, np.full(len(snk), n + 1)])
        caps = np.concatenate([cap, np.ones(len(sources) + len(sinks), dtype=np.int64)])
        graph = csr_matrix((caps.astype(np.int32), (rows, cols)), shape=(n + 2, n + 2))
        sent = maximum_flow(graph, n, n + 1, method="dinic").flow.tocoo()
        pos = sent.data > 0
        u, v, x = sent.row[pos].astype(np.int64), sent.col[pos].astype(np.int64), sent.data[pos]
        on_roadmap = (u < n) & (v < n)
        k = np.searchsorted(key, used[u[on_roadmap]] * V + used[v[on_roadmap]])
        xk = x[on_roadmap].astype(np.int64)
        back = backward[k]
        np.add.at(flow, k[~back], xk[~back])
        np.subtract.at(flow, rev[k[back]], xk[back])
        excess[used[v[u == n]]] -= 1
        excess[used[u[v == n + 1]]] += 1
    raise SolverError("the minimum-cost flow did not converge")


def transshipment_assignment(indptr, indices, starts, goals) -> tuple[np.ndarray, int]:
    """``(phi, total)``: an MDTA-optimal assignment (``int64[N]``, robot -> goal index) and
    its total ``min_phi sum_i D_{i, phi_i}`` (eq. B.1), from :func:`min_cost_flow` split
    into walks (module docstring).  ``starts`` and ``goals`` are distinct vertices each."""
    phi, lengths = transshipment_walks(indptr, indices, starts, goals)
    return phi, int(lengths.sum())


def transshipment_walks(indptr, indices, starts, goals) -> tuple[np.ndarray, np.ndarray]:
    """``(phi, lengths)``: the assignment of :func:`transshipment_assignment` and the length
    of each robot's walk (``int64[N]``), which is ``D_{i, phi_i}``: every walk of the optimal
    flow is a shortest path (a shorter path would give a cheaper flow), so the lengths add up to
    the MDTA total."""
    indptr = np.asarray(indptr, dtype=np.int64)
    indices = np.asarray(indices, dtype=np.int64)
    starts = np.asarray(starts, dtype=np.int64).reshape(-1)
    goals = np.asarray(goals, dtype=np.int64).reshape(-1)
    flow = min_cost_flow(indptr, indices, starts, goals)
    V = len(indptr) - 1
    goal_at = np.full(V, -1, dtype=np.int64)
    goal_at[goals] = np.arange(len(goals))
    demand = goal_at >= 0
    demand[starts] = False  # a goal under a start is that robot's own (below)
    left = flow.tolist()
    open_goal = demand.tolist()
    ptr, nbr = indptr.tolist(), indices.tolist()
    phi = np.empty(len(starts), dtype=np.int64)
    lengths = np.zeros(len(starts), dtype=np.int64)
    for i, s in enumerate(starts.tolist()):
        if goal_at[s] >= 0:
            phi[i] = goal_at[s]
            continue
        v, n = s, 0
        while not open_goal[v]:
            k = next(k for k in range(ptr[v], ptr[v + 1]) if left[k] > 0)
            left[k] -= 1
            v = nbr[k]
            n += 1
        open_goal[v] = False
        phi[i] = goal_at[v]
        lengths[i] = n
    if int(lengths.sum()) != int(flow.sum()):  # cannot happen: the walks carry the flow
        raise SolverError("the flow's walks do not add up to its cost")
    return phi, lengths
