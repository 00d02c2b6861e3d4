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
start with supply left (``scipy.sparse.csgraph.dijkstra``, ``min_only``), raises ``pi`` by
``min(d, delta)`` (``delta`` the distance of the nearest goal with demand left), and sends a
maximum flow (``scipy.sparse.csgraph.maximum_flow``, Dinic) along the arcs of zero reduced
cost.  Every augmenting path of a phase is a cheapest one, and the next phase's are dearer, so
there are at most as many phases as distinct augmenting-path costs; the flow stays integral,
and it is optimal when every supply is routed (a flow with potentials of non-negative reduced
cost on every residual arc has no negative cycle).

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
from scipy.sparse.csgraph import dijkstra, maximum_flow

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
        """The network of an :class:`~jaxmrta.instance.Instance`."""
        r = instance.roadmap
        return cls(np.asarray(r.indptr), np.asarray(r.indices), np.asarray(instance.starts),
                   np.asarray(instance.goals))


def _arcs(indptr: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(tail, head, rev)`` of the roadmap's directed arcs in CSR order (``int64[2E]``):
    arc ``k`` is ``tail[k] -> head[k]`` and ``rev[k]`` is the arc ``head[k] -> tail[k]``.
    :class:`SolverError` when the adjacency is not symmetric."""
    V = len(indptr) - 1
    tail = np.repeat(np.arange(V, dtype=np.int64), np.diff(indptr))
    head = np.asarray(indices, dtype=np.int64)
    key = tail * V + head
    order = np.argsort(key, kind="stable")
    pos = np.searchsorted(key[order], head * V + tail)
    rev = order[np.minimum(pos, len(key) - 1)] if len(key) else pos
    if len(key) and not np.array_equal(key[rev], head * V + tail):
        raise SolverError("the roadmap's adjacency is not symmetric")
    return tail, head, rev


def min_cost_flow(indptr, indices, starts, goals) -> np.ndarray:
    """``int64[2E]``: a least-cost integral flow on the roadmap's arcs (CSR order of
    ``indptr``, ``indices``) from one unit at each of ``starts`` to one unit at each of
    ``goals`` (distinct vertices each), unit arc costs (module docstring).

    Raises :class:`SolverError` when some goal cannot be supplied (no finite assignment)."""
    indptr = np.asarray(indptr, dtype=np.int64)
    V = len(indptr) - 1
    tail, head, rev = _arcs(indptr, indices)
    excess = (np.bincount(np.asarray(starts, dtype=np.int64), minlength=V)
              - np.bincount(np.asarray(goals, dtype=np.int64), minlength=V))
    flow = np.zeros(len(head), dtype=np.int64)
    pi = np.zeros(V, dtype=np.int64)
    big = int(max(1, (excess > 0).sum()))
    S, T = V, V + 1
    for _ in range(2 * V + 2):  # phases: distinct augmenting-path costs, at most 2V - 1
        sources = np.flatnonzero(excess > 0)
        if len(sources) == 0:
            return flow
        sinks = np.flatnonzero(excess < 0)
        backward = flow[rev] > 0  # arc k cancels flow on rev[k] (cost -1), else cost +1
        w = np.where(backward, -1, 1) + pi[tail] - pi[head]
        d = dijkstra(csr_matrix((w.astype(np.float64), head, indptr), shape=(V, V)),
                     indices=sources, min_only=True)
        delta = d[sinks].min()
        if not np.isfinite(delta):
            raise SolverError("no assignment reaches every goal: some goal has no path from "
                              "any start")
        m = np.minimum(d, delta).astype(np.int64)
        pi += m
        admissible = np.flatnonzero(w + m[tail] - m[head] == 0)
        cap = np.where(backward[admissible], flow[rev[admissible]], big)
        rows = np.concatenate([tail[admissible], np.full(len(sources), S), sinks])
        cols = np.concatenate([head[admissible], sources, np.full(len(sinks), T)])
        caps = np.concatenate([cap, np.ones(len(sources) + len(sinks), dtype=np.int64)])
        graph = csr_matrix((caps.astype(np.int32), (rows, cols)), shape=(V + 2, V + 2))
        sent = maximum_flow(graph, S, T, method="dinic").flow.tocoo()
        pos = sent.data > 0
        u, v, x = sent.row[pos].astype(np.int64), sent.col[pos].astype(np.int64), sent.data[pos]
        on_roadmap = (u < V) & (v < V)
        k = np.searchsorted(tail * V + head, u[on_roadmap] * V + v[on_roadmap])
        xk = x[on_roadmap].astype(np.int64)
        back = backward[k]
        np.add.at(flow, k[~back], xk[~back])
        np.subtract.at(flow, rev[k[back]], xk[back])
        excess[v[u == S]] -= 1
        excess[u[v == T]] += 1
    raise SolverError("the minimum-cost flow did not converge")


def transshipment_assignment(indptr, indices, starts, goals) -> tuple[np.ndarray, int]:
    """``(phi, total)``: an MDTA-optimal assignment (``int64[N]``, robot -> goal index) and
    its total ``min_phi sum_i D_{i, phi_i}`` (eq. B.1), from :func:`min_cost_flow` split
    into walks (module docstring).  ``starts`` and ``goals`` are distinct vertices each."""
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
    for i, s in enumerate(starts.tolist()):
        if goal_at[s] >= 0:
            phi[i] = goal_at[s]
            continue
        v = s
        while not open_goal[v]:
            k = next(k for k in range(ptr[v], ptr[v + 1]) if left[k] > 0)
            left[k] -= 1
            v = nbr[k]
        open_goal[v] = False
        phi[i] = goal_at[v]
    return phi, int(flow.sum())
