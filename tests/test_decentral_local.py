"""resolution="local" of the decentralized methods (beyond the thesis): the exchange that
keeps the summed distance, the hold, a chain of parked robots pushed in one step, two robots
meeting in a one-cell door, valid plans under both semantics, and every message counted."""

import importlib

import numpy as np
import pytest
from cases import grid_instances

from jaxmrta import grid
from jaxmrta.check import check_plan
from jaxmrta.decentral import CARRIED, MESSAGE_KINDS, diameter, neighbourhoods
from jaxmrta.decentral.pairwise import StepContext, hold_pair, improving_exchange
from jaxmrta.decentral.planning import OwnPlanning
from jaxmrta.errors import JaxmrtaError, SolverError
from jaxmrta.inputs.instance import make_instance
from jaxmrta.inputs.roadmap import from_edges
from jaxmrta.methods.decentralized import solve_decentralized
from jaxmrta.paths.avoidance import RobotState

execution_module = importlib.import_module("jaxmrta.decentral.execution")

LOCAL = {"semantics": "stay", "allow_wait": True, "resolution": "local"}
NONE = (frozenset(), frozenset())


def soc(plan):
    return sum(len(p) - 1 for p in plan.paths)


def assert_valid_and_counted(instance, plan, semantics):
    ok, problem = check_plan(instance, plan, semantics)
    assert plan.status == "ok" and ok, problem
    s = plan.stats
    assert s["messages"] == sum(s[f"messages_{k}"] for k in MESSAGE_KINDS if k not in CARRIED)
    assert s["messages_state_request"] == s["messages_state_reply"] == s["alg7_meetings"]


@pytest.fixture(autouse=True)
def count_meetings(monkeypatch):
    """Counts every pair a robot takes from its update list (``_meet``) into
    ``stats["alg7_meetings"]``: each must be one ``state_request`` and one ``state_reply``."""
    calls = [0]
    meet, solve = execution_module._meet, execution_module.simulate

    def counting_meet(*args, **kwargs):
        calls[0] += 1
        return meet(*args, **kwargs)

    monkeypatch.setattr(execution_module, "_meet", counting_meet)
    methods = importlib.import_module("jaxmrta.methods.decentralized")

    def simulate(*args, **kwargs):
        calls[0] = 0
        out = solve(*args, **kwargs)
        out.counters["alg7_meetings"] = calls[0]
        return out

    monkeypatch.setattr(methods, "simulate", simulate)


def test_equal_exchange_with_a_parked_robot_hand_worked():
    """Line 0 - 1 - 2: robot 0 at v0 for v2, robot 1 parked on its goal v1.  Exchanging
    keeps the summed distance (2 + 0 = 1 + 1): refused as an improving exchange, taken with
    ``allow_equal`` (TSWAP's target swap): robot 0 for v1, robot 1 on to v2."""
    r = grid(1, 3)
    instance = make_instance(r, [0, 1], [2, 1])
    ctx = StepContext(r.neighbours, instance.starts, instance.goals, "stay",
                      OwnPlanning(r, instance.starts, instance.goals))
    si, sk = ctx.state(0, 0), ctx.state(1, 1)
    assert improving_exchange(ctx, si, sk, NONE) is None
    a, b = improving_exchange(ctx, si, sk, NONE, allow_equal=True)
    assert (a.goal, a.path, b.goal, b.path) == (1, (0, 1), 0, (1, 2))
    assert ctx.first_collision(a, b) is None
    # The monitor still refuses a return to a state held earlier in this step.
    assert improving_exchange(ctx, si, sk, (frozenset({(1, 0)}), frozenset()),
                              allow_equal=True) is None
    # A longer exchange is never taken.
    far = make_instance(grid(1, 4), [0, 3], [1, 2])
    ctx = StepContext(grid(1, 4).neighbours, far.starts, far.goals, "stay")
    assert improving_exchange(ctx, ctx.state(0, 0), ctx.state(1, 1), NONE,
                              allow_equal=True) is None


def test_hold_hand_worked():
    """Line 0 - 1 - 2, head-on: robot 0 goes 0, 1, 2 and robot 1 goes 2, 1, 0 (both on v1 at
    t = 1).  One hold suffices: robot 0 stays on v0 for a step, the pair then first collides
    at t = 2 (deferrable).  Without wait budget no hold; when robot 0 may not change, robot
    1 holds."""
    r = grid(1, 3)
    ctx = StepContext(r.neighbours, [0, 2], [2, 0], "stay")
    si = RobotState(0, 0, 0, frozenset(), (0, 1, 2))
    sk = RobotState(1, 2, 1, frozenset(), (2, 1, 0))
    out = hold_pair(ctx, si, sk, movable=(True, True), held=NONE, waits=(3, 3))
    assert out is not None and out.ok
    assert (out.i.path, out.k.path) == ((0, 0, 1, 2), (2, 1, 0))
    assert (out.waits_i, out.waits_k) == (1, 0)
    assert ctx.first_collision(out.i, out.k).time >= 2
    assert hold_pair(ctx, si, sk, movable=(True, True), held=NONE, waits=(0, 0)) is None
    other = hold_pair(ctx, si, sk, movable=(False, True), held=NONE, waits=(3, 3))
    assert (other.i.path, other.k.path, other.waits_k) == ((0, 1, 2), (2, 2, 1, 0), 1)


def test_chain_of_parked_robots_is_pushed_in_one_step():
    """Line 0 - 1 - 2 - 3 - 4: robot 0 at v0 for v4, robots 1, 2, 3 parked on their goals
    v1, v2, v3.  The local resolution hands the goals down the chain (each exchange keeps
    the summed distance, each pushed robot meets the next) and all four move at t = 0: sum
    of costs 4, the bound, no wait, no fallback."""
    r = grid(1, 5)
    instance = make_instance(r, [0, 1, 2, 3], [4, 1, 2, 3])
    plan = solve_decentralized(instance, None, dict(LOCAL, rcom=2.0), "mdta")
    assert_valid_and_counted(instance, plan, "stay")
    assert soc(plan) == 4 == plan.lower_bound
    assert plan.stats["fallback_step"] == -1
    assert sorted(plan.assignment) == [0, 1, 2, 3]
    assert [list(p) for p in plan.paths] == [[0, 1], [1, 2], [2, 3], [3, 4]]


def door_roadmap():
    """Two 2 x 3 rooms joined by a one-cell door (vertex 12 at (3, 1))::

        0  1  2  .  6  7  8
        3  4  5  12 9 10 11
    """
    coords, edges = [], []
    for x0 in (0, 4):
        for y in range(2):
            for x in range(3):
                coords.append([x0 + x, y])
    for room in (0, 6):
        for y in range(2):
            for x in range(3):
                v = room + 3 * y + x
                if x < 2:
                    edges.append((v, v + 1))
                if y == 0:
                    edges.append((v, v + 3))
    coords.append([3, 1])
    edges += [(5, 12), (12, 9)]
    return from_edges(13, edges, coords=np.array(coords, dtype=float))


def test_two_robots_meeting_in_a_door():
    """Robot 0 in the left room (v4) assigned the right room's v10, robot 1 in the right room
    (v10) assigned the left room's v4 (execution from this crossing assignment), their paths
    meeting in the door v12, the rooms' other cells held by robots parked on their goals.
    Under "stay" each pushes the parked robot on its way (equal exchanges), the pushed ones
    meet head-on and exchange again, and where the exchange monitor refuses the way back the
    pair holds and exchanges at the next step: in the end nobody has moved (sum of costs 0,
    the optimum).  Under "vanish" the parked robots are gone; robots 0 and 1, out of each
    other's range (6 > R_com = 2), each step towards the door, meet as neighbours and
    exchange goals, and step back: 4.  No fallback, collision-free, every pair's messages
    counted."""
    from jaxmrta.decentral import DecentralOptions, MessageCounter, simulate
    from jaxmrta.paths.collisions import collisions

    r = door_roadmap()
    parked = [0, 1, 2, 3, 5, 6, 7, 8, 9, 11]
    instance = make_instance(r, [4, 10, *parked], [10, 4, *parked])
    for semantics in ("stay", "vanish"):
        counter = MessageCounter()
        opts = DecentralOptions(rcom=2.0, **dict(LOCAL, semantics=semantics))
        ex = simulate(instance, np.arange(instance.n_robots), opts, counter=counter)
        assert ex.status == "ok" and ex.counters["fallback_step"] == -1
        assert ex.counters["improving_exchanges"] >= 1
        goals = [instance.goals[j] for j in ex.assignment]
        assert [p[-1] for p in ex.paths] == goals and sorted(goals) == sorted(instance.goals)
        assert not collisions([tuple(p) for p in ex.paths], semantics)
        assert sum(len(p) - 1 for p in ex.paths) == (0 if semantics == "stay" else 4)
        assert counter.counts["state_request"] == counter.counts["state_reply"] > 0


def instances(seed, count):
    return grid_instances(seed, count, density=0.2, max_robots=14, share=2)


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_local_plans_are_valid_and_every_message_counted(semantics):
    """Seeded grids and obstacle grids, CBAA and the auction: every plan passes the
    independent check under its semantics, each pair taken from an update list is one
    request and one reply, the total is the sum of the kinds, and the assignment's rounds
    are at least the communication graph's diameter.  The runs defer and exchange."""
    runs, used = 0, dict.fromkeys(("ahead_deferrals", "improving_exchanges", "waits"), 0)
    for instance in instances(11, 12):
        nbrs = neighbourhoods(instance.roadmap.coords, instance.starts,
                              [True] * instance.n_robots, 3.0)
        for assignment in ("cbaa", "auction"):
            opts = dict(LOCAL, semantics=semantics, rcom=3.0, assignment=assignment)
            try:
                plan = solve_decentralized(instance, None, opts, "mdta")
            except JaxmrtaError as e:
                assert "disconnected" in str(e)
                break
            assert_valid_and_counted(instance, plan, semantics)
            assert plan.stats["cbaa_rounds"] >= diameter(nbrs)
            runs += 1
            for k in used:
                used[k] += plan.stats[k]
    assert runs >= 10
    assert all(used.values()), used


def test_local_needs_waits():
    instance = make_instance(grid(2, 2), [0, 3], [1, 2])
    with pytest.raises(SolverError, match="needs allow_wait"):
        solve_decentralized(instance, None, {"rcom": 2.0, "resolution": "local"}, "mdta")
