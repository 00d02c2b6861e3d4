"""Large-neighbourhood search on the sum of costs, with goal exchanges inside each group: the
last step of :func:`jaxmrta.paths.fallback.plan_complete`.

Host code only: no JAX.
"""

from __future__ import annotations

import random
import time

from .fields import shortest_path
from .spacetime import Reservations, plan_path


def improve(nbrs, starts, goal_vertices, phi, dist, paths, semantics: str, *,
            iterations: int | None = 60, group: int = 6, reassign: bool = True, seed: int = 0,
            deadline: float | None = None, patience: int | None = None,
            events: dict | None = None) -> tuple[list[int], list]:
    """Large-neighbourhood search on the sum of costs (MAPF-LNS style), with goal exchanges.

    Each iteration draws a delayed robot ``s`` (arrival later than its distance), with
    probability proportional to its delay, and releases it with up to ``group - 1`` robots
    whose trajectories touch ``s``'s canonical shortest path: first those that visit ``s``'s
    goal (under ``"stay"`` they decide when ``s`` may park there), then others, each in a
    random order.  With ``reassign`` the group's goals are redistributed among its robots by
    a minimum-distance assignment with random tie-breaking (the unlabeled freedom that graph
    modification's option 2 uses; ties are common on grids).  The group is replanned in a
    random order with :func:`~jaxmrta.paths.spacetime.plan_path` against the rest, each search
    bounded so that the group's total arrival time cannot grow (``max_cost``).  The new goals
    and trajectories are kept when all are found, the old ones restored otherwise, so the plan
    stays collision-free and its sum of costs never increases.  Seeded
    (``random.Random(seed)``): deterministic unless ``deadline`` stops it.

    Args:
      iterations: at most this many iterations (``None``: no bound).
      deadline: stop at this ``time.perf_counter()`` value.
      patience: stop after this many consecutive iterations that did not lower the sum of
        costs (``None``: never).  The search also stops when no robot is delayed.
      events: if given, a dict in which the run adds ``lns_iterations`` and ``lns_accepted``
        (iterations whose group was replaced).

    Returns:
      ``(phi, paths)``.
    """
    from scipy.optimize import linear_sum_assignment

    rng = random.Random(seed)
    N = len(starts)
    res = Reservations(semantics)
    visitors: dict[int, set[int]] = {}  # v -> the robots whose trajectory visits v
    for i, p in enumerate(paths):
        res.add(i, p)
        for v in p:
            visitors.setdefault(v, set()).add(i)
    paths, phi = list(paths), list(phi)
    delay = {}  # robot -> arrival time less distance, for the delayed robots
    for i in range(N):
        d = len(paths[i]) - 1 - int(dist[phi[i]][starts[i]])
        if d > 0:
            delay[i] = d
    done = accepted = idle = 0
    while delay and (iterations is None or done < iterations):
        if deadline is not None and time.perf_counter() > deadline:
            break
        if patience is not None and idle >= patience:
            break
        done += 1
        s = rng.choices(list(delay), weights=list(delay.values()))[0]
        goal = goal_vertices[phi[s]]
        first = sorted(visitors.get(goal, set()) - {s})
        touching = set()
        for v in shortest_path(nbrs, dist[phi[s]], starts[s]):
            touching |= visitors.get(v, set())
        touching = sorted(touching - set(first) - {s})
        rng.shuffle(first)
        rng.shuffle(touching)
        members = ([s] + first + touching)[:group]
        goals = {k: phi[k] for k in members}
        if reassign and len(members) > 1:
            js = [phi[k] for k in members]
            cost = [[dist[j][starts[k]] + rng.random() / len(members) for j in js]
                    for k in members]
            rows, cols = linear_sum_assignment(cost)
            goals = {members[r]: js[c] for r, c in zip(rows, cols, strict=True)}
        old = {k: res.remove(k) for k in members}
        before = budget = sum(len(p) - 1 for p in old.values())
        rng.shuffle(members)
        rest = sum(dist[goals[k]][starts[k]] for k in members)
        new = {}
        for k in members:
            rest -= dist[goals[k]][starts[k]]
            p = plan_path(nbrs, starts[k], goal_vertices[goals[k]], res, dist[goals[k]],
                          max_cost=budget - rest)
            if p is None:
                break
            res.add(k, p)
            new[k] = p
            budget -= len(p) - 1
        if len(new) == len(members):
            accepted += 1
            idle = idle + 1 if before - budget == 0 else 0
            for k, p in new.items():
                for v in paths[k]:
                    visitors[v].discard(k)
                for v in p:
                    visitors.setdefault(v, set()).add(k)
                paths[k] = p
                phi[k] = goals[k]
                d = len(p) - 1 - int(dist[goals[k]][starts[k]])
                if d > 0:
                    delay[k] = d
                else:
                    delay.pop(k, None)
        else:
            idle += 1
            for k in new:
                res.remove(k)
            for k, p in old.items():
                res.add(k, p)
    if events is not None:
        events["lns_iterations"] = events.get("lns_iterations", 0) + done
        events["lns_accepted"] = events.get("lns_accepted", 0) + accepted
    return phi, paths
