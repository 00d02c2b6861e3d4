"""Work that a time limit may abandon: a call that runs until a wall-clock deadline or
returns ``None`` (:func:`before`), and a whole bounded call that answers with the best
result its work offered so far (:func:`within`).

A jitted kernel can be interrupted neither while it compiles nor while it runs, nor can a
dense assignment, a HiGHS model being passed, or any stage that does not look at the clock,
so :func:`before` and :func:`within` run such work in a daemon thread and stop waiting at
the deadline.  Work run by :func:`within` calls :func:`offer` with a function that builds
its best result so far (a plan from the assignment it has, say) and :func:`stage` to say
what it is doing; when the deadline passes first, :func:`within` answers with the last offer,
built in the caller's thread, or says in which stage the work was.  The
abandoned work finishes in the background and its result is dropped (what it compiled stays
in JAX's caches).  At interpreter exit the abandoned threads are joined (:func:`wait_pending`
is registered with :mod:`atexit`): tearing down JAX under a running computation crashes the
process.  The command line, which has written its output by then, ends with ``os._exit``
instead when :func:`pending` says work is still running (:func:`jaxmrta.cli.main`).
"""

from __future__ import annotations

import atexit
import threading
import time
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")

_abandoned: list[threading.Thread] = []
_current = threading.local()


class Call(Generic[T]):
    """A call run by :func:`within`: its result when it finished in time, else what its work
    offered and the stage it was in.

    Attributes:
      finished: whether the work ended (returned or raised) by the deadline.
      best: the last function given to :func:`offer` (``None``: none yet).
      stage: the last text given to :func:`stage` (``"before it began"`` when none).
    """

    def __init__(self) -> None:
        self.finished = False
        self.best: Callable[[], T] | None = None
        self.stage = "before it began"
        self._box: dict = {}

    def result(self) -> T:
        """The work's value, or its exception raised here (only once :attr:`finished`)."""
        if "error" in self._box:
            raise self._box["error"]
        return self._box["value"]


def within(deadline: float, work: Callable[[], T]) -> Call[T]:
    """Run ``work()`` in a daemon thread until it ends or the wall-clock ``deadline``
    (``time.perf_counter()``) passes, whichever comes first; the :class:`Call` says which.
    While it runs, :func:`offer` and :func:`stage` in that thread record on the call.  Work
    still running at the deadline is abandoned (it finishes in the background: see the
    module docstring)."""
    call: Call[T] = Call()

    def target() -> None:
        _current.call = call
        try:
            call._box["value"] = work()
        except BaseException as e:  # re-raised by Call.result in the caller's thread
            call._box["error"] = e

    worker = threading.Thread(target=target, name="jaxmrta-within", daemon=True)
    worker.start()
    worker.join(_wait(deadline))
    if worker.is_alive():
        _abandon(worker)
    else:
        call.finished = True
    return call


def offer(build: Callable[[], object]) -> None:
    """Record ``build`` (no arguments: it builds the best result so far, in the caller's
    thread, after the deadline; it must read only what stays as it is) as the current
    :func:`within` call's answer should its deadline pass; a no-op outside one."""
    call = getattr(_current, "call", None)
    if call is not None:
        call.best = build


def stage(text: str) -> None:
    """Record what the current :func:`within` call is doing (``"while the distance tables
    were computed"``: it completes "the time limit passed ..."); a no-op outside one."""
    call = getattr(_current, "call", None)
    if call is not None:
        call.stage = text


def _wait(deadline: float) -> float:
    """Seconds from now to ``deadline``, within what a thread's ``join`` takes."""
    return min(max(0.0, deadline - time.perf_counter()), threading.TIMEOUT_MAX)


def _abandon(worker: threading.Thread) -> None:
    if not _abandoned:
        atexit.register(wait_pending)
    _abandoned.append(worker)


def before(deadline: float | None, work: Callable[[], T]) -> T | None:
    """``work()``, or ``None`` when the wall-clock ``deadline`` (``time.perf_counter()``)
    passes first; ``deadline=None`` runs ``work`` here.  An exception of ``work`` is raised
    in the caller's thread."""
    if deadline is None:
        return work()
    box: dict = {}

    def target() -> None:
        try:
            box["value"] = work()
        except BaseException as e:  # re-raised in the caller's thread
            box["error"] = e

    worker = threading.Thread(target=target, name="jaxmrta-deadline", daemon=True)
    worker.start()
    worker.join(_wait(deadline))
    if worker.is_alive():
        _abandon(worker)
        return None
    if "error" in box:
        raise box["error"]
    return box["value"]


def pending() -> bool:
    """Whether abandoned work is still running."""
    _abandoned[:] = [t for t in _abandoned if t.is_alive()]
    return bool(_abandoned)


def wait_pending() -> None:
    """Join every abandoned thread (at exit: see the module docstring)."""
    for worker in list(_abandoned):
        worker.join()
    _abandoned.clear()
