"""What the centralized methods (Section 4.4, Figure 4.4) share: the canonical trajectories
of an assignment, their colliding pairs, the plan-level outcome of an assignment, and the
plans offered or built when the time limit passes.  The stages themselves are in
:mod:`jaxmrta.methods.assignment` and :mod:`jaxmrta.methods.planning`.

A centralized stage reads a :class:`~jaxmrta.source.TrajectorySource` holding what it
declared it needs:

* ``"conflicts"``: a host :class:`~jaxmrta.types.Evaluation` with the conflict graph;
* ``"trajectories"``: ``D`` and ``path(i, j)``, the canonical trajectory ``xi_ij``
  (:class:`~jaxmrta.paths.tables.GoalTables`, or a given Evaluation).

Each stage ends with an :class:`~jaxmrta.status.Outcome`; :meth:`Outcome.then
<jaxmrta.status.Outcome.then>` combines them into the plan's status.

``objective=`` (:mod:`jaxmrta.assign.objectives`; ``slack=`` with it) picks the initial
assignment of the MDTA methods: ``"sum"``, the Hungarian (eq. B.1, the thesis), or
``"makespan"``, the lexicographic bottleneck assignment.  For the MCTA methods ``"makespan"``
restricts the program to the assignments whose every distance is at most ``b + slack``
(fewest collisions, then least total, among those).  Every plan states both bounds,
``lower_bound`` and ``makespan_lower_bound``, computed once with the assignment.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..assign.hungarian import total_distance
from ..assign.objectives import assign
from ..deadline import offer
from ..paths.graphs import distances_from_goals
from ..paths.tables import GoalTables, goal_tables
from ..plan import Plan, default_stats, make_plan
from ..source import TrajectorySource
from ..status import MctaOutcome, Outcome, Status


def _goal_table(instance, source: TrajectorySource | None) -> np.ndarray:
    """``int32[N, V]`` distances rooted at the goals for the space-time layer: the table that
    ``source`` holds when it is :class:`~jaxmrta.paths.tables.GoalTables` (widened when it is
    narrow), else one breadth-first search per goal."""
    if isinstance(source, GoalTables):
        return source.dist.astype(np.int32, copy=False)
    return distances_from_goals(instance.roadmap, instance.goals)


def _canonical_paths(source: TrajectorySource, phi) -> list[tuple[int, ...]]:
    """``xi_{i, phi_i}`` for every robot."""
    return [source.path(i, int(j)) for i, j in enumerate(phi)]


#: The share of a time limit that MCTA's program gets when graph modification follows it
#: (``mcta+gm``): the rest is graph modification's, so that a program stopped at its limit
#: leaves time to resolve the collisions of its best assignment (graph modification needs
#: little of it: ``experiments/BENCHMARKS.md``, "MCTA on room-32-32-4: limits that hold").
MCTA_SHARE: float = 0.75


def assignment_outcome(mcta: MctaOutcome | None, *, planned: bool) -> Outcome:
    """The plan-level :class:`Outcome` of the initial assignment: MCTA at its time limit is a
    ``TIME_LIMIT``; an infeasible conflict-free program (B.6) fails the assignment alone, but
    not a method that plans after it (graph modification resolves the collisions)."""
    if mcta == MctaOutcome.TIME_LIMIT:
        return Outcome(Status.TIME_LIMIT, mcta.message)
    if mcta == MctaOutcome.INFEASIBLE and not planned:
        return Outcome(Status.NO_COLLISION_FREE_PLAN, mcta.message)
    return Outcome()


def offer_trajectories(name: str, source: TrajectorySource, phi, plan_bounds: tuple[int, int],
                       options, reason: str, paths=None) -> None:
    """Offer (:func:`jaxmrta.deadline.offer`) the canonical trajectories of ``phi`` (or the
    given ``paths``, vertex tuples, waits allowed where ``options`` allow them) as
    ``name``'s plan should the time limit pass before the method returns: status
    ``"time_limit"`` with ``reason``.  The plan is built only then."""
    phi = np.array(phi, dtype=np.int64)
    semantics = options["semantics"]
    paths = None if paths is None else list(paths)

    def build() -> Plan:
        D = np.asarray(source.D)
        plan = make_plan(name, semantics, phi,
                         _canonical_paths(source, phi) if paths is None else paths,
                         lower_bound=plan_bounds[0], makespan_lower_bound=plan_bounds[1],
                         status=Status.TIME_LIMIT, reason=reason,
                         allow_wait=paths is not None and bool(options.get("allow_wait")))
        stats = default_stats(initial_total_distance=total_distance(D, phi),
                              initial_collisions=len(plan.collisions))
        return dataclasses.replace(plan, stats=stats)

    offer(build)


def evaluation_timed_out(instance, method: str, options, time_limit: float,
                         objective: tuple[str, int | None] = ("sum", None)) -> Plan:
    """The plan of ``method`` when the time limit passed before the kernels' conflict graph
    was ready: the canonical trajectories of the assignment of ``objective`` (``(objective,
    slack)``; MDTA for ``"sum"``: where MCTA and its relatives start, eq. B.1) from the host
    distance tables, with status ``"time_limit"``; their collisions are the plan's, as for a
    method stopped at its limit."""
    tables = goal_tables(instance.roadmap, instance.starts, instance.goals)
    D = np.asarray(tables.D)
    a = assign(D, *objective)
    paths = _canonical_paths(tables, a.phi)
    stats = default_stats(initial_total_distance=total_distance(D, a.phi))
    return make_plan(method, options["semantics"], a.phi, paths, lower_bound=a.lower_bound,
                     makespan_lower_bound=a.makespan_lower_bound, status=Status.TIME_LIMIT,
                     reason=f"the time limit ({time_limit:g} s) passed while the kernels "
                            "computed the conflict graph: the trajectories of the "
                            f"{objective[0]} assignment", stats=stats)
