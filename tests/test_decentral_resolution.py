"""decentral/resolution.py: what robot i decides for a pair of neighbours.  "thesis" is
Algorithm 7 itself; "swap" adds the improving exchange and the pair's waits; "local" resolves
only what collides in the coming move and defers the rest; every run of Algorithm 7 is
tallied."""

import dataclasses

import pytest
from cases import STAR

from jaxmrta.decentral import resolution
from jaxmrta.decentral.execution import COUNTERS, Robot
from jaxmrta.decentral.pairwise import PairOutcome, StepContext, modify_pair
from jaxmrta.inputs.roadmap import from_edges
from jaxmrta.paths.avoidance import TABLE_4_1, WAIT_OPTIONS, RobotState

LINE6 = from_edges(6, [(v, v + 1) for v in range(5)])


def pair(roadmap, starts, goals, semantics="vanish"):
    """The step context at ``t = 0`` and the two robots on their canonical paths (robot i to
    goal i)."""
    ctx = StepContext(roadmap.neighbours, starts, goals, semantics)
    ctx.new_step(0)
    robots = [Robot(ctx.state(i, i), [starts[i]]) for i in range(2)]
    return ctx, robots


def limits(movable=(True, True), waits=(0, 0)):
    return dict(movable=movable, held=(frozenset(), frozenset()), waits=waits)


def counters():
    return dict.fromkeys(COUNTERS, 0)


def test_thesis_is_algorithm_7_as_written():
    ctx, (ri, rk) = pair(LINE6, [0, 1], [5, 0])  # they swap along (0, 1) at once
    c = counters()
    out, exchanged = resolution.resolve(ri, rk, ctx, "thesis", limits(), c)
    assert out == modify_pair(ctx, ri.state, rk.state, **limits())
    assert not exchanged and out.ok
    assert c["alg7_calls"] == 1 and c["gm_iterations"] == len(out.applied)
    assert c["improving_exchanges"] == c["pair_waits"] == 0


def test_swap_takes_an_improving_exchange_first():
    """Robot 0 at 0 for 5 and robot 1 at 1 for 0: exchanging lowers the summed distance from 6
    to 4, and the exchanged plans do not collide."""
    ctx, (ri, rk) = pair(LINE6, [0, 1], [5, 0])
    c = counters()
    out, exchanged = resolution.resolve(ri, rk, ctx, "swap", limits(), c)
    assert exchanged and out.ok
    assert (out.i.goal, out.k.goal) == (1, 0) and out.i.path == (0,) and out.k.path[-1] == 5
    assert c["improving_exchanges"] == 1 and c["alg7_calls"] == 1


def test_swap_exchanges_only_when_every_robot_may_change():
    ctx, (ri, rk) = pair(LINE6, [0, 1], [5, 0])
    c = counters()
    out, exchanged = resolution.resolve(ri, rk, ctx, "swap", limits(movable=(True, False)), c)
    assert not exchanged and c["improving_exchanges"] == 0
    assert out == modify_pair(ctx, ri.state, rk.state, **limits(movable=(True, False)))


@pytest.mark.parametrize("name", ["thesis", "swap"])
def test_waits_resolve_what_table_4_1_cannot(name):
    """On the star under "stay" robots at leaves 1 and 2 for the centre 0 and leaf 3 meet at
    the centre whatever they do without waiting (no edge can go, the exchange ties); with a
    wait budget the one for the centre waits and the other passes first."""
    ctx, (ri, rk) = pair(STAR, [1, 2], [0, 3], "stay")
    thesis = resolution.resolve(ri, rk, ctx, "thesis", limits(waits=(0, 0)), counters())[0]
    assert not thesis.ok
    c = counters()
    out, exchanged = resolution.resolve(ri, rk, ctx, name, limits(waits=(3, 3)), c)
    assert out.ok and not exchanged
    assert c["waits"] == out.waits_i + out.waits_k >= 1
    assert set(out.applied) <= set(WAIT_OPTIONS)
    assert ctx.first_collision(out.i, out.k) is None
    assert out.i.path[-1] == 0 and out.k.path[-1] == 3


def test_local_defers_a_collision_two_or_more_steps_ahead():
    """Head-on on a line, meeting at t = 3: nothing to do now when neither robot may change;
    with both free, the exchange (each stays near its start) is taken at once."""
    ctx, (ri, rk) = pair(LINE6, [0, 5], [4, 1])
    assert ctx.first_collision(ri.state, rk.state).time >= 2
    c = counters()
    out, exchanged = resolution.resolve(ri, rk, ctx, "local", limits(movable=(False, False), waits=(2, 2)), c)
    assert out.ok and not exchanged and c["ahead_deferrals"] == 1
    assert (out.i, out.k) == (ri.state, rk.state)
    c = counters()
    out, exchanged = resolution.resolve(ri, rk, ctx, "relay", limits(waits=(2, 2)), c)
    assert out.ok and exchanged and c["improving_exchanges"] == 1
    assert (out.i.goal, out.k.goal) == (1, 0)


def test_local_resolves_the_coming_move():
    """A swap in the first move: the outcome is collision-free for at least the coming move,
    and exactly one decision is counted."""
    ctx, (ri, rk) = pair(STAR, [1, 2], [0, 3], "stay")
    c = counters()
    out, _ = resolution.resolve(ri, rk, ctx, "local", limits(waits=(3, 3)), c)
    assert out.ok
    col = ctx.first_collision(out.i, out.k)
    assert col is None or col.time >= 2
    decisions = ("improving_exchanges", "pair_waits", "alg7_resolved", "holds", "ahead_deferrals")
    assert sum(c[d] for d in decisions) == 1


def test_local_without_a_collision_is_algorithm_7_option_1():
    ctx, (ri, rk) = pair(LINE6, [0, 5], [1, 4])
    c = counters()
    out, exchanged = resolution.resolve(ri, rk, ctx, "local", limits(waits=(1, 1)), c)
    assert out.ok and not exchanged and out.numbers == (1,) and c["alg7_calls"] == 1


def test_arrival_counts_from_time_zero():
    s = RobotState(0, 3, 0, frozenset(), (3, 4, 5))
    moving = Robot(s, [0, 1, 2, 3])
    assert resolution.arrival(moving, s, 3) == 5
    parked = RobotState(0, 5, 0, frozenset(), (5,))
    robot = Robot(parked, [3, 4, 5, 5, 5], arrived=True)
    assert resolution.arrival(robot, parked, 9) == 4  # parked since t = 4 (the trajectory's end)
    sent_on = dataclasses.replace(parked, path=(5, 4))
    assert resolution.arrival(robot, sent_on, 9) == 10
    assert resolution.arrival(Robot(parked, [5]), parked, 6) == 6  # not arrived yet: now


def test_tally_adds_one_run_of_algorithm_7():
    option = {o.number: o for o in TABLE_4_1 + WAIT_OPTIONS}
    s = RobotState(0, 0, 0, frozenset(), (0,))
    out = PairOutcome(s, s, frozenset(), frozenset(),
                      (option[2], option[3], option[6], option[7], option[8], option[1]),
                      waits_i=1, waits_k=1)
    c = counters()
    resolution.tally(out, c)
    resolution.tally(out, c)
    assert c["alg7_calls"] == 2 and c["gm_iterations"] == 12
    assert c["goal_exchanges"] == 4  # options 2 and 6
    assert c["edge_removals"] == 4  # options 3 and 6, not the waits 7 and 8
    assert c["waits"] == 4


@pytest.mark.parametrize("resolution_name", ["thesis", "swap", "local", "relay"])
def test_every_resolution_keeps_the_pair_on_its_goals(resolution_name):
    """Whatever it decides, the two robots keep the pair's two goals between them."""
    ctx, (ri, rk) = pair(LINE6, [0, 5], [4, 1], "stay")
    out, _ = resolution.resolve(ri, rk, ctx, resolution_name, limits(waits=(2, 2)), counters())
    assert {out.i.goal, out.k.goal} == {0, 1}
    assert out.i.path[0] == 0 and out.k.path[0] == 5
