"""Planning with waits, to a collision-free plan: space-time repair, prioritized planning,
TSWAP and large-neighbourhood search, for the methods that allow waits.

Three layers, each used when the one before cannot finish:

1. **Graph modification with waits** (:func:`jaxmrta.paths.modify.modify_graphs` with
   ``options = TABLE_4_1 + WAIT_OPTIONS``; methods ``"mdta+gm"`` and ``"mcta+gm"`` with
   ``allow_wait=True``): Algorithm 3's loop with the six options of Table 4.1 and the two
   wait options 7 and 8 (robot ``i`` or ``k`` waits one step before ``p_col``).

2. **Space-time repair** (:func:`repair`): when no option resolves a collision, or the bound is
   reached, the robots involved in a remaining collision are released and replanned one by one
   with :func:`jaxmrta.paths.spacetime.plan_path` (A* on (vertex, time) with waits) against every
   other robot's fixed trajectory (the first step of :func:`plan_with_waits`).

3. **Space-time planning** (:func:`plan_with_waits`): a space-time repair of given
   trajectories if any; else prioritized planning in space-time from the assignment, with
   restarts that move a failing robot to the front of the order; and if that fails, TSWAP
   (:func:`tswap`), target swapping for unlabeled path finding (Okumura and Défago, "Solving
   simultaneously target assignment and path planning efficiently with time-independent
   execution", ICAPS 2022 / AIJ 2023).  Whichever succeeds, a seeded
   large-neighbourhood search (:func:`improve`, with goal exchanges inside each group) then
   lowers the sum of costs, never raising it and never introducing a collision: a fixed
   number of seeded iterations, then on while it keeps improving, within a time budget.

Why layer 3 is complete (``"stay"``, connected roadmap, distinct starts and goals): TSWAP
is, by Okumura and Défago's argument (:mod:`jaxmrta.paths.tswap` gives it for these rules);
:func:`tswap` still bounds the steps and :func:`plan_with_waits` then says so in the plan's
status (never observed in the tests).  A plan collision-free under ``"stay"`` is
collision-free under ``"vanish"``, so it serves both semantics.

The method ``"mdta+st"`` is layer 3 alone from the MDTA assignment and its canonical
trajectories (``allow_wait`` implied): a space-time planner without graph modification,
complete under ``"stay"`` (``experiments/BENCHMARKS.md``, "Waiting", compares it with the
``+gm`` methods).  Host code only: no JAX.

Layers 2 and 3 are here (:func:`repair`, :func:`plan_with_waits`); the planners they call
live in :mod:`~jaxmrta.paths.spacetime` (space-time A*), :mod:`~jaxmrta.paths.prioritized`
(prioritized planning, its order, :func:`untangle`), :mod:`~jaxmrta.paths.tswap`,
:mod:`~jaxmrta.paths.lns` (:func:`improve`) and :mod:`~jaxmrta.paths.fields` (neighbour
lists, canonical paths).
"""

from __future__ import annotations

import time
from typing import NamedTuple

from ..status import Status
from .collisions import collisions
from .fields import shortest_path
from .lns import improve
from .prioritized import prioritized, untangle
from .spacetime import Reservations, plan_path
from .tswap import tswap

#: The default iteration budget of :func:`plan_with_waits`'s second search phase, per robot.
LNS_ITERATIONS_PER_ROBOT = 4


class Completion(NamedTuple):
    """The result of :func:`plan_with_waits`.

    Attributes:
      phi: goal index of each robot (goal exchanges included).
      paths: one trajectory per robot (with waits); ``None`` when ``status`` is not ``OK``.
      planner: the layer that produced ``paths``: ``"repair"``, ``"prioritized"`` or
        ``"tswap"`` (the last one tried when none did).
      status: :attr:`Status.OK`; :attr:`Status.TIME_LIMIT` when the deadline had passed by
        the end (``paths`` collision-free, but the search may have been cut short); or
        :attr:`Status.NO_COLLISION_FREE_PLAN` when TSWAP ran out of ``max_steps`` (which its
        completeness rules out).
      reason: why not ``OK`` (empty when it is).
    """

    phi: list[int]
    paths: list | None
    planner: str
    status: Status = Status.OK
    reason: str = ""


def plan_with_waits(neighbours, starts, goal_vertices, phi, dist, semantics: str, *, initial=None,
                    restarts: int = 8, lns_iterations: int = 60, deadline: float | None = None,
                    exchange: bool = True, max_expansions: int | None = None,
                    lns_budget: int | None = None, lns_patience: int | None = None,
                    events: dict | None = None, objective: str = "sum"):
    """Layer 3: goal exchanges (:func:`untangle`, with ``exchange``); from ``initial``
    trajectories (if given; robots whose goal was exchanged start from their canonical path)
    a space-time :func:`repair`; else, or if it fails, prioritized planning; if that fails,
    TSWAP; then :func:`improve`.

    The search :func:`improve` runs ``lns_iterations`` iterations (seed 0), then goes on
    (seed 1) while it keeps finding better plans: until ``lns_patience`` consecutive
    iterations (default ``N``) have not lowered the sum of costs, or it has run
    ``lns_budget`` iterations (default :data:`LNS_ITERATIONS_PER_ROBOT` ``* N``; ``0``: no
    second phase).  Both phases count iterations, never seconds, so the result is a function
    of the input.  The clock only guards ``deadline`` (the method's time limit): prioritized
    planning's restarts and both search phases stop there, and a completion that ends past
    it has status :attr:`Status.TIME_LIMIT` (its trajectories are still collision-free).

    ``objective`` (``"sum"`` or ``"makespan"``) goes to every layer: :func:`untangle`,
    :func:`repair`, :func:`~jaxmrta.paths.prioritized.prioritized` and :func:`improve` each
    say what it changes there; ``"sum"`` leaves every layer as described above.

    Args:
      max_expansions: per search of the repair and of prioritized planning (a failing search
        then costs at most this much before the next layer is tried); default none.
      events: if given, a dict in which :func:`improve` tallies its iterations.

    Returns:
      a :class:`Completion`.
    """
    phi = [int(j) for j in phi]
    N = len(phi)
    if exchange:
        new = untangle(neighbours, starts, goal_vertices, phi, dist, objective)
        if initial is not None:
            initial = [p if new[i] == phi[i] else shortest_path(neighbours, dist[new[i]], starts[i])
                       for i, p in enumerate(initial)]
        phi = new
    paths, planner = None, "repair"
    if initial is not None:
        paths = repair(neighbours, goal_vertices, phi, dist, initial, semantics,
                       max_expansions=max_expansions, objective=objective)
    if paths is None:
        paths, _ = prioritized(neighbours, starts, goal_vertices, phi, dist, semantics,
                               restarts=restarts, deadline=deadline,
                               max_expansions=max_expansions, objective=objective)
        planner = "prioritized"
    if paths is None:
        out = tswap(neighbours, starts, goal_vertices, phi, dist)
        if out is None:
            return Completion(list(phi), None, "tswap", Status.NO_COLLISION_FREE_PLAN,
                              "TSWAP exceeded its step bound")
        (phi, paths), planner = out, "tswap"
    if lns_iterations:
        phi, paths = improve(neighbours, starts, goal_vertices, phi, dist, paths, semantics,
                             iterations=lns_iterations, deadline=deadline, events=events,
                             objective=objective)
    budget = LNS_ITERATIONS_PER_ROBOT * N if lns_budget is None else lns_budget
    if budget > 0:
        phi, paths = improve(neighbours, starts, goal_vertices, phi, dist, paths, semantics,
                             iterations=budget, seed=1, deadline=deadline, events=events,
                             patience=N if lns_patience is None else lns_patience,
                             objective=objective)
    if deadline is not None and time.perf_counter() > deadline:
        return Completion(list(phi), paths, planner, Status.TIME_LIMIT,
                          "the time limit passed during the space-time fallback")
    return Completion(list(phi), paths, planner)


def colliding(paths, semantics: str) -> list[tuple[int, int]]:
    """Every colliding pair ``(i, k)``, ``i < k``, sorted (Definition 1 under ``semantics``),
    by the one host collision check (:func:`jaxmrta.paths.collisions.collisions`, an occupancy
    table in ``O(N T)``)."""
    return [(i, k) for i, k, _ in collisions(paths, semantics)]


def _colliding_robots(paths, semantics: str) -> set[int]:
    """The robots in at least one colliding pair (:func:`colliding`)."""
    return {r for pair in colliding(paths, semantics) for r in pair}


def repair(neighbours, goal_vertices, phi, dist, paths, semantics: str, *,
           max_expansions: int | None = None, objective: str = "sum"):
    """Layer 2: release every robot in a colliding pair and replan them one by one in
    space-time against the others' fixed trajectories: longest trajectory first
    (``objective="sum"``), or least slack first (``"makespan"``: longest distance to the goal
    first, so the robots that decide the makespan take the earliest arrivals).

    Args:
      max_expansions: per search, as in :func:`~jaxmrta.paths.spacetime.plan_path`.

    Returns:
      the new paths, or ``None`` when one of them finds no trajectory.
    """
    if objective == "makespan":
        def key(i):
            return (-int(dist[phi[i]][paths[i][0]]), i)
    else:
        def key(i):
            return (-(len(paths[i]) - 1), i)
    involved = sorted(_colliding_robots(paths, semantics), key=key)
    fixed = set(involved)
    res = Reservations(semantics)
    for i, p in enumerate(paths):
        if i not in fixed:
            res.add(i, p)
    out = list(paths)
    for i in involved:
        p = plan_path(neighbours, paths[i][0], goal_vertices[phi[i]], res, dist[phi[i]],
                      max_expansions=max_expansions)
        if p is None:
            return None
        res.add(i, p)
        out[i] = p
    return out
