"""Reading input files: one size-limited reader for every input kind, and JSON parsing with
one-line errors of the caller's class.

Every file jaxmrta reads (instance JSON, roadmap JSON, plan JSON, solution text, MovingAI maps
and scenarios, study TOML) goes through :func:`read_bytes`, which refuses a file above its
kind's limit (:data:`jaxmrta.limits.MAX_INPUT_BYTES`, :data:`jaxmrta.limits.MAX_CONFIG_BYTES`)
before reading more than one byte past it: ``/dev/zero`` or a multi-gigabyte file is one line,
not an exhausted memory.
"""

from __future__ import annotations

import json
import os

from ..errors import JaxmrtaError


def read_bytes(path: str | os.PathLike, what: str, error: type[JaxmrtaError] = JaxmrtaError,
               limit: int | None = None) -> bytes:
    """The bytes of the file ``path`` (``what`` names it in messages: "instance JSON"), at most
    ``limit`` of them (default :data:`jaxmrta.limits.MAX_INPUT_BYTES`).

    A regular file larger than ``limit`` is refused from its size; any other file (a device, a
    pipe) from reading ``limit + 1`` bytes.

    Raises:
      error: one line: the file cannot be read, or it is larger than ``limit``.
    """
    from ..limits import MAX_INPUT_BYTES, format_bytes

    limit = MAX_INPUT_BYTES if limit is None else limit
    if not isinstance(path, str | os.PathLike):
        raise error(f"{what}: expected a file path, got {type(path).__name__} {path!r:.40}")
    name = os.fspath(path)
    too_big = error(f"{what} {name!r} is larger than {format_bytes(limit)}, the limit for "
                    "this kind of input (jaxmrta.limits)")
    try:
        with open(name, "rb") as f:
            st = os.fstat(f.fileno())
            if st.st_size > limit:
                raise too_big
            data = f.read(limit + 1)
    except OSError as err:
        raise error(f"cannot read {what} {name!r}: {err.strerror or err}") from None
    if len(data) > limit:
        raise too_big
    return data


def read_text(path: str | os.PathLike, what: str, error: type[JaxmrtaError] = JaxmrtaError,
              encoding: str = "utf-8", limit: int | None = None) -> str:
    """:func:`read_bytes`, decoded; ``error`` with one line when it is not ``encoding`` text."""
    data = read_bytes(path, what, error, limit)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as err:
        raise error(f"{what} {os.fspath(path)!r} is not {encoding.upper()} text (byte "
                    f"{err.start})") from None


def read_json(path: str | os.PathLike, error: type[JaxmrtaError] = JaxmrtaError,
              what: str = "JSON file"):
    """Parse a JSON file (:func:`read_text`), raising ``error`` with one line on any failure
    (unreadable or oversized file, bad encoding, malformed or too deeply nested JSON, an
    integer past the interpreter's digit limit)."""
    return parse_json(read_text(path, what, error), os.fspath(path), error)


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
    """The lines of a text file (:func:`read_text`; ``what`` names it in the message:
    "MovingAI map"), raising ``error`` with one line when it cannot be read or decoded."""
    return read_text(path, what, error, encoding).splitlines()
