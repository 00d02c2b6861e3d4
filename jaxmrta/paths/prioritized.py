"""Prioritized planning in space-time with restarts, its robot order, and the goal exchanges
(:func:`untangle`) made before it: the first planners of
:func:`jaxmrta.paths.waiting.plan_with_waits`.

Host code only: no JAX.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from .fields import shortest_path
from .spacetime import Reservations, plan_path


def prioritized(neighbours, starts: Sequence[int], goal_vertices: Sequence[int], phi: Sequence[int],
                dist: Sequence[Sequence[int]], semantics: str, order: Sequence[int] | None = None,
                *, restarts: int = 8, deadline: float | None = None,
                max_expansions: int | None = None, objective: str = "sum"):
    """Prioritized planning: robots in ``order`` each take the earliest-arrival trajectory
    (:func:`~jaxmrta.paths.spacetime.plan_path`) against those already planned.

    Default order (:func:`_priority_order`): robots whose goal fewer canonical paths cross go
    first, then (``objective="sum"``) shortest distance first, or (``"makespan"``) least
    slack first: the slack of a robot is the longest distance of the assignment less its
    own, so the robots that decide the makespan plan first and take their shortest
    trajectories while the others absorb the waits.  When a robot
    finds no trajectory it moves to the front and planning restarts, at most ``restarts``
    times.  ``max_expansions`` bounds each search (:func:`~jaxmrta.paths.spacetime.plan_path`).

    Returns:
      ``(paths, attempts)``; ``paths`` is ``None`` on failure.
    """
    N = len(starts)
    if order is None:
        order = _priority_order(neighbours, starts, goal_vertices, phi, dist, objective)
    order = list(order)
    for attempt in range(restarts + 1):
        res = Reservations(semantics)
        paths: list = [None] * N
        failed = None
        for i in order:
            p = plan_path(neighbours, starts[i], goal_vertices[phi[i]], res, dist[phi[i]],
                          max_expansions=max_expansions)
            if p is None:
                failed = i
                break
            res.add(i, p)
            paths[i] = p
        if failed is None:
            return paths, attempt + 1
        if deadline is not None and time.perf_counter() > deadline:
            break
        order.remove(failed)
        order.insert(0, failed)
    return None, attempt + 1


def _priority_order(neighbours, starts, goal_vertices, phi, dist, objective: str = "sum"
                    ) -> list[int]:
    """Robots sorted by how many other robots' canonical paths cross their goal (after their
    start), then by distance (``"makespan"``: by slack, longest distance first), then by
    index.

    Under ``"stay"`` a robot parked on its goal blocks every later robot whose path crosses it,
    while a robot planned after them only waits until they have passed; so crossed goals are
    filled last.  Among equals the shortest distance goes first (on 10x10 grids it beats
    longest-first clearly: 1.14-1.17 against 1.24 times the Hungarian bound).
    """
    goal_at = {int(g): j for j, g in enumerate(goal_vertices)}
    crossed = [0] * len(goal_vertices)
    for i, s in enumerate(starts):
        for v in shortest_path(neighbours, dist[phi[i]], s)[1:-1]:
            j = goal_at.get(v)
            if j is not None:
                crossed[j] += 1
    sign = -1 if objective == "makespan" else 1
    return sorted(range(len(starts)),
                  key=lambda i: (crossed[phi[i]], sign * int(dist[phi[i]][starts[i]]), i))


def untangle(neighbours, starts: Sequence[int], goal_vertices: Sequence[int], phi: Sequence[int],
             dist, objective: str = "sum") -> list[int]:
    """Goal exchanges after which no robot's canonical shortest path crosses another robot's
    goal, as far as exchanges that never raise the total distance allow.

    If robot ``k``'s canonical path reaches the goal ``g_j`` of robot ``i`` at step ``t``,
    ``k`` takes ``g_j`` (it stops there, ``t`` steps) and ``i`` takes ``k``'s goal: by the
    triangle inequality ``t + d(x_i, g_k) <= d(x_i, g_j) + d(x_k, g_k)``, so the total distance
    never grows (an MDTA assignment stays one, eq. 4.5).  An exchange is made when it lowers
    the total or else the number of (robot, foreign goal on its canonical path after the
    start) pairs (a robot starting on a foreign goal only has to leave it in time); the
    pair ``(total, crossings)`` decreases at every exchange, so the loop ends.  Under
    ``"stay"`` a goal crossed by another robot's path forces one of them to wait or detour,
    so this is the unlabeled freedom (option 2's goal exchange, Table 4.1) used before
    planning.  Deterministic: robots are visited in index order.

    With ``objective="makespan"`` an exchange is also refused when it gives either robot a
    distance longer than the assignment's longest (the exchange may lower the total and
    still lengthen the longest trajectory); ``"sum"`` is the rule above unchanged.

    Returns:
      the new assignment ``phi``.
    """
    N = len(starts)
    phi = [int(j) for j in phi]
    goal_at = {int(g): j for j, g in enumerate(goal_vertices)}
    owner = {j: i for i, j in enumerate(phi)}
    paths = [shortest_path(neighbours, dist[phi[i]], starts[i]) for i in range(N)]
    longest = max((len(p) for p in paths), default=0) if objective == "makespan" else None

    def crossings(path) -> int:
        return sum(1 for v in path[1:-1] if v in goal_at)

    pending = list(range(N - 1, -1, -1))
    queued = set(pending)
    while pending:
        k = pending.pop()
        queued.discard(k)
        for t, v in enumerate(paths[k][:-1]):
            j = goal_at.get(v)
            if j is None:
                continue
            i = owner[j]
            new_k = paths[k][: t + 1]
            new_i = shortest_path(neighbours, dist[phi[k]], starts[i])
            if longest is not None and len(new_i) > longest:
                continue
            before = (len(paths[i]) + len(paths[k]), crossings(paths[i]) + crossings(paths[k]))
            after = (len(new_i) + len(new_k), crossings(new_i) + crossings(new_k))
            if after >= before:
                continue
            phi[i], phi[k] = phi[k], j
            owner[phi[i]], owner[j] = i, k
            paths[i], paths[k] = new_i, new_k
            for r in (i, k):
                if r not in queued:
                    pending.append(r)
                    queued.add(r)
            break
    return phi
