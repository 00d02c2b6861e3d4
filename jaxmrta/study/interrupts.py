"""SIGTERM and SIGINT during a study, raised only where the runner checks for them.

Python runs a signal's handler in the main thread at its next bytecode, wherever that is, and
a ``KeyboardInterrupt`` raised from it can land anywhere: inside a Python callback of compiled
code (JAX's tracing under its nanobind dispatch, HiGHS's callbacks under pybind11), where the
exception cannot cross the C++ frames and the process aborts (``std::terminate``); in JAX's
garbage-collection hook, where it is printed and dropped; while a pool worker is being
spawned, whose start-up message is then half written (the worker prints ``EOFError`` on the
shared stderr); or inside ``concurrent.futures.wait`` between taking and releasing the
futures' locks, after which the pool's manager thread blocks on a lock nobody holds and the
interpreter's exit waits for it forever.

:class:`Guard` (the CLI wraps a study in it) therefore never raises from the handler: the
first signal is recorded, later ones do nothing (the clean-up that follows is not itself
interrupted), and :func:`checkpoint` raises the ``KeyboardInterrupt`` where the runner calls
it: between its waits on the workers, on a batch's evaluation and on other studies' claims,
each at most :data:`POLL` seconds long, and between trials run in the main process.  A
signal that comes while the main process compiles or solves takes effect when that work
ends.  A study whose work is all done when the signal comes still ends as interrupted
(:attr:`Guard.caught`).

The handler stays a Python function, never ``SIG_IGN``: an ignored signal is inherited by a
worker spawned after it, which ``terminate()`` could then not end.  Without a guard
(``run_study`` called from Python) :func:`checkpoint` does nothing and Ctrl-C raises wherever
it lands, as in any Python program.
"""

from __future__ import annotations

import signal
import threading

SIGNALS = (signal.SIGTERM, signal.SIGINT)

#: Seconds the runner waits at a time before it looks for a signal again.
POLL: float = 0.2

#: ``pending``: a guarded signal came and its ``KeyboardInterrupt`` is not raised yet.
_state = {"pending": False}


class Guard:
    """Record SIGTERM and SIGINT while the ``with`` block runs (the module docstring);
    ``caught``: whether one came."""

    def __init__(self):
        self.caught = False
        self.previous = {}

    def _handler(self, signum, frame):
        if not self.caught:  # later signals: nothing, during the clean-up too
            self.caught = True
            _state["pending"] = True

    def __enter__(self):
        self.previous = {s: signal.signal(s, self._handler) for s in SIGNALS}
        return self

    def __exit__(self, *exc):
        _state["pending"] = False
        for s, h in self.previous.items():
            signal.signal(s, h)


def checkpoint() -> None:
    """Raise ``KeyboardInterrupt`` (in the main thread, once) if a guarded signal has come
    and not yet been raised."""
    if _state["pending"] and threading.current_thread() is threading.main_thread():
        _state["pending"] = False
        raise KeyboardInterrupt
