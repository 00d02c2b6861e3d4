"""status.py: the status vocabulary, the MCTA program's outcome, and the one rule that
combines the outcomes of a method's stages (diffrax's update_result)."""

import pytest

from jaxmrta.status import FAILURES, PLAN_STATUSES, MctaOutcome, Outcome, Status

OK = Outcome()
LIMIT = Outcome(Status.TIME_LIMIT, "stopped early")
FAIL = Outcome(Status.NO_COLLISION_FREE_PLAN, "gave up")
COLLIDE = Outcome(Status.COLLISIONS, "collide")


@pytest.mark.parametrize("this, later, expected", [
    (OK, OK, OK), (OK, LIMIT, LIMIT), (OK, FAIL, FAIL),
    (LIMIT, OK, LIMIT), (LIMIT, LIMIT, LIMIT), (LIMIT, FAIL, FAIL),
    (FAIL, OK, FAIL), (FAIL, LIMIT, FAIL), (FAIL, COLLIDE, FAIL), (COLLIDE, FAIL, COLLIDE),
])
def test_then_keeps_a_failure_and_lets_a_later_failure_replace_a_success(this, later, expected):
    assert this.then(later) == expected


def test_outcome_messages_and_string_statuses():
    assert Outcome("time_limit").status is Status.TIME_LIMIT
    assert OK.ok and OK.message == "" and not FAIL.ok
    assert FAIL.message == "gave up"
    assert Outcome(Status.COLLISIONS).message == Status.COLLISIONS.message
    assert Status.ERROR in FAILURES and Status.TIME_LIMIT not in FAILURES
    assert Status.ERROR not in PLAN_STATUSES


def test_mcta_outcome_values_are_the_stored_mcta_status():
    assert [str(o) for o in MctaOutcome] == ["optimal", "time_limit", "infeasible"]
    assert all(o.message for o in MctaOutcome)
