"""Reading JSON files with one-line errors of the caller's class."""

from __future__ import annotations

import json
import os

from .errors import JaxmrtaError


def read_json(path: str | os.PathLike, error: type[JaxmrtaError] = JaxmrtaError):
    """Parse a JSON file, raising ``error`` with one line on any failure (unreadable file,
    bad encoding, malformed or too deeply nested JSON)."""
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except json.JSONDecodeError as err:
        raise error(f"{os.fspath(path)}: malformed JSON: {err.msg} at line {err.lineno}") from None
    except RecursionError:
        raise error(f"{os.fspath(path)}: JSON nested too deeply") from None
    except (OSError, UnicodeDecodeError) as err:
        raise error(f"cannot read {os.fspath(path)!r}: {err}") from None


def read_lines(path: str | os.PathLike, what: str, error: type[JaxmrtaError] = JaxmrtaError,
               encoding: str = "utf-8") -> list[str]:
    """The lines of a text file (``what`` names it in the message: "MovingAI map"), raising
    ``error`` with one line when it cannot be read or decoded."""
    try:
        with open(path, encoding=encoding) as f:
            return f.read().splitlines()
    except (OSError, UnicodeDecodeError) as err:
        raise error(f"cannot read {what} {os.fspath(path)!r}: {err}") from None
