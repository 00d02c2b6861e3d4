"""The study pipeline: deployments -> per-trial tasks -> workers -> store.

1. For each group (roadmap, N) every trial's deployment is drawn
   (:func:`jaxmrta.study.deployments.sample_group`: goals once, robots re-deployed until
   their communication graph is connected for a decentralized study).
2. The trials that still miss a row are claimed in the store a few at a time
   (:meth:`Store.claim`: trials another study on the same database has stored or holds are
   skipped, ``chunk`` trials per claim, default twice the workers) and each becomes a
   :class:`~jaxmrta.study.trial.Task`: the deployment and its missing runs, nothing computed
   from them.
3. Each task goes to a worker (:mod:`jaxmrta.study.executors`), which computes what the
   task's methods need, each need once (:class:`~jaxmrta.study.trial.TrialSources`: the
   kernels' Evaluation for a method that needs the conflict graph, one breadth-first search
   per goal for the methods that need only trajectories, nothing for the decentralized
   methods; the code :func:`jaxmrta.solve` runs) and runs every missing method on it
   (:func:`jaxmrta.study.trial.run_trial`).  Memory therefore grows with one trial per
   worker, and a Dask worker builds its trial's tables where it runs.
4. The main process writes each finished trial's rows in one transaction (:class:`Store`).
5. Trials skipped because another study on the store held them are looked at again until
   each is stored: every :data:`CLAIM_POLL` seconds the runner claims them anew, which takes
   over the claims of an owner that died (its process gone from this host, or its heartbeat
   older than :data:`~jaxmrta.study.store.CLAIM_TTL`), and runs what it got.  A study thus
   ends with all its rows stored, by itself or by the other study.

A worker that dies takes its in-flight trials with it (a process pool fails every trial in
flight when any of its workers dies); they are re-run one at a time, each alone in the pool
with nothing sent beside it, and a trial whose worker dies while it runs alone is recorded as
an error.  A method that raises is recorded with its error; the study goes on.
"""

from __future__ import annotations

import collections
import dataclasses
import os
import time
from typing import NamedTuple

import numpy as np

from ..errors import ConfigError, JaxmrtaError
from ..limits import check_workers
from ..status import Status
from .config import Group, StudyConfig, check_solver
from .deployments import sample_group
from .executors import make_executor
from .interrupts import POLL, checkpoint
from .store import Store, owner_id
from .trial import Task, error_rows, one_line, resolve_solver, run_trial, warm_up

#: Seconds between looks at the trials another study on the same store holds.
CLAIM_POLL: float = 2.0

# -- the study ------------------------------------------------------------------------------

@dataclasses.dataclass
class StudyResult:
    """What :func:`run_study` did."""

    study: str
    db: str
    trials_total: int = 0
    trials_done_before: int = 0
    trials_run: int = 0
    trials_skipped: int = 0
    rows_written: int = 0
    errors: int = 0
    resamples: dict = dataclasses.field(default_factory=dict)
    elapsed: float = 0.0
    interrupted: bool = False
    config_hashes: tuple = ()


#: The ``"auto"`` executor runs a study inline (in the main process) when at most this many
#: runs (trial x method) are missing and no worker count is asked for, and in a local pool
#: otherwise: a pool worker's start (an interpreter, JAX, scipy and HiGHS imported) costs
#: about as much as 25 to 50 runs of the Chapter 6 methods (30-70 ms each), so below this a
#: pool cannot win back its start.
AUTO_INLINE_RUNS = 24


def _todo(config: StudyConfig, group, stored) -> dict:
    """``{trial: runs}``: the runs of ``group`` that miss a row in ``stored``."""
    todo = {}
    for t in range(config.trials):
        missing = tuple(r for r in group.runs if (r.config_hash, r.method, t) not in stored)
        if missing:
            todo[t] = missing
    return todo


class PlannedGroup(NamedTuple):
    """One group's deployments and missing runs (:func:`plan_study`).

    Attributes:
      group: the (roadmap, N) group of the study.
      starts, goals: ``int32[trials, N]`` every trial's deployment.
      resamples: ``int[trials]`` the re-deployments each trial's connectivity took.
      todo: ``{trial: runs}``, each trial that misses a row and the runs it misses.
    """

    group: Group
    starts: np.ndarray
    goals: np.ndarray
    resamples: np.ndarray
    todo: dict


def plan_study(config: StudyConfig, store: Store) -> list[PlannedGroup]:
    """Deployments and missing runs per group, one :class:`PlannedGroup` each."""
    stored = store.done_keys(config.name)
    out = []
    for group in config.groups():
        roadmap = config.roadmap(group.roadmap_spec)
        starts, goals, resamples = sample_group(config, roadmap, group.n_robots,
                                                group.roadmap_spec)
        out.append(PlannedGroup(group, starts, goals, resamples, _todo(config, group, stored)))
    return out


def choose_executor(executor: str, missing_runs: int, workers: int | None = None) -> str:
    """The executor a study runs on: ``executor`` itself, or for ``"auto"`` ``"inline"`` when
    at most :data:`AUTO_INLINE_RUNS` runs are missing and ``workers`` is not given (a worker
    count asks for a pool), else ``"local"``."""
    if executor != "auto":
        return executor
    small = missing_runs <= AUTO_INLINE_RUNS and workers is None
    return "inline" if small else "local"


def _tasks(config: StudyConfig, planned, store: Store, owner: str, skipped, size: int):
    """Tasks claimed in the store ``size`` trials at a time, the groups with the most robots
    first (a stable sort: config order among equal sizes), each group's in trial order.  The
    largest trials take longest; sent first, they leave the short ones to fill the workers'
    last minutes, instead of one long trial running alone at the end (the longest-first rule
    of list scheduling).  ``skipped(n)`` hears of trials left out because another study
    stored or holds all their runs.  A task holds the deployment only: each worker computes
    what its methods need."""
    for group, starts, goals, resamples, todo in sorted(planned,
                                                        key=lambda p: -p.group.n_robots):
        trials = sorted(todo)
        roadmap = config.roadmap(group.roadmap_spec)
        for lo in range(0, len(trials), size):
            batch = trials[lo:lo + size]
            keys = [(r.config_hash, r.method, t) for t in batch for r in todo[t]]
            mine = store.claim(config.name, keys, owner)
            runs = {t: tuple(r for r in todo[t] if (r.config_hash, r.method, t) in mine)
                    for t in batch}
            if any(not runs[t] for t in batch):
                skipped(sum(not runs[t] for t in batch))
            for t in batch:
                if runs[t]:
                    yield Task(
                        study=config.name, trial=t, roadmap_spec=group.roadmap_spec,
                        roadmap=roadmap, starts=starts[t], goals=goals[t],
                        resamples=int(resamples[t]), runs=runs[t], semantics=config.semantics,
                        seed=config.seed, time_limit=config.time_limit, solver=config.solver,
                        scenario=config.scenario(group.roadmap_spec, t),
                        keep_plans=config.keep_plans,
                    )


def check_outputs(out: str | os.PathLike, db: str | os.PathLike) -> None:
    """Refuse, before any trial runs, an output folder (report, figures) or a database that
    cannot be written: one-line :class:`~jaxmrta.errors.JaxmrtaError`."""
    out = os.fspath(out)
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as err:
        raise JaxmrtaError(f"cannot create the output folder {out!r}: {err.strerror}") from None
    probe = os.path.join(out, f".jaxmrta-write-test-{os.getpid()}")
    try:
        with open(probe, "w", encoding="utf-8"):
            pass
        os.remove(probe)
    except OSError as err:
        raise JaxmrtaError(f"cannot write into the output folder {out!r}: {err.strerror}") from None
    Store(db).close()  # creates or opens the store for writing, or a one-line error


def run_study(config: StudyConfig, db: str | os.PathLike, *, workers: int | None = None,
              executor: str = "auto", scheduler=None, progress: bool = True,
              retry_errors: bool = False, trial_fn=run_trial) -> StudyResult:
    """Run (or resume) a study into the SQLite database ``db``.

    The executor starts before the deployments are drawn: pool workers start once, import
    what the study's methods need (:func:`~jaxmrta.study.trial.warm_up`) while the main
    process draws the deployments, and serve every trial; the progress bar's
    clock starts with the first trial.

    Args:
      config: the study.
      db: the database path (created if needed).
      workers: worker processes (default: the machine's CPU count; at most
        :data:`~jaxmrta.limits.MAX_WORKERS_PER_CPU` per CPU), and never more than the runs
        missing.
      executor: ``"auto"`` (the default, :func:`choose_executor`: inline for a study of at
        most :data:`AUTO_INLINE_RUNS` missing runs when ``workers`` is not given, else
        local), ``"local"`` (a process pool), ``"dask"``, or ``"inline"`` (the main process).
      scheduler: for ``"dask"``: an address, a ``distributed.Client``, or ``None`` for a
        local cluster.
      progress: show a tqdm progress bar (trials per second, time left) on stderr.
      retry_errors: forget the study's error rows first, so those trials run again.
      trial_fn: the per-trial function (picklable; :func:`run_trial` by default).
    """
    t_start = time.perf_counter()
    if workers is not None:
        check_workers(workers, ConfigError)
    asked, workers = workers, workers or os.cpu_count() or 1
    if executor not in ("auto", "local", "dask", "inline"):
        raise ConfigError(f"unknown executor {executor!r}: use 'auto', 'local', 'dask' or 'inline'")
    check_solver(config.solver)
    resolve_solver(config.solver)  # fail early, in the main process
    store = Store(db)
    pool = None
    owner = owner_id()
    stop_beat = store.keep_claims_alive(owner)
    try:
        if retry_errors:
            store.delete_errors(config.name)
        groups = config.groups()
        stored = store.done_keys(config.name)
        missing = sum(len(runs) for g in groups for runs in _todo(config, g, stored).values())
        kind = choose_executor(executor, missing, asked)
        # A Dask scheduler is reached before the deployments are drawn: a bad address fails
        # fast; pool workers start now and import while the deployments are drawn.
        if missing or kind == "dask":
            warm = (warm_up, (config.solver, tuple(r for g in groups for r in g.runs)))
            pool = make_executor(kind, max(1, min(workers, missing)), scheduler, warm)
        planned = plan_study(config, store)
        checkpoint()
        hashes = [r.config_hash for p in planned for r in p.group.runs]
        store.register_study(config.name, config.to_json(), hashes)
        result = StudyResult(study=config.name, db=os.fspath(db))
        result.trials_total = config.trials * len(planned)
        result.trials_run = sum(len(p.todo) for p in planned)
        result.trials_done_before = result.trials_total - result.trials_run
        result.resamples = {f"{p.group.roadmap_spec} N={p.group.n_robots}": int(p.resamples.sum())
                            for p in planned}
        result.config_hashes = tuple(hashes)
        if result.trials_run:
            pool, handed = None, pool  # _execute closes it
            _execute(config, store, planned, result, handed, progress, trial_fn, owner)
        while result.trials_skipped:
            left = _take_over(config, store, result, owner)
            if left is None:
                break
            runs_left = sum(len(runs) for p in left for runs in p.todo.values())
            pool = make_executor(kind, max(1, min(workers, runs_left)), scheduler)
            pool, handed = None, pool
            _execute(config, store, left, result, handed, progress, trial_fn, owner)
    finally:
        if pool is not None:
            pool.close()
        stop_beat.set()
        try:
            store.release(owner)
        finally:
            store.close()
    result.elapsed = time.perf_counter() - t_start
    return result


def _take_over(config, store, result, owner):
    """The skipped trials still missing a row, once some can be claimed (their owner died
    or released them), as :func:`plan_study` gives them; ``None`` when every one is stored.
    Waits :data:`CLAIM_POLL` seconds between looks while live owners hold them all; the
    trials counted in ``result.trials_skipped`` are then those the other study stored."""
    while True:
        planned = plan_study(config, store)
        checkpoint()
        left = sum(len(p.todo) for p in planned)
        if not left:
            return None
        held = store.held_by_others(config.name, owner)
        if any((r.config_hash, r.method, t) not in held
               for p in planned for t, runs in p.todo.items() for r in runs):
            result.trials_skipped = max(result.trials_skipped - left, 0)
            result.trials_run += left
            return planned
        for _ in range(max(1, round(CLAIM_POLL / POLL))):
            checkpoint()
            time.sleep(POLL)


def _rows_of(fut, task, isolated: bool, pool) -> tuple[list | None, bool]:
    """The rows of a finished trial and whether its worker died.  A trial whose worker died
    while others ran beside it gives ``None`` (it is re-run alone); run alone, it gives an
    error row, as does a trial that raised."""
    try:
        return fut.result(), False
    except KeyboardInterrupt:
        raise
    except BaseException as err:  # noqa: BLE001
        if not pool.died(err):
            return error_rows(task, one_line(err)), False
        if not isolated:
            return None, True
        return error_rows(task, "worker process died while running this trial"), True


def _execute(config, store, planned, result, pool, progress, trial_fn, owner):
    """Run the tasks of ``planned`` on the executor ``pool`` and store their rows, behind a
    progress bar (``progress``).

    Tasks are claimed in ``store`` as they are needed (:func:`_tasks`, ``config.chunk`` or
    twice the workers at a time, under the claim owner ``owner``; trials another study holds
    count in ``result.trials_skipped``) and kept ``max(2 * pool.workers, 2)`` in flight, each
    run as ``trial_fn(task) -> rows`` in a worker.  Each finished trial's rows are written in
    one transaction and counted in ``result`` (``rows_written``, ``errors``).  When a worker
    dies, the executor is restarted once nothing is in flight; the tasks that were in flight
    become suspects, re-run one at a time, and a suspect is recorded as an error when its
    worker dies while it runs alone (:func:`_rows_of`); a task the broken executor refused is sent
    again.  Between waits of :data:`~jaxmrta.study.interrupts.POLL` seconds, and after the
    finished trials are stored, it passes an interrupt checkpoint
    (:func:`~jaxmrta.study.interrupts.checkpoint`); an interrupt or an error sets
    ``result.interrupted``, kills the workers and propagates."""
    from tqdm import tqdm

    def skipped(n):
        result.trials_skipped += n
        result.trials_run -= n
        bar.update(n)

    limit = max(2 * pool.workers, 2)
    tasks = _tasks(config, planned, store, owner, skipped, config.chunk or limit)
    inflight: dict = {}
    suspects: collections.deque = collections.deque()  # in flight when a worker died
    unsent: collections.deque = collections.deque()  # drawn, not sent: the first, or refused

    def submit(task, isolated):
        nonlocal broken
        try:
            inflight[pool.submit(trial_fn, task)] = (task, isolated)
        except Exception as err:
            if not pool.died(err):
                raise
            broken = True
            (suspects if isolated else unsent).appendleft(task)

    bar = tqdm(total=result.trials_total, initial=result.trials_done_before, unit="trial",
               desc=config.name, disable=not progress, dynamic_ncols=True, smoothing=0.05)
    exhausted = broken = False
    try:
        # The first trials are claimed while the workers start; the bar's clock then
        # restarts, so that its rate and time left count trials only.
        first = next(tasks, None)
        if first is not None:
            unsent.append(first)
        while not pool.ready(POLL):
            checkpoint()
        bar.unpause()
        while True:
            if not broken:
                if suspects or any(isolated for _, isolated in inflight.values()):
                    # A suspect runs alone, the last one too: nothing is sent beside it.
                    if suspects and not inflight:
                        submit(suspects.popleft(), True)
                else:
                    while not broken and len(inflight) < limit:
                        task = unsent.popleft() if unsent else next(tasks, None)
                        if task is None:
                            exhausted = True
                            break
                        submit(task, False)
            if not inflight:
                if broken:
                    pool.restart()
                    broken = False
                    continue
                if exhausted and not suspects and not unsent:
                    break
                continue
            for fut in pool.wait_any(inflight, POLL):
                task, isolated = inflight.pop(fut)
                rows, died = _rows_of(fut, task, isolated, pool)
                broken = broken or died
                if rows is None:
                    suspects.append(task)
                    continue
                result.rows_written += store.write(rows)
                result.errors += sum(r.get("status") == Status.ERROR for r in rows)
                bar.update(1)
                if result.errors:
                    bar.set_postfix(errors=result.errors, refresh=False)
            checkpoint()  # after the finished trials are stored
    except BaseException:
        result.interrupted = True
        bar.close()
        pool.close(terminate=True)
        raise
    bar.close()
    pool.close()
