"""Starts and goals given as grid cells: MovingAI ``.scen`` files and ``"x,y;x,y"`` lists.

A ``.scen`` file (MovingAI MAPF benchmark) is a line ``version 1`` and then one agent a line,
tab-separated: ``bucket map width height start_x start_y goal_x goal_y optimal_length``,
``x`` the column and ``y`` the row of the map (row 0 its first text line).  The first ``n``
agents form the ``n``-agent instance.  Cells become vertex ids through
:class:`~jaxmrta.inputs.gridmap.GridMap`.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import InstanceError, RoadmapError
from .gridmap import GridMap
from .io import read_lines
from .roadmap import Roadmap

#: Fields of a scenario line.
_FIELDS = 9


def _grid(cells: GridMap | Roadmap) -> GridMap:
    return cells if isinstance(cells, GridMap) else GridMap.from_roadmap(cells)


def _agents(path: str | os.PathLike) -> list[tuple[int, list[str]]]:
    """``(line number, fields)`` of every agent line of a scenario file."""
    name = os.fspath(path)
    lines = read_lines(path, "scenario", InstanceError)
    numbered = [(n, line) for n, line in enumerate(lines, 1) if line.strip()]
    if not numbered or numbered[0][1].split()[:1] != ["version"]:
        raise InstanceError(f"{name}: not a MovingAI scenario: the first line must be 'version 1'")
    agents = []
    for n, line in numbered[1:]:
        fields = line.split("\t")
        if len(fields) != _FIELDS:
            fields = line.split()
        if len(fields) != _FIELDS:
            raise InstanceError(f"{name}:{n}: expected {_FIELDS} tab-separated fields (bucket map "
                                f"width height start_x start_y goal_x goal_y optimal_length), "
                                f"got {len(fields)}")
        agents.append((n, fields))
    return agents


def read_scenario(path: str | os.PathLike, cells: GridMap | Roadmap,
                  n: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The starts and goals of the first ``n`` agents of a MovingAI scenario (all when
    ``None``), as vertex ids of ``cells``' roadmap.

    Args:
      path: the ``.scen`` file.
      cells: the map (:func:`~jaxmrta.inputs.gridmap.read_movingai`); a plain grid roadmap is read
        through :meth:`GridMap.from_roadmap`, its size being its cells' extent.
      n: how many agents, at least 1.

    Returns:
      ``(starts, goals)``, ``int32[n]`` each; agent ``i`` is robot ``i`` and goal ``i``.

    Raises:
      InstanceError: one line naming the file and line: an unreadable file, no ``version``
        line, a line without nine fields or with non-integer numbers, a width/height other
        than the map's, an agent's cell outside the map or blocked, ``n`` beyond the file.
        Every line's format is checked; cells only for the agents taken.
    """
    name = os.fspath(path)
    grid = _grid(cells)
    agents = _agents(path)
    if n is None:
        n = len(agents)
    if not isinstance(n, int | np.integer) or isinstance(n, bool) or n < 1:
        raise InstanceError(f"number of agents must be a positive integer, got {n!r}")
    numbers = []
    for line, fields in agents:
        try:
            numbers.append([int(x) for x in fields[2:8]])
            float(fields[8])
        except ValueError:
            raise InstanceError(f"{name}:{line}: width, height and the cells must be integers, "
                                f"the optimal length a number: {' '.join(fields)!r}") from None
    if n > len(agents):
        raise InstanceError(f"{name}: {n} agents requested, the scenario has {len(agents)}")
    starts, goals = [], []
    for i in range(n):
        line, (width, height, sx, sy, gx, gy) = agents[i][0], numbers[i]
        if (width, height) != (grid.width, grid.height):
            raise InstanceError(f"{name}:{line}: scenario is for a {width}x{height} map (width x "
                                f"height), the map is {grid.width}x{grid.height} (a grid: spec "
                                f"names rows first: grid:{height}x{width} is this scenario's)")
        for what, out, x, y in (("start", starts, sx, sy), ("goal", goals, gx, gy)):
            try:
                out.append(grid.vertex_at(x, y))
            except RoadmapError as err:
                raise InstanceError(f"{name}:{line}: agent {i} {what}: {err}") from None
    return np.asarray(starts, dtype=np.int32), np.asarray(goals, dtype=np.int32)


def parse_cells(text: str, cells: GridMap | Roadmap, what: str = "cell") -> np.ndarray:
    """``int32[n]``: the vertices of the cells ``"x,y;x,y;..."`` (spaces allowed);
    ``what`` names one element in messages ("start", "goal").

    Raises:
      InstanceError: a malformed list, or a cell outside the grid or blocked.
    """
    grid = _grid(cells)
    out = []
    items = [item.strip() for item in str(text).split(";")]
    if items and items[-1] == "":
        items.pop()
    if not items:
        raise InstanceError(f"no {what} cells given: expected \"x,y;x,y;...\"")
    for k, item in enumerate(items):
        try:
            x, y = (int(c) for c in item.split(","))
        except ValueError:
            raise InstanceError(f"{what} {k}: expected a cell \"x,y\" of integers, got {item!r}") from None
        try:
            out.append(grid.vertex_at(x, y))
        except RoadmapError as err:
            raise InstanceError(f"{what} {k}: {err}") from None
    return np.asarray(out, dtype=np.int32)
