"""A study's SIGTERM/SIGINT is raised only at the runner's checkpoints (jaxmrta.study.interrupts)."""

import signal
import subprocess
import sys
import types

import pytest

from jaxmrta.study import interrupts
from jaxmrta.study.interrupts import Guard, checkpoint


def _signal(sig=signal.SIGTERM):
    signal.raise_signal(sig)  # the Python-level handler has run when this returns


def test_a_signal_is_raised_at_the_next_checkpoint_only():
    with Guard() as guard:
        _signal()  # compiled work, spawning, a wait's locks: nothing is raised here
        assert guard.caught
        with pytest.raises(KeyboardInterrupt):
            checkpoint()
        checkpoint()  # raised once: the clean-up that follows is not interrupted again


def test_later_signals_do_nothing_during_the_clean_up():
    before = signal.getsignal(signal.SIGINT)  # SIG_IGN where pytest started in the background
    with Guard() as guard:
        _signal(signal.SIGINT)
        with pytest.raises(KeyboardInterrupt):
            checkpoint()
        _signal()
        _signal(signal.SIGINT)
        checkpoint()
        assert guard.caught
    assert signal.getsignal(signal.SIGINT) is before


def test_a_worker_spawned_after_the_signal_can_still_be_terminated():
    """The guard does not ignore the signals (``SIG_IGN`` is inherited across exec): a pool
    worker started between the signal and the next checkpoint keeps SIGTERM's default."""
    probe = "import signal; print(int(signal.getsignal(signal.SIGTERM)))"
    with Guard() as guard:
        _signal()
        out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
        assert guard.caught
        with pytest.raises(KeyboardInterrupt):
            checkpoint()
    assert out.stdout.strip() == str(int(signal.SIG_DFL)), out


def test_without_a_guard_nothing_is_deferred():
    checkpoint()
    assert interrupts._state == {"pending": False}


def test_the_runner_stops_at_its_next_wait(tmp_path):
    """run_study inline under a guard: a signal during a trial ends the study after that
    trial, with its row stored and the rest not run."""
    from jaxmrta.study import config_from_dict, run_study
    from jaxmrta.study.store import Store

    config = config_from_dict(dict(name="g", trials=6, roadmaps=["grid:4x4"], robots=[2],
                                   methods=["mdta"]))
    calls = []

    def trial(task):
        from jaxmrta.study.trial import run_trial

        calls.append(task.trial)
        if len(calls) == 2:
            _signal()
        return run_trial(task)

    db = tmp_path / "g.sqlite"
    with Guard() as guard:
        with pytest.raises(KeyboardInterrupt):
            run_study(config, db, executor="inline", progress=False, trial_fn=trial)
        assert guard.caught
    assert calls == [0, 1]
    with Store(db) as store:
        assert sorted(r["trial"] for r in store.rows("g")) == [0, 1]


def test_a_study_with_all_work_done_is_still_reported_interrupted(tmp_path, monkeypatch):
    """The CLI: a signal that comes after the last checkpoint still ends the run as
    interrupted."""
    from jaxmrta.cli import study as cli_study

    def run(config, args):
        _signal()
        return 0

    monkeypatch.setattr(cli_study, "_run_and_show", run)
    args = types.SimpleNamespace(db=str(tmp_path / "s.sqlite"), out=None)
    assert cli_study.run_and_show(types.SimpleNamespace(name="s"), args) == 130
