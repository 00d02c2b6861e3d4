"""The study runner's mechanics with a fake solver (tests/test_study_fake.py): every method on
the same deployments, resume without duplicates, errors recorded, a dying worker, kill -9
mid-run, and the Dask executor's rows equal to the local ones."""

import concurrent.futures
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from concurrent.futures.process import BrokenProcessPool

import pytest

import jaxmrta.study.runner as runner
from jaxmrta.study import Store, config_from_dict, run_study
from jaxmrta.study.store import COLUMN_NAMES, NONDETERMINISTIC

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

CFG = dict(name="mech", trials=6, roadmaps=["grid:6x6"], robots=[4, 6],
           methods=["mdta", "mdta+gm", "dec-mdta+gm"], rcom=[3, 8],
           solver="test_study_fake:fake_solve", chunk=2)


@pytest.fixture(autouse=True)
def _tests_on_path(monkeypatch):
    # Spawned workers inherit the environment: let them import the fake solver.
    path = os.environ.get("PYTHONPATH", "")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in (HERE, ROOT, path) if p))
    monkeypatch.setenv("JAXMRTA_STUDY_SOLVERS", "test_study_fake:fake_solve")
    if HERE not in sys.path:
        monkeypatch.syspath_prepend(HERE)


def deterministic(rows):
    keep = [c for c in COLUMN_NAMES if c not in NONDETERMINISTIC]
    return sorted(tuple(r[c] for c in keep) for r in rows)


def test_inline_study_resumes_and_records_errors(tmp_path):
    db = tmp_path / "m.sqlite"
    cfg = config_from_dict({**CFG, "options": {"mdta+gm": {"fail_mod": 4}}})
    res = run_study(cfg, db, executor="inline", progress=False)
    assert res.trials_run == 12 and res.trials_total == 12
    with Store(db) as store:
        rows = store.rows("mech")
    assert len(rows) == 12 * 4  # mdta, mdta+gm, dec-mdta+gm at two radii
    errors = [r for r in rows if r["status"] == "error"]
    assert errors and all(r["method"] == "mdta+gm" for r in errors)
    assert all("fake failure" in r["error"] for r in errors)
    assert res.errors == len(errors)
    # All methods and radii of a trial ran on the same deployment.
    by_trial = {}
    for r in rows:
        by_trial.setdefault((r["n_robots"], r["trial"]), set()).add((r["starts"], r["goals"]))
    assert all(len(v) == 1 for v in by_trial.values())
    ok = [r for r in rows if r["status"] == "ok"]
    assert all(r["loss"] == r["total_distance"] - r["lower_bound"] for r in ok)
    assert {r["rcom"] for r in rows if r["method"] == "dec-mdta+gm"} == {3.0, 8.0}
    assert all(json.loads(r["stats"])["custom_counter"] == 7 for r in ok)

    again = run_study(cfg, db, executor="inline", progress=False)
    assert again.trials_run == 0 and again.rows_written == 0
    more = run_study(cfg.with_trials(8), db, executor="inline", progress=False)
    assert more.trials_run == 4 and more.trials_done_before == 12
    with Store(db) as store:
        failed = {(r["n_robots"], r["trial"]) for r in store.rows("mech") if r["error"]}
    retried = run_study(cfg.with_trials(8), db, executor="inline", progress=False,
                        retry_errors=True)
    assert retried.trials_run == len(failed)  # the failures are deterministic: again
    with Store(db) as store:
        keys = [(r["config_hash"], r["method"], r["trial"]) for r in store.rows("mech")]
    assert len(keys) == len(set(keys)) == 16 * 4


def test_process_pool_and_dask_rows_equal_inline(tmp_path):
    from distributed import LocalCluster

    cfg = config_from_dict(CFG)
    run_study(cfg, tmp_path / "inline.sqlite", executor="inline", progress=False)
    run_study(cfg, tmp_path / "local.sqlite", executor="local", workers=2, progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                      dashboard_address=None) as cluster:
        # By address, as `jaxmrta study --executor dask --scheduler ADDRESS` connects.
        run_study(cfg, tmp_path / "dask.sqlite", executor="dask",
                  scheduler=cluster.scheduler_address, progress=False)
    rows = {}
    for name in ("inline", "local", "dask"):
        with Store(tmp_path / f"{name}.sqlite") as store:
            rows[name] = deterministic(store.rows("mech"))
    assert len(rows["inline"]) == 48
    assert rows["local"] == rows["inline"]
    assert rows["dask"] == rows["inline"]


def test_a_trial_that_kills_its_worker_is_recorded_and_the_rest_finish(tmp_path):
    base = {k: v for k, v in CFG.items() if k != "rcom"}
    cfg = config_from_dict({**base, "robots": [4], "methods": ["mdta"],
                            "options": {"mdta": {"die_mod": 5}}})
    res = run_study(cfg, tmp_path / "d.sqlite", workers=2, progress=False)
    with Store(tmp_path / "d.sqlite") as store:
        rows = store.rows("mech")
    assert len(rows) == 6
    died = [r for r in rows if r["status"] == "error"]
    killers = [r for r in rows if sum(json.loads(r["starts"])) % 5 == 0]
    assert {r["trial"] for r in died} == {r["trial"] for r in killers}
    assert died and all("worker process died" in r["error"] for r in died)
    assert res.errors == len(died)


class _DeathBreaksThePool:
    """A process pool stand-in, run in this process, in the order that is worst for the
    runner: a trial of ``killers`` kills "its worker" at the first wait it is in flight at
    and, as in a ``ProcessPoolExecutor``, every trial in flight with it fails with
    ``BrokenProcessPool``; any other trial is still running at that first wait and ends at
    the next one.  ``waits`` records the trials in flight at each wait."""

    def __init__(self, workers, killers):
        self.workers, self.killers = workers, set(killers)
        self.inflight, self.running, self.waits, self.restarts = {}, set(), [], 0

    def ready(self, timeout=None):
        return True

    def submit(self, fn, task):
        fut = concurrent.futures.Future()
        self.inflight[fut] = (fn, task)
        return fut

    def wait_any(self, futures, timeout=None):
        self.waits.append([task.trial for _, task in self.inflight.values()])
        if any(task.trial in self.killers for _, task in self.inflight.values()):
            done = list(self.inflight)
            for fut in done:
                fut.set_exception(BrokenProcessPool("a worker died"))
        else:
            done = [fut for fut in self.inflight if fut in self.running]
            for fut in done:
                fn, task = self.inflight[fut]
                fut.set_result(fn(task))
        for fut in done:
            del self.inflight[fut]
        self.running = set(self.inflight)
        return done

    @staticmethod
    def died(err):
        return isinstance(err, BrokenProcessPool)

    def restart(self):
        self.restarts += 1

    def close(self, terminate=False):
        pass


def test_a_trial_re_run_alone_after_a_worker_death_runs_alone(tmp_path, monkeypatch):
    # Trials 0-3 are in flight when trial 1 kills its worker; each is then re-run alone, the
    # last of them (trial 3, innocent) too, with no new trial sent beside it: had trial 4
    # (a killer) run beside it, trial 3 would have lost its worker and been recorded as a
    # killer.
    pool = _DeathBreaksThePool(2, killers={1, 4})
    monkeypatch.setattr(runner, "make_executor", lambda *args, **kwargs: pool)
    base = {k: v for k, v in CFG.items() if k != "rcom"}
    cfg = config_from_dict({**base, "robots": [4], "methods": ["mdta"]})
    res = run_study(cfg, tmp_path / "d.sqlite", executor="local", workers=2, progress=False)
    in_flight = [w for i, w in enumerate(pool.waits) if i == 0 or w != pool.waits[i - 1]]
    assert in_flight == [[0, 1, 2, 3], [0], [1], [2], [3], [4, 5], [4], [5]]
    assert pool.restarts == 4  # the two breaks and the two killers' lone deaths
    with Store(tmp_path / "d.sqlite") as store:
        rows = store.rows("mech")
    assert sorted(r["trial"] for r in rows) == list(range(6))
    died = {r["trial"] for r in rows if r["status"] == "error"}
    assert died == {1, 4} and res.errors == 2
    assert all("worker process died" in r["error"] for r in rows if r["status"] == "error")


def test_kill_9_mid_run_then_resume_completes_without_duplicates(tmp_path):
    config = tmp_path / "slow.toml"
    config.write_text(
        'name = "slow"\nchunk = 4\ntrials = 16\nroadmaps = ["grid:6x6"]\nrobots = [4]\n'
        'methods = ["mdta", "mdta+gm"]\nsolver = "test_study_fake:fake_solve"\n'
        '[options."mdta"]\nsleep = 0.25\n')
    db = tmp_path / "slow.sqlite"
    cmd = [sys.executable, "-m", "jaxmrta", "study", str(config), "--db", str(db),
           "--workers", "2", "--no-progress", "--no-figures"]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.time() + 60
        count = 0
        while time.time() < deadline and count < 6:
            time.sleep(0.2)
            if db.exists():
                try:
                    count = sqlite3.connect(db).execute("SELECT COUNT(*) FROM rows").fetchone()[0]
                except sqlite3.OperationalError:
                    count = 0
        assert proc.poll() is None, "the study finished before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)  # the runner and its workers, like kill -9
        proc.wait()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    with Store(db) as store:
        partial = store.count("slow")
    assert 6 <= partial < 32
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "already stored" in done.stdout
    with Store(db) as store:
        rows = store.rows("slow")
    keys = [(r["method"], r["trial"]) for r in rows]
    assert len(keys) == len(set(keys)) == 32
    assert all(r["status"] == "ok" for r in rows)


def test_the_groups_with_the_most_robots_are_sent_first(tmp_path):
    """Longest first: the largest groups' trials go out before the smaller ones (config order
    among equal sizes, trial order within a group), and every trial goes out once."""
    cfg = config_from_dict({"name": "order", "trials": 2, "seed": 0,
                            "roadmaps": ["grid:6x6", "grid:7x7"], "robots": [4, 8, 6],
                            "methods": ["mdta"], "semantics": "stay"})
    with Store(tmp_path / "o.sqlite") as store:
        tasks = list(runner._tasks(cfg, runner.plan_study(cfg, store), store,
                                   "owner", lambda n: None, 3))
    sent = [(len(t.starts), t.roadmap_spec, t.trial) for t in tasks]
    assert sent == [(n, spec, t) for n in (8, 6, 4) for spec in ("grid:6x6", "grid:7x7")
                    for t in (0, 1)]


def test_the_local_dask_cluster_s_workers_run_without_dask_s_trim_threshold(monkeypatch):
    """The LocalCluster that the dask executor starts keeps Dask's worker environment but for
    MALLOC_TRIM_THRESHOLD_ (worker_environ), which a variable of the parent does not bring
    back either; the parent's own environment and Dask's config are left as they were."""
    import dask

    from jaxmrta.study.executors import DaskExecutor, worker_environ

    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    configured = dict(dask.config.get("distributed.nanny.pre-spawn-environ"))
    assert "MALLOC_TRIM_THRESHOLD_" not in worker_environ()
    assert worker_environ() == {k: v for k, v in configured.items()
                                if k != "MALLOC_TRIM_THRESHOLD_"}
    ex = DaskExecutor(workers=1)
    try:
        seen = ex.client.run(lambda: (os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                                      os.environ.get("OMP_NUM_THREADS")))
    finally:
        ex.close()
    assert list(seen.values()) == [(None, str(configured.get("OMP_NUM_THREADS")))]
    assert dict(dask.config.get("distributed.nanny.pre-spawn-environ")) == configured
