"""The one status vocabulary: how a plan, a solver result or a stored trial ended.

Each value carries the message that explains it (the model is diffrax's ``RESULTS``); a plan's
``reason`` may say more.  Values are strings, so they compare and serialise as the plan JSON
and the study store have always written them (``"ok"``, ``"no_collision_free_plan"``, ...).

A method runs in stages (an assignment, then graph modification or space-time planning);
each stage ends with an :class:`Outcome` (a status and its reason), and
:meth:`Outcome.then` is the one rule that combines them (diffrax's ``update_result``).  MCTA's
integer program ends with its own :class:`MctaOutcome`.
"""

from __future__ import annotations

import dataclasses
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
        """The sentence that says what this status means (the CLI and reports print it)."""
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

#: Statuses that say a stage failed (its result is not what the method promises).
FAILURES: frozenset[Status] = frozenset({Status.NO_COLLISION_FREE_PLAN, Status.COLLISIONS,
                                         Status.ERROR})


@dataclasses.dataclass(frozen=True)
class Outcome:
    """How one stage of a method ended: a :class:`Status` and the reason (empty for
    ``OK``; :attr:`Status.message` when none is given)."""

    status: Status = Status.OK
    reason: str = ""

    def __post_init__(self):
        object.__setattr__(self, "status", Status(self.status))

    @property
    def ok(self) -> bool:
        """Whether the stage ended :attr:`Status.OK`."""
        return self.status == Status.OK

    @property
    def message(self) -> str:
        """The reason, or the status's own message; empty when ``OK``."""
        return "" if self.ok else (self.reason or self.status.message)

    def then(self, later: Outcome) -> Outcome:
        """This stage's outcome followed by a later stage's (diffrax's ``update_result``):

        ============  ======  ==========  =========
        this \\ later  OK      TIME_LIMIT  a failure
        ============  ======  ==========  =========
        OK            OK      TIME_LIMIT  later
        TIME_LIMIT    this    this        later
        a failure     this    this        this
        ============  ======  ==========  =========

        A failure (:data:`FAILURES`) persists; a later failure replaces a success or a
        time limit; a time limit persists over a later success.
        """
        if self.status in FAILURES or (later.status not in FAILURES and not self.ok):
            return self
        return later


class MctaOutcome(enum.StrEnum):
    """How MCTA's integer program ended; the values are the ``mcta_status`` stat as studies
    store it."""

    OPTIMAL = "optimal"
    TIME_LIMIT = "time_limit"
    INFEASIBLE = "infeasible"

    @property
    def message(self) -> str:
        """The sentence that says how the program ended."""
        return _MCTA_MESSAGES[self]


_MCTA_MESSAGES = {
    MctaOutcome.OPTIMAL: "the program was solved to optimality",
    MctaOutcome.TIME_LIMIT: "MCTA stopped at the time limit (best assignment found)",
    MctaOutcome.INFEASIBLE: "the conflict-free program (B.6) is infeasible: every assignment "
                            "collides",
}
