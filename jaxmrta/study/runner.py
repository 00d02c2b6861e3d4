"""The study pipeline: deployments -> device kernels -> per-trial CPU solvers -> store.

1. For each group (roadmap, N) every trial's deployment is drawn with
   :func:`jaxmrta.kernels.sample_deployments`, from ``fold_in(fold_in(key(seed), N), attempt)``
   at trial index ``t``: trial ``t`` is the same whatever ``trials``, chunk or executor, and all
   methods (and all radii) of the group share it.  A decentralized study re-draws (``attempt``
   + 1) each deployment whose robots' communication graph at the smallest radius is not
   connected (Section 6.2), and counts the re-draws (``resamples``).
2. The trials that still miss a row are evaluated on the device in chunks
   (:func:`jaxmrta.kernels.iter_evaluate`: D, paths, A).
3. Each trial, with its host copy of the evaluation, goes to a worker (a spawn-started
   process pool, or a Dask cluster) that runs every missing method on it (:func:`run_trial`).
4. The main process writes each finished trial's rows in one transaction (:class:`Store`).

A worker that dies takes its in-flight trials with it; they are re-run one at a time, and a
trial that kills its worker alone is recorded as an error.  A method that raises is recorded
with its error; the study goes on.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import dataclasses
import importlib
import multiprocessing
import os
import signal
import socket
import time
import traceback

import numpy as np

from ..errors import ConfigError
from ..roadmap import Roadmap
from ..types import Evaluation
from .config import Run, StudyConfig
from .store import MEASURES, Store

#: Deployments drawn per trial at most before a study gives up on a connected one.
MAX_ATTEMPTS = 10_000


# -- deployments ---------------------------------------------------------------------------

def communication_connected(coords: np.ndarray, starts: np.ndarray, rcom: float) -> bool:
    """Whether robots at ``starts`` form a connected communication graph.

    Robots ``i`` and ``k`` communicate when the Euclidean distance between their vertices'
    coordinates is at most ``rcom`` (Section 5.1); CBAA needs this graph connected.  The rule
    is the decentralized simulation's own (:func:`jaxmrta.decentral.comm.neighbourhoods`), so a
    deployment accepted here is one CBAA accepts.
    """
    from ..decentral.comm import components, neighbourhoods

    starts = np.asarray(starts)
    nbrs = neighbourhoods(coords, starts, np.ones(len(starts), dtype=bool), rcom)
    return len(components(nbrs)) == 1


def sample_group(config: StudyConfig, roadmap: Roadmap, n_robots: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Deployments of one group: ``starts, goals: int32[T, N]`` and ``resamples: int[T]``.

    Attempt ``a`` of trial ``t`` is ``sample_deployments(fold_in(base, a), ...)[t]`` with
    ``base = fold_in(key(seed), N)``; a decentralized study keeps the first attempt whose
    communication graph is connected at :attr:`StudyConfig.resample_rcom`.
    """
    import jax

    from ..kernels import sample_deployments

    T = config.trials
    base = jax.random.fold_in(jax.random.key(config.seed), n_robots)
    R = config.resample_rcom
    starts = goals = None
    resamples = np.zeros(T, np.int64)
    todo = np.arange(T)
    for attempt in range(MAX_ATTEMPTS):
        s, g = sample_deployments(jax.random.fold_in(base, attempt), roadmap, n_robots, T,
                                  disjoint=config.disjoint)
        s, g = np.asarray(s), np.asarray(g)
        if starts is None:
            starts, goals = s.copy(), g.copy()
        else:
            starts[todo], goals[todo] = s[todo], g[todo]
        resamples[todo] = attempt
        if R is None:
            break
        ok = np.array([communication_connected(roadmap.coords, starts[t], R) for t in todo], bool)
        todo = todo[~ok]
        if todo.size == 0:
            break
    else:
        raise ConfigError(
            f"no connected deployment of {n_robots} robots at R_com = {R} found in "
            f"{MAX_ATTEMPTS} draws for trial {int(todo[0])}: use a larger radius or more robots")
    return starts.astype(np.int32), goals.astype(np.int32), resamples


# -- one trial ------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class Task:
    """Everything a worker needs for one trial: the deployment, its evaluation, the runs."""

    study: str
    trial: int
    roadmap_spec: str
    roadmap: Roadmap
    starts: np.ndarray
    goals: np.ndarray
    resamples: int
    evaluation: Evaluation  # host numpy arrays, no batch axis
    runs: tuple[Run, ...]
    semantics: str
    seed: int
    time_limit: float | None
    solver: str


def mdta_collisions(evaluation: Evaluation) -> int:
    """Colliding robot pairs of the MDTA assignment (``linear_sum_assignment`` on D, eq. B.1).

    The x axis of Figure 6.3; computed once per trial, whatever methods the study runs.
    """
    from scipy.optimize import linear_sum_assignment

    D, A = np.asarray(evaluation.D), np.asarray(evaluation.A)
    rows, cols = linear_sum_assignment(D)
    phi = np.empty(len(rows), np.int64)
    phi[rows] = cols
    N = len(phi)
    hit = A[np.arange(N)[:, None], phi[:, None], np.arange(N)[None, :], phi[None, :]]
    return int(np.triu(hit, 1).sum())


def resolve_solver(path: str):
    module, _, attr = path.partition(":")
    try:
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as err:
        raise ConfigError(f"cannot load solver {path!r}: {err}") from None
    return obj


def _plan_measures(plan) -> dict:
    stats = dict(getattr(plan, "stats", {}) or {})
    collisions = plan.collisions
    row = {
        "status": plan.status,
        "reason": getattr(plan, "reason", "") or None,
        "total_distance": int(plan.total_distance),
        "collision_free": bool(plan.collision_free),
        "collisions": collisions if isinstance(collisions, int | np.integer) else len(collisions),
        "lower_bound": int(plan.lower_bound),
        "loss": int(plan.loss),
    }
    for name, _ in MEASURES:
        if name not in row and name in stats:
            row[name] = stats.pop(name)
    row["stats"] = {k: v for k, v in stats.items() if isinstance(v, int | float | str | bool)} or None
    return row


def run_trial(task: Task) -> list[dict]:
    """Run every method of ``task`` on its deployment; one row per run, errors included."""
    from ..instance import make_instance

    solve = resolve_solver(task.solver)
    base = {
        "study": task.study, "trial": task.trial, "roadmap": task.roadmap_spec,
        "n_robots": int(len(task.starts)), "semantics": task.semantics, "seed": task.seed,
        "resamples": task.resamples, "starts": task.starts.tolist(), "goals": task.goals.tolist(),
        "host": socket.gethostname(), "pid": os.getpid(),
    }
    instance = make_instance(task.roadmap, task.starts.tolist(), task.goals.tolist())
    base["mdta_collisions"] = mdta_collisions(task.evaluation)
    rows = []
    for run in task.runs:
        row = dict(base, config_hash=run.config_hash, method=run.method, rcom=run.rcom)
        options = dict(run.options)
        if run.rcom is not None:
            options["rcom"] = run.rcom
        t0 = time.perf_counter()
        try:
            plan = solve(instance, run.method, semantics=task.semantics,
                         time_limit=task.time_limit, evaluation=task.evaluation, **options)
            row["solve_time"] = time.perf_counter() - t0
            row.update(_plan_measures(plan))
            row.setdefault("wall_time", row["solve_time"])
        except Exception as err:  # noqa: BLE001 - recorded, and the study goes on
            row["solve_time"] = time.perf_counter() - t0
            row.update(status="error", error=_one_line(err),
                       stats={"traceback": traceback.format_exc(limit=8)})
        row["finished_at"] = time.time()
        rows.append(row)
    return rows


def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split())
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def error_rows(task: Task, message: str) -> list[dict]:
    """Rows recording that a whole trial failed outside the solver (e.g. its worker died)."""
    return [{
        "study": task.study, "config_hash": run.config_hash, "method": run.method,
        "trial": task.trial, "roadmap": task.roadmap_spec, "n_robots": int(len(task.starts)),
        "rcom": run.rcom, "semantics": task.semantics, "seed": task.seed,
        "resamples": task.resamples, "starts": task.starts.tolist(),
        "goals": task.goals.tolist(), "status": "error", "error": message,
        "finished_at": time.time(),
    } for run in task.runs]


# -- executors -------------------------------------------------------------------------------

def _init_worker() -> None:
    """Process-pool worker set-up: CPU-only JAX, and Ctrl-C left to the main process."""
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalExecutor:
    """A ``ProcessPoolExecutor`` of spawn-started workers (never fork after JAX started)."""

    def __init__(self, workers: int):
        self.workers = workers
        self._start()

    def _start(self):
        self.pool = cf.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                           initializer=_init_worker)

    def submit(self, fn, task):
        return self.pool.submit(fn, task)

    def wait_any(self, futures):
        done, _ = cf.wait(list(futures), return_when=cf.FIRST_COMPLETED)
        return done

    @staticmethod
    def died(err: BaseException) -> bool:
        return isinstance(err, cf.process.BrokenProcessPool)

    def restart(self):
        self.close(terminate=True)
        self._start()

    def close(self, terminate: bool = False):
        if terminate:
            for p in list(getattr(self.pool, "_processes", {}).values()):
                if p.is_alive():
                    p.terminate()
        self.pool.shutdown(wait=not terminate, cancel_futures=True)


class InlineExecutor:
    """Trials run one by one in the main process (debugging, tests, tiny studies)."""

    workers = 1

    def submit(self, fn, task):
        fut = cf.Future()
        try:
            fut.set_result(fn(task))
        except Exception as err:  # noqa: BLE001
            fut.set_exception(err)
        return fut

    def wait_any(self, futures):
        return set(futures)

    @staticmethod
    def died(err: BaseException) -> bool:
        return False

    def restart(self):  # pragma: no cover - nothing can die
        pass

    def close(self, terminate: bool = False):
        pass


class DaskExecutor:
    """Trials on a Dask cluster: ``distributed.Client(scheduler)``.

    ``scheduler``: an address (``tcp://host:8786``), a ``distributed.Client``, or ``None`` for a
    ``LocalCluster`` of ``workers`` single-threaded worker processes on this machine.  Dask
    re-runs the tasks of a dead worker itself; a task that keeps killing workers raises
    ``KilledWorker``, which is recorded as that trial's error.
    """

    def __init__(self, scheduler=None, workers: int = 1):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ConfigError("the dask executor needs distributed: pip install 'jaxmrta[dask]'") from None
        self.cluster = None
        self.own_client = True
        if scheduler is None:
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                        dashboard_address=None)
            self.client = Client(self.cluster)
        elif isinstance(scheduler, str):
            try:
                self.client = Client(scheduler, timeout=30)
            except OSError as err:
                raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r}: {err}") from None
        else:
            self.client, self.own_client = scheduler, False
        self.workers = max(1, sum(w.get("nthreads", 1) for w in
                                  self.client.scheduler_info().get("workers", {}).values()))

    def submit(self, fn, task):
        return self.client.submit(fn, task, pure=False)

    def wait_any(self, futures):
        from distributed import wait

        done, _ = wait(list(futures), return_when="FIRST_COMPLETED")
        return done

    @staticmethod
    def died(err: BaseException) -> bool:
        return False

    def restart(self):  # pragma: no cover - Dask replaces dead workers itself
        pass

    def close(self, terminate: bool = False):
        if self.own_client:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


# -- the study ------------------------------------------------------------------------------

@dataclasses.dataclass
class StudyResult:
    """What :func:`run_study` did."""

    study: str
    db: str
    trials_total: int = 0
    trials_done_before: int = 0
    trials_run: int = 0
    rows_written: int = 0
    errors: int = 0
    resamples: dict = dataclasses.field(default_factory=dict)
    elapsed: float = 0.0
    interrupted: bool = False
    config_hashes: tuple = ()


def plan_study(config: StudyConfig, store: Store):
    """Deployments and missing runs per group: ``[(group, starts, goals, resamples, todo)]``.

    ``todo`` maps each trial that misses a row to the runs it misses.
    """
    done = store.done_keys(config.name)
    out = []
    for group in config.groups():
        roadmap = config.roadmap(group.roadmap_spec)
        starts, goals, resamples = sample_group(config, roadmap, group.n_robots)
        todo = {}
        for t in range(config.trials):
            missing = tuple(r for r in group.runs if (r.config_hash, r.method, t) not in done)
            if missing:
                todo[t] = missing
        out.append((group, starts, goals, resamples, todo))
    return out


def _tasks(config: StudyConfig, planned):
    from ..kernels import iter_evaluate

    for group, starts, goals, resamples, todo in planned:
        trials = sorted(todo)
        if not trials:
            continue
        roadmap = config.roadmap(group.roadmap_spec)
        # config.chunk None: the kernels' default_chunk (about 8 MB of A per chunk).
        for sl, ev in iter_evaluate(roadmap, starts[trials], goals[trials], config.semantics,
                                    config.chunk):
            ev = ev.to_numpy()
            for b, idx in enumerate(range(sl.start, sl.stop)):
                t = trials[idx]
                yield Task(
                    study=config.name, trial=t, roadmap_spec=group.roadmap_spec, roadmap=roadmap,
                    starts=starts[t], goals=goals[t], resamples=int(resamples[t]),
                    evaluation=Evaluation(D=ev.D[b].copy(), paths=ev.paths[b].copy(),
                                          bits=ev.bits[b].copy()),
                    runs=todo[t], semantics=config.semantics, seed=config.seed,
                    time_limit=config.time_limit, solver=config.solver,
                )


def run_study(config: StudyConfig, db: str | os.PathLike, *, workers: int | None = None,
              executor: str = "local", scheduler=None, progress: bool = True,
              retry_errors: bool = False, trial_fn=run_trial) -> StudyResult:
    """Run (or resume) a study into the SQLite database ``db``.

    Args:
      config: the study.
      db: the database path (created if needed).
      workers: worker processes (default: the machine's CPU count).
      executor: ``"local"`` (a process pool), ``"dask"``, or ``"inline"`` (the main process).
      scheduler: for ``"dask"``: an address, a ``distributed.Client``, or ``None`` for a
        local cluster.
      progress: show a tqdm progress bar (trials per second, time left) on stderr.
      retry_errors: forget the study's error rows first, so those trials run again.
      trial_fn: the per-trial function (picklable; :func:`run_trial` by default).
    """
    t_start = time.perf_counter()
    workers = workers or os.cpu_count() or 1
    if executor not in ("local", "dask", "inline"):
        raise ConfigError(f"unknown executor {executor!r}: use 'local', 'dask' or 'inline'")
    resolve_solver(config.solver)  # fail early, in the main process
    store = Store(db)
    try:
        if retry_errors:
            store.delete_errors(config.name)
        planned = plan_study(config, store)
        hashes = [r.config_hash for g, *_ in planned for r in g.runs]
        store.register_study(config.name, config.to_json(), hashes)
        result = StudyResult(study=config.name, db=os.fspath(db))
        result.trials_total = config.trials * len(planned)
        result.trials_run = sum(len(p[4]) for p in planned)
        result.trials_done_before = result.trials_total - result.trials_run
        result.resamples = {f"{g.roadmap_spec} N={g.n_robots}": int(r.sum())
                            for g, _, _, r, _ in planned}
        result.config_hashes = tuple(hashes)
        if result.trials_run:
            _execute(config, store, planned, result, workers, executor, scheduler, progress, trial_fn)
    finally:
        store.close()
    result.elapsed = time.perf_counter() - t_start
    return result


def _execute(config, store, planned, result, workers, executor, scheduler, progress, trial_fn):
    from tqdm import tqdm

    if executor == "local":
        pool = LocalExecutor(workers)
    elif executor == "dask":
        pool = DaskExecutor(scheduler, workers)
    else:
        pool = InlineExecutor()
    tasks = _tasks(config, planned)
    limit = max(2 * pool.workers, 2)
    inflight: dict = {}
    suspects: collections.deque = collections.deque()  # in flight when a worker died
    unsent: collections.deque = collections.deque()  # refused by a pool found broken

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
        while True:
            if not broken:
                if suspects:
                    if not inflight:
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
            for fut in pool.wait_any(inflight):
                task, isolated = inflight.pop(fut)
                try:
                    rows = fut.result()
                except BaseException as err:  # noqa: BLE001
                    if isinstance(err, KeyboardInterrupt):
                        raise
                    if pool.died(err):
                        broken = True
                        if not isolated:
                            suspects.append(task)
                            continue
                        rows = error_rows(task, "worker process died while running this trial")
                    else:
                        rows = error_rows(task, _one_line(err))
                result.rows_written += store.write(rows)
                result.errors += sum(r.get("status") == "error" for r in rows)
                bar.update(1)
                if result.errors:
                    bar.set_postfix(errors=result.errors, refresh=False)
    except BaseException:
        result.interrupted = True
        bar.close()
        pool.close(terminate=True)
        raise
    bar.close()
    pool.close()
