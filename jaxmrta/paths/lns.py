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
            iterations: int = 60, group: int = 6, reassign: bool = True, seed: int = 0,
            deadline: float | None = None) -> tuple[list[int], list]:
    """Large-neighbourhood search on the sum of costs (MAPF-LNS style), with goal exchanges.

    Each iteration draws a delayed robot ``s`` (arrival later than its distance), with
    probability proportional to its delay, and up to ``group - 1`` robots whose trajectories
    touch ``s``'s canonical shortest path, and releases them.  With ``reassign`` the group's
    goals are redistributed among its robots by a minimum-distance assignment with random
    tie-breaking (the unlabeled freedom that graph modification's option 2 uses; ties are
    common on grids).  The group is replanned in a random order with
    :func:`~jaxmrta.paths.spacetime.plan_path` against the rest, each search bounded so that the
    group's total arrival time cannot grow (``max_cost``).  The new goals and trajectories are
    kept when all are found, the old ones restored otherwise, so the plan stays collision-free
    and its sum of costs never increases.  Seeded (``random.Random(seed)``): deterministic.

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
    lb = [int(dist[phi[i]][starts[i]]) for i in range(N)]
    for _ in range(iterations):
        if deadline is not None and time.perf_counter() > deadline:
            break
        delayed = [i for i in range(N) if len(paths[i]) - 1 > lb[i]]
        if not delayed:
            break
        s = rng.choices(delayed, weights=[len(paths[i]) - 1 - lb[i] for i in delayed])[0]
        touching = set()
        for v in shortest_path(nbrs, dist[phi[s]], starts[s]):
            touching |= visitors.get(v, set())
        touching.discard(s)
        touching = sorted(touching)
        rng.shuffle(touching)
        members = [s] + touching[: group - 1]
        goals = {k: phi[k] for k in members}
        if reassign and len(members) > 1:
            js = [phi[k] for k in members]
            cost = [[dist[j][starts[k]] + rng.random() / len(members) for j in js]
                    for k in members]
            rows, cols = linear_sum_assignment(cost)
            goals = {members[r]: js[c] for r, c in zip(rows, cols, strict=True)}
        old = {k: res.remove(k) for k in members}
        budget = sum(len(p) - 1 for p in old.values())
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
            for k, p in new.items():
                for v in paths[k]:
                    visitors[v].discard(k)
                for v in p:
                    visitors.setdefault(v, set()).add(k)
                paths[k] = p
                phi[k] = goals[k]
                lb[k] = int(dist[goals[k]][starts[k]])
        else:
            for k in new:
                res.remove(k)
            for k, p in old.items():
                res.add(k, p)
    return phi, paths
