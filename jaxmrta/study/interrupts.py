"""SIGTERM and SIGINT during a study, raised only where the main thread can take them.

Python runs a signal's handler in the main thread at its next bytecode, wherever that is.
Raising ``KeyboardInterrupt`` from it at any moment of a study is unsafe in three places:
inside a Python callback of compiled code (JAX's tracing under its nanobind dispatch, HiGHS's
callbacks under pybind11), where the exception cannot cross the C++ frames and the process
aborts (``std::terminate``); while a pool worker is being spawned, whose start-up message is
then half written (the worker prints ``EOFError`` on the shared stderr); and inside the
executor's own locking.

:class:`Guard` (the CLI wraps a study in it) therefore defers the interrupt: the first signal
makes the process ignore both signals from then on, so that the clean-up (workers terminated,
claims released, the store closed) is not itself interrupted, and raises ``KeyboardInterrupt``
at once only if the main thread is inside :func:`interruptible` (the runner's waits on its
workers, on the first batch's evaluation, on other studies' claims: pure Python, a lock or a
sleep), and not inside a callback from JAX there (its garbage-collection hook, where an
exception would be dropped).  Otherwise it is raised on entering or leaving the next such wait,
or at a :func:`checkpoint`.
A study whose work is all done when the signal comes is still ended as interrupted:
:attr:`Guard.caught` stays set.

Without a guard (``run_study`` called from Python) both functions do nothing and Ctrl-C
raises wherever it lands, as in any Python program.
"""

from __future__ import annotations

import contextlib
import signal
import threading

SIGNALS = (signal.SIGTERM, signal.SIGINT)

#: ``open``: the main thread is inside :func:`interruptible`; ``pending``: a guarded signal
#: came and its ``KeyboardInterrupt`` is not raised yet.
_state = {"open": False, "pending": False}


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _called_back(frame) -> bool:
    """Whether the handler runs inside JAX's Python code, which, during a wait, is a callback
    of its compiled code (its garbage-collection hook): an exception raised there is printed
    and dropped, not propagated."""
    name = frame.f_globals.get("__name__", "") if frame is not None else ""
    return name.partition(".")[0] in CALLED_BACK


#: Top-level packages whose Python code runs as callbacks of compiled code.
CALLED_BACK = frozenset({"jax", "jaxlib"})


class Guard:
    """Catch SIGTERM and SIGINT while the ``with`` block runs (the module docstring);
    ``caught``: whether one came."""

    def __init__(self):
        self.caught = False
        self.previous = {}

    def _handler(self, signum, frame):
        if self.caught:
            return
        self.caught = True
        for s in SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        _state["pending"] = True
        if _state["open"] and not _called_back(frame):
            checkpoint()

    def __enter__(self):
        self.previous = {s: signal.signal(s, self._handler) for s in SIGNALS}
        return self

    def __exit__(self, *exc):
        _state.update(open=False, pending=False)
        for s, h in self.previous.items():
            signal.signal(s, h)


def checkpoint() -> None:
    """Raise ``KeyboardInterrupt`` if a guarded signal has come and not yet been raised."""
    if _state["pending"] and _main_thread():
        _state.update(open=False, pending=False)  # raised once
        raise KeyboardInterrupt


@contextlib.contextmanager
def interruptible():
    """A stretch of the main thread where a guarded signal is raised at once: a wait on a
    lock, a future or a sleep, nothing that calls back from compiled code.  A signal that
    came before is raised on entering, one that came inside a callback on leaving; in another
    thread this does nothing."""
    if not _main_thread():
        yield
        return
    checkpoint()
    _state["open"] = True
    try:
        yield
    finally:
        _state["open"] = False
        checkpoint()
