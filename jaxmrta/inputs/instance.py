"""Instances (a roadmap, robot starts, goals), their JSON exchange format, and deployments.

Instance JSON::

    {"roadmap": {"coords": [[x, y], ...], "edges": [[u, v], ...]},
     "starts": [v, ...], "goals": [v, ...]}

Vertex ids index ``coords``.  Robot ``i`` starts at ``starts[i]``; goal ``j`` is ``goals[j]``.
"""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np

from ..errors import InstanceError, JaxmrtaError
from . import roadmap as _roadmap
from .io import read_json
from .roadmap import Roadmap


@dataclasses.dataclass(frozen=True, eq=False)
class Instance:
    """N robots and N goals on a roadmap.

    Attributes:
      roadmap: the :class:`Roadmap`.
      starts: ``int32[N]`` robot start vertices ``x_i(0)``, distinct.
      goals: ``int32[N]`` goal vertices ``g_j``, distinct.
    """

    roadmap: Roadmap
    starts: np.ndarray
    goals: np.ndarray

    @property
    def n_robots(self) -> int:
        """``N``, the number of robots (and of goals)."""
        return int(self.starts.shape[0])

    def to_json(self) -> dict:
        """The instance JSON: ``{"roadmap": ..., "starts": [...], "goals": [...]}``, the roadmap as
        :meth:`Roadmap.to_json` writes it (:func:`load_instance` reads it back)."""
        return {
            "roadmap": self.roadmap.to_json(),
            "starts": self.starts.tolist(),
            "goals": self.goals.tolist(),
        }


def _vertex_ids(values, what: str, V: int) -> np.ndarray:
    """``values`` (any integer array-like: a list, a NumPy or JAX array) as int32 vertex ids;
    ``what`` names one element ("robot" or "goal").  A boolean is not a vertex id."""
    if isinstance(values, str | bytes | dict) or not hasattr(values, "__len__"):
        raise InstanceError(f"{what}s must be a list of vertex ids")
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise InstanceError(f"{what}s must be a flat list of vertex ids, got shape {list(arr.shape)}")
    if arr.dtype.kind not in "iu" or isinstance(values, list | tuple):
        for n, v in enumerate(values):
            if isinstance(v, bool) or not isinstance(v, int | np.integer):
                raise InstanceError(f"{what} {n} is not an integer vertex id: {v!r}")
    for n, v in enumerate(arr.tolist()):
        if not 0 <= int(v) < V:
            raise InstanceError(f"{what} {n} is at vertex {int(v)}, out of range 0..{V - 1}")
    return arr.astype(np.int32).reshape(-1)


def make_instance(roadmap: Roadmap, starts, goals) -> Instance:
    """Validate and build an :class:`Instance`.

    Raises:
      InstanceError: naming the offending robot, goal or vertex, for a vertex id out of range,
        duplicate starts, duplicate goals, unequal numbers of robots and goals, no robot, or no
        assignment whose distances are all finite (robots and goals in different components),
        or a ``roadmap`` that is no :class:`~jaxmrta.inputs.roadmap.Roadmap`.
    """
    if not isinstance(roadmap, Roadmap):
        raise InstanceError(f"make_instance takes a Roadmap (jaxmrta.grid, from_networkx, ...), "
                            f"got {type(roadmap).__name__}")
    V = roadmap.n_vertices
    starts = _vertex_ids(starts, "robot", V)
    goals = _vertex_ids(goals, "goal", V)
    if len(starts) == 0:
        raise InstanceError("instance has no robot: starts is empty")
    if len(starts) != len(goals):
        raise InstanceError(
            f"instance needs as many goals as robots: {len(starts)} starts, {len(goals)} goals"
        )
    for what, arr in (("robot", starts), ("goal", goals)):
        seen: dict[int, int] = {}
        for n, v in enumerate(arr.tolist()):
            if v in seen:
                raise InstanceError(f"{what}s {seen[v]} and {n} are both at vertex {v}")
            seen[v] = n
    # Some assignment has every distance finite iff every component holds as many goals as
    # robots: each robot can take any goal of its component.
    label = roadmap.components
    n_labels = int(label.max()) + 1
    surplus = (np.bincount(label[starts], minlength=n_labels)
               - np.bincount(label[goals], minlength=n_labels))
    unmatched = np.flatnonzero(surplus[label[starts]] > 0)
    if len(unmatched):
        i = int(unmatched[0])
        raise InstanceError(
            f"no assignment has all distances finite: robot {i} at vertex {int(starts[i])} "
            "cannot be matched to a reachable goal (roadmap disconnected)"
        )
    starts.setflags(write=False)
    goals.setflags(write=False)
    return Instance(roadmap=roadmap, starts=starts, goals=goals)


def instance_from_json(data) -> Instance:
    """Validate instance JSON (already parsed) into an :class:`Instance`."""
    if not isinstance(data, dict):
        raise InstanceError("instance JSON must be an object")
    missing = [key for key in ("roadmap", "starts", "goals") if key not in data]
    if missing:
        raise InstanceError(f"instance JSON lacks {', '.join(repr(m) for m in missing)}")
    return make_instance(_roadmap.from_json(data["roadmap"]), data["starts"], data["goals"])


def load_instance(path: str | os.PathLike) -> Instance:
    """Read and validate an instance JSON file (at most
    :data:`jaxmrta.limits.MAX_INPUT_BYTES`); :class:`InstanceError` with one line otherwise."""
    if not isinstance(path, str | os.PathLike):
        raise InstanceError(f"load_instance takes a file path, got {type(path).__name__}")
    try:
        return instance_from_json(read_json(path, InstanceError, "instance JSON"))
    except JaxmrtaError as err:
        msg = str(err)
        prefix = f"{os.fspath(path)}: "
        raise type(err)(msg if msg.startswith(prefix) else prefix + msg) from None


def save_instance(instance: Instance, path: str | os.PathLike) -> None:
    """Write an instance JSON file."""
    with open(path, "w", encoding="utf-8") as f:
        json.dump(instance.to_json(), f)
        f.write("\n")
