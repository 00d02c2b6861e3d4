"""A study's SIGTERM/SIGINT is raised only inside the runner's waits (jaxmrta.study.interrupts)."""

import os
import signal
import time
import types

import pytest

from jaxmrta.study import interrupts
from jaxmrta.study.interrupts import Guard, checkpoint, interruptible


def _signal(sig=signal.SIGTERM):
    os.kill(os.getpid(), sig)
    time.sleep(0.01)  # the handler runs at the next bytecode after delivery


def test_a_signal_outside_a_wait_is_raised_at_the_next_wait():
    with Guard() as guard:
        _signal()  # compiled work, spawning, the store: not interrupted here
        assert guard.caught
        with pytest.raises(KeyboardInterrupt):
            with interruptible():
                pytest.fail("the deferred interrupt must be raised on entering")


def test_a_signal_inside_a_wait_is_raised_at_once():
    with Guard() as guard:
        with pytest.raises(KeyboardInterrupt):
            with interruptible():
                _signal(signal.SIGINT)
                pytest.fail("not raised inside the wait")
        assert guard.caught
        checkpoint()  # raised once: the clean-up that follows is not interrupted again


def test_later_signals_are_ignored_during_the_clean_up():
    with Guard():
        with pytest.raises(KeyboardInterrupt):
            with interruptible():
                _signal()
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
        with interruptible():
            _signal()
            _signal(signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_inside_a_callback_from_jax_the_signal_waits_for_the_end_of_the_wait():
    guard = Guard()
    frame = types.SimpleNamespace(f_globals={"__name__": "jax._src.lib"})
    with guard:
        with pytest.raises(KeyboardInterrupt):
            with interruptible():
                guard._handler(signal.SIGTERM, frame)  # as if in JAX's gc callback
                reached = True
        assert reached and guard.caught


def test_without_a_guard_nothing_is_deferred():
    with interruptible():
        checkpoint()
    assert interrupts._state == {"open": False, "pending": False}


def test_a_study_with_all_work_done_is_still_reported_interrupted(tmp_path, monkeypatch):
    """The CLI: a signal that comes after the last wait still ends the run as interrupted."""
    from jaxmrta.cli import study as cli_study

    def run(config, args):
        _signal()
        return 0

    monkeypatch.setattr(cli_study, "_run_and_show", run)
    args = types.SimpleNamespace(db=str(tmp_path / "s.sqlite"), out=None)
    assert cli_study.run_and_show(types.SimpleNamespace(name="s"), args) == 130
