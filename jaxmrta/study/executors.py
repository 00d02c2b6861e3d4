"""Where trials run: a process pool on this machine, a Dask cluster, or the main process.

Every executor has the same small interface: ``workers`` (how many trials run at once),
``submit(fn, task) -> future``, ``wait_any(futures, timeout) -> done`` (the finished ones,
empty when ``timeout`` seconds passed first), ``died(err)`` (whether an exception means the
worker process died), ``ready(timeout) -> bool`` (whether a worker has started),
``restart()`` and ``close(terminate)``.  The runner waits in short steps, so that it can end
at a signal between them (:mod:`jaxmrta.study.interrupts`).

Warm workers.  An executor takes ``warm = (fn, args)``, run once in every worker as it starts
(:func:`jaxmrta.study.trial.warm_up`: the imports the study's solvers would otherwise make in
their first trial, so that no trial's ``solve_time`` holds an import), and in the main process
by the inline executor.  A pool starts all its workers when it is made, so that they import
while the main process draws and evaluates the first deployments; each then serves every
trial of the study.

Pool workers watch their parent: each starts a daemon thread that polls ``os.getppid()`` every
:data:`PARENT_POLL` seconds and ends the worker (``os._exit``) once the process that started it
is gone, so a study killed with ``kill -9`` leaves no worker behind (and multiprocessing's
resource tracker, which exits when the last holder of its pipe does).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import threading
import time

from ..errors import ConfigError

#: Seconds between a pool worker's checks that its parent process is alive.
PARENT_POLL = 0.5
#: Seconds a Dask client waits for an external scheduler before the study gives up.
SCHEDULER_TIMEOUT = 5


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(PARENT_POLL)
        if os.getppid() != parent:
            os._exit(1)


def _init_worker(parent: int | None = None, warm=None) -> None:
    """Process-pool worker set-up: CPU-only JAX, Ctrl-C left to the main process, a
    watchdog that ends the worker when its parent (the study's main process) dies, then
    ``warm = (fn, args)`` (module docstring)."""
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = os.getppid() if parent is None else parent
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                     name="jaxmrta-parent-watch").start()
    if warm is not None:
        warm[0](*warm[1])


def _started() -> int:
    """A pool worker's answer once its set-up is done: its process id."""
    return os.getpid()


#: How long :meth:`LocalExecutor.close` waits, after killing the workers, for the pool's
#: manager thread to end (it ends as soon as it has seen them die).
MANAGER_JOIN_S: float = 10.0


class LocalExecutor:
    """A ``ProcessPoolExecutor`` of spawn-started workers (never fork after JAX started),
    all started at once and kept for the whole study."""

    def __init__(self, workers: int, warm=None):
        self.workers = workers
        self.warm = warm
        self._start()

    def _start(self):
        self.pool = cf.ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                           initializer=_init_worker,
                                           initargs=(os.getpid(), self.warm))
        # The pool starts a process per submission while none is idle: one each.
        self._started = [self.pool.submit(_started) for _ in range(self.workers)]

    def ready(self, timeout: float | None = None) -> bool:
        """Whether a worker has started and warmed up (the others follow), waiting up to
        ``timeout`` seconds for one."""
        done, _ = cf.wait(self._started, timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return bool(done)

    def submit(self, fn, task):
        """Run ``fn(task)`` in a pool worker; returns its future."""
        return self.pool.submit(fn, task)

    def wait_any(self, futures, timeout: float | None = None):
        """The futures of ``futures`` that are done, waiting up to ``timeout`` seconds for the first
        (empty when none finished in time)."""
        done, _ = cf.wait(list(futures), timeout=timeout, return_when=cf.FIRST_COMPLETED)
        return done

    @staticmethod
    def died(err: BaseException) -> bool:
        """Whether ``err`` says a worker process died (a broken pool)."""
        return isinstance(err, cf.process.BrokenProcessPool)

    def restart(self):
        """Kill the workers and start a fresh pool (after a worker died and broke this one)."""
        self.close(terminate=True)
        self._start()

    def close(self, terminate: bool = False):
        """Shut the pool down; ``terminate``: kill its workers first (SIGKILL, which no worker
        can ignore or outlive) and do not wait for their tasks.  The pool's task queue is then
        not joined at exit: its feeder thread may be blocked writing to workers that are gone
        (the pipe's read end is held by this process too), which would keep the interpreter
        from exiting.  The pool's manager thread, which sees the workers die and closes the
        pool's pipes, is waited for (up to :data:`MANAGER_JOIN_S`): left running, it would
        close them while the process's exit (multiprocessing's finalizers) closes them too,
        and print an ``OSError`` (bad file descriptor) after the caller's last line."""
        if terminate:
            for p in list(getattr(self.pool, "_processes", {}).values()):
                if p.is_alive():
                    p.kill()
            queue = getattr(self.pool, "_call_queue", None)
            if queue is not None:
                queue.cancel_join_thread()
        manager = getattr(self.pool, "_executor_manager_thread", None)  # shutdown drops it
        self.pool.shutdown(wait=not terminate, cancel_futures=True)
        if terminate and manager is not None:
            manager.join(MANAGER_JOIN_S)


class InlineExecutor:
    """Trials run one by one in the main process (debugging, tests, tiny studies)."""

    workers = 1

    def __init__(self, warm=None):
        if warm is not None:
            warm[0](*warm[1])

    def ready(self, timeout: float | None = None) -> bool:
        """Always true: the main process is the worker."""
        return True

    def submit(self, fn, task):
        """Run ``fn(task)`` now, in the main process; returns a done future holding its result or
        its exception."""
        fut = cf.Future()
        try:
            fut.set_result(fn(task))
        except Exception as err:  # noqa: BLE001
            fut.set_exception(err)
        return fut

    def wait_any(self, futures, timeout: float | None = None):
        """All of ``futures``: every inline future is already done."""
        return set(futures)

    @staticmethod
    def died(err: BaseException) -> bool:
        """Always false: no worker process can die."""
        return False

    def restart(self):  # pragma: no cover - nothing can die
        """Nothing to restart."""
        pass

    def close(self, terminate: bool = False):
        """Nothing to close."""
        pass


def worker_environ() -> dict:
    """The environment of the worker processes of the ``LocalCluster`` that
    :class:`DaskExecutor` starts: Dask's ``distributed.nanny.pre-spawn-environ`` without
    ``MALLOC_TRIM_THRESHOLD_``.  Dask sets that glibc variable (to 64 KiB) so that freed memory
    goes back to the system at once; a large trial allocates and frees large arrays all the
    time, and each of them would be returned and faulted in again.  A cluster the user starts
    keeps the environment the user gives it."""
    import dask

    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", default={}) or {})
    environ.pop("MALLOC_TRIM_THRESHOLD_", None)
    return environ


class DaskExecutor:
    """Trials on a Dask cluster: ``distributed.Client(scheduler)``.

    ``scheduler``: an address (``tcp://host:8786``), a ``distributed.Client``, or ``None`` for a
    ``LocalCluster`` of ``workers`` single-threaded worker processes on this machine (their
    environment: :func:`worker_environ`).  Dask
    re-runs the tasks of a dead worker itself; a task that keeps killing workers raises
    ``KilledWorker``, which is recorded as that trial's error.
    """

    def __init__(self, scheduler=None, workers: int = 1, warm=None):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ConfigError("the dask executor needs distributed: pip install 'jaxmrta[dask]'") from None
        self.cluster = None
        self.own_client = True
        if scheduler is None:
            import dask

            with dask.config.set({"distributed.nanny.pre-spawn-environ": worker_environ()}):
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                            processes=True, dashboard_address=None)
            self.client = Client(self.cluster)
        elif isinstance(scheduler, str):
            try:
                self.client = Client(scheduler, timeout=SCHEDULER_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as err:
                raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r}: "
                                  f"{' '.join(str(err).split()) or type(err).__name__}") from None
        else:
            self.client, self.own_client = scheduler, False
        self.workers = max(1, sum(w.get("nthreads", 1) for w in
                                  self.client.scheduler_info().get("workers", {}).values()))
        if warm is not None:
            self.client.run(warm[0], *warm[1])  # the workers present now

    def ready(self, timeout: float | None = None) -> bool:
        """Always true: the workers that the client sees are running."""
        return True

    def submit(self, fn, task):
        """Submit ``fn(task)`` to the cluster (``pure=False``: every submission runs); returns its
        future."""
        return self.client.submit(fn, task, pure=False)

    def wait_any(self, futures, timeout: float | None = None):
        """The futures of ``futures`` that are done, waiting up to ``timeout`` seconds for the first
        (empty when none finished in time)."""
        from distributed import wait

        try:
            done, _ = wait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:  # distributed's wait raises where concurrent.futures returns
            return set()
        return done

    @staticmethod
    def died(err: BaseException) -> bool:
        """Always false: Dask re-runs a dead worker's tasks itself (``KilledWorker`` is a trial's
        error)."""
        return False

    def restart(self):  # pragma: no cover - Dask replaces dead workers itself
        """Nothing to restart: Dask replaces dead workers itself."""
        pass

    def close(self, terminate: bool = False):
        """Close the client if this executor made it, and the local cluster if it started one."""
        if self.own_client:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def make_executor(name: str, workers: int, scheduler=None, warm=None):
    """``"local"`` (:class:`LocalExecutor`), ``"dask"`` (:class:`DaskExecutor`) or
    ``"inline"`` (:class:`InlineExecutor`); ``warm = (fn, args)`` as in the module docstring."""
    if name == "local":
        return LocalExecutor(workers, warm)
    if name == "dask":
        return DaskExecutor(scheduler, workers, warm)
    if name == "inline":
        return InlineExecutor(warm)
    raise ConfigError(f"unknown executor {name!r}: use 'local', 'dask' or 'inline'")
