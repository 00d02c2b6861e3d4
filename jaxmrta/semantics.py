"""The collision semantics: what happens to a robot once it has arrived (Definition 1).

Two trajectories collide on a shared vertex at the same time, or by a swap along one edge
(Definition 1); the semantics says which times are compared and where an arrived robot is:

* :attr:`Semantics.VANISH`, ``"vanish"``: Algorithm 1 as written.  Two trajectories are
  compared up to the shorter one's length; a robot leaves the roadmap after its last vertex.
* :attr:`Semantics.STAY`, ``"stay"``: the multi-agent path-finding convention.  An arrived
  robot waits on its goal from then on, so two trajectories are compared up to the longer
  one's length.

The names ``"vanish"`` and ``"stay"`` are the contract (command-line values, plan and study
JSON, stored rows, config hashes): a :class:`Semantics` *is* its name, a ``str`` equal to it,
hashing, printing, ``repr``-ing and serialising as it.  Parse a name once where it enters
(:meth:`Semantics.parse`: :func:`jaxmrta.solve`, the command line, the study config, the
kernels' ``evaluate``) and ask the member what differs; never compare names.  The jitted
kernels take it as a static argument and branch on it when traced (parsing it there); JAX keys
a static argument by its type as well as its value, so the package hands the jitted programs
the plain name (``.value``), as a user calling them does, and each compiles once.  Pure
Python: no NumPy, no JAX.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence

from .constants import NO_VERTEX
from .errors import SemanticsError


class Semantics(enum.StrEnum):
    """The collision semantics, ``"vanish"`` or ``"stay"`` (module docstring)."""

    VANISH = "vanish"
    STAY = "stay"

    def __repr__(self) -> str:
        return repr(self.value)

    @classmethod
    def parse(cls, value) -> Semantics:
        """The member named ``value`` (a member is returned as it is); a one-line
        :class:`~jaxmrta.errors.SemanticsError` for anything else."""
        if type(value) is cls:
            return value
        try:
            member = _MEMBERS.get(value) if isinstance(value, str) else None
        except TypeError:  # an unhashable str subclass
            member = None
        if member is not None:
            return member
        raise SemanticsError(f"unknown semantics {value!r}: use 'vanish' or 'stay'")

    @property
    def parks(self) -> bool:
        """Whether an arrived robot still occupies its goal (``"stay"``): it is on the roadmap,
        and in every neighbourhood, after its last vertex."""
        return self is Semantics.STAY

    def position(self, path: Sequence[int], t: int) -> int:
        """Where the robot on ``path`` is at time ``t >= 0``: ``path[t]``, after arrival its
        goal ``path[-1]`` (``"stay"``) or :data:`~jaxmrta.constants.NO_VERTEX` (``"vanish"``,
        it has left the roadmap; an empty path is nowhere under either)."""
        if t < len(path):
            return path[t]
        return path[-1] if self.parks and len(path) else NO_VERTEX

    def horizon(self, length_p: int, length_q: int) -> int:
        """How many time steps ``t = 0 .. horizon - 1`` two trajectories of ``length_p`` and
        ``length_q`` vertices are compared over: the shorter length (Algorithm 1's ``t_min``,
        ``"vanish"``) or the longer (``"stay"``, the shorter one waiting on its goal)."""
        return max(length_p, length_q) if self.parks else min(length_p, length_q)


#: Each member by its name (what :meth:`Semantics.parse` looks up).
_MEMBERS: dict[str, Semantics] = {s.value: s for s in Semantics}

#: The names, in the order the command line lists them.
SEMANTICS: tuple[str, ...] = tuple(s.value for s in Semantics)
