"""Decentralized initial task assignment: CBAA (Appendix B.3, Algorithms 10 and 11), the
auction, and Random TA; the bids they compare are computed in :mod:`.bids`, the consensus of
every robot at once in :mod:`.consensus`.

CBAA runs in synchronous rounds on a fixed communication graph (the neighbourhoods at
``t = 0``).  One round is, for every robot at once, the auction (Algorithm 10) and then the
consensus (Algorithm 11) on the lists that the neighbours held after their auctions.

Bids are costs: the lowest bid wins, and a tie goes to the lower robot index, so bids are
compared as pairs ``(y, z)`` (bid, bidder) lexicographically.  Two places where Appendix B.3
reads differently from what is implemented here:

* Algorithm 11, line 4 writes ``z_ij = argmin_k y_kj``, the *neighbour* holding the lowest
  bid; what that neighbour knows as the winner, ``z_kj``, is meant (standard CBAA): the
  winner is whoever placed the bid, possibly several hops away.
* Algorithm 10, lines 10-11: a robot may bid on goal ``j`` when ``(F_ij, i) < (y_ij, z_ij)``
  (ties to the lower index), and when no goal is available it places no bid this round
  (``argmin`` over an all-zero ``sigma`` would otherwise pick goal 0).

Termination (a rule each robot applies alone).  Robot ``i`` stops after a round in which its
lists ``(y_i, z_i)`` have been unchanged for ``2 D`` consecutive rounds, where ``D`` is a bound on
the communication graph's diameter that every robot knows (Choi, Brunet and How, "Consensus-based
decentralized auctions for robust task allocation", IEEE Transactions on Robotics 25(4), 2009,
assume such a bound: CBAA converges within ``N D`` rounds, their Theorem 1).  A stopped robot
sends nothing more; the others go on with its last lists.  Why ``2 D`` unchanged rounds prove
convergence: every entry of every ``y`` only falls, and a bid that beats every bid placed so far
on its goal (a *record*, in the ``(y, z)`` order) changes the lists of every robot it reaches,
each within ``D`` rounds.  If robot ``i``'s lists were unchanged in rounds ``r+1 .. r+2D``, no
record was placed in rounds ``r+1 .. r+D+1``, and ``i`` already held every record placed up to
round ``r+D+1``.  Its lists reach every robot by round ``r+D``, so then every robot knows the
lowest bid on every goal, each goal's lowest bidder holds it and every other robot has been
outbid.  A robot still without a goal would bid in round ``r+D+1``, and its bid would be a
record (it beats every bid known on its goal, and all are known): there is none, so every robot
holds a distinct goal and no robot bids again.  The robots therefore stop on the converged
assignment, the same as a global observer's (:attr:`CBAAResult.converged`), after at least
``2 D`` rounds, and at most ``2 D`` rounds after the last change anywhere.  ``D`` defaults to
the diameter of the network at ``t = 0`` (:func:`diameter`), as if announced to the robots;
``N - 1`` bounds the diameter of any connected network of ``N`` robots and needs no knowledge
of the network.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from typing import NamedTuple

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from ..errors import SolverError
from ..status import Outcome, Status
from . import consensus
from .comm import MessageCounter, check_connected
from .loss import Channel

#: No winner recorded for a goal (``z_ij = -1``, Algorithm 10 line 4).
NO_ROBOT = -1


class CBAAResult(NamedTuple):
    """The outcome of :func:`run_cbaa`.

    Attributes:
      assignment: ``int[N]`` the goal ``J_i`` won by each robot (a permutation).
      rounds: synchronous rounds (one auction and one consensus each) until the last robot
        stopped by the rule of the module docstring.
      busy: ``float[N]`` each robot's processing time, seconds (``time.perf_counter``).
      converged: the round after which no list changed any more (what a global observer sees;
        no robot knows it).
      stopped: ``int[N]`` the round at which each robot stopped.
      diameter_bound: the bound ``D`` the robots used.
    """

    assignment: np.ndarray
    rounds: int
    busy: np.ndarray
    converged: int = 0
    stopped: np.ndarray | None = None
    diameter_bound: int = 0

    def agreement(self) -> Outcome:
        """``OK`` when the robots hold distinct goals, else ``NO_COLLISION_FREE_PLAN`` with what
        they got wrong (possible only under message loss, :mod:`.loss`)."""
        phi = np.asarray(self.assignment)
        if (phi < 0).any():
            return Outcome(Status.NO_COLLISION_FREE_PLAN,
                           f"robot {int(np.flatnonzero(phi < 0)[0])} stopped without a goal "
                           f"after {self.rounds} rounds")
        goals, count = np.unique(phi, return_counts=True)
        if (count > 1).any():
            j = int(goals[count > 1][0])
            i, k = np.flatnonzero(phi == j)[:2].tolist()
            return Outcome(Status.NO_COLLISION_FREE_PLAN,
                           f"robots {i} and {k} both stopped holding goal {j} "
                           f"({int((count > 1).sum())} goals held twice or more)")
        return Outcome()


def random_assignment(n_robots: int) -> np.ndarray:
    """Random TA (Section 5.4): robot ``i`` takes goal ``i``; goals are deployed at random."""
    return np.arange(n_robots, dtype=np.int32)


def diameter(comm_nbrs: Sequence[Iterable[int]]) -> int:
    """Hop diameter of a connected communication graph (0 for one robot): breadth-first
    searches from every robot (``scipy.sparse.csgraph.shortest_path``, unweighted), in chunks
    of rows so that no ``N x N`` table is held."""
    N = len(comm_nbrs)
    rows = [i for i, ks in enumerate(comm_nbrs) for _ in ks]
    cols = [k for ks in comm_nbrs for k in ks]
    graph = csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(N, N))
    out = 0
    for a in range(0, N, 256):
        d = shortest_path(graph, unweighted=True, indices=np.arange(a, min(N, a + 256)))
        out = max(out, int(d[np.isfinite(d)].max(initial=0)))
    return out


def _auction(bidders: np.ndarray, F: np.ndarray, y: np.ndarray, z: np.ndarray,
             held: np.ndarray) -> None:
    """Algorithm 10 for the robots ``bidders`` (those holding no goal), each on its own lists,
    in place (``z`` holds ``N`` for no robot)."""
    b = bidders
    # sigma_ij: (F_ij, i) beats (y_ij, z_ij); an empty z (y = inf) never ties a finite F.
    sigma = (F[b] < y[b]) | ((F[b] == y[b]) & (b[:, None] < z[b]))
    has = sigma.any(axis=1)
    b = b[has]
    J = np.argmin(np.where(sigma[has], F[b], np.inf), axis=1)
    held[b] = J
    y[b, J] = F[b, J]
    z[b, J] = b


def run_cbaa(F: np.ndarray, comm_nbrs: Sequence[frozenset[int]],
             counter: MessageCounter | None = None, max_rounds: int | None = None,
             diameter_bound: int | None = None, channel: Channel | None = None,
             rebid: Callable | None = None, simulation: str = "flood") -> CBAAResult:
    """CBAA, Algorithms 10 and 11, in synchronous rounds, each robot stopping by itself.

    Args:
      F: ``float[N, N]`` bids ``F_ij`` of robot ``i`` for goal ``j`` (lower is better).
      comm_nbrs: ``N_i`` per robot (symmetric), the communication graph; it must be connected.
      counter: message counter; each round every robot that has not stopped sends each of
        its neighbours one message, ``y_i`` (``cbaa_bid``) with ``z_i`` (``cbaa_winner``)
        carried on it (Algorithm 11, line 1).
      max_rounds: a safety cap; defaults to ``N * (N + 1) + 2 D + 1``, beyond the ``N D``
        rounds that CBAA needs to converge and the ``2 D`` of the stopping rule.
      diameter_bound: ``D``, the bound on the network's diameter that the robots share (the
        module docstring); must be at least the diameter; ``None``: :func:`diameter`.
      channel: the sends' :class:`.loss.Channel` (``None``: every message arrives).  Under
        loss the robots may stop before they agree: the result's assignment may then repeat
        a goal, or hold ``-1`` for a robot without one (:meth:`CBAAResult.agreement`).
      rebid: bids that a robot computes when it bids, from its winner list
        (:func:`.bids.conditional_bids`); ``None``: the fixed bids ``F``.
      simulation: how the simulator computes the consensus, the same lists each way:
        ``"flood"`` (the default) bid by bid (:class:`~.consensus.Flood`) without loss, neighbour by
        neighbour under loss, both in C where built (``jaxmrta.decentral._flood``);
        ``"numpy"`` the same in NumPy; ``"offers"`` each changed entry offered to every
        neighbour, in NumPy, with or without loss (:func:`~.consensus.offers`).

    Returns:
      :class:`CBAAResult`.

    Raises:
      DisconnectedError: the communication graph is not connected.
      SolverError: ``diameter_bound`` below the diameter, or no convergence within
        ``max_rounds`` (a bug; never expected).
    """
    F = np.asarray(F, dtype=np.float64)
    check_connected(comm_nbrs)
    D = _checked_bound(comm_nbrs, diameter_bound)
    if rebid is None:
        bid = _auction
    else:
        F = F.copy()

        def bid(bidders, F_, y, z, held):
            F_[bidders] = rebid(bidders, z)
            _auction(bidders, F_, y, z, held)

    return _rounds(F, comm_nbrs, counter, max_rounds, D, bid, np.inf, channel,
                   _checked_simulation(simulation))


def _price_bid(bidders: np.ndarray, F: np.ndarray, y: np.ndarray, z: np.ndarray,
               held: np.ndarray, epsilon: float) -> None:
    """The distributed auction's bid of the robots ``bidders`` (in place; ``y = -p`` holds
    the prices).  A robot without a goal takes ``j* = argmin_j (F_ij + p_j)`` and raises its
    price by the margin to the second best plus ``epsilon`` (Bertsekas' bid; with one goal
    only, ``epsilon``)."""
    b = bidders
    cost = F[b] - y[b]  # F_ij + p_j
    J = np.argmin(cost, axis=1)
    best = cost[np.arange(len(b)), J]
    second = np.partition(cost, 1, axis=1)[:, 1] if cost.shape[1] > 1 else best
    held[b] = J
    y[b, J] -= (second - best) + epsilon
    z[b, J] = b


def run_auction(F: np.ndarray, comm_nbrs: Sequence[frozenset[int]],
                counter: MessageCounter | None = None, epsilon: float | None = None,
                max_rounds: int | None = None, diameter_bound: int | None = None,
                channel: Channel | None = None, simulation: str = "flood") -> CBAAResult:
    """A distributed auction for the assignment problem: ``min sum_i F_(i, phi_i)`` within
    ``N epsilon`` (beyond the thesis, whose CBAA is greedy).

    Zavlanos, Spesivtsev and Pappas, "A distributed auction algorithm for the assignment
    problem", IEEE CDC 2008: Bertsekas' auction run by robots that know only their own row of
    ``F`` and talk to their neighbours.  Each robot keeps a price ``p_j`` per goal with its
    highest bidder, agreed on by the same max-consensus as CBAA's (Algorithm 11, on
    ``y = -p``, ties to the lower robot index); a robot that holds no goal, or learns that it
    was outbid, bids (:func:`_price_bid`).  Prices only rise, so the stopping rule of the
    module docstring applies unchanged (a robot stops after ``2 D`` rounds with unchanged
    lists), and so do the messages (one per neighbour per round, ``cbaa_bid`` carrying the
    prices, ``cbaa_winner`` the bidders).  With integer ``F`` and ``epsilon < 1 / N`` the
    assignment is optimal; the default ``epsilon = 1 / (N + 1)``.

    Args, Returns, Raises: as :func:`run_cbaa` (``epsilon`` must be positive; no ``rebid``).
    """
    F = np.asarray(F, dtype=np.float64)
    N = F.shape[0]
    check_connected(comm_nbrs)
    D = _checked_bound(comm_nbrs, diameter_bound)
    eps = 1.0 / (N + 1) if epsilon is None else float(epsilon)
    if not np.isfinite(eps) or eps <= 0:
        raise SolverError(f"auction epsilon must be positive, got {epsilon!r}")
    if max_rounds is None:  # every bid raises a price by epsilon: N (range F / eps + 1) bids
        spread = float(F.max() - F.min()) if F.size else 0.0
        max_rounds = int(N * (spread / eps + 1) * (D + 1)) + 2 * D + 1
    return _rounds(F, comm_nbrs, counter, max_rounds, D,
                   lambda b, F_, y, z, held: _price_bid(b, F_, y, z, held, eps), 0.0, channel,
                   _checked_simulation(simulation))


def _rounds(F: np.ndarray, comm_nbrs, counter: MessageCounter | None, max_rounds: int | None,
            D: int, bid, y0: float, channel: Channel | None = None,
            simulation: str = "flood") -> CBAAResult:
    """The synchronous rounds shared by CBAA and the auction: every active robot without a
    goal bids (``bid(bidders, F, y, z, held)``, ``z`` with ``N`` for no robot), then every
    active robot takes the consensus; each stops by the rule of the module docstring.  ``y``
    starts at ``y0`` everywhere, ``z`` at no robot.  Each phase runs for all its robots at once (NumPy over their lists,
    each robot's work the same ``O(|N_i| N)``); its time is shared equally among them."""
    N = F.shape[0]
    max_rounds = N * (N + 1) + 2 * D + 1 if max_rounds is None else max_rounds
    degree = np.array([len(c) for c in comm_nbrs], dtype=np.int64)
    indptr = np.concatenate([[0], np.cumsum(degree + 1)]).astype(np.int64)
    ks = indptr, np.array([v for i, c in enumerate(comm_nbrs) for v in (i, *sorted(c))],
                          dtype=np.int64)
    held = np.full(N, NO_ROBOT, dtype=np.int64)  # J_i when x_i has a one, else -1
    y = np.full((N, N), y0)  # y_i: lowest bid known per goal
    zkey = np.full((N, N), N, dtype=np.int64)  # z_i: its bidder (N: none, -1 in Algorithm 10)
    busy = np.zeros(N)
    last = np.zeros(N, dtype=np.int64)  # the round robot i's lists last changed (0: none yet)
    stopped = np.zeros(N, dtype=np.int64)  # 0 while active, else the round it stopped
    active = np.ones(N, dtype=bool)
    n_active = N
    sending = int(degree.sum())  # the active robots' links: each sends on each, every round
    share = 0.0  # consensus time per active robot, summed over the rounds so far
    earliest = 2 * D  # no robot stops before this round (a bound: lists only stay unchanged)
    converged = 0
    pending = np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)  # last consensus's
    lossy = channel is not None and channel.lossy
    flood = consensus.Flood(comm_nbrs, N, simulation == "flood") \
        if simulation in ("flood", "numpy") and not lossy else None
    if lossy:
        sender = np.repeat(np.arange(N), degree + 1)
        link = ks[1] != sender  # not a robot's own entry
        backlog = [np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)]
    native_loss = lossy and simulation == "flood" and consensus.compiled()
    if native_loss:  # the C loop's scratch, all-zero between rounds
        scratch = np.zeros(N * N, dtype=np.uint8)
    for rounds in range(1, max_rounds + 1):
        t0 = time.perf_counter()
        bidders = np.flatnonzero(active & (held == NO_ROBOT))
        if len(bidders):
            bid(bidders, F, y, zkey, held)
        placed = bidders[held[bidders] != NO_ROBOT]
        t1 = time.perf_counter()
        busy[bidders] += (t1 - t0) / max(1, len(bidders))
        if counter is not None:
            counter.send("cbaa_bid", sending)
            counter.send("cbaa_winner", sending)
        if flood is not None:
            rows = flood.consensus(active, placed, held[placed], y, zkey)
        else:
            # Synchronous: the lists changed since the last consensus (its changes, the bids).
            k_idx = np.concatenate([pending[0], placed])
            j_idx = np.concatenate([pending[1], held[placed]])
            loss = None
            if lossy:
                arrives = np.ones(len(link), dtype=bool)
                sends = link & (stopped[sender] == 0)
                arrives[sends] = channel.arrive(int(sends.sum()))
                loss = arrives, backlog
            if native_loss:
                pending = consensus.lossy_offers(ks, k_idx, j_idx, backlog, arrives, active, y,
                                                 zkey, scratch)
            else:
                pending = consensus.offers(active, ks, k_idx, j_idx, y, zkey, loss)
            rows = pending[0]
        # Only a robot whose lists changed can have been outbid on the goal it holds.
        changed = np.zeros(N, dtype=bool)
        changed[placed] = True
        changed[rows] = True
        moved = np.flatnonzero(changed)
        h = held[moved]
        lost = (h != NO_ROBOT) & (zkey[moved, np.maximum(h, 0)] != moved)
        held[moved[lost]] = NO_ROBOT
        last[moved] = rounds
        if len(moved):
            converged = rounds
        share += (time.perf_counter() - t1) / n_active
        if rounds < earliest:  # no active robot's lists have been unchanged for 2 D rounds
            continue
        done = np.flatnonzero(active & (last <= rounds - 2 * D) & (held != NO_ROBOT))
        if len(done):
            stopped[done], active[done] = rounds, False
            n_active -= len(done)
            busy[done] += share
            sending -= int(degree[done].sum())
            if not n_active:
                if len(set(held.tolist())) != N and not lossy:
                    raise SolverError("CBAA robots stopped on an assignment that is not a "
                                      "permutation")
                return CBAAResult(assignment=held.astype(np.int32), rounds=rounds, busy=busy,
                                  converged=converged, stopped=stopped, diameter_bound=D)
        earliest = int(last[active].min()) + 2 * D
    busy[active] += share
    if lossy:  # the robots still active give up with what they hold
        return CBAAResult(assignment=held.astype(np.int32), rounds=max_rounds, busy=busy,
                          converged=converged, stopped=stopped, diameter_bound=D)
    raise SolverError(f"CBAA did not converge within {max_rounds} rounds")


def _checked_simulation(simulation: str) -> str:
    """``simulation`` if it names one of :func:`run_cbaa`'s consensus simulations, else raise."""
    if simulation not in ("flood", "numpy", "offers"):
        raise SolverError(f"unknown consensus simulation {simulation!r}: use 'flood', 'numpy' "
                          "or 'offers'")
    return simulation


def _checked_bound(comm_nbrs, diameter_bound: int | None) -> int:
    """The diameter bound ``D``: the given one if it is at least the diameter, else raise."""
    if diameter_bound is None:
        return diameter(comm_nbrs)
    if isinstance(diameter_bound, bool) or not isinstance(diameter_bound, int | np.integer):
        raise SolverError(f"diameter_bound must be an integer, got {diameter_bound!r}")
    actual = diameter(comm_nbrs)
    if diameter_bound < actual:
        raise SolverError(f"diameter_bound {diameter_bound} is below the communication "
                          f"graph's diameter {actual}: CBAA's stopping rule needs a true bound")
    return int(diameter_bound)
