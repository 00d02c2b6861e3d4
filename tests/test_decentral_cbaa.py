"""CBAA (Algorithms 10, 11), with the decentralized bids of :mod:`jaxmrta.decentral.bids`."""

import networkx as nx
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from jaxmrta import JaxmrtaError
from jaxmrta.decentral import (
    DisconnectedError,
    MessageCounter,
    mcta_bids,
    random_assignment,
    run_cbaa,
)
from jaxmrta.decentral.cbaa import diameter
from jaxmrta.errors import SolverError


def path_graph(n):
    """Neighbourhoods of robots 0 - 1 - ... - n-1 in a line."""
    return [frozenset(k for k in (i - 1, i + 1) if 0 <= k < n) for i in range(n)]


def greedy(F):
    """Sequential greedy auction: repeatedly the lowest (bid, robot) pair left wins."""
    N = F.shape[0]
    out = [-1] * N
    free_r, free_g = set(range(N)), set(range(N))
    while free_r:
        _, i, j = min((F[i, j], i, j) for i in free_r for j in free_g)
        out[i] = j
        free_r.discard(i)
        free_g.discard(j)
    return out


def test_hand_worked_three_robots_on_a_line():
    """Robots 0 - 1 - 2 (robot 0 and 2 hear each other only through 1).

    F = [[1, 4, 6], [5, 2, 7], [0, 3, 8]].

    Round 1. Auction: r0 bids g0 at 1, r1 bids g1 at 2, r2 bids g0 at 0.
      Consensus (on the post-auction lists): r0 sees {r0, r1}: y0 = [1, 2, inf], keeps g0;
      r1 sees all: y1 = [0, 2, inf], z1 = [2, 1, -]; r2 keeps g0.  Held: 0, 1, 0.
    Round 2. Nobody is free, no bid.  Consensus: r0 learns (0, r2) on g0 from r1 and loses
      g0.  Held: -, 1, 0.
    Round 3. Auction: r0 may bid only where (F_0j, 0) < (y_0j, z_0j): not g0 (1 > 0), not g1
      (4 > 2), g2 (6 < inf): bids g2.  Held: 2, 1, 0, distinct (final).  Consensus: r1 learns
      r0's bid on g2.
    Round 4. r2 learns it from r1: the last change anywhere (converged = 4).
    Stopping (diameter D = 2, so 2D = 4 unchanged rounds): r0's and r1's lists last changed in
    round 3, r2's in round 4; r0 and r1 stop after round 7, r2 after round 8: 8 rounds.
    Messages: per round one message ("Send y_i and z_i", Algorithm 11 line 1) from each active
    robot to each neighbour: r0 7 x 1, r1 7 x 2, r2 8 x 1 = 29 messages, carrying 29 y and 29
    z lists (the count of one message per list, 58, is the sum of the parts).
    """
    F = np.array([[1, 4, 6], [5, 2, 7], [0, 3, 8]], dtype=float)
    counter = MessageCounter()
    res = run_cbaa(F, path_graph(3), counter)
    assert res.assignment.tolist() == [2, 1, 0]
    assert res.diameter_bound == 2
    assert res.converged == 4
    assert res.stopped.tolist() == [7, 7, 8]
    assert res.rounds == 8
    assert counter.as_dict()["cbaa_bid"] == 29
    assert counter.as_dict()["cbaa_winner"] == 29
    assert counter.total == 29
    assert sum(counter.as_dict().values()) == 58
    assert res.busy.shape == (3,) and (res.busy >= 0).all()


def test_tie_goes_to_lower_index():
    """Equal bids on goal 0: robot 0 keeps it; robot 1 cannot re-bid (1, 1) against (1, 0).
    Round 1 both bid goal 0; robot 1 loses it; round 2 it bids goal 1 (converged: robot 0
    learns of it in the same round).  D = 1: each stops after 2 unchanged rounds, round 4."""
    F = np.array([[1.0, 5.0], [1.0, 5.0]])
    res = run_cbaa(F, [frozenset({1}), frozenset({0})])
    assert res.assignment.tolist() == [0, 1]
    assert res.converged == 2
    assert res.rounds == 4


def test_single_robot():
    """Diameter 0: the robot stops after the round in which it bids."""
    res = run_cbaa(np.array([[3.0]]), [frozenset()])
    assert res.assignment.tolist() == [0]
    assert res.rounds == 1


@pytest.mark.parametrize("N", [4, 9, 15])
def test_line_network_needs_many_hops(N):
    """Everyone prefers goal 0 and robot N-1, at the far end, bids lowest on every goal.

    F_ij = (N - i) + N j: the greedy outcome is robot N-1-j on goal j.  Robot 0 learns that it
    lost goal 0 only after robot N-1's bid has travelled N-1 hops, so at least N-1 rounds.
    """
    i, j = np.meshgrid(np.arange(N), np.arange(N), indexing="ij")
    F = ((N - i) + N * j).astype(float)
    counter = MessageCounter()
    res = run_cbaa(F, path_graph(N), counter)
    assert res.assignment.tolist() == [N - 1 - i for i in range(N)]
    assert res.converged >= N - 1
    assert res.rounds >= res.converged + 2 * (N - 1)
    sends = sum(int(res.stopped[i]) * len(path_graph(N)[i]) for i in range(N))
    assert counter.as_dict()["cbaa_bid"] == sends
    assert counter.total == sends
    assert (res.stopped >= 2 * (N - 1)).all()


@st.composite
def connected_bids(draw):
    N = draw(st.integers(1, 8))
    values = draw(st.permutations(list(range(N * N))))
    F = np.array(values, dtype=float).reshape(N, N)
    # A random spanning tree plus random extra links: connected.
    nbrs = [set() for _ in range(N)]
    for i in range(1, N):
        k = draw(st.integers(0, i - 1))
        nbrs[i].add(k)
        nbrs[k].add(i)
    for _ in range(draw(st.integers(0, N))):
        a, b = draw(st.integers(0, N - 1)), draw(st.integers(0, N - 1))
        if a != b:
            nbrs[a].add(b)
            nbrs[b].add(a)
    return F, [frozenset(s) for s in nbrs]


@given(connected_bids())
def test_cbaa_is_a_permutation_equal_to_greedy(case):
    """Every robot stops by its own rule on the greedy assignment, after at least 2D rounds
    and no later than 2D rounds after the last change anywhere."""
    F, nbrs = case
    res = run_cbaa(F, nbrs)
    N = F.shape[0]
    D = diameter(nbrs)
    assert sorted(res.assignment.tolist()) == list(range(N))
    assert res.assignment.tolist() == greedy(F)
    assert res.diameter_bound == D
    assert (res.stopped >= 2 * D).all()
    assert res.converged <= res.rounds <= res.converged + 2 * D
    assert res.rounds >= D


def diameter_by_networkx(nbrs):
    g = nx.Graph()
    g.add_nodes_from(range(len(nbrs)))
    g.add_edges_from((i, k) for i, ks in enumerate(nbrs) for k in ks)
    return nx.diameter(g)


@given(connected_bids())
def test_diameter_matches_networkx(case):
    _, nbrs = case
    assert diameter(nbrs) == diameter_by_networkx(nbrs)


@given(connected_bids(), st.integers(0, 5))
def test_any_true_diameter_bound_gives_the_same_assignment(case, extra):
    """A looser shared bound (up to N - 1 and beyond) only adds rounds after convergence."""
    F, nbrs = case
    D = diameter(nbrs)
    tight, loose = run_cbaa(F, nbrs), run_cbaa(F, nbrs, diameter_bound=D + extra)
    assert loose.assignment.tolist() == tight.assignment.tolist()
    assert loose.converged == tight.converged
    assert (loose.stopped == tight.stopped + 2 * extra).all()


def test_diameter_bound_below_the_diameter_is_refused():
    F = np.zeros((4, 4))
    with pytest.raises(SolverError, match="below the communication graph's diameter 3"):
        run_cbaa(F, path_graph(4), diameter_bound=2)
    with pytest.raises(SolverError, match="must be an integer"):
        run_cbaa(F, path_graph(4), diameter_bound=3.5)


def test_disconnected_is_a_clear_error():
    F = np.zeros((4, 4))
    nbrs = [frozenset({1}), frozenset({0}), frozenset({3}), frozenset({2})]
    with pytest.raises(DisconnectedError, match="disconnected .2 components") as info:
        run_cbaa(F, nbrs)
    assert isinstance(info.value, JaxmrtaError)


def test_random_assignment_is_identity():
    assert random_assignment(5).tolist() == [0, 1, 2, 3, 4]


def test_conditional_bids_keep_cbaa_a_permutation():
    """CBAA with bids recomputed from each bidder's winner list ends on distinct goals, with
    the same first-round bids as (5.6)."""
    from jaxmrta.decentral.bids import conditional_bids, local_conflict_rows

    rng = np.random.default_rng(4)
    N = 7
    nbrs = path_graph(N)
    D = rng.integers(1, 9, (N, N))
    paths = rng.integers(0, 5, (N, N, 6))
    rows = [local_conflict_rows(paths[i], paths[sorted(nbrs[i])], "vanish") for i in range(N)]
    rebid = conditional_bids(D, rows, [sorted(k) for k in nbrs])
    F = mcta_bids(D, lambda i: rows[i])
    assert np.allclose(rebid(np.arange(N), np.full((N, N), N)), F)
    res = run_cbaa(F, nbrs, rebid=rebid)
    assert sorted(res.assignment.tolist()) == list(range(N))


@pytest.mark.parametrize("method", ["dec-mdta+gm", "dec-random+gm"])
def test_the_conditional_bid_is_refused_where_no_mcta_bid_is_made(method):
    """``bid`` is decentralized MCTA's (5.6 or its conditional form): the methods that bid
    distances or none refuse another bid in one line instead of ignoring it."""
    from jaxmrta import grid, make_instance, solve
    from jaxmrta.errors import SolverError

    inst = make_instance(grid(3, 3), [0, 2], [8, 6])
    with pytest.raises(SolverError, match="only dec-mcta\\+gm takes it") as err:
        solve(inst, method, rcom=3.0, bid="conditional")
    assert "\n" not in str(err.value)
    assert solve(inst, "dec-mcta+gm", rcom=3.0, bid="conditional").collision_free


def random_connected(rng, N, p):
    """Neighbourhoods of a connected random graph: a random spanning tree plus each other
    pair with probability ``p``."""
    nbrs = [set() for _ in range(N)]
    order = rng.permutation(N)
    for a, b in enumerate(order[1:], start=1):
        u, v = int(order[rng.integers(a)]), int(b)
        nbrs[u].add(v), nbrs[v].add(u)
    for u in range(N):
        for v in range(u + 1, N):
            if rng.random() < p:
                nbrs[u].add(v), nbrs[v].add(u)
    return [frozenset(s) for s in nbrs]


def _same(a, b):
    return (a.rounds == b.rounds and a.converged == b.converged and a.diameter_bound
            == b.diameter_bound and (a.stopped == b.stopped).all()
            and (a.assignment == b.assignment).all())


@pytest.mark.parametrize("seed", range(12))
def test_the_flooded_consensus_gives_the_same_rounds_stops_and_assignment(seed):
    """The consensus simulated bid by bid (C and NumPy) and neighbour by neighbour: the same
    rounds, converged round, stopping round of every robot, assignment and messages, for
    CBAA, the auction (two increments) and CBAA with the conditional bids, ties included
    (integer bids from a small range)."""
    from jaxmrta.decentral import run_auction
    from jaxmrta.decentral.bids import conditional_bids, local_conflict_rows

    rng = np.random.default_rng(seed)
    N = int(rng.integers(2, 25))
    nbrs = random_connected(rng, N, float(rng.choice([0.0, 0.1, 0.4])))
    F = rng.integers(0, 6 if seed % 2 else 40, (N, N)).astype(float)
    paths = rng.integers(0, 6, (N, N, 5))
    rows = [local_conflict_rows(paths[i], paths[sorted(nbrs[i])], "stay") for i in range(N)]
    rebid = conditional_bids(F, rows, [sorted(k) for k in nbrs])
    runs = {"cbaa": lambda sim, c: run_cbaa(F, nbrs, c, simulation=sim),
            "cbaa2D": lambda sim, c: run_cbaa(F, nbrs, c, diameter_bound=2 * diameter(nbrs),
                                              simulation=sim),
            "auction": lambda sim, c: run_auction(F, nbrs, c, epsilon=1.0, simulation=sim),
            "auction-small": lambda sim, c: run_auction(F, nbrs, c, simulation=sim),
            "conditional": lambda sim, c: run_cbaa(mcta_bids(F, lambda i: rows[i]), nbrs, c,
                                                   rebid=rebid, simulation=sim)}
    for name, run in runs.items():
        results = {}
        for sim in ("offers", "numpy", "flood"):
            counter = MessageCounter()
            results[sim] = run(sim, counter), counter.as_dict()
        (ref, ref_msgs) = results["offers"]
        assert sorted(ref.assignment.tolist()) == list(range(N)), name
        for sim in ("numpy", "flood"):
            assert _same(ref, results[sim][0]), (name, sim)
            assert results[sim][1] == ref_msgs, (name, sim)


def test_an_unknown_consensus_simulation_is_refused():
    with pytest.raises(SolverError, match="unknown consensus simulation"):
        run_cbaa(np.zeros((2, 2)), path_graph(2), simulation="fast")
