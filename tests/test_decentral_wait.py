"""The decentralized methods with waits (issue 6, ``allow_wait=True``): the star instance,
parked robots that move on, realized plans that pass the independent checker in both
semantics, the solved rates with and without waits on fixed seeded sets (grids, and grids
with obstacles, where deferring an unresolved pair to the next step matters), wait messages,
and the R_com rules (unchanged)."""

import importlib
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxmrta import grid
from jaxmrta.check import check_plan, reference_evaluation
from jaxmrta.cli import main
from jaxmrta.decentral import (
    MESSAGE_KINDS,
    DisconnectedError,
    RcomError,
    modify_pair,
    solve_decentralized,
)
from jaxmrta.instance import make_instance
from jaxmrta.modify import PathContext
from jaxmrta.roadmap import from_edges
from jaxmrta.solve import solve
from jaxmrta.spacetime import makespan, sum_of_costs, travelled

INITIALS = ("mdta", "mcta", "random")
SEMANTICS = ("vanish", "stay")

#: The module (``jaxmrta.decentral.simulate`` names the function re-exported by the package).
simulate_module = importlib.import_module("jaxmrta.decentral.simulate")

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
    assert plan.stats["messages"] == sum(plan.stats[f"messages_{k}"] for k in MESSAGE_KINDS)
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


def test_star_with_goals_swapped_waits_exchanges_and_waits():
    """Goals swapped (robot 0 to leaf 3, robot 1 to the centre), "stay": Algorithm 7 at t = 0
    ties options 7 and 8 at J = 4 and takes 7 (robot 0 waits: 1 1 0 3), which clears p_col
    (t = 1) but leaves robot 0 meeting robot 1, parked on the centre, at t = 2.  The exchange
    (option 2, J = 1 + 2 = 3) then clears that collision point and brings back the star's
    first case, which option 7 solves: applied 7, 2, 7; the plan has the optimum's one wait."""
    instance = make_instance(STAR, [1, 2], [3, 0])
    plan = run(instance, {"rcom": 2, "semantics": "stay", "allow_wait": True}, "random")
    assert plan.status == "ok"
    assert plan.assignment == (1, 0) and plan.paths == ((1, 1, 0), (2, 0, 3))
    s = plan.stats
    assert (s["gm_iterations"], s["waits"], s["goal_exchanges"]) == (3, 2, 1)
    assert s["messages"] == 3 and s["messages_wait_send"] == 0
    assert_wait_plan(instance, plan)


def test_wait_decided_for_the_neighbour_is_a_message():
    """Options 7 and 8 cost the same (one step on one arrival), so option 8 wins only where
    robot i may not wait, here because its per-step budget is spent.  Star, "vanish", robot
    0 (1 -> 0) and robot 1 (2 -> 0 -> 3): robot 1 waits (2 2 0 3); it cannot derive that
    from its unchanged goal and graph, so robot 0 sends it: state request, reply, graph
    send and one wait_send."""
    from jaxmrta.decentral.comm import MessageCounter
    from jaxmrta.decentral.simulate import DecentralOptions, Robot, StepContext, _meet

    ctx = StepContext(STAR.neighbours, [1, 2], [0, 3], None, "vanish")
    opts = DecentralOptions(rcom=2, allow_wait=True)
    ri = Robot(ctx.state(0, 0), [1], nbrs=frozenset({1}), waits_left=0)
    rk = Robot(ctx.state(1, 1), [2], nbrs=frozenset({0}), waits_left=4)
    counter, counters = MessageCounter(), dict.fromkeys(
        ("goal_exchanges", "edge_removals", "gm_iterations", "alg7_calls", "waits"), 0)
    assert _meet(ri, rk, ctx, opts, counter, counters) == ""
    assert ri.state.path == (1, 0) and rk.state.path == (2, 2, 0, 3)
    assert (ri.waits_left, rk.waits_left, counters["waits"]) == (0, 3, 1)
    assert {k: v for k, v in counter.as_dict().items() if v} == {
        "state_request": 1, "state_reply": 1, "graph_send": 1, "wait_send": 1}


def test_modify_pair_wait_budget():
    """Algorithm 7 on the star pair: no budget, no wait option (Table 4.1 alone fails); a
    budget for robot k only gives option 8, which works under "vanish" and not under "stay"."""
    for semantics in SEMANTICS:
        ctx = PathContext(STAR.neighbours, [1, 2], [0, 3], None, semantics)
        si, sk = ctx.state(0, 0), ctx.state(1, 1)
        assert not modify_pair(ctx, si, sk).ok
        out = modify_pair(ctx, si, sk, waits=(1, 1))
        assert out.ok and out.applied == (7,) and (out.waits_i, out.waits_k) == (1, 0)
        assert out.i.path == (1, 1, 0) and out.k == sk
        out = modify_pair(ctx, si, sk, waits=(0, 1))
        if semantics == "vanish":
            assert out.ok and out.applied == (8,) and out.k.path == (2, 2, 0, 3)
        else:
            assert not out.ok and "no option" in out.reason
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
    its waits and every plan that says ok passes check_plan (JSON route).  Under "vanish"
    (as without waits) every run ends ok."""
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
                    if semantics == "vanish":
                        assert plan.status == "ok", plan.reason
    assert outcomes["ok"] > 20 * outcomes["no_collision_free_plan"]
    assert waited > 0 and outcomes["disconnected"] > 0


def obstacle_grid(rng, rows, cols, density):
    """A grid less random obstacle cells: the component of the free cells that holds the
    first free one (so the roadmap is connected), with the grid's coordinates."""
    r = grid(rows, cols)
    keep = rng.random(rows * cols) > density
    keep[int(np.argmax(keep))] = True
    adj = np.asarray(r.adjacency, dtype=bool) & keep[:, None] & keep[None, :]
    todo = [int(np.argmax(keep))]
    seen = set(todo)
    while todo:
        for w in np.flatnonzero(adj[todo.pop()]).tolist():
            if w not in seen:
                seen.add(w)
                todo.append(w)
    cells = sorted(seen)
    index = {v: n for n, v in enumerate(cells)}
    edges = [(index[u], index[w]) for u in cells for w in np.flatnonzero(adj[u]).tolist()
             if u < w]
    return from_edges(len(cells), edges, coords=np.asarray(r.coords)[cells])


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
    """Whatever the outcome, the run ends (bounded waits, the monitor, max_steps), its plan
    declares its waits, and a plan that says ok passes the independent checker; under
    "stay" it then passes under "vanish" too."""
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
        if plan.status == "ok" and semantics == "stay":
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
        V = r.n_vertices
        N = int(rng.integers(max(1, V // 4), max(1, V // 2) + 1))
        instance = make_instance(r, rng.permutation(V)[:N].tolist(),
                                 rng.permutation(V)[:N].tolist())
        for semantics in SEMANTICS:
            ev = reference_evaluation(instance, semantics)
            for variant in ("without", "waits", "no deferral"):
                if variant == "no deferral" and semantics == "vanish":
                    continue
                opts = {"rcom": 2.0, "semantics": semantics, "allow_wait": variant != "without"}
                with monkeypatch.context() as m:
                    if variant == "no deferral":
                        m.setattr(simulate_module, "_deferrable", lambda *args: False)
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
