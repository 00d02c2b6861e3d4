"""How a study starts: the executor the "auto" rule picks, pool workers started at once and
warmed up, and warm_up importing everything a trial's solvers would import on first use."""

import os
import pickle
import subprocess
import sys
import time

from jaxmrta.study import Store, config_from_dict
from jaxmrta.study.executors import LocalExecutor, make_executor
from jaxmrta.study.runner import AUTO_INLINE_RUNS, _tasks, choose_executor, plan_study
from jaxmrta.study.store import owner_id

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

#: Every method family once: each imports its own modules on first use.
ALL_METHODS = ["mdta", "mdta+gm", "mcta+gm", "mcta", "rmcta", "mdta+st", "dec-mdta+gm",
               "dec-mcta+gm", "dec-random+gm"]


def test_auto_runs_small_studies_inline_and_a_worker_count_asks_for_a_pool():
    assert choose_executor("auto", 9) == "inline"  # the 3-trial demo: 3 trials x 3 methods
    assert choose_executor("auto", AUTO_INLINE_RUNS) == "inline"
    assert choose_executor("auto", AUTO_INLINE_RUNS + 1) == "local"
    assert choose_executor("auto", 9, workers=2) == "local"
    for name in ("local", "inline", "dask"):
        assert choose_executor(name, 1) == name and choose_executor(name, 10**6) == name


def _record_pid(folder):
    with open(os.path.join(folder, str(os.getpid())), "w"):
        pass


def test_a_pool_starts_every_worker_at_once_and_warms_each(tmp_path):
    pool = make_executor("local", 2, warm=(_record_pid, (str(tmp_path),)))
    try:
        assert isinstance(pool, LocalExecutor)
        assert len(pool.pool._processes) == 2  # both started before any trial is sent
        pool.ready()
        procs = {str(p) for p in pool.pool._processes}
        deadline = time.monotonic() + 120
        while set(os.listdir(tmp_path)) != procs and time.monotonic() < deadline:
            time.sleep(0.1)
        assert set(os.listdir(tmp_path)) == procs  # each ran the warm-up once
    finally:
        pool.close()


def _sleep(seconds):
    time.sleep(seconds)


def test_a_terminated_pool_has_no_thread_left_to_close_its_pipes_later():
    """``close(terminate=True)`` while tasks run kills the workers and returns only once the
    pool's manager thread has ended: nothing of the pool touches its pipes after it (the
    process's exit closes them), and the tasks' futures are done."""
    for _ in range(3):
        pool = make_executor("local", 2)
        pool.ready(120)
        futures = [pool.submit(_sleep, 30) for _ in range(4)]
        time.sleep(0.2)
        manager = pool.pool._executor_manager_thread
        assert manager.is_alive()
        pool.close(terminate=True)
        assert not manager.is_alive()
        assert all(f.done() for f in futures)


WORKER = """
import pickle, sys
with open(sys.argv[1], "rb") as f:
    tasks = pickle.load(f)  # what a pool worker receives
from jaxmrta.study.trial import run_trial, warm_up
warm_up(tasks[0].solver, tasks[0].runs)
before = set(sys.modules)
for task in tasks:
    rows = run_trial(task)
    assert not [r for r in rows if r["status"] == "error"], rows
new = sorted(m for m in set(sys.modules) - before if m.split(".")[0] not in ("jax", "jaxlib"))
print(" ".join(new))
"""


def test_warm_up_imports_what_the_first_trial_would(tmp_path):
    """In a fresh interpreter that holds only what a worker unpickles, warm_up leaves the
    first trial of every method family nothing to import (jax's own lazy compile modules
    apart): no trial's solve_time holds an import."""
    cfg = config_from_dict({"name": "warm", "trials": 1, "seed": 0, "roadmaps": ["grid:6x6"],
                            "robots": [6], "methods": ALL_METHODS, "rcom": [4],
                            "semantics": "stay", "options": {"mdta+gm": {"allow_wait": True}}})
    with Store(tmp_path / "w.sqlite") as store:
        tasks = list(_tasks(cfg, plan_study(cfg, store), store, owner_id(), lambda n: None, 4))
    with open(tmp_path / "tasks.pkl", "wb") as f:
        pickle.dump(tasks, f)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT, os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, "-c", WORKER, str(tmp_path / "tasks.pkl")], env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == []
