"""Grid maps: roadmaps whose vertices are the free cells of a grid, and MovingAI ``.map`` files.

A :class:`GridMap` goes between a plan's vertex ids and the cells ``(x, y)`` that the field's
formats speak of (MovingAI maps and scenarios, :mod:`jaxmrta.inputs.scenario`; solution texts,
:mod:`jaxmrta.inputs.formats`).
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from ..constants import NO_VERTEX
from ..errors import RoadmapError
from .roadmap import Roadmap, from_edges

#: MovingAI ``.map`` characters: passable and blocked terrain.
MOVINGAI_PASSABLE = frozenset(".GS")
MOVINGAI_BLOCKED = frozenset("@OTW")

#: A roadmap's coordinates name grid cells (:meth:`GridMap.from_roadmap`, size inferred) only if
#: their extent holds at most this many cells per vertex (plus 4096).
_SPARSE_CELLS = 64


@dataclasses.dataclass(frozen=True, eq=False)
class GridMap:
    """A roadmap whose vertices are the free cells of a ``width x height`` grid.

    Vertex ``v`` is cell ``(x, y) = roadmap.coords[v]``: ``x`` the column, ``y`` the row
    (row 0 is a MovingAI map's first text line).  Plans keep vertex ids; this table goes
    between them and cells.

    Attributes:
      roadmap: the :class:`Roadmap`.
      width, height: the grid's columns and rows.
      vertex: ``int32[height, width]``: ``vertex[y, x]`` is the vertex of cell ``(x, y)``,
        ``NO_VERTEX`` (-1) for a blocked cell.
    """

    roadmap: Roadmap
    width: int
    height: int
    vertex: np.ndarray

    @classmethod
    def from_roadmap(cls, roadmap: Roadmap, width: int | None = None,
                     height: int | None = None) -> GridMap:
        """The cells of a roadmap whose coordinates are distinct non-negative integers (a
        :func:`grid`, :func:`obstacle_grid` or MovingAI roadmap, or their JSON); the size
        defaults to the coordinates' extent, which may then hold at most ``64 V + 4096`` cells.

        Raises:
          RoadmapError: coordinates that are not grid cells, or cells outside the size.
        """
        xy = np.asarray(roadmap.coords, dtype=np.float64)
        cells = xy.astype(np.int64)
        if not (np.array_equal(cells, xy) and (cells >= 0).all()):
            raise RoadmapError("roadmap vertices are not grid cells: coordinates must be "
                               "non-negative integers (x, y)")
        if width is None or height is None:
            width, height = (int(c) + 1 for c in cells.max(axis=0))
            if width * height > _SPARSE_CELLS * len(cells) + 4096:
                raise RoadmapError(f"roadmap vertices are not grid cells: {len(cells)} vertices "
                                   f"spread over a {width}x{height} grid")
        if (cells[:, 0] >= width).any() or (cells[:, 1] >= height).any():
            raise RoadmapError(f"roadmap has cells outside a {width}x{height} grid")
        vertex = np.full((height, width), NO_VERTEX, dtype=np.int32)
        vertex[cells[:, 1], cells[:, 0]] = np.arange(len(cells), dtype=np.int32)
        if (vertex >= 0).sum() != len(cells):
            raise RoadmapError("roadmap vertices are not grid cells: two share a cell")
        vertex.setflags(write=False)
        return cls(roadmap=roadmap, width=width, height=height, vertex=vertex)

    def vertex_at(self, x: int, y: int) -> int:
        """The vertex of cell ``(x, y)``.

        Raises:
          RoadmapError: a cell outside the grid or blocked.
        """
        if not (0 <= x < self.width and 0 <= y < self.height):
            raise RoadmapError(f"cell ({x}, {y}) is outside the {self.width}x{self.height} grid")
        v = int(self.vertex[y, x])
        if v == NO_VERTEX:
            raise RoadmapError(f"cell ({x}, {y}) is blocked")
        return v

    def cell(self, v: int) -> tuple[int, int]:
        """The cell ``(x, y)`` of vertex ``v``."""
        x, y = self.roadmap.coords[v]
        return int(x), int(y)


def read_movingai(path: str | os.PathLike) -> GridMap:
    """Read a MovingAI ``.map`` grid (``type``, ``height``, ``width``, ``map``, then rows).

    The header must agree with the rows: ``type octile`` (the type may be left out), exactly
    ``height`` rows (trailing empty lines aside) of exactly ``width`` cells each; any other
    map is refused (:class:`RoadmapError`, one line), never read truncated.

    ``.``, ``G`` and ``S`` are passable; ``@``, ``O``, ``T`` and ``W`` blocked; passable cells
    are 4-connected (no diagonal moves, as the MAPF tools read these maps).  Passable cells
    are numbered row by row; cell ``(x, y)`` (column x, row y from the top) is the vertex with
    coordinates ``(x, y)``.
    """
    from .io import read_lines

    name = os.fspath(path)
    lines = read_lines(path, "MovingAI map", RoadmapError, encoding="ascii")
    header: dict[str, str] = {}
    body_at = None
    for at, line in enumerate(lines):
        words = line.split()
        if not words:
            continue
        if words[0].lower() == "map":
            body_at = at + 1
            break
        header[words[0].lower()] = words[1] if len(words) > 1 else ""
    from ..limits import check_cells, parse_int

    if header.get("type", "octile") != "octile":
        raise RoadmapError(f"MovingAI map {name!r} is of type {header['type'][:20]!r}: only "
                           "'type octile' grids are read")
    try:
        height, width = (parse_int(header[k], k, RoadmapError) for k in ("height", "width"))
    except (KeyError, RoadmapError):
        raise RoadmapError(f"MovingAI map {name!r} lacks a valid height/width header") from None
    if height < 1 or width < 1:
        raise RoadmapError(f"MovingAI map {name!r}: height {height} and width {width} must be "
                           "positive")
    if body_at is None:
        raise RoadmapError(f"MovingAI map {name!r} has no 'map' line")
    check_cells(height * width, f"MovingAI map {name!r}", RoadmapError)
    rows = [line.rstrip("\r") for line in lines[body_at:]]
    while rows and not rows[-1].strip():
        rows.pop()  # trailing empty lines
    if len(rows) != height:
        raise RoadmapError(f"MovingAI map {name!r} has {len(rows)} rows, its header says "
                           f"height {height}")
    short = next((y for y, r in enumerate(rows) if len(r) != width), None)
    if short is not None:
        raise RoadmapError(f"MovingAI map {name!r}: row {short} has {len(rows[short])} cells, "
                           f"its header says width {width}")
    cells = {}
    for y, row in enumerate(rows):
        for x, ch in enumerate(row[:width]):
            if ch in MOVINGAI_PASSABLE:
                cells[(x, y)] = len(cells)
            elif ch not in MOVINGAI_BLOCKED:
                raise RoadmapError(f"MovingAI map {name!r}: unknown terrain {ch!r} at ({x}, {y})")
    if not cells:
        raise RoadmapError(f"MovingAI map {name!r} has no passable cell")
    edges = [(v, cells[(x + dx, y + dy)]) for (x, y), v in cells.items()
             for dx, dy in ((1, 0), (0, 1)) if (x + dx, y + dy) in cells]
    return GridMap.from_roadmap(from_edges(len(cells), edges, list(cells)), width, height)


def from_movingai(path: str | os.PathLike) -> Roadmap:
    """The roadmap of a MovingAI ``.map`` grid (see :func:`read_movingai`, which also gives
    the cell <-> vertex table); vertex coordinates are the cells ``(x, y)``."""
    return read_movingai(path).roadmap
