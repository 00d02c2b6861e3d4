"""Roadmap specifications as text, as the command line and study configs write them:
``grid:ROWSxCOLS``, ``hex:ROWSxCOLS``, ``movingai:PATH`` (a ``.map`` file) and ``json:PATH``
(a roadmap or instance JSON file).

``grid:4x3`` is 4 rows by 3 columns (:func:`jaxmrta.inputs.roadmap.grid`): the number of rows comes
first, so its cells ``(x, y)`` have ``x < 3`` and ``y < 4``, and a MovingAI scenario for it
says width 3, height 4 (MovingAI writes width first).  Sizes above
:data:`jaxmrta.limits.MAX_CELLS` cells are refused before anything is allocated."""

from __future__ import annotations

from ..errors import RoadmapError
from .gridmap import GridMap, read_movingai
from .io import read_json
from .roadmap import Roadmap, from_json, grid, hexagonal

#: The spec forms, for messages.
SPEC_FORMS = "grid:ROWSxCOLS, hex:ROWSxCOLS, movingai:PATH or json:PATH"


def _read(spec: str) -> Roadmap | GridMap:
    """The roadmap (or, for ``movingai:``, the grid map) that a spec names: ``grid:ROWSxCOLS``,
    ``hex:ROWSxCOLS``, ``movingai:PATH`` or ``json:PATH`` (a roadmap JSON, or an instance JSON's
    ``roadmap``); :class:`~jaxmrta.errors.RoadmapError` with the spec for anything else."""
    if not isinstance(spec, str):
        raise RoadmapError(f"roadmap spec must be a string, got {spec!r}")
    kind, _, arg = spec.partition(":")
    if kind in ("grid", "hex"):
        from ..limits import parse_int

        try:
            a, b = (parse_int(x, f"roadmap spec {spec!r}", RoadmapError)
                    for x in arg.lower().split("x"))
        except (ValueError, RoadmapError):
            raise RoadmapError(f"roadmap spec {spec!r}: expected {kind}:ROWSxCOLS (rows first), "
                               f"e.g. {kind}:10x10") from None
        return grid(a, b) if kind == "grid" else hexagonal(a, b)
    if kind == "movingai":
        return read_movingai(arg)
    if kind == "json":
        data = read_json(arg, RoadmapError, "roadmap JSON")
        try:
            return from_json(data.get("roadmap", data) if isinstance(data, dict) else data)
        except RoadmapError as err:
            raise RoadmapError(f"{arg}: {err}") from None
    raise RoadmapError(f"unknown roadmap spec {spec!r}: use {SPEC_FORMS}")


def parse_spec(spec: str) -> Roadmap:
    """The roadmap a spec names.

    Raises:
      RoadmapError: an unknown or malformed spec, an unreadable or invalid file.
    """
    found = _read(spec)
    return found.roadmap if isinstance(found, GridMap) else found


def parse_grid_spec(spec: str) -> GridMap:
    """The roadmap a spec names with its cells: a MovingAI map's own size, a grid's
    ``COLS x ROWS``, a JSON roadmap's coordinate extent.

    Raises:
      RoadmapError: as :func:`parse_spec`, or a roadmap whose vertices are not grid cells
        (``hex:``, a JSON roadmap with other coordinates).
    """
    found = _read(spec)
    if isinstance(found, GridMap):
        return found
    try:
        return GridMap.from_roadmap(found)
    except RoadmapError as err:
        raise RoadmapError(f"roadmap {spec!r} has no cells to name: {err}") from None
