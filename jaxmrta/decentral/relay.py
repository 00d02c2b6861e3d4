"""Multi-hop relay of intended paths (beyond the thesis; ``resolution="relay"``).

Under ``resolution="local"`` (:mod:`.execution`) a robot learns of another only once it is
within ``R_com`` (Section 5.1).  A robot ``p`` parked on its goal (``"stay"``) on the path of
a robot ``a`` farther away is sent on (TSWAP's target swap: ``a`` takes ``p``'s goal, ``p``
goes on to ``a``'s, :func:`.pairwise.improving_exchange` with ``allow_equal``) only when
``a`` comes near.  The swap keeps the pair's summed distance (``p`` lies on ``a``'s shortest
path), so what it costs is the steps ``p`` stood on its goal: sent on at step ``t`` after
parking at step ``s``, ``p`` arrives ``t - s`` steps later than a robot that had walked
straight on.  Sent on while ``a`` is still far, ``p`` walks ahead of ``a``, and the parked
robots along one path move off together, each to the next one's goal.

The relay: at the start of every step each robot that has not arrived floods its
*intention* (its index, its vertex and its plan ``xi_i``) over the communication graph for
``relay_hops`` hops (:class:`.options.DecentralOptions`, :data:`RELAY_HOPS` by default).  A
parked robot whose vertex lies on the plan of a robot it then knows of, and that is not its
neighbour, meets that robot as a neighbour would (Algorithm 5, line 4; the request, reply and
``graph_send`` relayed along the hops; both robots then recheck their neighbours, Algorithm 5
line 7 and Algorithm 6, so Proposition 3's argument holds): the earliest such robot on its
plan, ties to the lower index.

Messages (the rule at :data:`.comm.MESSAGE_KINDS`): in relay round ``r = 1 .. hops`` every
robot that learned an intention in round ``r - 1`` (its own in round 1) sends one ``relay``
message to each of its neighbours, carrying every intention it learned then (one
``relay_path`` part each).  A relayed meeting over ``h`` hops costs its ``state_request``,
``state_reply`` and ``graph_send`` plus ``h - 1`` ``relay`` forwards of each.

Pure logic on the neighbourhoods and the plans: no timing (the execution loop,
:mod:`.execution`, charges the robots).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

#: Hops an intention travels over the communication graph by default: on the room and random
#: maps with 400 robots (``R_com`` 2 to 2.8) a plan passes parked robots up to about a dozen
#: hops away; the flood's messages grow linearly in the hops (``experiments/DECENTRAL.md``).
RELAY_HOPS = 12


class Relay(NamedTuple):
    """One step's relay.

    Attributes:
      pairs: ``(p, a, h)``: parked robot ``p`` meets robot ``a``, ``h`` hops away, whose path
        passes ``p``'s vertex (the earliest such robot on its path, ties to the lower index);
        at most one pair per parked robot, in the order of ``p``.
      messages: ``relay`` messages of the flood.
      parts: ``relay_path`` parts (intentions carried).
    """

    pairs: list[tuple[int, int, int]]
    messages: int
    parts: int


def adjacency(comm_nbrs: Sequence[frozenset]) -> csr_matrix:
    """``int8[N, N]`` sparse adjacency of the communication graph."""
    n = len(comm_nbrs)
    degree = np.fromiter((len(ks) for ks in comm_nbrs), dtype=np.int64, count=n)
    indptr = np.concatenate([[0], np.cumsum(degree)])
    cols = np.fromiter((k for ks in comm_nbrs for k in sorted(ks)), dtype=np.int64,
                       count=int(indptr[-1]))
    return csr_matrix((np.ones(len(cols), dtype=np.int8), cols, indptr), shape=(n, n))


def hop_distances(comm_nbrs: Sequence[frozenset], sources: Sequence[int],
                  hops: int, channel=None) -> tuple[csr_matrix, int, int]:
    """Hop distances from each source over the communication graph, up to ``hops``.

    Returns ``(H, messages, parts)``: ``H`` sparse ``int32[S, N]`` (compressed columns: one
    robot's sources together) holding ``1 +`` the hop distance from ``sources[s]`` to each
    robot it reaches within ``hops`` (no entry: farther, or another component); the flood's
    ``relay`` messages and ``relay_path`` parts (module docstring).  Sparse throughout:
    ``O(S * reach)`` memory.  Under loss (``channel``, a :class:`.loss.Channel`) each round's
    message on a link may be lost, and then carries nothing that round.
    """
    n, S = len(comm_nbrs), len(sources)
    adj = adjacency(comm_nbrs)
    degree = np.asarray(adj.sum(axis=1), dtype=np.int64).ravel()
    frontier = csr_matrix((np.ones(S, dtype=np.int8), (np.arange(S), np.asarray(sources,
                          dtype=np.int64))), shape=(S, n))
    H = frontier.astype(np.int32)
    messages = parts = 0
    for r in range(1, hops + 1):
        if not frontier.nnz:
            break
        holders = np.bincount(frontier.indices, minlength=n)  # intentions each robot forwards
        messages += int(degree[holders > 0].sum())
        parts += int(holders @ degree)
        links = adj
        if channel is not None and channel.lossy:
            links = adj.copy()
            sending = np.repeat(holders > 0, degree)  # the links of robots that send
            arrive = np.ones(links.nnz, dtype=bool)
            arrive[sending] = channel.arrive(int(sending.sum()))
            links.data = arrive.astype(np.int8)
            links.eliminate_zeros()
        reached = (frontier @ links).astype(bool).astype(np.int8)
        frontier = (reached - reached.multiply(H.astype(bool))).astype(np.int8)
        frontier.eliminate_zeros()
        H = H + frontier.astype(np.int32) * (r + 1)
    return H.tocsc(), messages, parts


def hop_table(comm_nbrs: Sequence[frozenset], sources: Sequence[int],
              hops: int) -> tuple[np.ndarray, int, int]:
    """:func:`hop_distances` of a lossless flood as a table: ``(dist, messages, parts)``,
    ``dist`` ``int32[S, N]`` the hop distance from ``sources[s]`` to each robot within
    ``hops``, ``-1`` beyond (one breadth-first search per source, cut at ``hops``:
    ``scipy.sparse.csgraph.dijkstra`` with ``limit``); the same messages and parts."""
    n, S = len(comm_nbrs), len(sources)
    if not S:
        return np.zeros((0, n), dtype=np.int32), 0, 0
    adj = adjacency(comm_nbrs)
    degree = np.asarray(adj.sum(axis=1), dtype=np.int64).ravel()
    d = dijkstra(adj, unweighted=True, indices=np.asarray(sources, dtype=np.int64),
                 limit=hops)
    dist = np.where(np.isfinite(d), d, -1).astype(np.int32)
    # robot v forwards in round r the intentions it learned in round r - 1 (at r - 1 hops)
    s_idx, v_idx = np.nonzero((dist >= 0) & (dist < hops))
    held = np.bincount(v_idx * hops + dist[s_idx, v_idx], minlength=n * hops).reshape(n, hops)
    messages = int(((held > 0) * degree[:, None]).sum())
    parts = int(held.sum(axis=1) @ degree)
    return dist, messages, parts


def relay_pairs(comm_nbrs: Sequence[frozenset], vertices: Sequence[int],
                paths: Sequence[tuple | None], moving: Sequence[bool], parked: Sequence[bool],
                hops: int = RELAY_HOPS, channel=None) -> Relay:
    """The step's relay (module docstring).

    Args:
      comm_nbrs: ``N_i(t)`` of every robot.
      vertices: ``x_i(t)``.
      paths: each robot's plan ``xi_i`` (``None``: none).
      moving: robots that have not arrived (they send an intention).
      parked: robots parked on their goal that may still change (they look for a path
        through their vertex).
      channel: the sends' :class:`.loss.Channel` (``None``: every message arrives).
    """
    sources = [i for i, m in enumerate(moving) if m and paths[i] is not None]
    if channel is not None and channel.lossy:
        H, messages, parts = hop_distances(comm_nbrs, sources, hops, channel)
        dist = H.toarray() - 1  # -1: not reached
    else:
        dist, messages, parts = hop_table(comm_nbrs, sources, hops)
    on_path: dict[int, list[tuple[int, int, int]]] = {}  # vertex -> (position, robot, source)
    for si, a in enumerate(sources):
        first: dict[int, int] = {}
        for pos, v in enumerate(paths[a]):
            first.setdefault(v, pos)
        for v, pos in first.items():
            on_path.setdefault(v, []).append((pos, a, si))
    pairs = []
    for p in np.flatnonzero(np.asarray(parked, dtype=bool)).tolist():
        best = None
        for pos, a, si in on_path.get(vertices[p], ()):
            h = int(dist[si, p])
            if h >= 2 and (best is None or (pos, a) < best[0]):
                best = ((pos, a), a, h)
        if best is not None:
            pairs.append((p, best[1], best[2]))
    return Relay(pairs, messages, parts)
