"""The balancing options of the decentralized methods (beyond the thesis): the auction's
convex bids (``balance``, :func:`jaxmrta.decentral.bids.balanced_bids`) and the neighbours'
balancing exchanges before the first move (``balance_exchanges``,
:func:`jaxmrta.decentral.pairwise.balancing_exchange`): worked by hand, valid plans with every
message counted, skipped under loss, off by default and on in ``dec-auction+relay``."""

import numpy as np
import pytest
from cases import assert_counted_stay_plan, grid_instances

from jaxmrta import solve
from jaxmrta.check import check_plan
from jaxmrta.decentral import DecentralOptions, MessageCounter, simulate
from jaxmrta.decentral.bids import balanced_bids, mdta_bids
from jaxmrta.decentral.cbaa import run_auction
from jaxmrta.decentral.pairwise import StepContext, balancing_exchange
from jaxmrta.errors import JaxmrtaError, SolverError
from jaxmrta.inputs.instance import make_instance
from jaxmrta.inputs.roadmap import from_edges
from jaxmrta.methods.planning import FIELD_PRESET
from jaxmrta.paths.fields import neighbour_lists

BALANCED = {"semantics": "stay", "allow_wait": True, "assignment": "auction",
            "resolution": "relay", "balance": 0.05, "balance_exchanges": True}


def line(n: int):
    coords = np.array([[x, 0] for x in range(n)], dtype=float)
    return from_edges(n, [(v, v + 1) for v in range(n - 1)], coords=coords)


def test_balanced_bids_hand_worked():
    D = np.array([[0, 1, 4], [4, 9, 0], [1, 1, 1]])
    assert balanced_bids(D, 0.0).tolist() == mdta_bids(D).tolist()
    F = balanced_bids(D, 0.05)
    assert F[0].tolist() == pytest.approx([0.0, 1.05, 4.4])
    assert F[1].tolist() == pytest.approx([4.4, 10.35, 0.0])


def test_balanced_bids_break_the_ties_of_equal_total_distance():
    """Two robots, both assignments 5 long: the convex term prefers 2 + 3 to 4 + 1, and the
    auction (fine enough) finds it, whichever way round the tie lies."""
    nbrs = [frozenset({1}), frozenset({0})]
    for D, balanced in (([[2, 4], [1, 3]], [0, 1]), ([[4, 2], [3, 1]], [1, 0])):
        D = np.array(D)
        plain = run_auction(mdta_bids(D), nbrs, epsilon=0.1).assignment
        assert D[[0, 1], plain].sum() == 5
        out = run_auction(balanced_bids(D, 0.05), nbrs, epsilon=0.1).assignment
        assert out.tolist() == balanced


def test_balancing_exchange_hand_worked():
    """On the line 0 - 4: robot 0 at v0 for v4 (4) and robot 1 at v1 for v2 (1), summed 5,
    squares 17; exchanged 2 + 3, squares 13: they exchange.  The exchanged pair is not
    exchanged back, and an exchange that lengthens the sum is refused."""
    r = line(5)
    inst = make_instance(r, [0, 1], [4, 2])
    ctx = StepContext(neighbour_lists(r), inst.starts, inst.goals, "stay")
    a, b = ctx.state(0, 0), ctx.state(1, 1)
    out = balancing_exchange(ctx, a, b)
    assert out is not None
    na, nb = out
    assert (na.goal, nb.goal) == (1, 0) and na.path == (0, 1, 2) and nb.path == (1, 2, 3, 4)
    assert balancing_exchange(ctx, na, nb) is None
    inst2 = make_instance(r, [0, 4], [1, 3])  # 1 + 1 against 3 + 3
    ctx2 = StepContext(neighbour_lists(r), inst2.starts, inst2.goals, "stay")
    assert balancing_exchange(ctx2, ctx2.state(0, 0), ctx2.state(1, 1)) is None


def test_balancing_exchanges_before_the_first_move():
    """The line instance above through simulate: the neighbours exchange before moving (one
    balancing exchange, its request, reply and graph_send counted) and the plan is the
    balanced one, 2 + 3; without the option no balancing exchange is made."""
    inst = make_instance(line(5), [0, 1], [4, 2])
    counter = MessageCounter()
    ex = simulate(inst, np.array([0, 1]), DecentralOptions(rcom=1.0, **BALANCED), counter=counter)
    assert ex.status == "ok" and ex.counters["balancing_exchanges"] == 1
    assert ex.assignment.tolist() == [1, 0]
    assert [list(p) for p in ex.paths] == [[0, 1, 2], [1, 2, 3, 4]]
    assert counter.counts["graph_send"] >= 1 and counter.counts["state_request"] >= 1
    plain = dict(BALANCED, balance_exchanges=False)
    ex = simulate(inst, np.array([0, 1]), DecentralOptions(rcom=1.0, **plain))
    assert ex.status == "ok" and ex.counters["balancing_exchanges"] == 0


def test_balancing_exchanges_are_skipped_under_loss():
    inst = make_instance(line(5), [0, 1], [4, 2])
    opts = DecentralOptions(rcom=1.0, loss=0.2, loss_seed=1, **BALANCED)
    ex = simulate(inst, np.array([0, 1]), opts)
    assert ex.counters["balancing_exchanges"] == 0


def test_balanced_plans_are_valid_and_every_message_counted():
    """Seeded crowded grids and obstacle grids through ``dec-auction+relay`` (the balancing
    options on): every plan passes the independent check, the total is the sum of the kinds,
    requests equal replies, and balancing exchanges happen."""
    runs, exchanges = 0, 0
    for instance in grid_instances(7, 12, density=0.2, max_robots=18, share=1):
        try:
            plan = solve(instance, "dec-auction+relay", semantics="stay", rcom=2.0)
        except JaxmrtaError as e:
            assert "disconnected" in str(e)
            continue
        s = assert_counted_stay_plan(instance, plan)
        runs += 1
        exchanges += s["balancing_exchanges"]
    assert runs >= 4 and exchanges > 0


def test_off_by_default_and_on_in_dec_auction_relay():
    o = DecentralOptions(rcom=2.0)
    assert (o.balance, o.balance_exchanges) == (0.0, False)
    assert (FIELD_PRESET["balance"], FIELD_PRESET["balance_exchanges"],
            FIELD_PRESET["auction_epsilon"]) == (0.05, True, 0.25)


@pytest.mark.parametrize("kw", [{"balance": -0.1, "assignment": "auction"},
                                {"balance": float("nan"), "assignment": "auction"},
                                {"balance": True, "assignment": "auction"},
                                {"balance": 0.05}])
def test_bad_balance_is_refused_with_one_line(kw):
    with pytest.raises(SolverError) as err:
        DecentralOptions(rcom=2.0, **kw)
    assert "balance" in str(err.value) and "\n" not in str(err.value)


def test_balance_is_refused_where_the_bids_are_not_the_distances():
    """dec-mcta+gm bids expected collisions (5.6): its auction has no distance bids to
    balance, so balance there is a one-line SolverError, not an option without effect."""
    inst = make_instance(from_edges(6, [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]), [0, 1], [4, 5])
    opts = dict(semantics="stay", allow_wait=True, rcom=6.0, assignment="auction")
    with pytest.raises(SolverError) as err:
        solve(inst, "dec-mcta+gm", balance=0.05, **opts)
    assert "only dec-mdta+gm and dec-auction+relay take it" in str(err.value)
    assert "\n" not in str(err.value)
    assert check_plan(inst, solve(inst, "dec-mdta+gm", balance=0.05, **opts))[0]
