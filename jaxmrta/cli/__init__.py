"""The ``jaxmrta`` command line: a thin layer over the library.

Each command module registers its subcommands with ``register(subparsers)``; each subcommand
sets ``func(args) -> int`` (the exit code, :mod:`jaxmrta.cli.common`): 0 ok, 1 ``check``
found an invalid plan, 2 bad input (one line on stderr, no traceback), 3 no collision-free
plan.  Command modules import the library inside their handlers, so that ``--help`` and
argument errors answer without loading JAX.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from ..errors import JaxmrtaError, TimeLimitError
from .common import EXIT_BAD_INPUT, EXIT_NO_PLAN, EXIT_OK

#: Modules that contribute subcommands, in help order.
COMMAND_MODULES = ("jaxmrta.cli.core", "jaxmrta.cli.study", "jaxmrta.cli.plan", "jaxmrta.cli.export")


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit code 2; a subcommand's
    message names the subcommand (``instance: argument --robots: ...``)."""

    def error(self, message):  # noqa: D102
        command = self.prog.partition(" ")[2]
        raise JaxmrtaError(f"{command}: {message}" if command else message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="jaxmrta", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv=None) -> int:
    """Run the command line; as the program (``argv`` None), end at once after the command
    when a time limit left work running in the background (:mod:`jaxmrta.deadline`): its
    output is written, and waiting for the work would overrun the limit."""
    code = _main(argv)
    if argv is None:
        from .. import deadline

        if deadline.pending():
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    return code


def _main(argv) -> int:
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args))
    except TimeLimitError as err:  # not bad input: no plan within the limit
        print(f"jaxmrta: {err}", file=sys.stderr)
        return EXIT_NO_PLAN
    except JaxmrtaError as err:
        print(f"jaxmrta: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("jaxmrta: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_OK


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
