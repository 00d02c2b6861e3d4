"""The one status vocabulary: how a plan, a solver result or a stored trial ended.

Each value carries the message that explains it (the model is diffrax's ``RESULTS``); a plan's
``reason`` may say more.  Values are strings, so they compare and serialise as the plan JSON
and the study store have always written them (``"ok"``, ``"no_collision_free_plan"``, ...).
"""

from __future__ import annotations

import enum


class Status(enum.StrEnum):
    """How a method, a solver or a trial ended."""

    OK = "ok"
    NO_COLLISION_FREE_PLAN = "no_collision_free_plan"
    TIME_LIMIT = "time_limit"
    COLLISIONS = "collisions"
    ERROR = "error"

    @property
    def message(self) -> str:
        return _MESSAGES[self]


_MESSAGES = {
    Status.OK: "solved: the result is what the method promises (optimal, or collision-free)",
    Status.NO_COLLISION_FREE_PLAN: "no collision-free plan was found (the plan keeps its collisions)",
    Status.TIME_LIMIT: "stopped at the time limit with the best result found so far",
    Status.COLLISIONS: "the trajectories collide (the method does not resolve collisions)",
    Status.ERROR: "the trial raised an error (stored with its message, never a plan)",
}

#: The statuses a plan may have (``ERROR`` is a stored trial's, never a plan's).
PLAN_STATUSES: tuple[Status, ...] = (Status.OK, Status.NO_COLLISION_FREE_PLAN, Status.TIME_LIMIT,
                                     Status.COLLISIONS)
