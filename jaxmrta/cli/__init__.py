"""The ``jaxmrta`` command line: a thin layer over the library.

Each command module registers its subcommands with ``register(subparsers)``; each subcommand
sets ``func(args) -> int`` (the exit code).  Exit codes: 0 ok, 2 bad input (one line on
stderr, no traceback), 3 no collision-free plan; ``check`` uses 1 for an invalid plan.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ..errors import JaxmrtaError

#: Modules that contribute subcommands, in help order.
COMMAND_MODULES = ("jaxmrta.cli.core", "jaxmrta.cli.study", "jaxmrta.cli.plan")

EXIT_OK, EXIT_INVALID, EXIT_BAD_INPUT, EXIT_NO_PLAN = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors as one line and exit code 2."""

    def error(self, message):  # noqa: D102
        raise JaxmrtaError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="jaxmrta", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv=None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args))
    except JaxmrtaError as err:
        print(f"jaxmrta: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("jaxmrta: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
