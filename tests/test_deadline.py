"""deadline.py: work that a time limit may abandon.  Synchronised by events, never by sleeping:
a deadline already passed abandons work that blocks on an event, and a far one waits for it."""

import threading
import time

import pytest

from jaxmrta import deadline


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
