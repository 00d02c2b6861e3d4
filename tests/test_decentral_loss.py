"""Lost messages (:mod:`jaxmrta.decentral.loss`, :mod:`jaxmrta.decentral.meeting`): the seeded
channel, CBAA's rounds with lost bids, and the execution under loss, whose realized moves
never collide (small instances, many seeds), whose goals stay a permutation, and which gives
up, saying why, where the messages do not come through."""

import numpy as np
import pytest

from jaxmrta import grid
from jaxmrta.decentral import DecentralOptions, mdta_bids, run_auction, run_cbaa, simulate
from jaxmrta.decentral.loss import MAX_ATTEMPTS, Channel
from jaxmrta.errors import SolverError
from jaxmrta.inputs.instance import make_instance
from jaxmrta.methods.registry import solve
from jaxmrta.paths.collisions import collisions
from jaxmrta.status import Status


def line_network(n):
    return [frozenset({i - 1, i + 1} - {-1, n}) for i in range(n)]


def random_instance(seed, rows=6, cols=6, n=8):
    g = grid(rows, cols)
    v = np.random.default_rng(seed).choice(g.n_vertices, 2 * n, replace=False)
    return make_instance(g, v[:n], v[n:])


def test_channel_without_loss_draws_nothing():
    ch = Channel(0.0, seed=3)
    assert ch.arrive(50).all() and ch.send() and ch.relayed(4) == (True, 4)
    assert ch.stats() == {"lost_sends": 0, "timeouts": 0} and not ch.lossy


def test_channel_is_seeded_and_loses_about_p():
    a, b = Channel(0.2, seed=7), Channel(0.2, seed=7)
    draws = a.arrive(20000)
    assert np.array_equal(draws, b.arrive(20000))
    assert a.lost == 20000 - draws.sum()
    # binomial(20000, 0.2): mean 4000, sd about 57; 5 sd either side
    assert 3700 < a.lost < 4300
    assert not np.array_equal(draws, Channel(0.2, seed=8).arrive(20000))


def test_a_relayed_send_is_lost_only_on_its_first_hop():
    """The sender's own send may be lost; the forwarders retransmit until a forward arrives,
    each retransmission counted."""
    ch = Channel(0.5, seed=1)
    lost_first = arrived_all = 0
    for _ in range(300):
        before = ch.lost
        arrived, sends = ch.relayed(5)
        if not arrived:
            lost_first += 1
            assert sends == 1 and ch.lost == before + 1
        else:
            arrived_all += 1
            assert sends == 5 + (ch.lost - before)  # one send per hop, plus the lost ones
    assert lost_first > 100 and arrived_all > 100


@pytest.mark.parametrize("bad", [{"loss": 1.0}, {"loss": -0.1}, {"loss": "0.1"},
                                 {"loss_timeout": 0}, {"loss_seed": -1},
                                 {"bid": "conditional", "assignment": "auction"},
                                 {"bid": "greedy"}])
def test_bad_loss_options_are_refused(bad):
    with pytest.raises(SolverError):
        DecentralOptions(rcom=2.0, **bad)


@pytest.mark.parametrize("protocol", [run_cbaa, run_auction])
def test_lost_bids_delay_but_do_not_spoil_an_agreed_assignment(protocol):
    """On a line of 8 robots (diameter 7) with 30% of the bids lost, a run in which the
    robots stop on distinct goals stops on CBAA's lossless assignment (its greedy outcome
    does not depend on when a list arrives), or for the auction within ``N epsilon`` of the
    least total; the rest say which robots hold which goal.  The auction's robots stop early
    more often (25 of 40 agree); with twice the diameter bound, a longer wait before
    stopping, all 40 agree."""
    from scipy.optimize import linear_sum_assignment

    rng = np.random.default_rng(0)
    nbrs = line_network(8)
    agreed = patient = 0
    for seed in range(40):
        F = mdta_bids(rng.integers(0, 20, (8, 8)))
        ch = Channel(0.3, seed)
        res = protocol(F, nbrs, channel=ch)
        assert ch.lost > 0
        patient += protocol(F, nbrs, channel=Channel(0.3, seed),
                            diameter_bound=14).agreement().ok
        agreement = res.agreement()
        if not agreement.ok:
            assert agreement.status == Status.NO_COLLISION_FREE_PLAN
            assert "stopped" in agreement.reason
            continue
        agreed += 1
        if protocol is run_cbaa:
            assert np.array_equal(res.assignment, protocol(F, nbrs).assignment)
        else:
            r, c = linear_sum_assignment(F)
            eps = 1.0 / 9  # the default epsilon, 1 / (N + 1)
            assert F[np.arange(8), res.assignment].sum() <= F[r, c].sum() + 8 * eps + 1e-9
    assert agreed >= 20 and patient == 40


def test_lossless_channel_gives_the_same_rounds_and_messages():
    from jaxmrta.decentral import MessageCounter

    F = mdta_bids(np.random.default_rng(2).integers(0, 9, (6, 6)))
    a, b = MessageCounter(), MessageCounter()
    ra = run_cbaa(F, line_network(6), a)
    rb = run_cbaa(F, line_network(6), b, channel=Channel(0.0))
    assert np.array_equal(ra.assignment, rb.assignment) and ra.rounds == rb.rounds
    assert a.as_dict() == b.as_dict()


def executed_prefix(paths, steps):
    """The realized trajectories up to the step at which the run ended."""
    return [list(p[: steps + 1]) for p in paths]


CASES = [("vanish", {}), ("stay", {"allow_wait": True}),
         ("stay", {"allow_wait": True, "resolution": "local"}),
         ("stay", {"allow_wait": True, "resolution": "relay"}),
         ("vanish", {"allow_wait": True, "resolution": "swap"})]


@pytest.mark.parametrize(("semantics", "kw"), CASES)
def test_moves_under_loss_never_collide(semantics, kw):
    """60 seeded runs per case at loss 0.1 and 0.3 (R_com = 2, Assumption 2's radius): the
    moves the robots made collide nowhere, whatever the run's end; the final goals are a
    permutation; a run that ends ok passes the full check; losses and time-outs happened,
    and most runs still end ok."""
    ok = runs = timeouts = 0
    for seed in range(30):
        inst = random_instance(seed)
        phi = np.random.default_rng(seed + 100).permutation(8)
        for p in (0.1, 0.3):
            opts = DecentralOptions(rcom=2.0, semantics=semantics, loss=p, loss_seed=seed, **kw)
            ex = simulate(inst, phi, opts)
            runs += 1
            assert sorted(ex.assignment.tolist()) == list(range(8))
            prefix = executed_prefix(ex.paths, ex.steps) if ex.status != "ok" else ex.paths
            assert collisions(prefix, semantics) == [], (seed, p, ex.reason)
            timeouts += ex.counters["timeouts"]
            if ex.status == "ok":
                ok += 1
                assert collisions(ex.paths, semantics) == []
                assert [p_[-1] for p_ in ex.paths] == inst.goals[ex.assignment].tolist()
            else:
                assert ex.reason
    assert timeouts > 0
    assert ok >= runs // 2


def test_nothing_arrives_so_nobody_moves_into_a_neighbour():
    """Two robots on a line head for each other's starts; at loss 0.99 no meeting completes:
    the run gives up (the messages are named) before either moves into the other."""
    inst = make_instance(grid(1, 6), [0, 5], [5, 0])
    opts = DecentralOptions(rcom=2.0, semantics="vanish", loss=0.99, loss_seed=0)
    ex = simulate(inst, [0, 1], opts)
    assert ex.status == "no_collision_free_plan"
    assert "messages lost" in ex.reason and f"{MAX_ATTEMPTS} attempts" in ex.reason
    assert collisions(executed_prefix(ex.paths, ex.steps), "vanish") == []
    assert ex.counters["timeouts"] >= MAX_ATTEMPTS


def test_loss_stats_reach_the_plan_and_the_fallback_does_not_run():
    inst = random_instance(4, n=10)
    plan = solve(inst, "dec-mdta+gm", semantics="stay", rcom=3.0, allow_wait=True,
                 loss=0.2, loss_seed=1)
    s = plan.stats
    assert s["lost_sends"] > 0 and s["timeouts"] > 0 and s["subrounds"] > 0
    assert s["messages"] >= s["lost_sends"]  # a lost message is still a send
    assert s["fallback_step"] == -1
    again = solve(inst, "dec-mdta+gm", semantics="stay", rcom=3.0, allow_wait=True,
                  loss=0.2, loss_seed=1)
    assert again.paths == plan.paths and again.stats["lost_sends"] == s["lost_sends"]


def test_loss_zero_is_the_lossless_method():
    inst = random_instance(5, n=10)
    a = solve(inst, "dec-mdta+gm", semantics="stay", rcom=3.0, allow_wait=True)
    b = solve(inst, "dec-mdta+gm", semantics="stay", rcom=3.0, allow_wait=True, loss=0.0,
              loss_seed=9)
    assert a.paths == b.paths and a.stats["messages"] == b.stats["messages"]
    assert b.stats["lost_sends"] == b.stats["timeouts"] == b.stats["messages_graph_ack"] == 0


def test_disagreeing_robots_give_up_with_a_plan_of_distinct_goals(monkeypatch):
    """When CBAA's robots stop on a goal held twice (possible only under loss) the method
    gives up: the plan names the robots, and its assignment is still a permutation."""
    import importlib

    cbaa = importlib.import_module("jaxmrta.decentral.cbaa")
    real = cbaa.run_cbaa

    def stops_early(*args, **kwargs):
        res = real(*args, **kwargs)
        phi = res.assignment.copy()
        phi[1] = phi[0]
        return res._replace(assignment=phi)

    monkeypatch.setattr(cbaa, "run_cbaa", stops_early)
    inst = random_instance(6)
    plan = solve(inst, "dec-mdta+gm", semantics="stay", rcom=3.0, allow_wait=True, loss=0.1)
    assert plan.status == "no_collision_free_plan"
    assert "robots 0 and 1 both stopped holding goal" in plan.reason
    assert sorted(plan.assignment) == list(range(8))


@pytest.mark.parametrize("seed", range(10))
def test_the_lossy_consensus_in_c_gives_the_numpy_rounds_and_lists(seed):
    """Under loss the consensus in C (``simulation="flood"``) and in NumPy (``"offers"``),
    from the same channel seed: the same rounds, stops, assignment (agreed or not), lost
    sends and messages, for CBAA and the auction, on random connected graphs."""
    from test_decentral_cbaa import random_connected

    from jaxmrta.decentral import MessageCounter

    rng = np.random.default_rng(seed)
    N = int(rng.integers(3, 20))
    nbrs = random_connected(rng, N, float(rng.choice([0.0, 0.2])))
    F = mdta_bids(rng.integers(0, 8, (N, N)))
    p = float(rng.choice([0.1, 0.3, 0.5]))
    for protocol, kw in ((run_cbaa, {}), (run_auction, {"epsilon": 1.0}), (run_auction, {})):
        out = []
        for sim in ("offers", "flood"):
            counter, ch = MessageCounter(), Channel(p, seed)
            res = protocol(F, nbrs, counter, channel=ch, simulation=sim, **kw)
            out.append((res.rounds, res.converged, res.stopped.tolist(),
                        res.assignment.tolist(), ch.lost, counter.as_dict()))
        assert out[0] == out[1], (protocol.__name__, kw)


@pytest.mark.parametrize("loss", [0.0, 0.2])
def test_the_compiled_consensus_and_relay_give_the_plans_of_numpy(monkeypatch, loss):
    """dec-auction+relay (and the thesis's CBAA) on seeded grids, with and without loss: the
    same plan, status, rounds and messages with the C consensus as with the NumPy one
    (``consensus._flood`` absent), and, without loss, as the neighbour-by-neighbour offers."""
    from jaxmrta.decentral import DisconnectedError, cbaa, consensus

    def run():
        out = []
        for seed in range(12):
            inst = random_instance(seed, 6, 7, 10)
            for method in ("dec-auction+relay", "dec-mdta+gm"):
                try:
                    plan = solve(inst, method, semantics="stay", allow_wait=True, rcom=3.0,
                                 loss=loss, loss_seed=seed)
                except DisconnectedError:
                    out.append("disconnected")
                    continue
                out.append((str(plan.status), list(plan.assignment),
                            [list(p) for p in plan.paths], plan.stats["cbaa_rounds"],
                            plan.stats["messages"], plan.stats["lost_sends"]))
        return out

    compiled = run()
    assert compiled.count("disconnected") < len(compiled) // 2
    assert consensus.compiled()  # the C loop is built here
    monkeypatch.setattr(consensus, "_flood", None)
    assert run() == compiled
    if loss == 0.0:
        rounds = cbaa._rounds
        monkeypatch.setattr(cbaa, "_rounds", lambda *a, **k: rounds(*a[:8], "offers"))
        assert run() == compiled
