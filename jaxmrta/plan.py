"""Plans: the result of every method, and the plan JSON exchanged by ``solve`` and ``check``.

Plan JSON::

    {"method": "mdta+gm", "semantics": "vanish",
     "assignment": [goal index per robot], "paths": [[vertex at t = 0, 1, ...] per robot],
     "total_distance": int, "collision_free": bool, "collisions": [[i, k], ...],
     "lower_bound": int (the MDTA total, eq. B.1), "loss": total_distance - lower_bound,
     "makespan_lower_bound": int (b, the least longest distance of any assignment),
     "status": "ok" | "no_collision_free_plan" | "time_limit" | "collisions",
     "reason": str (when not "ok"),
     "stats": {...}}

``collisions`` lists the colliding robot pairs ``i < k`` by Definition 1 under ``semantics``.
A plan whose path repeats a vertex (a wait) must declare ``"allow_wait": true``;
``extras`` carries such additional top-level fields through ``to_json`` / ``from_json``.
``makespan_lower_bound`` (:func:`jaxmrta.assign.objectives.bottleneck`: no plan finishes
before it) is optional in plan JSON read back: plans written without it still parse.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping

from .errors import PlanError
from .semantics import SEMANTICS
from .status import PLAN_STATUSES, Status

#: Plan status values (the plan JSON's ``"status"``).
STATUSES: tuple[str, ...] = tuple(str(s) for s in PLAN_STATUSES)

#: Keys of every plan JSON object (``reason`` only when ``status != "ok"``).
_REQUIRED = ("method", "semantics", "assignment", "paths", "total_distance", "collision_free",
             "collisions", "lower_bound", "status")
_OWN = frozenset(_REQUIRED) | {"loss", "reason", "stats", "allow_wait", "makespan_lower_bound"}

#: Stats every centralized plan carries (zeros where a phase did not run).
STAT_KEYS: tuple[str, ...] = (
    "wall_time", "assign_time", "gm_time", "ilp_build_time", "ilp_solve_time", "edge_removals",
    "goal_exchanges", "gm_iterations", "initial_total_distance", "initial_collisions",
)


class Stats(Mapping):
    """A plan's statistics: a read-only mapping (a plan is made once, by :func:`make_plan`;
    ``dataclasses.replace(plan, stats=...)`` gives a plan with other statistics)."""

    __slots__ = ("_values",)

    def __init__(self, values: Mapping | None = None):
        self._values = dict(values or {})

    def __getitem__(self, key):
        return self._values[key]

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __repr__(self) -> str:
        return f"Stats({self._values!r})"

    def __reduce__(self):
        return (Stats, (self._values,))


@dataclasses.dataclass(frozen=True)
class Plan:
    """A task assignment and one trajectory per robot.

    Attributes:
      method: the method name (``"mdta+gm"``, ...).
      semantics: ``"vanish"`` or ``"stay"``, the collision semantics it was planned under.
      assignment: ``f_i``, the goal index of each robot (a permutation of ``0..N-1``).
      paths: ``xi_i``, the vertex of robot ``i`` at ``t = 0, 1, ...`` until it reaches its goal.
      total_distance: ``sum_i l(xi_i)``, edges travelled (eq. 3.1; waits excluded).
      collisions: colliding robot pairs ``(i, k)``, ``i < k``, by Definition 1.
      lower_bound: the MDTA total distance, a lower bound of every plan's total.
      status: a :class:`~jaxmrta.status.Status` of :data:`PLAN_STATUSES
        <jaxmrta.status.PLAN_STATUSES>` (a string value is converted).
      reason: why the status is not ``"ok"`` (empty when it is).
      stats: timings and counters (see :data:`STAT_KEYS`), JSON numbers; read-only
        (:class:`Stats`).
      allow_wait: whether the paths may repeat a vertex (a wait).
      extras: further top-level JSON fields (for example ``sum_of_costs``), kept as given.
      makespan_lower_bound: ``b = min_phi max_i D_{i, phi_i}``, a lower bound of every plan's
        makespan (:func:`jaxmrta.assign.objectives.bottleneck`); ``None`` when not stated.
    """

    method: str
    semantics: str
    assignment: tuple[int, ...]
    paths: tuple[tuple[int, ...], ...]
    total_distance: int
    collisions: tuple[tuple[int, int], ...]
    lower_bound: int
    status: Status = Status.OK
    reason: str = ""
    stats: Mapping = dataclasses.field(default_factory=Stats)
    allow_wait: bool = False
    extras: Mapping = dataclasses.field(default_factory=dict)
    makespan_lower_bound: int | None = None

    def __post_init__(self):
        if self.status not in STATUSES:
            raise PlanError(f"plan status {self.status!r} is not one of {', '.join(STATUSES)}")
        object.__setattr__(self, "status", Status(self.status))
        if not isinstance(self.stats, Stats):
            object.__setattr__(self, "stats", Stats(self.stats))

    @property
    def collision_free(self) -> bool:
        """Whether no pair of trajectories collides (:attr:`collisions` is empty)."""
        return not self.collisions

    @property
    def loss(self) -> int:
        """``total_distance - lower_bound`` (Figure 6.3(c))."""
        return self.total_distance - self.lower_bound

    @property
    def makespan(self) -> int:
        """``max_i (len(xi_i) - 1)``: the last arrival time (the plan JSON's ``makespan``)."""
        return max((len(p) - 1 for p in self.paths), default=0)

    @property
    def sum_of_costs(self) -> int:
        """``sum_i (len(xi_i) - 1)``: the arrival times, waits included (the plan JSON's
        ``sum_of_costs``)."""
        return sum(len(p) - 1 for p in self.paths)

    @property
    def n_robots(self) -> int:
        """``N``, the number of robots."""
        return len(self.assignment)

    def to_json(self) -> dict:
        """The plan JSON: the fields above (``collision_free`` and ``loss`` derived; ``reason`` only
        when the status is not ``"ok"``, ``allow_wait`` only when true, ``makespan_lower_bound``
        only when stated), then :attr:`extras`; :meth:`from_json` reads it back."""
        out = {
            "method": self.method,
            "semantics": self.semantics,
            "assignment": [int(j) for j in self.assignment],
            "paths": [[int(v) for v in p] for p in self.paths],
            "total_distance": int(self.total_distance),
            "collision_free": self.collision_free,
            "collisions": [[int(i), int(k)] for i, k in self.collisions],
            "lower_bound": int(self.lower_bound),
            "loss": int(self.loss),
        }
        if self.makespan_lower_bound is not None:
            out["makespan_lower_bound"] = int(self.makespan_lower_bound)
        out["status"] = str(self.status)
        if self.status != Status.OK:
            out["reason"] = self.reason
        if self.allow_wait:
            out["allow_wait"] = True
        out["stats"] = {k: _json_number(v) for k, v in self.stats.items()}
        out.update(self.extras)
        return out

    @classmethod
    def from_json(cls, data) -> Plan:
        """Parse plan JSON; raises :class:`PlanError` (one line) when it is malformed.

        Only the structure is checked here (types, keys); whether the plan is right for an
        instance is :func:`jaxmrta.check_plan`'s job.
        """
        if not isinstance(data, Mapping):
            raise PlanError("plan JSON must be an object")
        missing = [k for k in _REQUIRED if k not in data]
        if missing:
            raise PlanError(f"plan JSON lacks {', '.join(repr(m) for m in missing)}")
        if data["semantics"] not in SEMANTICS:
            raise PlanError(f"plan semantics {data['semantics']!r} is not 'vanish' or 'stay'")
        if data["status"] not in STATUSES:
            raise PlanError(f"plan status {data['status']!r} is not one of {', '.join(STATUSES)}")
        assignment = _int_list(data["assignment"], "assignment")
        paths = data["paths"]
        if not isinstance(paths, list):
            raise PlanError("plan 'paths' must be a list of vertex lists")
        paths = tuple(tuple(_int_list(p, f"path {i}")) for i, p in enumerate(paths))
        collisions = data["collisions"]
        if not isinstance(collisions, list) or not all(
            isinstance(c, list | tuple) and len(c) == 2 for c in collisions
        ):
            raise PlanError("plan 'collisions' must be a list of [i, k] robot pairs")
        collisions = tuple(tuple(_int_list(c, "collision pair")) for c in collisions)
        for key in ("total_distance", "lower_bound", "makespan_lower_bound"):
            if key in data and not _is_int(data[key]):
                raise PlanError(f"plan {key!r} must be an integer, got {data[key]!r}")
        if not isinstance(data["collision_free"], bool):
            raise PlanError("plan 'collision_free' must be true or false")
        stats = data.get("stats", {})
        if not isinstance(stats, Mapping):
            raise PlanError("plan 'stats' must be an object")
        allow_wait = data.get("allow_wait", False)
        if not isinstance(allow_wait, bool):
            raise PlanError("plan 'allow_wait' must be true or false")
        return cls(
            method=str(data["method"]), semantics=data["semantics"],
            assignment=tuple(assignment), paths=paths,
            total_distance=int(data["total_distance"]), collisions=collisions,
            lower_bound=int(data["lower_bound"]), status=Status(data["status"]),
            reason=str(data.get("reason", "")), stats=dict(stats), allow_wait=allow_wait,
            extras={k: v for k, v in data.items() if k not in _OWN},
            makespan_lower_bound=(int(data["makespan_lower_bound"])
                                  if "makespan_lower_bound" in data else None),
        )


def _is_int(x) -> bool:
    return isinstance(x, int) and not isinstance(x, bool)


def _int_list(values, what: str) -> list[int]:
    if not isinstance(values, list | tuple) or not all(_is_int(v) for v in values):
        raise PlanError(f"plan {what} must be a list of integers")
    return [int(v) for v in values]


def _json_number(x):
    """Python int/float/bool/str for a stat (numpy scalars converted; NaN/inf as None)."""
    if isinstance(x, bool | str) or x is None:
        return x
    if hasattr(x, "item"):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Mapping):
        return {k: _json_number(v) for k, v in x.items()}
    return x


def default_stats(**values) -> dict:
    """The :data:`STAT_KEYS` at zero, updated with ``values``."""
    stats = dict.fromkeys(STAT_KEYS, 0)
    for k in ("wall_time", "assign_time", "gm_time", "ilp_build_time", "ilp_solve_time"):
        stats[k] = 0.0
    stats.update(values)
    return stats


def make_plan(method: str, semantics: str, assignment, paths, *, D=None,
              lower_bound: int | None = None, makespan_lower_bound: int | None = None,
              status: Status = Status.OK, reason: str = "",
              stats: Mapping | None = None, allow_wait: bool = False,
              require_collision_free: bool = False, extras: Mapping | None = None,
              collision_reason: Callable[[tuple], str] | None = None) -> Plan:
    """The one plan builder: every method's result becomes a :class:`Plan` here.

    The collisions are computed from ``paths`` by the host collision check (Definition 1
    under ``semantics``), never taken from the solver, so ``collision_free`` cannot be wrong.
    ``total_distance`` counts edges travelled (waits excluded, eq. 3.1); ``sum_of_costs``
    (arrival times, waits included) and ``makespan`` are added as extras.

    Args:
      method, semantics: the plan's method name and collision semantics.
      assignment: ``int[N]`` goal index of each robot.
      paths: ``N`` vertex sequences, robot ``i``'s vertex at ``t = 0, 1, ...``.
      D: ``int[N, N]`` distances (eq. 4.4), for the bounds (the MDTA total, eq. B.1, and
        ``b``, :func:`jaxmrta.assign.objectives.bounds`); or give ``lower_bound`` and
        ``makespan_lower_bound`` directly (a method that computed them with its assignment).
      status, reason: how the method ended (:class:`~jaxmrta.status.Status`).
      stats: timings and counters.
      allow_wait: whether the paths may repeat a vertex.
      require_collision_free: the method promises a collision-free plan when its status is
        ``"ok"``; if collisions remain, the status becomes ``"no_collision_free_plan"``.  For
        a method that promises none (MDTA, MCTA alone) an ``"ok"`` plan that collides becomes
        ``"collisions"``: a plan's status is ``"ok"`` only when it is collision-free.
      collision_reason: ``pairs -> reason``, what the method says when the final check finds
        the colliding ``pairs`` in a plan it ended ``"ok"`` (default: their count and the
        first pair).
    """
    from .paths.collisions import collisions
    from .paths.spacetime import makespan, sum_of_costs, travelled

    if lower_bound is None or (makespan_lower_bound is None and D is not None):
        if D is None:
            raise PlanError("make_plan needs D or lower_bound")
        from .assign.objectives import bounds

        lower_bound, makespan_lower_bound = bounds(D)
    paths = tuple(tuple(int(v) for v in p) for p in paths)
    pairs = tuple((i, k) for i, k, _ in collisions(paths, semantics))
    status = Status(status)
    if pairs and status == Status.OK:
        i, k = pairs[0]
        if require_collision_free:
            status = Status.NO_COLLISION_FREE_PLAN
            reason = f"the final check found {len(pairs)} colliding pair(s), first robots {i} and {k}"
        else:
            status = Status.COLLISIONS
            reason = f"{len(pairs)} colliding pair(s), first robots {i} and {k}"
        if collision_reason is not None:
            reason = collision_reason(pairs)
    total = sum(travelled(p) for p in paths)
    more = {"sum_of_costs": sum_of_costs(paths), "makespan": makespan(paths)}
    more.update(extras or {})
    return Plan(method=method, semantics=semantics, assignment=tuple(int(j) for j in assignment),
                paths=paths, total_distance=int(total), collisions=pairs,
                lower_bound=int(lower_bound), status=status,
                reason="" if status == Status.OK else (reason or status.message),
                stats=Stats(stats), allow_wait=allow_wait, extras=more,
                makespan_lower_bound=(None if makespan_lower_bound is None
                                      else int(makespan_lower_bound)))
