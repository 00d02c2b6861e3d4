"""Plan JSON and the independent validator."""

import copy
import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from jaxmrta import PlanError, check_plan, make_instance, solve
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.methods.planning import spacetime_method as solve_spacetime
from jaxmrta.plan import Plan
from jaxmrta.testing import reference_evaluation


@pytest.fixture(scope="module")
def case():
    inst = make_instance(grid(3, 3), [0, 2, 6], [8, 6, 1])
    plan = solve(inst, "mdta+gm", evaluation=reference_evaluation(inst))
    assert plan.collision_free
    return inst, plan.to_json()


def test_plan_json_has_the_issue_keys(case):
    _, data = case
    for key in ("method", "semantics", "assignment", "paths", "total_distance",
                "collision_free", "collisions", "lower_bound", "loss", "status", "stats"):
        assert key in data
    assert "reason" not in data and "allow_wait" not in data
    assert Plan.from_json(data).to_json() == data


def test_valid_plan_passes(case):
    inst, data = case
    assert check_plan(inst, data) == (True, "")
    assert check_plan(inst, Plan.from_json(data)) == (True, "")


def mutate(data, fn):
    d = copy.deepcopy(data)
    fn(d)
    return d


@pytest.mark.parametrize("fn, words", [
    (lambda d: d["assignment"].__setitem__(0, d["assignment"][1]), "not a permutation"),
    (lambda d: d["assignment"].pop(), "entries for 3 robots"),
    (lambda d: d["paths"].pop(), "paths for 3 robots"),
    (lambda d: d["paths"][0].__setitem__(0, 4), "starts at"),
    (lambda d: d["paths"][0].append(d["paths"][0][-2]), "ends at"),
    (lambda d: d["paths"][0].insert(1, d["paths"][0][0]), "waits"),
    (lambda d: d.__setitem__("total_distance", d["total_distance"] + 1), "total_distance"),
    (lambda d: d.__setitem__("lower_bound", 0), "lower_bound"),
    (lambda d: d.__setitem__("collisions", [[0, 1]]), "lists robots 0 and 1"),
    (lambda d: d["paths"][1].__setitem__(1, 8) if len(d["paths"][1]) > 2 else
     d["paths"][1].__setitem__(0, 8), ""),
])
def test_each_problem_is_named(case, fn, words):
    inst, data = case
    ok, problem = check_plan(inst, mutate(data, fn))
    assert not ok and words in problem


def test_jump_is_not_an_edge():
    inst = make_instance(grid(3, 3), [0], [8])
    data = {"method": "x", "semantics": "vanish", "assignment": [0], "paths": [[0, 4, 8]],
            "total_distance": 2, "collision_free": True, "collisions": [], "lower_bound": 4,
            "loss": -2, "status": "ok", "stats": {}}
    ok, problem = check_plan(inst, data)
    assert not ok and "0 -> 4" in problem and "not a roadmap edge" in problem


def test_waits_are_accepted_only_when_declared():
    inst = make_instance(grid(1, 3), [0], [2])
    data = {"method": "x", "semantics": "stay", "assignment": [0], "paths": [[0, 0, 1, 2]],
            "total_distance": 2, "collision_free": True, "collisions": [], "lower_bound": 2,
            "loss": 0, "status": "ok", "stats": {}}
    assert not check_plan(inst, data)[0]
    data["allow_wait"] = True
    assert check_plan(inst, data) == (True, "")


def test_undeclared_collision_and_false_claim():
    # Two robots swapping along the edge 0-1 (Definition 1(b)); MDTA keeps them in place.
    inst = make_instance(grid(1, 2), [0, 1], [1, 0])
    data = {"method": "x", "semantics": "vanish", "assignment": [0, 1],
            "paths": [[0, 1], [1, 0]], "total_distance": 2, "collision_free": True,
            "collisions": [], "lower_bound": 0, "loss": 2, "status": "ok", "stats": {}}
    ok, problem = check_plan(inst, data)
    assert not ok and "robots 0 and 1 collide" in problem and "does not list" in problem
    data["collisions"] = [[0, 1]]
    ok, problem = check_plan(inst, data)
    assert not ok and "collision_free is True" in problem
    data["collision_free"] = False
    ok, problem = check_plan(inst, data)
    assert not ok and problem == "robots 0 and 1 collide (Definition 1, 'vanish')"
    data["loss"] = 1
    ok, problem = check_plan(inst, data)
    assert not ok and "loss" in problem


def test_semantics_override():
    # Robot 0 parks at 1 at t = 1; robot 1 passes vertex 1 at t = 2: a collision only if it stays.
    inst = make_instance(grid(1, 4), [0, 3], [1, 0])
    data = {"method": "x", "semantics": "vanish", "assignment": [0, 1],
            "paths": [[0, 1], [3, 2, 1, 0]], "total_distance": 4, "collision_free": True,
            "collisions": [], "lower_bound": 2, "loss": 2, "status": "ok", "stats": {}}
    assert check_plan(inst, data) == (True, "")
    ok, problem = check_plan(inst, data, "stay")
    assert not ok and "robots 0 and 1 collide" in problem


@pytest.mark.parametrize("bad, words", [
    ([], "object"),
    ({"method": "x"}, "lacks"),
    ({"method": "x", "semantics": "wobble", "assignment": [], "paths": [], "total_distance": 0,
      "collision_free": True, "collisions": [], "lower_bound": 0, "status": "ok"}, "semantics"),
    ({"method": "x", "semantics": "vanish", "assignment": ["a"], "paths": [],
      "total_distance": 0, "collision_free": True, "collisions": [], "lower_bound": 0,
      "status": "ok"}, "assignment"),
    ({"method": "x", "semantics": "vanish", "assignment": [0], "paths": [[0]],
      "total_distance": 0, "collision_free": "yes", "collisions": [], "lower_bound": 0,
      "status": "ok"}, "collision_free"),
    ({"method": "x", "semantics": "vanish", "assignment": [0], "paths": [[0]],
      "total_distance": 0, "collision_free": True, "collisions": [], "lower_bound": 0,
      "status": "done"}, "status"),
])
def test_malformed_plan_json_raises_one_line(bad, words):
    inst = make_instance(grid(1, 2), [0], [1])
    with pytest.raises(PlanError, match=words) as err:
        check_plan(inst, bad)
    assert "\n" not in str(err.value)


@given(st.data())
def test_occupancy_check_matches_the_oracle(data):
    """check's own O(N T) collision table against Definition 1 by Algorithm 1, pair by pair,
    on random walks with waits, unequal lengths and shared vertices, in both semantics."""
    from jaxmrta import reference
    from jaxmrta.check import colliding_pairs

    R = grid(3, 3)
    nbrs = R.neighbours
    n = data.draw(st.integers(1, 6))
    paths = []
    for _ in range(n):
        p = [data.draw(st.integers(0, 8))]
        for _ in range(data.draw(st.integers(0, 7))):
            p.append(data.draw(st.sampled_from([p[-1], *map(int, nbrs[p[-1]])])))
        paths.append(p)
    for semantics in ("vanish", "stay"):
        want = [(i, k) for i in range(n) for k in range(i + 1, n)
                if reference.collide(paths[i], paths[k], semantics)]
        assert colliding_pairs(paths, semantics) == want


def test_partial_plans_and_stated_figures(case):
    inst, data = case
    assert check_plan(inst, {"paths": data["paths"]}) == (True, "")
    assert check_plan(inst, {"assignment": data["assignment"], "paths": data["paths"]}) == (True, "")
    waits = [[p[0], *p] for p in data["paths"]]  # everyone waits one step first
    assert check_plan(inst, {"paths": waits}) == (True, "")
    ok, problem = check_plan(inst, {"paths": [data["paths"][1], data["paths"][0], data["paths"][2]]})
    assert not ok and "starts at" in problem
    for key, value, words in (("sum_of_costs", 999, "sum_of_costs is 999"),
                              ("makespan", -7, "makespan is -7"),
                              ("status", "no_collision_free_plan", "status is")):
        ok, problem = check_plan(inst, mutate(data, lambda d, k=key, v=value: d.__setitem__(k, v)))
        assert not ok and words in problem, problem


STAR = from_edges(4, [(0, 1), (0, 2), (0, 3)])  # centre 0, leaves 1, 2, 3


def test_plan_json_declares_waits_and_check_refuses_undeclared_waits():
    inst = make_instance(STAR, [1, 2], [0, 3])
    plan = solve_spacetime(inst, None, {"semantics": "stay"})
    data = plan.to_json()
    assert data["allow_wait"] is True
    assert (data["sum_of_costs"], data["makespan"], data["total_distance"]) == (4, 2, 3)
    again = Plan.from_json(json.loads(json.dumps(data)))
    assert again.allow_wait and again.extras == plan.extras
    del data["allow_wait"]
    ok, problem = check_plan(inst, data)
    assert not ok and "allow_wait" in problem


#: The README's cells.json: two robots down the sides of the 4x4 grid.
CELLS = make_instance(grid(4, 4), [0, 3], [12, 15])
CELLS_PATHS = [[0, 4, 8, 12], [3, 7, 11, 15]]


@pytest.mark.parametrize("claims, words", [
    # the hostile partial plan: every figure false, and a status of a colliding plan
    ({"makespan": 99, "sum_of_costs": 1, "makespan_lower_bound": 99, "status": "collisions"},
     "makespan_lower_bound is 99"),
    ({"makespan": 99}, "makespan is 99"),
    ({"sum_of_costs": 1}, "sum_of_costs is 1"),
    ({"status": "collisions"}, "status is 'collisions'"),
    ({"status": "banana"}, "status is 'banana', not one of"),
    ({"loss": 3}, "loss is 3"),
    ({"lower_bound": 5}, None),  # a lower_bound makes it a full plan: malformed then
    ({"makespan": "3"}, "makespan is '3', not an integer"),
    ({"makespan_lower_bound": True}, "makespan_lower_bound is True, not an integer"),
])
def test_a_partial_plan_has_every_stated_figure_verified(claims, words):
    data = {"paths": CELLS_PATHS, **claims}
    if words is None:
        with pytest.raises(PlanError):
            check_plan(CELLS, data)
        return
    ok, problem = check_plan(CELLS, data)
    assert not ok and words in problem, problem
    right = {"paths": CELLS_PATHS, "makespan": 3, "sum_of_costs": 6, "loss": 0,
             "makespan_lower_bound": 3, "status": "ok"}
    assert check_plan(CELLS, right) == (True, "")


@pytest.mark.parametrize("key, value, words", [
    ("loss", "0", "loss is '0', not an integer"),
    ("loss", 1, "loss is 1 but the edges travelled (6) less the MDTA total (6) are 0"),
    ("sum_of_costs", 6.0, "sum_of_costs is 6.0, not an integer"),
    ("total_distance", 7, "total_distance is 7"),
])
def test_a_full_plan_names_a_false_or_mistyped_figure(key, value, words):
    data = solve(CELLS, "mdta").to_json()
    assert check_plan(CELLS, data) == (True, "")
    ok, problem = check_plan(CELLS, {**data, key: value})
    assert not ok and words in problem, problem


def _crossing():
    """Two robots that cross the centre of a star at t = 1 (a vertex collision)."""
    inst = make_instance(from_edges(5, [(0, 1), (0, 2), (0, 3), (0, 4)]), [1, 2], [3, 4])
    return inst, solve(inst, "mdta").to_json()


@pytest.mark.parametrize("pairs, words", [
    ([[0, 1], [0, 1]], "names robots 0 and 1 twice"),
    ([[0, 1], [1, 0]], "names robots 0 and 1 twice ([0, 1] and [1, 0])"),
    ([[1, 0], [1, 0]], "twice"),
    ([[0, 0]], "not two robots"),
    ([[0, 5]], "not two robots"),
])
def test_collisions_naming_a_pair_twice_or_a_bad_pair_fail_without_a_traceback(pairs, words):
    inst, data = _crossing()
    assert data["collisions"] == [[0, 1]]
    ok, problem = check_plan(inst, data)
    assert not ok and "collide" in problem  # the plan is honest but collides
    ok, problem = check_plan(inst, {**data, "collisions": pairs})
    assert not ok and words in problem, problem


def test_a_plan_object_and_an_empty_path():
    plan = solve(CELLS, "mdta")
    assert check_plan(CELLS, plan) == (True, "")
    ok, problem = check_plan(CELLS, {"paths": [[], CELLS_PATHS[1]]})
    assert (ok, problem) == (False, "path of robot 0 is empty")
    ok, problem = check_plan(CELLS, {"assignment": [0, 1], "paths": [CELLS_PATHS[0], []]})
    assert (ok, problem) == (False, "path of robot 1 is empty")


@pytest.mark.parametrize("instance, plan", [(None, {"paths": CELLS_PATHS}), ("x.json", {}),
                                            (CELLS, None), (CELLS, "plan.json"), (CELLS, 5)])
def test_check_plan_refuses_what_is_no_instance_or_plan(instance, plan):
    with pytest.raises(PlanError):
        check_plan(instance, plan)
