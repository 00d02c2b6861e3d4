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
