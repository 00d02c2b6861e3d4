"""The decentralized methods with waits (issue 6, ``allow_wait=True``): the star instance,
parked robots that move on, realized plans that pass the independent checker in both
semantics, the solved rates with and without waits on fixed seeded sets (grids, and grids
with obstacles, where deferring an unresolved pair to the next step matters), the complete
fallback (TSWAP where graph modification gives up: every run on a connected roadmap ends
ok; a corridor where it is needed; its messages), wait messages, and the R_com rules
(unchanged)."""

import importlib
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxmrta import grid
from jaxmrta.check import check_plan
from jaxmrta.cli import main
from jaxmrta.decentral import CARRIED, MESSAGE_KINDS, DisconnectedError, RcomError, modify_pair
from jaxmrta.inputs.instance import make_instance
from jaxmrta.inputs.roadmap import from_edges
from jaxmrta.inputs.roadmap import obstacle_grid as roadmap_obstacle_grid
from jaxmrta.methods.decentralized import solve_decentralized
from jaxmrta.methods.registry import solve
from jaxmrta.paths.avoidance import PathContext
from jaxmrta.paths.spacetime import makespan, sum_of_costs, travelled
from jaxmrta.status import Outcome, Status
from jaxmrta.testing import reference_evaluation

INITIALS = ("mdta", "mcta", "random")
SEMANTICS = ("vanish", "stay")

#: The modules whose private helpers the tests replace (the package re-exports functions of
#: the same names).
execution_module = importlib.import_module("jaxmrta.decentral.execution")
handover_module = importlib.import_module("jaxmrta.decentral.handover")
pairwise_module = importlib.import_module("jaxmrta.decentral.pairwise")

#: Issue 3's star: centre 0, leaves 1, 2, 3 (unit edges).
STAR = from_edges(4, [(0, 1), (0, 2), (0, 3)], coords=[[0, 0], [1, 0], [-1, 0], [0, 1]])


def line(n):
    return grid(1, n)  # vertex v at (v, 0)


def run(instance, options, initial):
    """``solve_decentralized`` on the oracle's evaluation (no kernel compilation per shape)."""
    ev = reference_evaluation(instance, options.get("semantics", "vanish"))
    return solve_decentralized(instance, ev, options, initial)


def waits_in(paths):
    return sum(a == b for p in paths for a, b in zip(p, p[1:], strict=False))


def assert_wait_plan(instance, plan):
    """A plan of ``allow_wait=True``: declared, measured, and honest about collisions."""
    assert plan.allow_wait
    assert plan.extras == {"sum_of_costs": sum_of_costs(plan.paths),
                           "makespan": makespan(plan.paths)}
    assert plan.total_distance == sum(travelled(p) for p in plan.paths)
    assert plan.stats["waits"] >= 0
    assert plan.stats["messages"] == sum(plan.stats[f"messages_{k}"] for k in MESSAGE_KINDS
                                         if k not in CARRIED)
    data = plan.to_json()
    assert data["allow_wait"] is True
    ok, problem = check_plan(instance, json.loads(json.dumps(data)))  # the JSON route
    if plan.status == "ok":
        assert ok, problem
        assert plan.collision_free
    else:
        assert plan.reason
        if not ok:  # a failed run's plan is well formed: only collisions may be wrong
            assert "collide" in problem, problem


# ---------------------------------------------------------------------------------------------
# The star instance


@pytest.mark.parametrize("semantics", SEMANTICS)
@pytest.mark.parametrize("initial", INITIALS)
def test_star_is_solvable_with_waits(initial, semantics):
    """Without waits every assignment sends both robots through the centre at t = 1 and no
    option of Table 4.1 helps (tests/test_decentral_simulate.py).  With waits, at t = 0 robot
    0 (index order) runs Algorithm 7 with robot 1: the assignment is (0, 1), xi_0 = 1 0 and
    xi_1 = 2 0 3 meet on the centre at t = 1; removals and exchanges are infeasible.

    * "vanish": option 7 (robot 0 waits: 1 1 0) and option 8 (robot 1 waits: 2 2 0 3) both
      resolve it with J = 2 + 2 = 1 + 3 = 4; the tie goes to option 7.
    * "stay": option 8 would leave robot 0 parked on the centre, where robot 1 arrives at
      t = 2: only option 7 is a candidate.

    Either way the robot bound for the centre waits one step and the other crosses first:
    three moves, one wait, sum of costs 4 (the optimum), makespan 2, and one Algorithm 7
    run's three messages (no wait_send: robot 0 decided its own wait)."""
    instance = make_instance(STAR, [1, 2], [0, 3])
    assert run(instance, {"rcom": 2, "semantics": semantics}, initial).status \
        == "no_collision_free_plan"
    plan = run(instance, {"rcom": 2, "semantics": semantics, "allow_wait": True}, initial)
    assert plan.status == "ok", plan.reason
    assert plan.method == f"dec-{initial}+gm"
    assert_wait_plan(instance, plan)
    assert plan.assignment == (0, 1)
    assert plan.paths == ((1, 1, 0), (2, 0, 3))
    assert plan.extras == {"sum_of_costs": 4, "makespan": 2} and plan.total_distance == 3
    s = plan.stats
    assert (s["waits"], s["alg7_calls"], s["goal_exchanges"], s["edge_removals"]) == (1, 1, 0, 0)
    assert (s["messages_state_request"], s["messages_state_reply"], s["messages_graph_send"],
            s["messages_wait_send"]) == (1, 1, 1, 0)
    for other in SEMANTICS:  # collision-free under "stay" is collision-free under "vanish"
        if semantics == "stay" or other == "vanish":
            assert check_plan(instance, plan, other)[0]


def test_star_with_goals_swapped_the_wait_that_only_postpones_is_not_offered():
    """Goals swapped (robot 0 from leaf 1 to leaf 3, robot 1 from leaf 2 to the centre),
    "stay": xi_0 = 1 0 3 and xi_1 = 2 0 meet on the centre at t = 1.  Option 7 (robot 0
    waits: 1 1 0 3) clears p_col but robot 1, parked on the centre from t = 1, meets it there
    at t = 2: the wait only postpones the conflict, so it is not offered (it would be taken
    again and again).  Option 8 (robot 1 waits: 2 2 0) lets robot 0 cross first and resolves
    the pair (J = 2 + 2 = 4): one iteration, one wait, sum of costs 4 (the optimum), and,
    since robot 0 decided robot 1's wait, one wait_send carried by the graph_send: three
    messages (four parts; it was counted as a fourth message before one send was one
    message)."""
    instance = make_instance(STAR, [1, 2], [3, 0])
    plan = run(instance, {"rcom": 2, "semantics": "stay", "allow_wait": True}, "random")
    assert plan.status == "ok"
    assert plan.assignment == (0, 1) and plan.paths == ((1, 0, 3), (2, 2, 0))
    assert plan.extras == {"sum_of_costs": 4, "makespan": 2}
    s = plan.stats
    assert (s["gm_iterations"], s["waits"], s["goal_exchanges"]) == (1, 1, 0)
    assert s["messages"] == 3 and s["messages_wait_send"] == 1
    assert_wait_plan(instance, plan)


def test_wait_decided_for_the_neighbour_is_a_message():
    """Options 7 and 8 cost the same (one step on one arrival), so option 8 wins only where
    robot i may not wait, here because its per-step budget is spent.  Star, "vanish", robot
    0 (1 -> 0) and robot 1 (2 -> 0 -> 3): robot 1 waits (2 2 0 3); it cannot derive that
    from its unchanged goal and graph, so robot 0 sends it: state request, reply, graph
    send and one wait_send."""
    from jaxmrta.decentral.comm import MessageCounter
    from jaxmrta.decentral.execution import DecentralOptions, Robot, _meet
    from jaxmrta.decentral.pairwise import StepContext

    ctx = StepContext(STAR.neighbours, [1, 2], [0, 3], "vanish")
    opts = DecentralOptions(rcom=2, allow_wait=True)
    ri = Robot(ctx.state(0, 0), [1], comm_nbrs=frozenset({1}), waits_left=0)
    rk = Robot(ctx.state(1, 1), [2], comm_nbrs=frozenset({0}), waits_left=4)
    counter, counters = MessageCounter(), dict.fromkeys(
        ("goal_exchanges", "edge_removals", "gm_iterations", "alg7_calls", "waits"), 0)
    assert _meet(ri, rk, ctx, opts, counter, counters) == Outcome()
    assert ri.state.path == (1, 0) and rk.state.path == (2, 2, 0, 3)
    assert (ri.waits_left, rk.waits_left, counters["waits"]) == (0, 3, 1)
    assert {k: v for k, v in counter.as_dict().items() if v} == {
        "state_request": 1, "state_reply": 1, "graph_send": 1, "wait_send": 1}
    assert counter.total == 3  # the wait schedule rides on the graph_send


def test_modify_pair_wait_budget():
    """Algorithm 7 on the star pair: no budget, no wait option (Table 4.1 alone fails); a
    budget for robot k only gives option 8, which works under "vanish" and not under "stay"."""
    for semantics in SEMANTICS:
        ctx = PathContext(STAR.neighbours, [1, 2], [0, 3], None, semantics)
        si, sk = ctx.state(0, 0), ctx.state(1, 1)
        assert not modify_pair(ctx, si, sk).ok
        out = modify_pair(ctx, si, sk, waits=(1, 1))
        assert out.ok and out.numbers == (7,) and (out.waits_i, out.waits_k) == (1, 0)
        assert out.i.path == (1, 1, 0) and out.k == sk
        out = modify_pair(ctx, si, sk, waits=(0, 1))
        if semantics == "vanish":
            assert out.ok and out.numbers == (8,) and out.k.path == (2, 2, 0, 3)
        else:
            assert not out.ok and "no option" in out.outcome.reason
        out = modify_pair(ctx, si, sk, movable=(False, True), waits=(1, 1))  # i may not wait
        assert out.ok == (semantics == "vanish")


# ---------------------------------------------------------------------------------------------
# Parked robots under "stay"


def test_parked_robot_moves_on_with_waits():
    """Line 0..6, R = 2.  Robot 0 starts on its goal v3 (parked at t = 0); robot 1 at v0 heads
    for v6 through it.  Without waits a parked robot may not change: at t = 1, when they meet,
    Assumption 1 fails.  With waits the parked robot may: the exchange (option 2) sends it on
    to v6 and robot 1 stops at v3; robot 0's realized trajectory records the step it stood on
    v3 as a wait."""
    instance = make_instance(line(7), [3, 0], [3, 6])
    base = {"rcom": 2, "semantics": "stay"}
    plan = run(instance, base, "random")
    assert plan.status == "no_collision_free_plan" and "step 1" in plan.reason
    plan = run(instance, dict(base, allow_wait=True), "random")
    assert plan.status == "ok", plan.reason
    assert plan.assignment == (1, 0)
    assert plan.paths == ((3, 3, 4, 5, 6), (0, 1, 2, 3))
    assert plan.stats["goal_exchanges"] == 1 and plan.extras["sum_of_costs"] == 7
    assert_wait_plan(instance, plan)


# ---------------------------------------------------------------------------------------------
# Seeded deployments


def deployment(rng, rows, cols, N):
    r = grid(rows, cols)
    v = rng.permutation(rows * cols)
    # Starts distinct, goals distinct; goals may sit on starts (half the time).
    goals = v[N : 2 * N] if rng.random() < 0.5 else rng.permutation(rows * cols)[:N]
    return make_instance(r, v[:N].tolist(), goals.tolist())


def test_many_seeded_deployments_pass_check_with_waits():
    """Every method, radii from 2 to beyond the diameter, both semantics: each plan declares
    its waits, every run ends ok (graph modification, else the complete fallback) and passes
    check_plan (JSON route); under "stay" it passes under "vanish" too."""
    rng = np.random.default_rng(6)
    outcomes = {"ok": 0, "no_collision_free_plan": 0, "disconnected": 0}
    waited = 0
    for trial in range(24):
        rows, cols = [(3, 3), (4, 4), (4, 5), (5, 5)][trial % 4]
        N = int(rng.integers(2, rows * cols // 2 + 1))
        instance = deployment(rng, rows, cols, N)
        for semantics in SEMANTICS:
            ev = reference_evaluation(instance, semantics)
            for rcom in (2.0, 3.0, 12.0):
                for initial in INITIALS:
                    opts = {"rcom": rcom, "semantics": semantics, "allow_wait": True}
                    try:
                        plan = solve_decentralized(instance, ev, opts, initial)
                    except DisconnectedError:
                        outcomes["disconnected"] += 1
                        continue
                    assert_wait_plan(instance, plan)
                    outcomes[plan.status] += 1
                    waited += plan.stats["waits"] > 0
                    assert plan.status == "ok", plan.reason
                    if semantics == "stay":
                        assert check_plan(instance, plan, "vanish")[0]
    assert outcomes["ok"] > 300 and outcomes["no_collision_free_plan"] == 0
    assert waited > 0 and outcomes["disconnected"] > 0


def obstacle_grid(rng, rows, cols, density):
    """:func:`jaxmrta.inputs.roadmap.obstacle_grid` with the generator first, as these tests draw."""
    return roadmap_obstacle_grid(rows, cols, density, rng)


def draw_instance(rng, r):
    """N from V/4 to V/2 robots, random distinct starts and distinct goals (goals may lie on
    starts), drawn from ``rng`` in this order."""
    V = r.n_vertices
    N = int(rng.integers(max(1, V // 4), max(1, V // 2) + 1))
    return make_instance(r, rng.permutation(V)[:N].tolist(), rng.permutation(V)[:N].tolist())


@st.composite
def cases(draw):
    """A grid, or a grid with random obstacles, robots up to half the vertices, either
    semantics, a radius."""
    rows, cols = draw(st.sampled_from([(2, 3), (3, 3), (3, 4), (4, 4), (5, 5)]))
    rng = np.random.default_rng(draw(st.integers(0, 2**31 - 1)))
    r = obstacle_grid(rng, rows, cols, 0.2) if draw(st.booleans()) else grid(rows, cols)
    V = r.n_vertices
    N = draw(st.integers(1, max(1, V // 2)))
    starts, goals = rng.permutation(V)[:N], rng.permutation(V)[:N]
    semantics = draw(st.sampled_from(SEMANTICS))
    rcom = draw(st.sampled_from([2.0, 3.0, 12.0]))
    return make_instance(r, starts.tolist(), goals.tolist()), semantics, rcom


@settings(max_examples=60)
@given(cases())
def test_property_plans_with_waits_pass_check(case):
    """The run ends (bounded waits, the monitor, max_steps, then the fallback's bound), its
    plan declares its waits, says ok (the roadmap is connected and R_com meets the
    guarantee: the complete fallback) and passes the independent checker; under "stay" it
    passes under "vanish" too."""
    instance, semantics, rcom = case
    ev = reference_evaluation(instance, semantics)
    for initial in INITIALS:
        try:
            plan = solve_decentralized(instance, ev, {"rcom": rcom, "semantics": semantics,
                                                      "allow_wait": True}, initial)
        except DisconnectedError:
            assert initial != "random"
            continue
        assert_wait_plan(instance, plan)
        assert plan.status == "ok", plan.reason
        if semantics == "stay":
            assert check_plan(instance, plan, "vanish")[0]


def measure(semantics: str, allow_wait: bool):
    """Solved runs out of runs on the fixed seeded set (dense: N from V/4 to V/2, R = 2),
    per initial assignment; deployments whose network is disconnected are left out for every
    method (CBAA refuses them)."""
    rng = np.random.default_rng(11)
    solved, runs = dict.fromkeys(INITIALS, 0), 0
    for trial in range(60):
        rows, cols = [(3, 3), (4, 4), (4, 5), (5, 5)][trial % 4]
        N = int(rng.integers(rows * cols // 4, rows * cols // 2 + 1))
        instance = deployment(rng, rows, cols, N)
        ev = reference_evaluation(instance, semantics)
        opts = {"rcom": 2.0, "semantics": semantics, "allow_wait": allow_wait}
        try:
            plans = {i: solve_decentralized(instance, ev, opts, i) for i in INITIALS}
        except DisconnectedError:
            continue
        runs += 1
        for i, plan in plans.items():
            ok, problem = check_plan(instance, plan)
            assert ok == (plan.status == "ok"), problem
            solved[i] += plan.status == "ok"
    return solved, runs


def test_waits_lower_the_failure_rate_under_stay():
    """Measured on this set (43 connected deployments): under "stay" without waits 34
    (dec-mdta), 40 (dec-mcta) and 36 (dec-random) are solved, with waits all 43 for each;
    under "vanish" all 43, with waits or without.  Asserted with a margin: waits never solve
    fewer, under "stay" they solve all (the complete fallback) where without they solve at
    most 93%."""
    without, runs = measure("stay", False)
    with_waits, runs_w = measure("stay", True)
    assert runs == runs_w and runs >= 40
    for i in INITIALS:
        assert with_waits[i] >= without[i]
        assert with_waits[i] == runs
    assert sum(without.values()) <= 0.93 * 3 * runs
    vanish, _ = measure("vanish", False)
    vanish_w, _ = measure("vanish", True)
    for i in INITIALS:
        assert vanish_w[i] >= vanish[i] >= 0.95 * runs


# ---------------------------------------------------------------------------------------------
# The complete fallback (TSWAP from the state where graph modification gives up)


def test_seeded_open_and_obstacle_grids_all_solved():
    """30 seeded deployments, open 6x6 grids and connected 7x7 obstacle maps in turn, N from
    V/4 to V/2, R = 2 and 12, every initial, both semantics: every run ends ok and passes
    the checker (a "stay" plan under "vanish" too).  Measured: the fallback ran in 5 of the
    stay runs and 1 vanish run (dec-random and dec-mcta; dec-mdta's graph modification
    finished alone on this set, its fallback runs in the corridor test below)."""
    rng = np.random.default_rng(61)
    runs, fallbacks = 0, 0
    for trial in range(30):
        r = obstacle_grid(rng, 7, 7, 0.25) if trial % 2 else grid(6, 6)
        instance = draw_instance(rng, r)
        for semantics in SEMANTICS:
            ev = reference_evaluation(instance, semantics)
            for rcom in (2.0, 12.0):
                for initial in INITIALS:
                    opts = {"rcom": rcom, "semantics": semantics, "allow_wait": True}
                    try:
                        plan = solve_decentralized(instance, ev, opts, initial)
                    except DisconnectedError:
                        continue
                    runs += 1
                    assert plan.status == "ok", plan.reason
                    assert check_plan(instance, plan)[0]
                    if semantics == "stay":
                        assert check_plan(instance, plan, "vanish")[0]
                    fallbacks += plan.stats["fallback_step"] >= 0
    assert runs >= 250 and fallbacks >= 3


#: A corridor 0 - 1 - ... - 6 with a one-vertex pocket 7 above vertex 3.
CORRIDOR = from_edges(8, [(v, v + 1) for v in range(6)] + [(3, 7)],
                      coords=[[v, 0] for v in range(7)] + [[3, 1]])

#: Per initial, a seeded corridor deployment (starts, goals, R_com) on which graph
#: modification with waits gives up under "stay" (found by a seeded search).
CORRIDOR_CASES = {
    "mdta": ([1, 0, 4, 7, 2], [6, 5, 3, 2, 4], 12.0),
    "mcta": ([3, 4, 5, 7, 6], [2, 0, 3, 6, 1], 12.0),
    "random": ([3, 2, 5], [5, 6, 0], 2.0),
}


@pytest.mark.parametrize("initial", INITIALS)
def test_corridor_needs_the_fallback(initial, monkeypatch):
    """In the corridor the local method alone fails (with the fallback disabled the run ends
    no_collision_free_plan); with it the run ends ok, collision-free in both semantics, and
    records the step at which it switched, why, and its messages."""
    starts, goals, rcom = CORRIDOR_CASES[initial]
    instance = make_instance(CORRIDOR, starts, goals)
    opts = {"rcom": rcom, "semantics": "stay", "allow_wait": True}
    with monkeypatch.context() as m:
        m.setattr(execution_module, "_fallback",
                  lambda *args: Outcome(Status.NO_COLLISION_FREE_PLAN, "disabled"))
        alone = run(instance, opts, initial)
    assert alone.status == "no_collision_free_plan" and "disabled" in alone.reason
    assert alone.stats["fallback_step"] == -1
    plan = run(instance, opts, initial)
    assert plan.status == "ok" and plan.reason == ""
    s = plan.stats
    assert s["fallback_step"] >= 0 and s["stuck"] in alone.reason
    assert s["messages_fallback"] == instance.n_robots - 1  # "stay": everyone is present
    assert s["tswap_moves"] > 0 and s["messages_tswap_move"] >= 0
    assert_wait_plan(instance, plan)
    for semantics in SEMANTICS:
        assert check_plan(instance, plan, semantics)[0]
    assert sorted(plan.assignment) == list(range(instance.n_robots))


def test_tswap_events_by_hand():
    """The tallies behind the fallback's messages, on two tiny cases worked by hand.

    Line 0 - 1 - 2, robot 0 at v0 for v2, robot 1 parked on its target v1: robot 0 swaps
    targets with it (1 swap); robot 1 moves to v2 (no robot next to v2 then), robot 0 to v1
    one step later (robot 1 on v2 is next to it: 1 notice).  Triangle, each robot wanting the
    next one's vertex: a deadlock found in 3 chain hops and one rotation of 3; no move."""
    from jaxmrta.paths.fields import neighbour_lists
    from jaxmrta.paths.graphs import distances_from_goals
    from jaxmrta.paths.tswap import tswap

    r = line(3)
    events = {}
    out = tswap(neighbour_lists(r), [0, 1], [2, 1], [0, 1], distances_from_goals(r, [2, 1]),
                events=events)
    assert out == ([1, 0], [[0, 0, 1], [1, 2]])
    assert events == {"steps": 2, "swaps": 1, "rotations": 0, "rotated": 0, "chain_hops": 0,
                      "moves": 2, "move_notices": 1}
    tri = from_edges(3, [(0, 1), (1, 2), (0, 2)], coords=[[0, 0], [1, 0], [0, 1]])
    events = {"moves": 5}  # tallies add to what is there
    out = tswap(neighbour_lists(tri), [0, 1, 2], [1, 2, 0], [0, 1, 2],
                distances_from_goals(tri, [1, 2, 0]), events=events)
    assert out == ([2, 0, 1], [[0], [1], [2]])
    assert events == {"steps": 1, "swaps": 0, "rotations": 1, "rotated": 3, "chain_hops": 3,
                      "moves": 5, "move_notices": 0}


def test_fallback_messages_follow_the_tswap_tallies(monkeypatch):
    """The fallback's message kinds are the TSWAP tallies as comm.MESSAGE_KINDS defines them
    (captured from the run), the total is the sum of the kinds, and under "vanish" only the
    robots still on the roadmap take part and hear of the switch."""
    import jaxmrta.paths.tswap as tswap_module

    seen = []

    def spy(*args, **kwargs):
        out = tswap_module.tswap(*args, **kwargs)
        seen.append((len(args[1]), dict(kwargs["events"])))
        return out

    monkeypatch.setattr(handover_module, "tswap", spy)
    checked = 0
    for semantics in SEMANTICS:
        for initial, (starts, goals, rcom) in CORRIDOR_CASES.items():
            instance = make_instance(CORRIDOR, starts, goals)
            plan = run(instance, {"rcom": rcom, "semantics": semantics, "allow_wait": True},
                       initial)
            assert plan.status == "ok"
            assert_wait_plan(instance, plan)
            s = plan.stats
            if s["fallback_step"] < 0:
                assert not any(s[f"messages_{k}"] for k in ("fallback", "tswap_swap",
                                                             "tswap_chain", "tswap_move"))
                continue
            n, ev = seen.pop()
            assert n <= instance.n_robots and (semantics == "vanish" or n == instance.n_robots)
            assert s["messages_fallback"] == n - 1
            assert s["messages_tswap_swap"] == 2 * ev["swaps"] + ev["rotated"]
            assert s["messages_tswap_chain"] == ev["chain_hops"]
            assert s["messages_tswap_move"] == ev["move_notices"]
            assert (s["tswap_steps"], s["tswap_swaps"], s["tswap_rotations"],
                    s["tswap_moves"]) == (ev["steps"], ev["swaps"], ev["rotations"], ev["moves"])
            checked += 1
    assert checked >= 3 and not seen


def test_without_waits_the_fallback_never_runs():
    """allow_wait=False: the corridor runs fail as before, with no fallback and no message of
    its kinds."""
    for initial, (starts, goals, rcom) in CORRIDOR_CASES.items():
        instance = make_instance(CORRIDOR, starts, goals)
        plan = run(instance, {"rcom": rcom, "semantics": "stay"}, initial)
        assert plan.status == "no_collision_free_plan"
        s = plan.stats
        assert s["fallback_step"] == -1 and "stuck" not in s
        assert s["messages_fallback"] == s["messages_tswap_move"] == 0


def test_fallback_needs_a_connected_roadmap():
    """Two components, a goal in the other one: nothing can reach it, the fallback does not
    run (TSWAP's completeness needs a connected graph) and the reason says both."""
    two = from_edges(4, [(0, 1), (2, 3)], coords=[[0, 0], [1, 0], [5, 0], [6, 0]])
    instance = make_instance(two, [0, 2], [3, 1])
    plan = run(instance, {"rcom": 2, "semantics": "stay", "allow_wait": True}, "random")
    assert plan.status == "no_collision_free_plan" and plan.stats["fallback_step"] == -1
    assert "cannot reach" in plan.reason and "disconnected roadmap" in plan.reason


# ---------------------------------------------------------------------------------------------
# Communication radius, registry, CLI


def test_rcom_rules_unchanged_with_waits():
    instance = make_instance(line(7), [0, 3], [6, 4])
    with pytest.raises(RcomError, match="unsafe_rcom"):
        run(instance, {"rcom": 1.5, "allow_wait": True}, "random")
    with pytest.raises(DisconnectedError):
        run(make_instance(line(9), [0, 8], [4, 5]), {"rcom": 2, "allow_wait": True}, "mdta")
    # Below the guarantee the robots two apart never hear each other in time: the realized
    # collision is reported, never hidden.
    instance = make_instance(line(5), [0, 2], [3, 1])
    for semantics in SEMANTICS:
        plan = run(instance, {"rcom": 1, "unsafe_rcom": True, "allow_wait": True,
                              "semantics": semantics}, "random")
        assert plan.status == "no_collision_free_plan" and "collide" in plan.reason
        assert not plan.collision_free and not check_plan(instance, plan)[0]
        assert_wait_plan(instance, plan)
        safe = run(instance, {"rcom": 2, "allow_wait": True, "semantics": semantics}, "random")
        assert safe.status == "ok"
        assert_wait_plan(instance, safe)


def test_max_steps_hands_over_to_the_fallback_with_waits():
    """Without waits max_steps stops the run (tests/test_decentral_simulate.py); with waits
    the complete fallback takes over at that step and finishes it."""
    instance = make_instance(line(7), [0], [6])
    plan = run(instance, {"rcom": 2, "max_steps": 2, "allow_wait": True}, "random")
    assert plan.status == "ok" and plan.reason == ""
    assert "within 2 steps" in plan.stats["stuck"] and plan.stats["fallback_step"] == 2
    assert plan.paths == ((0, 1, 2, 3, 4, 5, 6),)
    assert plan.stats["messages_fallback"] == 0  # nobody else to tell
    assert plan.stats["messages_tswap_move"] == 0  # nobody adjacent to tell
    assert plan.stats["tswap_moves"] == 4
    assert_wait_plan(instance, plan)


def test_solve_and_cli_allow_wait(tmp_path):
    instance = make_instance(STAR, [1, 2], [0, 3])
    plan = solve(instance, "dec-mdta+gm", semantics="stay", rcom=2, allow_wait=True,
                 evaluation=reference_evaluation(instance, "stay"))
    assert plan.status == "ok" and plan.allow_wait and plan.extras["sum_of_costs"] == 4
    path = tmp_path / "star.json"
    path.write_text(json.dumps(instance.to_json()))
    out = tmp_path / "plan.json"
    code = main(["solve", str(path), "--method", "dec-random+gm", "--rcom", "2",
                 "--semantics", "stay", "--allow-wait", "-o", str(out)])
    assert code == 0
    data = json.loads(out.read_text())
    assert data["allow_wait"] is True and (data["sum_of_costs"], data["makespan"]) == (4, 2)
    assert main(["check", str(path), str(out)]) == 0


def test_obstacle_maps_waits_deferrals_and_fallback(monkeypatch):
    """dec-random+gm (no CBAA: every deployment runs) on 80 seeded 7x7 grids with a quarter
    of the cells blocked, N from V/4 to V/2, R = 2.  Measured: under "stay" 33 solved without
    waits; with waits all 80, graph modification alone (with deferrals) finishing 67 and the
    complete fallback the other 13 (without deferrals it takes over in 20); under "vanish"
    70 without waits, 80 with (the fallback ran twice).  Asserted: all solved with waits, and
    the fallback ran where the local method gave up; every run's check agrees with it."""
    rng = np.random.default_rng(5)
    solved, fallbacks, deferred = {}, {}, 0
    for _ in range(80):
        r = obstacle_grid(rng, 7, 7, 0.25)
        instance = draw_instance(rng, r)
        for semantics in SEMANTICS:
            ev = reference_evaluation(instance, semantics)
            for variant in ("without", "waits", "no deferral"):
                if variant == "no deferral" and semantics == "vanish":
                    continue
                opts = {"rcom": 2.0, "semantics": semantics, "allow_wait": variant != "without"}
                with monkeypatch.context() as m:
                    if variant == "no deferral":
                        m.setattr(pairwise_module, "deferrable", lambda *args: False)
                    plan = solve_decentralized(instance, ev, opts, "random")
                ok, problem = check_plan(instance, plan)
                assert ok == (plan.status == "ok"), problem
                key = (semantics, variant)
                solved[key] = solved.get(key, 0) + (plan.status == "ok")
                fallbacks[key] = fallbacks.get(key, 0) + (plan.stats["fallback_step"] >= 0)
                if variant == "waits":
                    deferred += plan.stats["deferrals"] > 0
                else:
                    assert plan.stats["deferrals"] == 0
                if plan.stats["fallback_step"] >= 0:
                    assert plan.status == "ok" and plan.reason == "" and plan.stats["stuck"]
                    if semantics == "stay":
                        assert check_plan(instance, plan, "vanish")[0]
    assert solved["stay", "without"] <= 38 and fallbacks["stay", "without"] == 0
    for key in [("stay", "waits"), ("stay", "no deferral"), ("vanish", "waits")]:
        assert solved[key] == 80
    assert 5 <= fallbacks["stay", "waits"] < fallbacks["stay", "no deferral"] and deferred > 0
    assert solved["vanish", "without"] <= 75
