"""The output guard: which existing files a command may replace.

A command writes the files it was asked to write (``-o``, ``--csv``, ``--db``, ...).  Besides
them it writes a file (the study's ``report.md`` and figures beside its store, the figures of
``report --figures``, the ``.map`` beside ``export --format mapf-visualizer``'s output) only
when no file is there, or when the one there is jaxmrta's own from an earlier run, recognised
by

- :data:`MARKER` in the file: the report's last line ``<!-- written by jaxmrta -->``, and the
  figures' ``Creator`` metadata (PNG text chunk, PDF and SVG metadata), both written with it;
- for a MovingAI ``.map``, a format with no room for a marker, its text: a ``.map`` that is
  already exactly the map the command would write is left as it is.

Any other file is refused before anything is written (one line, exit 2), unless the command is
given ``--force``.
"""

from __future__ import annotations

import os

from .errors import OutputError

#: What jaxmrta writes into the files it creates beside those it was asked for.
MARKER = "written by jaxmrta"

#: The report's marker line (a Markdown comment: invisible when rendered).
REPORT_MARKER = f"<!-- {MARKER} -->"

#: Metadata that marks a figure (``Figure.savefig(..., metadata=FIGURE_METADATA)``).
FIGURE_METADATA = {"Creator": MARKER}

#: Files larger than this are not read for the marker (none of jaxmrta's is as large).
_MARKED_BYTES = 64 << 20


def is_marked(path: str | os.PathLike) -> bool:
    """Whether the file ``path`` carries :data:`MARKER` (jaxmrta wrote it)."""
    try:
        if os.path.getsize(path) > _MARKED_BYTES:
            return False
        with open(path, "rb") as f:
            return MARKER.encode() in f.read(_MARKED_BYTES)
    except OSError:
        return False


def claim(path: str | os.PathLike, what: str, *, force: bool = False,
          content: str | None = None) -> None:
    """Refuse to replace ``path`` (``what`` names it: "the report beside the store") unless
    it is absent, jaxmrta's own (:func:`is_marked`, or its text is exactly ``content``), or
    ``force``.

    Raises:
      OutputError: one line naming ``what`` and the path, and ``--force``.
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        raise OutputError(f"{what} {path!r} is a directory")
    if force or not os.path.lexists(path):
        return
    if content is not None:
        try:
            with open(path, "rb") as f:
                if f.read(len(content.encode()) + 1) == content.encode():
                    return
        except OSError:
            pass
    elif is_marked(path):
        return
    raise OutputError(f"{what} {path!r} is a file jaxmrta did not write: refusing to replace "
                      "it (move it away, or pass --force)")
