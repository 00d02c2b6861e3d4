"""Communication: neighbourhoods within ``R_com``, the radius guarantee, message counters.

Robot ``k`` is a neighbour of robot ``i`` when the Euclidean distance between the coordinates
of their current vertices is at most ``R_com`` (Section 5.1)::

    N_i = {k | d_E(x_i, x_k) <= R_com, k != i}

Neighbourhoods are symmetric.  Sensing who is within the radius is free; what robots *send*
is counted by :class:`MessageCounter`, by kind (:data:`MESSAGE_KINDS`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence

import numpy as np

from ..errors import RcomError

#: Message kinds, one count each.  One message is one send from one robot to one other robot
#: (a broadcast to ``n`` neighbours counts ``n``):
#:
#: * ``cbaa_bid``: robot ``i`` sends its lowest-bid list ``y_i`` to a neighbour (Algorithm 11,
#:   line 1), once per neighbour per CBAA round;
#: * ``cbaa_winner``: the same for its winner list ``z_i``;
#: * ``position``: a neighbour's position sent to robot ``i`` so that it can build its local
#:   conflict graph for the decentralized MCTA bids (5.3), once per ordered pair at ``t = 0``;
#: * ``state_request``: robot ``i`` asks robot ``k`` for ``x_k, f_k, gamma_k`` (Algorithm 5,
#:   line 4);
#: * ``state_reply``: robot ``k``'s answer;
#: * ``graph_send``: robot ``i`` sends ``f_k`` and ``gamma_k`` back (Algorithm 5, line 9);
#: * ``wait_send``: with ``allow_wait`` (issue 6), robot ``i`` sends robot ``k`` a wait
#:   schedule that ``k`` cannot derive from ``f_k, gamma_k`` (option 8 made ``k`` wait), once
#:   per run of Algorithm 7 that does so;
#:
#: and those of the complete fallback (``allow_wait``, :mod:`.simulate`: TSWAP from the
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
#:   vertex it moved to (its new neighbours learn its position and target state).
MESSAGE_KINDS: tuple[str, ...] = (
    "cbaa_bid", "cbaa_winner", "position", "state_request", "state_reply", "graph_send",
    "wait_send", "fallback", "tswap_swap", "tswap_chain", "tswap_move",
)

#: Relative slack on ``d_E <= R_com`` so that float32 coordinates do not drop a neighbour
#: that sits exactly on the radius (a hexagonal lattice's ``sqrt(3)``, say).
RADIUS_SLACK = 1e-6




class MessageCounter:
    """Counts of messages sent, by kind (:data:`MESSAGE_KINDS`)."""

    def __init__(self) -> None:
        self.counts: Counter[str] = Counter(dict.fromkeys(MESSAGE_KINDS, 0))

    def send(self, kind: str, n: int = 1) -> None:
        if kind not in MESSAGE_KINDS:
            raise ValueError(f"unknown message kind {kind!r}")
        self.counts[kind] += int(n)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def as_dict(self) -> dict[str, int]:
        """``{kind: count}`` for every kind, in :data:`MESSAGE_KINDS` order."""
        return {kind: int(self.counts[kind]) for kind in MESSAGE_KINDS}


def required_rcom(roadmap) -> float:
    """The smallest ``R_com`` for which Proposition 3's argument holds on this roadmap.

    Two robots can collide during the next step only if their vertices are at most two hops
    apart (a shared vertex) or one hop (a swap).  The guarantee therefore needs every pair of
    vertices within two hops to be within ``R_com`` of each other: the largest Euclidean
    distance over such pairs.  On a unit grid this is 2 (Assumption 2); in general it is at
    most two edge lengths.  A roadmap with no edge needs 0.
    """
    adj = np.asarray(roadmap.adjacency, dtype=bool)
    if not adj.any():
        return 0.0
    within2 = adj | ((adj.astype(np.int32) @ adj.astype(np.int32)) > 0)
    np.fill_diagonal(within2, False)
    us, vs = np.nonzero(np.triu(within2, k=1))
    coords = np.asarray(roadmap.coords, dtype=np.float64)
    return float(np.max(np.linalg.norm(coords[us] - coords[vs], axis=1)))


def check_rcom(roadmap, rcom: float, unsafe_rcom: bool = False) -> float:
    """Validate ``R_com``; returns the roadmap's :func:`required_rcom`.

    Raises:
      RcomError: ``rcom`` is not a positive finite number, or it is below
        :func:`required_rcom` and ``unsafe_rcom`` is not set.
    """
    if isinstance(rcom, bool) or not isinstance(rcom, int | float | np.integer | np.floating):
        raise RcomError(f"communication radius must be a number, got {rcom!r}")
    if not np.isfinite(rcom) or rcom <= 0:
        raise RcomError(f"communication radius must be positive and finite, got {rcom!r}")
    need = required_rcom(roadmap)
    if not unsafe_rcom and rcom < need * (1 - RADIUS_SLACK):
        raise RcomError(
            f"communication radius {rcom:g} is below {need:g}, the distance of vertices two "
            "hops apart: collision-freedom is not guaranteed (Assumption 2); pass "
            "unsafe_rcom=True to run without the guarantee"
        )
    return need


def neighbourhoods(coords, positions: Sequence[int], present: Sequence[bool],
                   rcom: float) -> list[frozenset[int]]:
    """``N_i`` for every robot: the present robots within ``rcom`` of robot ``i``.

    Args:
      coords: ``float[V, 2]`` vertex coordinates (:attr:`Roadmap.coords`).
      positions: ``int[N]`` current vertex ``x_i`` of each robot.
      present: ``bool[N]``; an absent robot (vanished) has and is in no neighbourhood.
    """
    pos = np.asarray(coords, dtype=np.float64)[np.asarray(positions, dtype=np.int64)]
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=-1)
    mask = d <= rcom * (1 + RADIUS_SLACK)
    live = np.asarray(present, dtype=bool)
    mask &= live[:, None] & live[None, :]
    np.fill_diagonal(mask, False)
    return [frozenset(np.flatnonzero(row).tolist()) for row in mask]


def links(nbrs: Sequence[Iterable[int]]) -> list[tuple[int, int]]:
    """The communication links ``(i, k)``, ``i < k``, of a neighbourhood list."""
    return sorted((i, k) for i, ks in enumerate(nbrs) for k in ks if i < k)


def links_over_time(roadmap, paths: Sequence[Sequence[int]], rcom: float,
                    semantics: str = "vanish") -> list[list[tuple[int, int]]]:
    """Communication links at every step ``t = 0 .. max_i l(xi_i)`` of a realized plan.

    Under ``"vanish"`` a robot leaves the roadmap (and every neighbourhood) after arriving;
    under ``"stay"`` it keeps its goal vertex.  This is what an animation draws at each frame.
    """
    T = max(len(p) for p in paths)
    out = []
    for t in range(T):
        present = [t < len(p) or semantics == "stay" for p in paths]
        positions = [p[min(t, len(p) - 1)] for p in paths]
        out.append(links(neighbourhoods(roadmap.coords, positions, present, rcom)))
    return out


def components(nbrs: Sequence[Iterable[int]]) -> list[list[int]]:
    """Connected components of the communication graph, each sorted, by smallest member."""
    seen = [False] * len(nbrs)
    out = []
    for s in range(len(nbrs)):
        if seen[s]:
            continue
        seen[s] = True
        stack, comp = [s], []
        while stack:
            u = stack.pop()
            comp.append(u)
            for w in nbrs[u]:
                if not seen[w]:
                    seen[w] = True
                    stack.append(w)
        out.append(sorted(comp))
    return out
