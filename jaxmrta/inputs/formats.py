"""The multi-agent path-finding tools' file formats: solutions as LaCAM, PIBT and Kei18's
mapf-visualizer write them, MovingAI ``.map`` files, and a flat CSV of plans.

Solution text (one line per time step, the configuration of every agent at ``t``)::

    0:(x,y),(x,y),...
    1:(x,y),(x,y),...

``x`` is the column and ``y`` the row of a grid cell.  Besides the time steps, a line may be
empty or a header line ``key=value`` or ``key:value`` (LaCAM's and TSWAP's output files:
``agents=``, ``solution=``, ``elapsed_assignment:0``, ...), which are skipped; any other
line is an error naming its line number.  Cells map to vertices through the roadmap's
coordinates, which for :func:`jaxmrta.inputs.roadmap.grid` and :func:`jaxmrta.inputs.gridmap.from_movingai`
are exactly the cells ``(x, y)``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from ..errors import PlanError, RoadmapError
from .gridmap import GridMap
from .roadmap import Roadmap

_STEP = re.compile(r"^\s*([+-]?\d+)\s*:(.*)$")
_CELL = re.compile(r"\(\s*(-?\d+)\s*,\s*(-?\d+)\s*\)")
#: A time step's configuration: cells, each followed by a comma (the last one optionally).
_CONFIG = re.compile(r"^\s*(\(\s*-?\d+\s*,\s*-?\d+\s*\)\s*(,\s*|$))*$")
_HEADER = re.compile(r"^\s*[A-Za-z_][\w.-]*\s*[=:]")


def read_solution(text: str, roadmap: Roadmap) -> list[list[int]]:
    """Per-robot vertex sequences from solution text (see the module docstring).

    Every robot's sequence has one vertex per time step, up to the last line; a robot that
    stays at its goal repeats it (trim the trailing repeats for a plan's paths).

    Raises:
      PlanError: naming the line: a line that is neither a time step nor a header, no time
        step, steps out of order, a different number of agents on some line, an integer of
        more than :data:`jaxmrta.limits.MAX_DIGITS` digits, or a cell that is not a vertex
        of the roadmap.
    """
    from ..limits import parse_int

    grid = GridMap.from_roadmap(roadmap)
    configs: list[list[int]] = []
    for n, line in enumerate(text.splitlines(), start=1):
        m = _STEP.match(line)
        if m is None:
            if line.strip() and not _HEADER.match(line):
                raise PlanError(f"solution line {n}: expected a time step 't:(x,y),(x,y),...' or "
                                f"a 'key=value' header, got {line.strip()[:40]!r}")
            continue
        where = f"solution line {n}"
        step = parse_int(m.group(1), f"{where}: time step", PlanError)
        if step != len(configs):
            raise PlanError(f"{where}: time step {m.group(1)} where {len(configs)} was expected")
        if not _CONFIG.match(m.group(2)):
            raise PlanError(f"{where}: expected the agents' cells '(x,y),(x,y),...' after "
                            f"'{m.group(1)}:', got {m.group(2).strip()[:40]!r}")
        config = []
        for x, y in _CELL.findall(m.group(2)):
            x, y = (parse_int(c, f"{where}: cell", PlanError) for c in (x, y))
            inside = 0 <= x < grid.width and 0 <= y < grid.height
            v = int(grid.vertex[y, x]) if inside else -1
            if v < 0:
                where = "blocked" if inside else f"outside the {grid.width}x{grid.height} grid"
                raise PlanError(f"solution line {n}: cell ({x},{y}) is {where}: not a free cell "
                                "of the roadmap")
            config.append(v)
        if configs and len(config) != len(configs[0]):
            raise PlanError(f"solution line {n}: {len(config)} agents where line 1 has {len(configs[0])}")
        configs.append(config)
    if not configs or not configs[0]:
        raise PlanError("solution text has no 't:(x,y),...' line")
    return [list(p) for p in zip(*configs, strict=True)]


#: Header keys of solution text (LaCAM's result files) that state a figure of the plan, and
#: the figure (:data:`jaxmrta.check.FIGURES`) :func:`jaxmrta.check.check_plan` verifies them as.
#: The other headers (``agents``, ``solver``, ``comp_time``, the tools' own bounds for a fixed
#: assignment ``soc_lb`` and ``makespan_lb``, ...) state nothing about the plan checked here.
TEXT_FIGURES = {"soc": "sum_of_costs", "makespan": "makespan"}


def solution_figures(text: str) -> dict:
    """The figures that solution text's headers state (:data:`TEXT_FIGURES`), by figure
    name: an integer, or the header's text when it is none (which the check then names)."""
    from ..limits import parse_int

    out = {}
    for line in text.splitlines():
        if _STEP.match(line) or not _HEADER.match(line):
            continue
        key, value = re.split(r"\s*[=:]\s*", line.strip(), maxsplit=1)
        if key in TEXT_FIGURES:
            try:
                out[TEXT_FIGURES[key]] = parse_int(value, key, PlanError)
            except PlanError:
                out[TEXT_FIGURES[key]] = value.strip()[:40]
    return out


def write_solution(paths: Sequence[Sequence[int]], roadmap: Roadmap) -> str:
    """Solution text for ``paths`` (a robot that has arrived stays at its goal, as the
    visualizer and the MAPF tools expect)."""
    grid = GridMap.from_roadmap(roadmap)
    cells = [grid.cell(v) for v in range(roadmap.n_vertices)]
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
    grid = GridMap.from_roadmap(roadmap)
    free = grid.vertex >= 0
    right = free[:, :-1] & free[:, 1:]
    down = free[:-1, :] & free[1:, :]
    want = {tuple(e) for e in np.concatenate([
        np.stack([grid.vertex[:, :-1][right], grid.vertex[:, 1:][right]], axis=1),
        np.stack([grid.vertex[:-1, :][down], grid.vertex[1:, :][down]], axis=1)]).tolist()}
    have = {(int(u), int(v)) for u, v in roadmap.edges.tolist()}
    if {(min(e), max(e)) for e in want} != have:
        raise RoadmapError("the roadmap is not the 4-connected grid of its cells: no .map describes it")
    body = "\n".join("".join("." if f else "@" for f in row) for row in free)
    height, width = free.shape
    return f"type octile\nheight {height}\nwidth {width}\nmap\n{body}\n"


def plan_rows(paths: Sequence[Sequence[int]], roadmap: Roadmap) -> list[tuple[int, int, int, float, float]]:
    """``(robot, t, vertex, x, y)`` for every step of every path, for a CSV or a DataFrame."""
    xy = np.asarray(roadmap.coords)
    return [(i, t, int(v), float(xy[v, 0]), float(xy[v, 1]))
            for i, p in enumerate(paths) for t, v in enumerate(p)]
