"""The decentralized methods beyond the thesis (the distributed auction, resolution="swap"),
the robots' own planning charges, and CBAA's stopping rule seen through solve()."""

import numpy as np
import pytest
from cases import grid_instances
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from jaxmrta import grid
from jaxmrta.check import check_plan
from jaxmrta.decentral import MessageCounter, neighbourhoods
from jaxmrta.decentral.cbaa import diameter, run_auction, run_cbaa
from jaxmrta.decentral.pairwise import StepContext, improving_exchange, pair_waits
from jaxmrta.decentral.planning import OwnPlanning, PlanningCharges, field_key
from jaxmrta.errors import JaxmrtaError, SolverError
from jaxmrta.inputs.instance import make_instance
from jaxmrta.methods.decentralized import solve_decentralized
from jaxmrta.paths.avoidance import RobotState


@st.composite
def connected_costs(draw):
    N = draw(st.integers(1, 7))
    F = np.array(draw(st.lists(st.integers(0, 12), min_size=N * N, max_size=N * N)),
                 dtype=float).reshape(N, N)
    nbrs = [set() for _ in range(N)]
    for i in range(1, N):
        k = draw(st.integers(0, i - 1))
        nbrs[i].add(k)
        nbrs[k].add(i)
    return F, [frozenset(s) for s in nbrs]


def optimum(F):
    r, c = linear_sum_assignment(F)
    return F[r, c].sum()


@settings(max_examples=60, deadline=None)
@given(connected_costs())
def test_auction_with_small_epsilon_is_optimal(case):
    """Integer costs and epsilon < 1 / N: the distributed auction reaches the Hungarian
    optimum (ties included), and every robot stops by the 2D rule after convergence."""
    F, nbrs = case
    N = F.shape[0]
    res = run_auction(F, nbrs, epsilon=1.0 / (N + 1))
    assert sorted(res.assignment.tolist()) == list(range(N))
    assert F[np.arange(N), res.assignment].sum() == optimum(F)
    D = diameter(nbrs)
    assert (res.stopped >= 2 * D).all() and res.rounds <= res.converged + 2 * D


@settings(max_examples=60, deadline=None)
@given(connected_costs())
def test_auction_with_unit_epsilon_is_within_n_of_the_optimum(case):
    F, nbrs = case
    N = F.shape[0]
    res = run_auction(F, nbrs, epsilon=1.0)
    assert F[np.arange(N), res.assignment].sum() <= optimum(F) + N


def test_auction_beats_cbaa_where_greedy_is_poor():
    """F = [[1, 2], [2, 10]]: CBAA's greedy gives robot 0 goal 0 (1 + 10 = 11); the optimum
    is 2 + 2 = 4, which the auction finds."""
    F = np.array([[1.0, 2.0], [2.0, 10.0]])
    nbrs = [frozenset({1}), frozenset({0})]
    assert run_cbaa(F, nbrs).assignment.tolist() == [0, 1]
    counter = MessageCounter()
    res = run_auction(F, nbrs, counter, epsilon=0.25)
    assert res.assignment.tolist() == [1, 0]
    assert counter.total == int(res.stopped.sum())  # one message a round while active


def test_bad_epsilon_is_refused():
    with pytest.raises(SolverError, match="epsilon must be positive"):
        run_auction(np.zeros((2, 2)), [frozenset({1}), frozenset({0})], epsilon=0.0)


def test_charges_bill_each_robot_once_at_the_recorded_cost():
    c = PlanningCharges(3)
    c.record("a", 2.0)            # computed by the simulator: everyone who uses it pays
    c.record("b", 5.0, by=1)      # computed by robot 1: robot 1 has paid with its own time
    for robot in (0, 0, 1, None):
        c.bill(robot, "a")
    for robot in (1, 2, 2):
        c.bill(robot, "b")
    assert c.charges.tolist() == [2.0, 2.0, 5.0]


def test_step_context_bills_the_fields_a_robot_uses():
    """Robot 0 extracts its own trajectory: it pays goal 0's field (the extraction is its own
    timed work); robot 1 reading the same trajectory pays the field and the extraction; a
    field on a modified graph computed while robot 0 is the actor costs robot 0 nothing more,
    robot 1 its measured cost."""
    r = grid(3, 4)
    instance = make_instance(r, [0, 11], [3, 8])
    own = OwnPlanning(r, instance.starts, instance.goals)
    ctx = StepContext(r.neighbours, instance.starts, instance.goals, "vanish", own)
    ctx.actor = 0
    ctx.state(0, 0)
    first = own.charges.charges[0]
    assert first == own.field_cost > 0
    ctx.state(0, 0)
    assert own.charges.charges[0] == first
    ctx.actor = 1
    ctx.state(0, 0)
    assert own.charges.charges[1] > first
    removed = frozenset({(0, 1)})
    ctx.actor = 0
    ctx.state(0, 0, removed)
    assert own.charges.charges[0] == first
    ctx.actor = 1
    before = own.charges.charges[1]
    ctx.state(0, 0, removed)
    assert own.charges.charges[1] > before
    assert own.charges.known(field_key(0, removed))


def test_every_robot_pays_for_its_row_and_its_goal():
    r = grid(4, 4)
    instance = make_instance(r, [0, 5, 10], [15, 12, 3])
    plan = solve_decentralized(instance, None, {"rcom": 3.0}, "mdta")
    s = plan.stats
    assert s["execution_time"] == pytest.approx(s["assign_time"] + s["gm_time"])
    assert s["assign_time"] > 0 and s["gm_time"] > 0


def test_improving_exchange_hand_worked():
    """Line 0..5: robot 0 at 1 heads for goal 0 at v5, robot 1 at 4 for goal 1 at v0:
    4 + 4 = 8 against 1 + 1 = 2 exchanged.  Robot 0 decides it, both replanned."""
    r = grid(1, 6)
    instance = make_instance(r, [1, 4], [5, 0])
    ctx = StepContext(r.neighbours, instance.starts, instance.goals, "vanish",
                      OwnPlanning(r, instance.starts, instance.goals))
    si, sk = ctx.state(0, 0), ctx.state(1, 1)
    out = improving_exchange(ctx, si, sk, (frozenset(), frozenset()))
    assert out is not None
    a, b = out
    assert (a.goal, a.path, b.goal, b.path) == (1, (1, 0), 0, (4, 5))
    assert improving_exchange(ctx, a, b, (frozenset(), frozenset())) is None
    # The monitor: robot 0 held goal 1 earlier in this step.
    assert improving_exchange(ctx, si, sk, (frozenset({(1, 0)}), frozenset())) is None


def test_pair_waits_hand_worked():
    """A T: corridor 0 - 1 - 2 and a stub 3 on vertex 1.  Robot 0 goes 0, 1, 2; robot 1
    goes 3, 1, 0 (its goal is robot 0's start): both on vertex 1 at t = 1.  However long robot
    0 waits on vertex 0, robot 1 arrives there; robot 1 waiting one step on vertex 3 lets
    robot 0 through: (3, 3, 1, 0), one wait, no collision left."""
    from jaxmrta.inputs.roadmap import from_edges

    r = from_edges(4, [(0, 1), (1, 2), (1, 3)], coords=[[0, 0], [1, 0], [2, 0], [1, 1]])
    ctx = StepContext(r.neighbours, [0, 3], [2, 0], "vanish")
    si = RobotState(0, 0, 0, frozenset(), (0, 1, 2))
    sk = RobotState(1, 3, 1, frozenset(), (3, 1, 0))
    out = pair_waits(ctx, si, sk, movable=(True, True), held=(frozenset(), frozenset()),
                     waits=(5, 5))
    assert out is not None and out.ok
    assert out.i.path == (0, 1, 2)
    assert out.k.path == (3, 3, 1, 0)
    assert (out.waits_i, out.waits_k) == (0, 1)
    assert ctx.first_collision(out.i, out.k) is None
    assert pair_waits(ctx, si, sk, movable=(True, True), held=(frozenset(), frozenset()),
                      waits=(0, 0)) is None


def field_instances(seed, count):
    return grid_instances(seed, count, density=0.15, max_robots=12, share=3)


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_every_variant_plan_is_valid_and_cbaa_rounds_reach_the_diameter(semantics):
    """Every combination of assignment and resolution, with waits: the plan passes the
    independent check, and CBAA's (or the auction's) rounds are at least the diameter of
    the communication graph at t = 0 (the robots cannot stop before)."""
    runs = 0
    for instance in field_instances(3, 10):
        nbrs = neighbourhoods(instance.roadmap.coords, instance.starts,
                              [True] * instance.n_robots, 3.0)
        for assignment in ("cbaa", "auction"):
            for resolution in ("thesis", "swap"):
                opts = {"rcom": 3.0, "semantics": semantics, "allow_wait": True,
                        "assignment": assignment, "resolution": resolution}
                try:
                    plan = solve_decentralized(instance, None, opts, "mdta")
                except JaxmrtaError as e:
                    assert "disconnected" in str(e)
                    break
                ok, problem = check_plan(instance, plan)
                assert plan.status == "ok" and ok, problem
                assert plan.stats["cbaa_rounds"] >= diameter(nbrs)
                assert plan.stats["cbaa_diameter_bound"] == diameter(nbrs)
                runs += 1
    assert runs >= 8


def test_the_thesis_resolution_is_the_default():
    for instance in field_instances(5, 6):
        opts = {"rcom": 3.0, "semantics": "stay", "allow_wait": True}
        try:
            default = solve_decentralized(instance, None, opts, "mdta")
        except JaxmrtaError:
            continue
        explicit = solve_decentralized(instance, None, dict(opts, resolution="thesis",
                                                            assignment="cbaa"), "mdta")
        assert (default.assignment, default.paths) == (explicit.assignment, explicit.paths)
        assert default.stats["improving_exchanges"] == 0 == default.stats["pair_waits"]


def test_unknown_option_values_are_one_line_errors():
    instance = make_instance(grid(2, 2), [0, 3], [1, 2])
    for bad, match in (({"resolution": "magic"}, "unknown local resolution"),
                       ({"assignment": "vote"}, "unknown decentralized assignment")):
        with pytest.raises(SolverError, match=match):
            solve_decentralized(instance, None, dict({"rcom": 2.0}, **bad), "mdta")
