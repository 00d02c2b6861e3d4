"""The ``jaxmrta`` command line: a thin layer over the library.

Each command module registers its subcommands with ``register(subparsers)``; each subcommand
sets ``func(args) -> int`` (the exit code, :mod:`jaxmrta.cli.common`): 0 ok, 1 ``check``
found an invalid plan, 2 bad input (one line on stderr, no traceback), 3 no collision-free
plan.  Command modules import the library inside their handlers, so that ``--help`` and
argument errors answer without loading JAX.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import sys

from ..errors import JaxmrtaError, TimeLimitError
from .common import EXIT_BAD_INPUT, EXIT_NO_PLAN, EXIT_OK

#: The exit code after SIGINT or SIGTERM (128 + SIGINT, as shells report Ctrl-C).
EXIT_INTERRUPTED = 130

#: Modules that contribute subcommands, in help order.
COMMAND_MODULES = ("jaxmrta.cli.core", "jaxmrta.cli.study", "jaxmrta.cli.plan", "jaxmrta.cli.export")


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit code 2; a subcommand's
    message names the subcommand (``instance: argument --robots: ...``)."""

    def _print_message(self, message, file=None):
        """Write ``--help``'s and ``--version``'s text; a write error is raised (argparse's own
        method ignores it, so ``jaxmrta --help > /dev/full`` would end 0 with nothing written)."""
        if message:
            (file or sys.stderr).write(message)

    def error(self, message):  # noqa: D102
        command = self.prog.partition(" ")[2]
        raise JaxmrtaError(f"{command}: {message}" if command else message)


#: What ``jaxmrta --help`` says above the commands, and below them.
DESCRIPTION = ("jaxmrta: collision-free task assignment and trajectory planning for "
               "multi-robot systems on a roadmap.")
EPILOG = ("exit codes: 0 ok, 1 'check' found an invalid or colliding plan, 2 bad input (one "
          "line on stderr), 3 no collision-free plan. 'jaxmrta COMMAND --help' describes a "
          "command.")


def build_parser() -> argparse.ArgumentParser:
    """The ``jaxmrta`` argument parser: ``--version`` and one subcommand per command, registered by
    each module of :data:`COMMAND_MODULES` (their ``register``); its errors are one line and
    exit 2."""
    from .. import __version__

    parser = _Parser(prog="jaxmrta", description=DESCRIPTION, epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"jaxmrta {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv=None) -> int:
    """Run the command line; as the program (``argv`` None), end at once after the command
    when a time limit left work running in the background (:mod:`jaxmrta.deadline`): its
    output is written, and waiting for the work would overrun the limit; and likewise after
    an interrupt (exit 130): the study has stored its trials, closed its store and ended its
    workers, and the interpreter's finalization (JAX's and XLA's teardown, 0.3-2 s on a
    loaded machine) would keep the process alive well after its "interrupted" line."""
    if argv is None:
        _quiet_resource_tracker()
    code = _main(argv)
    if argv is None:
        from .. import deadline

        if deadline.pending() or code == EXIT_INTERRUPTED:
            _end_now(code)
    return code


#: The ``-W`` option that the processes the command line starts (multiprocessing's resource
#: tracker among them) take from :data:`sys.warnoptions`.
QUIET_RESOURCE_TRACKER = "ignore::UserWarning:multiprocessing.resource_tracker"


def _quiet_resource_tracker() -> None:
    """Start every later child process with :data:`QUIET_RESOURCE_TRACKER`: after an
    interrupt the workers are killed and the process ends at once (:func:`_end_now`), so
    multiprocessing's resource tracker, the last process to end, may find a pool semaphore
    whose release it was not told of (a thread was releasing it), remove it, and warn of it
    on stderr after the "interrupted" line."""
    if QUIET_RESOURCE_TRACKER not in sys.warnoptions:
        sys.warnoptions.append(QUIET_RESOURCE_TRACKER)


def _end_now(code: int) -> None:
    """End the process with ``code`` at once (``os._exit``), after what must not be skipped:
    multiprocessing's own exit (the pool's semaphores are released, else its resource tracker
    warns of them on stderr after the last line) and the flush of stdout and stderr."""
    util = sys.modules.get("multiprocessing.util")
    if util is not None:
        util._exit_function()
    try:
        sys.stdout.flush()
    except OSError:
        pass
    sys.stderr.flush()
    os._exit(code)


def _main(argv) -> int:
    """Parse ``argv`` and run its command; returns the exit code.  Every error a user can cause
    ends here as one line on stderr: a time limit without a plan 3, bad input
    (:class:`~jaxmrta.errors.JaxmrtaError`) 2, an interrupt 130, a closed pipe 0, a failed
    write to standard output 2; ``--help`` and ``--version`` return argparse's code."""
    try:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as parser_exit:  # --help or --version: argparse printed, then exits
            sys.stdout.flush()  # a full disk fails here, as a command's output would
            return parser_exit.code if isinstance(parser_exit.code, int) else EXIT_OK
        code = int(args.func(args))
        sys.stdout.flush()  # a full disk fails here, with the command's own message below
        return code
    except TimeLimitError as err:  # not bad input: no plan within the limit
        print(f"jaxmrta: {err}", file=sys.stderr)
        return EXIT_NO_PLAN
    except JaxmrtaError as err:
        print(f"jaxmrta: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("jaxmrta: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_OK
    except OSError as err:
        if err.filename is not None or err.errno not in _WRITE_ERRORS:
            raise
        # a write without a file name: standard output (every file is written by name)
        print(f"jaxmrta: error: cannot write to standard output: {err.strerror}", file=sys.stderr)
        _silence_stdout()
        return EXIT_BAD_INPUT


#: The errors of a write that cannot be done (a full disk, ``> /dev/full``, a quota, an I/O
#: error): the commands report them as one line, exit 2.
_WRITE_ERRORS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO})


def _silence_stdout() -> None:
    """After the reader of stdout went away (``jaxmrta report DB | head``): point stdout at
    ``/dev/null``, so that the interpreter's last flush is silent, as Unix tools are."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
