"""Reading JSON files with one-line errors of the caller's class."""

from __future__ import annotations

import json
import os

from .errors import JaxmrtaError


def read_json(path: str | os.PathLike, error: type[JaxmrtaError] = JaxmrtaError):
    """Parse a JSON file, raising ``error`` with one line on any failure (unreadable file,
    bad encoding, malformed or too deeply nested JSON, an integer past the interpreter's
    digit limit)."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except (OSError, UnicodeDecodeError) as err:
        raise error(f"cannot read {os.fspath(path)!r}: {err}") from None
    return parse_json(text, os.fspath(path), error)


def parse_json(text: str, where: str, error: type[JaxmrtaError] = JaxmrtaError):
    """Parse JSON text (``where`` names it), raising ``error`` with one line when it is
    malformed, nested too deeply, or holds an integer of more digits than the interpreter
    converts (4300)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise error(f"{where}: malformed JSON: {err.msg} at line {err.lineno}") from None
    except RecursionError:
        raise error(f"{where}: JSON nested too deeply") from None
    except ValueError as err:  # int() past sys.get_int_max_str_digits()
        raise error(f"{where}: malformed JSON: {' '.join(str(err).split()[:8])}") from None


def read_lines(path: str | os.PathLike, what: str, error: type[JaxmrtaError] = JaxmrtaError,
               encoding: str = "utf-8") -> list[str]:
    """The lines of a text file (``what`` names it in the message: "MovingAI map"), raising
    ``error`` with one line when it cannot be read or decoded."""
    try:
        with open(path, encoding=encoding) as f:
            return f.read().splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise error(f"cannot read {what} {os.fspath(path)!r}: {err}") from None
