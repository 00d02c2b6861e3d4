"""What the commands share: exit codes, argument types, arguments declared once, output files.

Nothing here imports JAX (nor does any command module at import time), so that ``--help``
and every bad-input error answer before JAX is loaded.
"""

from __future__ import annotations

import argparse
import os

from ..errors import JaxmrtaError
from ..limits import SEED_RANGE
from ..semantics import SEMANTICS, Semantics

#: Exit codes: 0 ok, 1 ``check`` found an invalid plan, 2 bad input (one line on stderr),
#: 3 no collision-free plan (the plan is still written).
EXIT_OK, EXIT_INVALID, EXIT_BAD_INPUT, EXIT_NO_PLAN = 0, 1, 2, 3

def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def nonnegative_int(text: str) -> int:
    """argparse type: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def seed(text: str) -> int:
    """argparse type: a 64-bit signed integer (:data:`jaxmrta.limits.SEED_RANGE`)."""
    lo, hi = SEED_RANGE
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is None or not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"expected an integer seed from -2**63 to 2**63-1, got {text!r}")
    return value


def _semantics(text: str) -> Semantics | str:
    """``--semantics``'s value parsed into a :class:`~jaxmrta.semantics.Semantics`; any other
    text as it is, for the option's ``choices`` to refuse with argparse's own line."""
    return Semantics.parse(text) if text in SEMANTICS else text


def add_semantics(parser, default: str | None = "vanish", help: str | None = None) -> None:
    """The ``--semantics`` option: a :class:`~jaxmrta.semantics.Semantics` (its default too)."""
    parser.add_argument("--semantics", type=_semantics, choices=SEMANTICS, default=default,
                        help=help or "collision semantics: 'vanish' (thesis, default) or 'stay'")


def add_force(parser, what: str) -> None:
    """The ``--force`` option: replace ``what`` even when jaxmrta did not write it
    (:mod:`jaxmrta.outputs`)."""
    parser.add_argument("--force", action="store_true",
                        help=f"replace {what} even when jaxmrta did not write them")


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether ``a`` and ``b`` name one file: the same resolved path (symbolic links and
    ``..`` followed), or, both existing, the same device and inode (a hard link)."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def store_files(db: str | os.PathLike) -> list[str]:
    """A SQLite store and the files SQLite keeps beside it (``-wal``, ``-shm``, ``-journal``)."""
    db = os.fspath(db)
    return [db] + [db + suffix for suffix in ("-wal", "-shm", "-journal")]


def spec_files(spec: str | None) -> list[str]:
    """The file a roadmap spec reads (``movingai:PATH``, ``json:PATH``), if any."""
    kind, _, arg = (spec or "").partition(":")
    return [arg] if kind in ("movingai", "json") and arg else []


def check_not_input(path: str, option: str, inputs: dict | None) -> None:
    """Refuse an output ``path`` that is one of ``inputs`` (``{what: path or [paths]}``),
    compared by :func:`same_file`: one line naming ``option``, ``what`` and the path."""
    for what, others in (inputs or {}).items():
        for other in [others] if isinstance(others, str | os.PathLike) else others or ():
            if other and same_file(path, other):
                raise JaxmrtaError(f"{option} {os.fspath(path)!r} is the {what} "
                                   f"{os.fspath(other)!r}: refusing to write over it")


def check_writable(path: str, option: str = "-o", inputs: dict | None = None) -> None:
    """Refuse, before any work, an output path whose folder does not exist or cannot be
    written, or that is one of ``inputs`` (``{what: path or [paths]}``: the command's input
    files, its store; compared by :func:`same_file`), so that no command writes over what it
    reads.

    Raises:
      JaxmrtaError: one line naming ``option`` and the path.
    """
    folder = os.path.dirname(os.path.abspath(path)) or "."
    if os.path.isdir(path):
        raise JaxmrtaError(f"{option} {path!r} is a directory, not a file")
    check_not_input(path, option, inputs)
    if not os.path.isdir(folder):
        raise JaxmrtaError(f"{option} {path!r}: no folder {folder!r}")
    if not os.access(folder, os.W_OK) or (os.path.exists(path) and not os.access(path, os.W_OK)):
        raise JaxmrtaError(f"{option} {path!r}: not writable")


def write_text(path: str, text: str, option: str = "-o") -> None:
    """Write ``text`` and a newline to ``path``, a one-line :class:`JaxmrtaError` if it fails."""
    try:
        with open(path, "w", encoding="utf-8") as f:
            f.write(text + "\n")
    except OSError as err:
        raise JaxmrtaError(f"cannot write {option} {path!r}: {err.strerror or err}") from None
