"""Work that a time limit may abandon: a call that runs until a wall-clock deadline or
returns ``None``.

A jitted kernel can be interrupted neither while it compiles nor while it runs, so
:func:`before` runs such work in a daemon thread and stops waiting at the deadline.  The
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
from typing import TypeVar

T = TypeVar("T")

_abandoned: list[threading.Thread] = []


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
    worker.join(max(0.0, deadline - time.perf_counter()))
    if worker.is_alive():
        if not _abandoned:
            atexit.register(wait_pending)
        _abandoned.append(worker)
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
