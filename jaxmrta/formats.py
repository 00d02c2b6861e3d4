"""The multi-agent path-finding tools' file formats: solutions as LaCAM, PIBT and Kei18's
mapf-visualizer write them, MovingAI ``.map`` files, and a flat CSV of plans.

Solution text (one line per time step, the configuration of every agent at ``t``)::

    0:(x,y),(x,y),...
    1:(x,y),(x,y),...

``x`` is the column and ``y`` the row of a grid cell.  Lines that do not start with ``t:`` (the
``key=value`` header of LaCAM's output files, a ``solution=`` line) are skipped.  Cells map to
vertices through the roadmap's coordinates, which for :func:`jaxmrta.roadmap.grid` and
:func:`jaxmrta.roadmap.from_movingai` are exactly the cells ``(x, y)``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from .errors import PlanError, RoadmapError
from .roadmap import Roadmap

_STEP = re.compile(r"^\s*(\d+)\s*:(.*)$")
_CELL = re.compile(r"\(\s*(-?\d+)\s*,\s*(-?\d+)\s*\)")


def cell_table(roadmap: Roadmap) -> dict[tuple[int, int], int]:
    """``{(x, y): vertex}`` for a roadmap whose coordinates are distinct integer cells.

    Raises:
      RoadmapError: the coordinates are not distinct integer cells (a hexagonal lattice, a
        roadmap from networkx with real positions), so cells do not name vertices.
    """
    xy = np.asarray(roadmap.coords, dtype=np.float64)
    cells = np.rint(xy).astype(np.int64)
    if not np.array_equal(cells, xy):
        raise RoadmapError("the roadmap's coordinates are not integer grid cells")
    table = {(int(x), int(y)): v for v, (x, y) in enumerate(cells.tolist())}
    if len(table) != roadmap.n_vertices:
        raise RoadmapError("two vertices of the roadmap share a grid cell")
    return table


def read_solution(text: str, roadmap: Roadmap) -> list[list[int]]:
    """Per-robot vertex sequences from solution text (see the module docstring).

    Every robot's sequence has one vertex per time step, up to the last line; a robot that
    stays at its goal repeats it (trim the trailing repeats for a plan's paths).

    Raises:
      PlanError: no time step, steps out of order, a different number of agents on some line,
        or a cell that is not a vertex of the roadmap.
    """
    table = cell_table(roadmap)
    configs: list[list[int]] = []
    for n, line in enumerate(text.splitlines(), start=1):
        m = _STEP.match(line)
        if m is None:
            continue
        if int(m.group(1)) != len(configs):
            raise PlanError(f"solution line {n}: time step {m.group(1)} where {len(configs)} was expected")
        config = []
        for x, y in _CELL.findall(m.group(2)):
            v = table.get((int(x), int(y)))
            if v is None:
                raise PlanError(f"solution line {n}: cell ({x},{y}) is not a free cell of the roadmap")
            config.append(v)
        if configs and len(config) != len(configs[0]):
            raise PlanError(f"solution line {n}: {len(config)} agents where line 1 has {len(configs[0])}")
        configs.append(config)
    if not configs or not configs[0]:
        raise PlanError("solution text has no 't:(x,y),...' line")
    return [list(p) for p in zip(*configs, strict=True)]


def write_solution(paths: Sequence[Sequence[int]], roadmap: Roadmap) -> str:
    """Solution text for ``paths`` (a robot that has arrived stays at its goal, as the
    visualizer and the MAPF tools expect)."""
    cells = {v: xy for xy, v in cell_table(roadmap).items()}
    horizon = max((len(p) for p in paths), default=0)
    lines = []
    for t in range(horizon):
        row = "".join("({},{}),".format(*cells[p[min(t, len(p) - 1)]]) for p in paths)
        lines.append(f"{t}:{row}")
    return "\n".join(lines) + "\n"


def write_movingai_map(roadmap: Roadmap) -> str:
    """The roadmap as a MovingAI ``.map`` (``type octile``; free cells ``.``, others ``@``).

    Raises:
      RoadmapError: the roadmap is not a 4-connected grid of its cells (some edge joins cells
        that are not side by side, or two side-by-side cells are not joined), so a ``.map``
        would describe another graph.
    """
    table = cell_table(roadmap)
    xs = [x for x, _ in table]
    ys = [y for _, y in table]
    if min(xs) < 0 or min(ys) < 0:
        raise RoadmapError("the roadmap has cells with negative coordinates")
    width, height = max(xs) + 1, max(ys) + 1
    want = {(v, table[(x + dx, y + dy)]) for (x, y), v in table.items()
            for dx, dy in ((1, 0), (0, 1)) if (x + dx, y + dy) in table}
    have = {(int(u), int(v)) for u, v in roadmap.edges.tolist()}
    if {tuple(sorted(e)) for e in want} != have:
        raise RoadmapError("the roadmap is not the 4-connected grid of its cells: no .map describes it")
    rows = [["@"] * width for _ in range(height)]
    for x, y in table:
        rows[y][x] = "."
    body = "\n".join("".join(r) for r in rows)
    return f"type octile\nheight {height}\nwidth {width}\nmap\n{body}\n"


def plan_rows(paths: Sequence[Sequence[int]], roadmap: Roadmap) -> list[tuple[int, int, int, float, float]]:
    """``(robot, t, vertex, x, y)`` for every step of every path, for a CSV or a DataFrame."""
    xy = np.asarray(roadmap.coords)
    return [(i, t, int(v), float(xy[v, 0]), float(xy[v, 1]))
            for i, p in enumerate(paths) for t, v in enumerate(p)]
