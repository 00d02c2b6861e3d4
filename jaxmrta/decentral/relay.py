"""Multi-hop relay of intended paths (beyond the thesis; ``resolution="relay"``).

Under ``resolution="local"`` a robot learns of another only once it is within ``R_com``
(Section 5.1).  A robot parked on its goal (``"stay"``) that lies on the path of a robot
three or more cells away is then sent on (TSWAP's target swap,
:func:`.pairwise.improving_exchange` with ``allow_equal``) only when that robot comes near,
and it has stood there since it arrived: each step it stood adds one to its arrival time.
With the relay, at the start of every step each robot that has not arrived floods its
*intention* (its index, its vertex and its planned path ``xi_i``) over the communication
graph for :data:`RELAY_HOPS` hops; a parked robot whose vertex lies on the path of a robot
it then knows of, and that is not its neighbour, meets that robot as a neighbour would
(Algorithm 5, line 4, the request, reply and ``graph_send`` relayed along the hops): the
exchange sends it on at once, ahead of the robot that wanted its vertex.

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

#: Hops an intention travels over the communication graph.
RELAY_HOPS = 3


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
    """``bool[N, N]`` sparse adjacency of the communication graph."""
    rows = [i for i, ks in enumerate(comm_nbrs) for _ in ks]
    cols = [k for ks in comm_nbrs for k in ks]
    n = len(comm_nbrs)
    return csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n, n))


def hop_distances(comm_nbrs: Sequence[frozenset], sources: Sequence[int],
                  hops: int) -> tuple[np.ndarray, int, int]:
    """Hop distances from each source over the communication graph, up to ``hops``.

    Returns ``(H, messages, parts)``: ``H`` ``int16[S, N]``, the hop distance from
    ``sources[s]`` to each robot (``-1``: farther than ``hops`` or unreachable); the flood's
    ``relay`` messages and ``relay_path`` parts (module docstring).
    """
    n, S = len(comm_nbrs), len(sources)
    H = np.full((S, n), -1, dtype=np.int16)
    if not S:
        return H, 0, 0
    adj = adjacency(comm_nbrs)
    degree = np.asarray(adj.sum(axis=1)).ravel()
    frontier = np.zeros((S, n), dtype=bool)
    frontier[np.arange(S), np.asarray(sources)] = True
    H[frontier] = 0
    messages = parts = 0
    for r in range(1, hops + 1):
        senders = frontier.any(axis=0)
        messages += int(degree[senders].sum())
        parts += int((frontier.astype(np.int64) @ degree).sum())
        reached = (adj @ frontier.T.astype(np.int8)).T > 0
        frontier = reached & (H < 0)
        H[frontier] = r
        if not frontier.any():
            break
    return H, messages, parts


def relay_pairs(comm_nbrs: Sequence[frozenset], vertices: Sequence[int],
                paths: Sequence[tuple | None], moving: Sequence[bool], parked: Sequence[bool],
                hops: int = RELAY_HOPS) -> Relay:
    """The step's relay (module docstring).

    Args:
      comm_nbrs: ``N_i(t)`` of every robot.
      vertices: ``x_i(t)``.
      paths: each robot's plan ``xi_i`` (``None``: none).
      moving: robots that have not arrived (they send an intention).
      parked: robots parked on their goal that may still change (they look for a path
        through their vertex).
    """
    sources = [i for i, m in enumerate(moving) if m and paths[i] is not None]
    H, messages, parts = hop_distances(comm_nbrs, sources, hops)
    pairs = []
    for p in np.flatnonzero(np.asarray(parked, dtype=bool)).tolist():
        v, best = vertices[p], None
        for s in np.flatnonzero(H[:, p] >= 2).tolist():
            path = paths[sources[s]]
            if v in path:
                key = (path.index(v), sources[s])
                if best is None or key < best[0]:
                    best = (key, sources[s], int(H[s, p]))
        if best is not None:
            pairs.append((p, best[1], best[2]))
    return Relay(pairs, messages, parts)
