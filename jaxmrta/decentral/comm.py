"""Communication: neighbourhoods within ``R_com``, the radius guarantee, message counters.

Robot ``k`` is a neighbour of robot ``i`` when the Euclidean distance between the coordinates
of their current vertices is at most ``R_com`` (Section 5.1)::

    N_i = {k | d_E(x_i, x_k) <= R_com, k != i}

Neighbourhoods are symmetric, found with a KD-tree (``scipy.spatial.cKDTree``), so sensing
costs ``O(N log N)`` plus the links, not ``O(N^2)``.  Sensing who is within the radius is
free; what robots *send* is counted by :class:`MessageCounter` (the rule at
:data:`MESSAGE_KINDS`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..constants import NO_VERTEX
from ..errors import DisconnectedError, RcomError, SolverError
from ..semantics import Semantics

#: Message kinds.  **The counting rule**: one message is one send from one robot to one other
#: robot in one round (a broadcast to ``n`` neighbours is ``n`` messages), whatever it carries:
#: an algorithm step that the thesis writes as one send is one message.  A message carries one
#: or more *parts*, each of a kind; ``messages_<kind>`` counts the parts of that kind, and the
#: total counts messages.  A kind in :data:`CARRIED` always rides on a message of another kind
#: (same sender, receiver and round) and adds no message of its own, so the total is the sum of
#: the other kinds' parts, and the sum over every kind rebuilds the one-part-per-message
#: convention.
#:
#: * ``cbaa_bid``: robot ``i`` sends its lowest-bid list ``y_i`` to a neighbour (Algorithm 11,
#:   line 1, "Send y_i and z_i"), once per neighbour per CBAA round;
#: * ``cbaa_winner``: its winner list ``z_i``, carried by the same message;
#: * ``position``: a neighbour's position sent to robot ``i`` so that it can build its local
#:   conflict rows for the decentralized MCTA bids (5.3), once per ordered pair at ``t = 0``;
#: * ``state_request``: robot ``i`` asks robot ``k`` for ``x_k, f_k, gamma_k`` (Algorithm 5,
#:   line 4);
#: * ``state_reply``: robot ``k``'s answer (with waits: its wait schedule too);
#: * ``graph_send``: robot ``i`` sends ``f_k`` and ``gamma_k`` back (Algorithm 5, line 9);
#: * ``graph_ack``: under message loss only (:mod:`.loss`), robot ``k`` acknowledges it;
#: * ``wait_send``: with ``allow_wait``, the wait schedule that robot ``k`` cannot derive from
#:   ``f_k, gamma_k`` (option 8 made ``k`` wait), carried by that ``graph_send``;
#:
#: and those of the TSWAP handover (``allow_wait``, :mod:`.handover`: TSWAP from the
#: state at which graph modification gives up):
#:
#: * ``fallback``: the robot that gives up announces the switch to every other robot on the
#:   roadmap (``n - 1`` sends; with a disconnected communication network this is an
#:   idealisation: the announcement is assumed to reach everyone, relayed or not);
#: * ``tswap_swap``: a target exchange with a robot parked on its target (request and reply:
#:   2), and one per member of a deadlock rotation (each passes its target on);
#: * ``tswap_chain``: one per hop of deadlock detection (a query passed to the robot on the
#:   vertex that the chain's last robot wants);
#: * ``tswap_move``: a robot that moves tells each robot then on a vertex adjacent to the
#:   vertex it moved to (its new neighbours learn its position and target state);
#:
#: and those of the relay (``resolution="relay"``, :mod:`.relay`):
#:
#: * ``relay``: a robot forwards to a neighbour the intentions (index, vertex, plan) it
#:   learned in the previous relay round, once per neighbour per round; and one forward per
#:   extra hop of a relayed meeting's request, reply and ``graph_send``;
#: * ``relay_path``: one intention, carried by a ``relay`` message.
MESSAGE_KINDS: tuple[str, ...] = (
    "cbaa_bid", "cbaa_winner", "position", "state_request", "state_reply", "graph_send",
    "graph_ack", "wait_send", "fallback", "tswap_swap", "tswap_chain", "tswap_move", "relay", "relay_path",
)

#: Kinds carried by another kind's message: ``{carried: carrier}``.
CARRIED: dict[str, str] = {"cbaa_winner": "cbaa_bid", "wait_send": "graph_send",
                           "relay_path": "relay"}

#: Relative slack on ``d_E <= R_com`` so that float32 coordinates do not drop a neighbour
#: that sits exactly on the radius (a hexagonal lattice's ``sqrt(3)``, say).
RADIUS_SLACK = 1e-6


class MessageCounter:
    """Messages sent and their parts by kind (:data:`MESSAGE_KINDS`; the rule above)."""

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter(dict.fromkeys(MESSAGE_KINDS, 0))

    def send(self, kind: str, n: int = 1) -> None:
        """``n`` parts of ``kind``: ``n`` messages, or none if ``kind`` is :data:`CARRIED`."""
        if kind not in MESSAGE_KINDS:
            raise SolverError(f"unknown message kind {kind!r}")
        self.counts[kind] += int(n)

    @property
    def total(self) -> int:
        """Messages: one per (sender, receiver, round)."""
        return sum(n for kind, n in self.counts.items() if kind not in CARRIED)

    def as_dict(self) -> dict[str, int]:
        """``{kind: parts}`` for every kind, in :data:`MESSAGE_KINDS` order."""
        return {kind: int(self.counts[kind]) for kind in MESSAGE_KINDS}


def required_rcom(roadmap) -> float:
    """The smallest ``R_com`` for which Proposition 3's argument holds on this roadmap.

    Two robots can collide during the next step only if their vertices are at most two hops
    apart (a shared vertex) or one hop (a swap).  The guarantee therefore needs every pair of
    vertices within two hops to be within ``R_com`` of each other: the largest Euclidean
    distance over the edges and over the pairs of neighbours of a common vertex.  On a unit
    grid this is 2 (Assumption 2); in general it is at most two edge lengths.  A roadmap with
    no edge needs 0.  Sparse: ``O(sum_u deg(u)^2)``.
    """
    coords = np.asarray(roadmap.coords, dtype=np.float64)
    edges = np.asarray(roadmap.edges, dtype=np.int64).reshape(-1, 2)
    if not len(edges):
        return 0.0
    indptr = np.asarray(roadmap.indptr, dtype=np.int64)
    indices = np.asarray(roadmap.indices, dtype=np.int64)
    degree = np.diff(indptr)
    us, vs = [edges[:, 0]], [edges[:, 1]]
    for d in np.unique(degree[degree > 1]).tolist():  # the vertices of one degree together
        nb = indices[indptr[np.flatnonzero(degree == d)][:, None] + np.arange(d)]
        a, b = np.triu_indices(d, k=1)
        us.append(nb[:, a].ravel())
        vs.append(nb[:, b].ravel())
    us, vs = np.concatenate(us), np.concatenate(vs)
    return float(np.max(np.linalg.norm(coords[us] - coords[vs], axis=1)))


def check_radius(rcom) -> float:
    """``rcom`` as a float when it is a positive finite number; :class:`RcomError` otherwise."""
    if isinstance(rcom, bool) or not isinstance(rcom, int | float | np.integer | np.floating):
        raise RcomError(f"communication radius must be a number, got {rcom!r}")
    if not np.isfinite(rcom) or rcom <= 0:
        raise RcomError(f"communication radius must be positive and finite, got {rcom!r}")
    return float(rcom)


def check_rcom(roadmap, rcom: float, unsafe_rcom: bool = False) -> float:
    """Validate ``R_com``; returns the roadmap's :func:`required_rcom`.

    Raises:
      RcomError: ``rcom`` is not a positive finite number, or it is below
        :func:`required_rcom` and ``unsafe_rcom`` is not set.
    """
    rcom = check_radius(rcom)
    need = required_rcom(roadmap)
    if not unsafe_rcom and rcom < need * (1 - RADIUS_SLACK):
        raise RcomError(
            f"communication radius {rcom:g} is below {need:g}, the distance of vertices two "
            "hops apart: collision-freedom is not guaranteed (Assumption 2); pass "
            "unsafe_rcom=True to run without the guarantee"
        )
    return need


def _pairs_within(xy: np.ndarray, rcom: float) -> np.ndarray:
    """``int[P, 2]``: the index pairs ``(a, b)``, ``a < b``, of points at most ``rcom`` apart
    (with :data:`RADIUS_SLACK`), from a KD-tree (``scipy.spatial.cKDTree``)."""
    if len(xy) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    return cKDTree(xy).query_pairs(rcom * (1 + RADIUS_SLACK), output_type="ndarray")


def neighbourhoods(coords, positions: Sequence[int], present: Sequence[bool],
                   rcom: float) -> list[frozenset[int]]:
    """``N_i`` for every robot: the present robots within ``rcom`` of robot ``i``.

    Args:
      coords: ``float[V, 2]`` vertex coordinates (:attr:`Roadmap.coords`).
      positions: ``int[N]`` current vertex ``x_i`` of each robot.
      present: ``bool[N]``; an absent robot (vanished) has and is in no neighbourhood.
    """
    live = np.flatnonzero(np.asarray(present, dtype=bool))
    xy = np.asarray(coords, dtype=np.float64)[np.asarray(positions, dtype=np.int64)[live]]
    pairs = live[_pairs_within(xy, rcom)].reshape(-1, 2)
    a = np.concatenate([pairs[:, 0], pairs[:, 1]])
    b = np.concatenate([pairs[:, 1], pairs[:, 0]])
    order = np.argsort(a, kind="stable")
    ends = np.searchsorted(a[order], np.arange(len(positions) + 1))
    ks = b[order].tolist()
    return [frozenset(ks[lo:hi]) for lo, hi in zip(ends[:-1].tolist(), ends[1:].tolist(),
                                                   strict=True)]


def check_connected(comm_nbrs: Sequence[Iterable[int]]) -> None:
    """Raise :class:`DisconnectedError` unless the communication graph is connected."""
    comps = components(comm_nbrs)
    if len(comps) > 1:
        _refuse_disconnected([len(c) for c in comps])


def check_connected_at(coords, positions: Sequence[int], rcom: float) -> None:
    """Raise :class:`DisconnectedError` unless the communication graph of robots on
    ``positions`` (all present) is connected: a KD-tree and
    ``scipy.sparse.csgraph.connected_components``, ``O(N log N)`` plus the links."""
    n = len(positions)
    xy = np.asarray(coords, dtype=np.float64)[np.asarray(positions, dtype=np.int64)]
    pairs = _pairs_within(xy, rcom)
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])),
                       shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    if count > 1:
        _refuse_disconnected(np.bincount(labels).tolist())


def _refuse_disconnected(sizes: Sequence[int]) -> None:
    sizes = sorted(sizes, reverse=True)
    raise DisconnectedError(
        f"communication graph at t = 0 is disconnected ({len(sizes)} components of sizes "
        f"{', '.join(map(str, sizes))}): CBAA needs every robot in one network; re-sample "
        "the deployment or increase the communication radius"
    )


def links(comm_nbrs: Sequence[Iterable[int]]) -> list[tuple[int, int]]:
    """The communication links ``(i, k)``, ``i < k``, of a neighbourhood list."""
    return sorted((i, k) for i, ks in enumerate(comm_nbrs) for k in ks if i < k)


def links_over_time(roadmap, paths: Sequence[Sequence[int]], rcom: float,
                    semantics: Semantics | str = "vanish") -> list[list[tuple[int, int]]]:
    """Communication links at every step ``t = 0 .. max_i l(xi_i)`` of a realized plan.

    Each robot is where :meth:`Semantics.position <jaxmrta.semantics.Semantics.position>` puts
    it: under ``"vanish"`` it leaves the roadmap (and every neighbourhood) after arriving;
    under ``"stay"`` it keeps its goal vertex.  This is what an animation draws at each frame.
    """
    position = Semantics.parse(semantics).position
    T = max(len(p) for p in paths)
    out = []
    for t in range(T):
        at = [position(p, t) for p in paths]
        out.append(links(neighbourhoods(roadmap.coords, at, [v != NO_VERTEX for v in at], rcom)))
    return out


def components(comm_nbrs: Sequence[Iterable[int]]) -> list[list[int]]:
    """Connected components of the communication graph, each sorted, by smallest member."""
    seen = [False] * len(comm_nbrs)
    out = []
    for s in range(len(comm_nbrs)):
        if seen[s]:
            continue
        seen[s] = True
        stack, comp = [s], []
        while stack:
            u = stack.pop()
            comp.append(u)
            for w in comm_nbrs[u]:
                if not seen[w]:
                    seen[w] = True
                    stack.append(w)
        out.append(sorted(comp))
    return out
