"""The decentralized methods end to end: realized plans pass ``check_plan``; hand-worked runs."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

import jaxmrta
from jaxmrta import grid
from jaxmrta.check import check_plan
from jaxmrta.decentral import (
    DecentralOptions,
    DisconnectedError,
    RcomError,
    components,
    modify_pair,
    neighbourhoods,
)
from jaxmrta.errors import SolverError
from jaxmrta.inputs.instance import make_instance
from jaxmrta.inputs.roadmap import from_edges
from jaxmrta.methods.decentralized import solve_decentralized
from jaxmrta.methods.registry import solve
from jaxmrta.paths.avoidance import PathContext
from jaxmrta.testing import reference_evaluation

INITIALS = ("mdta", "mcta", "random")


def line(n):
    return grid(1, n)  # vertex v at (v, 0)


def deployment(rng, rows, cols, N):
    r = grid(rows, cols)
    v = rng.permutation(rows * cols)
    # Starts distinct, goals distinct; goals may sit on starts (half the time).
    goals = v[N : 2 * N] if rng.random() < 0.5 else rng.permutation(rows * cols)[:N]
    return make_instance(r, v[:N].tolist(), goals.tolist())


def run(instance, options, initial):
    """``solve_decentralized`` on the oracle's evaluation (no kernel compilation per shape)."""
    ev = reference_evaluation(instance, options.get("semantics", "vanish"))
    return solve_decentralized(instance, ev, options, initial)


def mdta_optimum(D):
    rows, cols = linear_sum_assignment(D)
    return int(D[rows, cols].sum())


def assert_valid(instance, plan, evaluation, semantics):
    ok, problem = check_plan(instance, plan)
    if plan.status == "ok":
        assert ok, problem
        assert plan.collision_free
    else:
        assert plan.reason
        # A failed run's plan is still well formed: only collisions may be wrong with it.
        if not ok:
            assert "collide" in problem, problem
    D = np.asarray(evaluation.D)
    opt = mdta_optimum(D)
    assert plan.lower_bound == opt
    assert plan.stats["initial_total_distance"] >= opt
    assert plan.total_distance >= opt
    assert plan.stats["initial_collisions"] >= 0
    assert plan.stats["execution_time"] >= 0 and plan.stats["wall_time"] > 0
    assert plan.stats["messages"] == sum(
        plan.stats[f"messages_{k}"] for k in jaxmrta.decentral.MESSAGE_KINDS
        if k not in jaxmrta.decentral.CARRIED)
    assert plan.semantics == semantics


RADII = (2.0, 2.5, 3.0, 5.0, 12.0)  # 12 is beyond every roadmap's diameter here


def test_many_seeded_deployments_pass_check():
    """Every method, five radii from 2 to beyond the diameter, both semantics."""
    rng = np.random.default_rng(2026)
    outcomes = {"ok": 0, "no_collision_free_plan": 0, "disconnected": 0}
    for trial in range(24):
        rows, cols = [(3, 3), (4, 4), (4, 5), (5, 5)][trial % 4]
        N = int(rng.integers(2, min(10, rows * cols // 2) + 1))
        instance = deployment(rng, rows, cols, N)
        for semantics in ("vanish", "stay"):
            ev = reference_evaluation(instance, semantics)
            for rcom in RADII:
                nbrs = neighbourhoods(instance.roadmap.coords, instance.starts, [True] * N, rcom)
                connected = len(components(nbrs)) == 1
                for initial in INITIALS:
                    opts = {"rcom": rcom, "semantics": semantics}
                    if initial != "random" and not connected:
                        with pytest.raises(DisconnectedError):
                            solve_decentralized(instance, ev, opts, initial)
                        outcomes["disconnected"] += 1
                        continue
                    plan = solve_decentralized(instance, ev, opts, initial)
                    assert plan.method == f"dec-{initial}+gm"
                    assert_valid(instance, plan, ev, semantics)
                    outcomes[plan.status] += 1
                    if semantics == "vanish":
                        assert plan.status == "ok", plan.reason
    assert outcomes["ok"] > 10 * outcomes["no_collision_free_plan"]
    assert outcomes["disconnected"] > 0


def test_a_step_whose_path_cache_fills_evicts_its_oldest_state(monkeypatch):
    """Graph modification's state cache (``paths.avoidance.STATE_CACHE_SIZE``) is an LRU in the
    decentralized execution too: when a step fills it, its oldest entry goes (the per-step
    memo used to be a plain dict, whose ``popitem(last=False)`` raised TypeError)."""
    from jaxmrta.paths import avoidance

    monkeypatch.setattr(avoidance, "STATE_CACHE_SIZE", 2)
    rng = np.random.default_rng(7)
    planned = 0
    for _ in range(6):
        instance = deployment(rng, 4, 4, 6)
        ev = reference_evaluation(instance, "stay")
        plan = solve_decentralized(instance, ev, {"rcom": 20.0, "semantics": "stay",
                                                  "allow_wait": True}, "mdta")
        assert_valid(instance, plan, ev, "stay")
        planned += plan.stats["gm_iterations"] > 0
    assert planned > 0  # graph modification ran, so states were cached past the size


@st.composite
def cases(draw):
    rows, cols = draw(st.sampled_from([(2, 3), (3, 3), (3, 4), (4, 4)]))
    N = draw(st.integers(1, min(8, rows * cols // 2)))
    seed = draw(st.integers(0, 2**31 - 1))
    semantics = draw(st.sampled_from(["vanish", "stay"]))
    rcom = draw(st.sampled_from(RADII))
    return deployment(np.random.default_rng(seed), rows, cols, N), semantics, rcom


@given(cases())
def test_property_realized_plans_pass_check(case):
    instance, semantics, rcom = case
    ev = reference_evaluation(instance, semantics)
    for initial in INITIALS:
        try:
            plan = solve_decentralized(instance, ev, {"rcom": rcom, "semantics": semantics},
                                       initial)
        except DisconnectedError:
            assert initial != "random"
            continue
        assert_valid(instance, plan, ev, semantics)


def test_solve_registry_and_default_evaluation():
    instance = make_instance(line(7), [0, 3], [6, 4])
    plan = solve(instance, "dec-mdta+gm", rcom=3)
    assert plan.method == "dec-mdta+gm" and plan.status == "ok"
    plan2 = solve_decentralized(instance, None, DecentralOptions(rcom=3), "mdta")  # host
    assert plan2.paths == plan.paths


def test_hand_worked_random_vanish():
    """Line 0..6, robot 0 at 0 -> goal 0 at v6, robot 1 at 3 -> goal 1 at v4, R = 3.

    t = 0: the robots are 3 apart, neighbours.  Robot 0 (first in index order) asks robot 1
    for its state (request, reply), runs Algorithm 7: under "vanish" xi_0 = 0..6 and
    xi_1 = 3, 4 compare up to t = 1 only, no collision; exchanging gives 4 + 3 = 7, not
    shorter than 6 + 1: option 1.  Robot 0 sends robot 1 its (unchanged) goal and graph; robot
    1 drops robot 0 from its update list.  3 messages.  Robot 1 arrives at t = 1 and vanishes.
    """
    instance = make_instance(line(7), [0, 3], [6, 4])
    plan = run(instance, {"rcom": 3}, "random")
    assert plan.status == "ok"
    assert plan.assignment == (0, 1)
    assert plan.paths == ((0, 1, 2, 3, 4, 5, 6), (3, 4))
    s = plan.stats
    assert (s["messages_state_request"], s["messages_state_reply"], s["messages_graph_send"]) \
        == (1, 1, 1)
    assert s["messages"] == 3 and s["cbaa_rounds"] == 0
    assert (s["alg7_calls"], s["goal_exchanges"], s["edge_removals"]) == (1, 0, 0)
    assert s["initial_total_distance"] == 7 and s["initial_collisions"] == 0
    assert s["steps"] == 6


def test_hand_worked_random_stay():
    """The same under "stay": robot 1 would park on v4, on robot 0's way at t = 4.

    Algorithm 7 at t = 0: collision at v4, t = 4.  Option 3 removes (3, 4) from gamma_0 and
    option 4 removes (3, 4) from gamma_1 (robot 1's edge into its goal): both leave a robot
    without a path.  Exchanged, xi_0' = 0..4 and xi_1' = 3..6 are not both at v4 at t = 4:
    option 2, J = 4 + 3, and the pair is collision-free.  One exchange, 3 messages.
    """
    instance = make_instance(line(7), [0, 3], [6, 4])
    plan = run(instance, {"rcom": 3, "semantics": "stay"}, "random")
    assert plan.status == "ok"
    assert plan.assignment == (1, 0)
    assert plan.paths == ((0, 1, 2, 3, 4), (3, 4, 5, 6))
    assert plan.total_distance == 7
    s = plan.stats
    assert s["messages"] == 3
    assert (s["alg7_calls"], s["goal_exchanges"], s["edge_removals"]) == (1, 1, 0)
    assert s["initial_collisions"] == 1
    ok, problem = check_plan(instance, plan)
    assert ok, problem


def test_hand_worked_mdta_messages():
    """CBAA first: D = [[6, 4], [3, 1]].  Round 1: both bid goal 1 (4 and 1); robot 0 loses.
    Round 2: robot 0 bids goal 0 (the last change: robot 1 hears it in the same round).  The
    network's diameter is 1, so each robot stops after 2 unchanged rounds: after round 4.
    4 rounds x 2 directed links = 8 CBAA messages, each carrying y and z (Algorithm 11, line 1:
    one send), then the 3 of the execution (as in the random case): 11.  (Counting y and z as
    a message each gives 16 + 3 = 19: the sum of the parts.)"""
    instance = make_instance(line(7), [0, 3], [6, 4])
    plan = run(instance, {"rcom": 3}, "mdta")
    s = plan.stats
    assert (s["cbaa_rounds"], s["cbaa_converged"], s["cbaa_diameter_bound"]) == (4, 2, 1)
    assert (s["messages_cbaa_bid"], s["messages_cbaa_winner"]) == (8, 8)
    assert s["messages"] == 11
    assert sum(s[f"messages_{k}"] for k in jaxmrta.decentral.MESSAGE_KINDS) == 19
    assert plan.assignment == (0, 1)
    mcta = run(instance, {"rcom": 3}, "mcta")
    assert mcta.stats["messages_position"] == 2


def test_star_no_plan_without_waiting():
    """Issue 3's star: centre 0, leaves 1, 2, 3; robots on 1, 2; goals 0 and 3.  Both go
    through the centre at t = 1 in every assignment; no option resolves it."""
    star = from_edges(4, [(0, 1), (0, 2), (0, 3)], coords=[[0, 0], [1, 0], [-1, 0], [0, 1]])
    instance = make_instance(star, [1, 2], [0, 3])
    for semantics in ("vanish", "stay"):
        for initial in INITIALS:
            plan = run(instance, {"rcom": 2, "semantics": semantics}, initial)
            assert plan.status == "no_collision_free_plan"
            assert "step 0" in plan.reason and "no option" in plan.reason
            assert not plan.collision_free
            ok, problem = check_plan(instance, plan)
            assert not ok and "collide" in problem


def test_rcom_guarantee_and_unsafe_flag():
    instance = make_instance(line(7), [0, 3], [6, 4])
    with pytest.raises(RcomError, match="unsafe_rcom"):
        run(instance, {"rcom": 1.5}, "random")
    with pytest.raises(RcomError):
        solve(instance, "dec-random+gm", rcom=1, evaluation=reference_evaluation(instance))
    plan = run(instance, {"rcom": 1, "unsafe_rcom": True}, "random")
    assert plan.stats["rcom_required"] == pytest.approx(2.0)
    ok, problem = check_plan(instance, plan)
    assert ok == (plan.status == "ok"), problem


def test_unsafe_rcom_reports_realized_collisions():
    """R = 1 on a line: robots 2 apart heading to the same middle vertex never hear each
    other in time; the collision happens and the plan says so."""
    instance = make_instance(line(5), [0, 2], [3, 1])
    plan = run(instance, {"rcom": 1, "unsafe_rcom": True}, "random")
    ok, problem = check_plan(instance, plan)
    assert not plan.collision_free and plan.status == "no_collision_free_plan"
    assert "collide" in plan.reason
    assert not ok
    safe = run(instance, {"rcom": 2}, "random")
    assert safe.status == "ok" and check_plan(instance, safe)[0]


def test_disconnected_cbaa_but_random_runs():
    instance = make_instance(line(9), [0, 8], [4, 5])
    for initial in ("mdta", "mcta"):
        with pytest.raises(DisconnectedError, match="2 components"):
            run(instance, {"rcom": 2}, initial)
    plan = run(instance, {"rcom": 2}, "random")
    assert plan.status == "ok" and plan.stats["messages"] == 0


def test_bad_options():
    instance = make_instance(line(4), [0], [3])
    with pytest.raises(SolverError, match="rcom"):
        run(instance, {}, "mdta")
    with pytest.raises(SolverError, match="initial"):
        run(instance, {"rcom": 2}, "greedy")


def test_modify_pair_exchange_and_parked_robot():
    """A 2x3 grid (0 1 2 / 3 4 5).

    Robots at 0 and 2 heading for each other's vertex: exchanging the goals costs 0 (option 2).
    Under "stay", robot 1 parked on v1 and robot 0 at 0 -> v2: they collide at v1 at t = 1;
    robot 1 may not change, so only option 3 is offered: remove (0, 1) from gamma_0.  The new
    canonical path 0 3 4 1 2 still meets the parked robot at v1 (t = 3): Algorithm 7 loops and
    removes (1, 4); robot 0 goes 0 3 4 5 2.
    """
    r = grid(2, 3)
    ctx = PathContext(r.neighbours, [0, 2], [2, 0], None, "vanish")
    out = modify_pair(ctx, ctx.state(0, 0), ctx.state(1, 1))
    assert out.ok and out.numbers == (2,)
    assert (out.i.goal, out.k.goal) == (1, 0)

    ctx = PathContext(r.neighbours, [0, 1], [2, 1], None, "stay")
    si, sk = ctx.state(0, 0), ctx.state(1, 1)
    out = modify_pair(ctx, si, sk, movable=(True, False))
    assert out.ok and out.numbers == (3, 3)
    assert out.i.path == (0, 3, 4, 5, 2) and out.i.removed == {(0, 1), (1, 4)}
    assert out.k == sk
    assert ctx.first_collision(out.i, out.k) is None
    assert out.held_i == {(0, 0), (0, 1), (0, 2)}


def test_max_steps_stops_and_says_so():
    instance = make_instance(line(7), [0], [6])
    plan = run(instance, {"rcom": 2, "max_steps": 2}, "random")
    assert plan.status == "no_collision_free_plan" and "within 2 steps" in plan.reason
    assert plan.paths == ((0, 1, 2, 3, 4, 5, 6),)  # realized 0 1 2, completed by its plan
    assert plan.stats["steps"] == 2


def test_robot_starting_on_its_goal_arrives_at_once():
    instance = make_instance(line(5), [2, 0], [2, 4])
    for semantics in ("vanish", "stay"):
        plan = run(instance, {"rcom": 2, "semantics": semantics}, "random")
        assert plan.paths[0] == (2,)
        if semantics == "vanish":
            assert plan.status == "ok" and plan.paths[1] == (0, 1, 2, 3, 4)
        else:  # robot 0 is parked on the only way: Assumption 1 fails at once
            assert plan.status == "no_collision_free_plan" and "step 0" in plan.reason


def test_exchange_monitor_blocks_returning_to_a_held_state():
    """On the 2x3 grid robots at 0 and 2 want each other's vertex; the exchange (option 2,
    J = 0) is best.  If robot 0 already held goal 1 on this graph earlier in the step, the
    monitor refuses it; the exchanged trajectories do not collide at p_col, so options 5 and
    6 are not candidates, and an edge removal (3 or 4) resolves the head-on collision."""
    r = grid(2, 3)
    ctx = PathContext(r.neighbours, [0, 2], [2, 0], None, "vanish")
    si, sk = ctx.state(0, 0), ctx.state(1, 1)
    out = modify_pair(ctx, si, sk, held=(frozenset({(1, 0)}), frozenset()))
    assert out.ok
    assert 2 not in out.numbers and 5 not in out.numbers
    assert (out.i.goal, out.k.goal) == (0, 1)
    assert out.numbers[0] in (3, 4)
    assert ctx.first_collision(out.i, out.k) is None
