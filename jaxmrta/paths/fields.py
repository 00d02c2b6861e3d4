"""Neighbour lists and canonical shortest paths on the goal-rooted distance tables
(:func:`jaxmrta.paths.graphs.distances_from_goals`, ``N x V``; never ``V x V``), for the
planners on large roadmaps: the canonical rule is :mod:`jaxmrta.paths.graphs`'s
(:func:`~jaxmrta.paths.graphs.next_vertex`, :func:`~jaxmrta.paths.graphs.canonical_path`).

Host code only: no JAX.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import SolverError
from .graphs import canonical_path
from .graphs import next_vertex as next_vertex


def neighbour_lists(roadmap) -> list[list[int]]:
    """``neighbours[u]``: the neighbours of ``u`` in increasing index order, as Python lists (fast
    to iterate): the roadmap's cached :attr:`~jaxmrta.inputs.roadmap.Roadmap.neighbour_lists`."""
    return roadmap.neighbour_lists


def shortest_path(neighbours, dist: Sequence[int], v: int) -> list[int]:
    """The canonical shortest path from ``v`` to the goal of ``dist``
    (:func:`jaxmrta.paths.graphs.canonical_path` on the unmodified roadmap); a
    :class:`~jaxmrta.errors.SolverError` when the goal is unreachable from ``v``."""
    path = canonical_path(neighbours, dist, v)
    if path is None:
        raise SolverError(f"no path from vertex {v} to its goal: they lie in different components")
    return path
