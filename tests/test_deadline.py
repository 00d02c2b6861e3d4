"""Bounded calls: ``within`` answers at its deadline with the work's last offer, and
``solve(..., time_limit=)`` returns while a stage that never looks at the clock is still
running (each slow stage here blocks on an event that the test sets only afterwards: solve
cannot have waited for it)."""

import threading
import time

import numpy as np
import pytest

import jaxmrta
import jaxmrta.methods.assignment as assignment
import jaxmrta.methods.planning as planning
import jaxmrta.methods.registry as registry
from jaxmrta import check_plan, deadline, make_instance, solve
from jaxmrta.inputs.roadmap import grid
from jaxmrta.status import Status


def test_within_returns_the_value_or_the_error_of_work_that_ends():
    call = deadline.within(float("inf"), lambda: 7)
    assert call.finished and call.result() == 7

    def fails():
        raise ValueError("inside")

    call = deadline.within(float("inf"), fails)
    with pytest.raises(ValueError, match="inside"):
        call.result()


def test_within_answers_with_the_last_offer_and_stage_of_work_that_blocks():
    release, offered = threading.Event(), threading.Event()

    def work():
        deadline.stage("in the first stage")
        deadline.offer(lambda: "first")
        deadline.offer(lambda: "second")
        deadline.stage("in the second stage")
        offered.set()
        release.wait(30)
        return "late"

    blocked = deadline.within(0.0, work)  # a deadline already passed: answers at once
    try:
        assert not blocked.finished
        assert offered.wait(30)
        assert blocked.best() == "second" and blocked.stage == "in the second stage"
        assert deadline.pending()
    finally:
        release.set()
    deadline.wait_pending()
    assert not deadline.pending()


def test_offer_and_stage_outside_a_bounded_call_do_nothing():
    deadline.offer(lambda: 1)
    deadline.stage("nowhere")


def _colliding_instance():
    rng = np.random.default_rng(19)  # MDTA collides: MCTA solves programs
    return make_instance(grid(6, 6), rng.permutation(36)[:12].tolist(),
                         rng.permutation(36)[:12].tolist())


def _blocking(release: threading.Event, entered: list):
    def stage(*args, **kwargs):
        entered.append(True)
        release.wait(30)
        raise AssertionError("solve waited for the abandoned stage")

    return stage


@pytest.mark.parametrize("method", ["mcta", "mcta+gm"])
def test_a_blocked_mcta_program_gives_mdtas_trajectories(monkeypatch, method):
    import jaxmrta.assign.mcta as mcta

    release, entered = threading.Event(), []
    monkeypatch.setattr(mcta, "solve_mcta", _blocking(release, entered))
    inst = _colliding_instance()
    try:
        plan = solve(inst, method, time_limit=0.05)
    finally:
        release.set()
    mdta = solve(inst, "mdta")
    assert entered and plan.status is Status.TIME_LIMIT and "MCTA's program" in plan.reason
    assert plan.method == method
    assert (plan.assignment, plan.paths) == (mdta.assignment, mdta.paths)
    assert (plan.lower_bound, plan.makespan_lower_bound) == \
        (mdta.lower_bound, mdta.makespan_lower_bound)
    assert check_plan(inst, plan)[0] == plan.collision_free
    assert plan.stats["wall_time"] > 0 and "evaluation_time" in plan.stats
    assert plan.stats["initial_collisions"] == len(plan.collisions) > 0


@pytest.mark.parametrize("method", ["mcta", "mcta+gm"])
def test_a_blocked_mcta_program_gives_the_best_assignment_it_had_found(monkeypatch, method):
    """MCTA blocked after telling ``on_better`` of a collision-free assignment (MCTA's own
    optimum): the plan at the time limit is that assignment's, not MDTA's."""
    import jaxmrta.assign.mcta as mcta

    inst = _colliding_instance()
    best = solve(inst, "mcta")  # also compiles what the bounded calls below evaluate
    assert best.collision_free and best.assignment != solve(inst, "mdta").assignment
    release, entered = threading.Event(), []

    def tells_then_blocks(*args, on_better=None, **kwargs):
        on_better(np.array(best.assignment))
        entered.append(True)
        release.wait(30)
        raise AssertionError("solve waited for the abandoned stage")

    monkeypatch.setattr(mcta, "solve_mcta", tells_then_blocks)
    try:
        plan = solve(inst, method, time_limit=1.0)
    finally:
        release.set()
    assert entered and plan.status is Status.TIME_LIMIT and "best assignment" in plan.reason
    assert (plan.assignment, plan.paths) == (best.assignment, best.paths)
    assert plan.collision_free and check_plan(inst, plan) == (True, "")


def test_a_blocked_graph_modification_gives_the_initial_trajectories(monkeypatch):
    release, entered = threading.Event(), []
    monkeypatch.setattr(planning, "modify_graphs", _blocking(release, entered))
    inst = _colliding_instance()
    try:
        plan = solve(inst, "mdta+gm", time_limit=0.05)
    finally:
        release.set()
    mdta = solve(inst, "mdta")
    assert entered and plan.status is Status.TIME_LIMIT
    assert "graph modification" in plan.reason
    assert (plan.assignment, plan.paths) == (mdta.assignment, mdta.paths)


@pytest.mark.parametrize(("module", "name", "stage"), [
    (registry, "goal_tables", "while the distance tables were computed"),
    (assignment, "assign", "while the initial assignment was computed"),
])
def test_a_blocked_stage_before_any_assignment_is_a_time_limit_error(monkeypatch, module, name,
                                                                      stage):
    release, entered = threading.Event(), []
    monkeypatch.setattr(module, name, _blocking(release, entered))
    try:
        with pytest.raises(jaxmrta.TimeLimitError) as err:
            solve(_colliding_instance(), "mdta+gm", time_limit=0.05)
    finally:
        release.set()
    assert entered
    assert str(err.value) == f"the time limit passed {stage} (limit 0.05 s): no plan"


def test_without_a_time_limit_the_call_runs_in_the_callers_thread(monkeypatch):
    threads = []
    real = planning.modify_graphs

    def spy(*args, **kwargs):
        threads.append(threading.current_thread())
        return real(*args, **kwargs)

    monkeypatch.setattr(planning, "modify_graphs", spy)
    solve(_colliding_instance(), "mdta+gm")
    solve(_colliding_instance(), "mdta+gm", time_limit=1e300)  # beyond a thread's wait
    assert threads[0] is threading.main_thread() and threads[1] is not threading.main_thread()


def test_under_the_makespan_objective_the_offered_assignment_keeps_its_bound(monkeypatch):
    """MCTA blocked under ``objective="makespan"``: the plan is the bottleneck assignment's
    (every distance within ``b + slack``), not MDTA's."""
    import jaxmrta.assign.mcta as mcta

    release, entered = threading.Event(), []
    monkeypatch.setattr(mcta, "solve_mcta", _blocking(release, entered))
    inst = _colliding_instance()
    try:
        plan = solve(inst, "mcta+gm", time_limit=0.05, objective="makespan", slack=0)
    finally:
        release.set()
    expected = solve(inst, "mdta", objective="makespan", slack=0)
    assert entered and plan.status is Status.TIME_LIMIT and "makespan" in plan.reason
    assert plan.assignment == expected.assignment
    assert max(len(p) - 1 for p in plan.paths) == plan.makespan_lower_bound


def test_a_blocked_fallback_gives_graph_modifications_trajectories(monkeypatch):
    """Graph modification stopped short (here: after no iteration), the fallback blocked:
    the plan is graph modification's own trajectories, with waits allowed."""
    import jaxmrta.paths.waiting as waiting

    release, entered = threading.Event(), []
    monkeypatch.setattr(waiting, "plan_with_waits", _blocking(release, entered))
    inst = _colliding_instance()
    try:
        plan = solve(inst, "mdta+gm", time_limit=0.05, allow_wait=True, max_iterations=0)
    finally:
        release.set()
    assert entered and plan.status is Status.TIME_LIMIT and "fallback" in plan.reason
    assert plan.allow_wait and check_plan(inst, plan)[0] == plan.collision_free


# -- before(): work that a time limit may abandon (events, never sleeping) --------------------


@pytest.fixture
def release():
    """An event that blocked work waits on; set (and abandoned work joined) at the end, so no
    test leaves a thread running."""
    event = threading.Event()
    yield event
    event.set()
    deadline.wait_pending()


def test_no_deadline_runs_the_work_in_the_callers_thread():
    caller = threading.get_ident()
    assert deadline.before(None, threading.get_ident) == caller


def test_a_far_deadline_returns_the_value_computed_in_a_worker_thread():
    caller = threading.get_ident()
    assert deadline.before(time.perf_counter() + 600, threading.get_ident) != caller
    assert deadline.before(time.perf_counter() + 600, lambda: [1, 2]) == [1, 2]
    assert deadline.before(time.perf_counter() + 600, lambda: None) is None


@pytest.mark.parametrize("limit", [None, 600])
def test_an_exception_of_the_work_is_raised_in_the_caller(limit):
    class Boom(RuntimeError):
        pass

    err = Boom("inside")

    def work():
        raise err

    when = None if limit is None else time.perf_counter() + limit
    with pytest.raises(Boom) as caught:
        deadline.before(when, work)
    assert caught.value is err


def test_a_passed_deadline_abandons_the_work_and_it_finishes_in_the_background(release):
    started, finished = threading.Event(), threading.Event()

    def work():
        started.set()
        release.wait()
        finished.set()
        return "late"

    assert deadline.before(time.perf_counter() - 1.0, work) is None
    assert started.wait(60)  # it was started, and is still running
    assert deadline.pending() and not finished.is_set()
    release.set()
    deadline.wait_pending()  # joins it
    assert finished.is_set() and not deadline.pending()


def test_pending_forgets_abandoned_work_once_it_has_ended(release):
    workers, started = [], threading.Event()

    def work():
        workers.append(threading.current_thread())
        started.set()
        release.wait()

    assert deadline.before(time.perf_counter() - 1.0, work) is None
    assert deadline.pending()
    release.set()
    assert started.wait(60)
    workers[0].join(60)
    assert not workers[0].is_alive() and not deadline.pending()


def test_wait_pending_with_nothing_abandoned_returns_at_once():
    deadline.wait_pending()
    assert not deadline.pending()
