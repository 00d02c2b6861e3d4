"""Large-neighbourhood search on the plan's objective, with goal exchanges inside each group:
the last step of :func:`jaxmrta.paths.waiting.plan_with_waits`.

Host code only: no JAX.
"""

from __future__ import annotations

import random
import time

from .fields import shortest_path
from .spacetime import Reservations, plan_path


class _Search:
    """The state of one :func:`improve` run: the plan, its reservations, the vertex -> robots
    index, the delayed robots (arrival later than the distance) and the robots by arrival."""

    def __init__(self, neighbours, starts, goal_vertices, phi, dist, paths, semantics: str,
                 delays: bool = True):
        self.neighbours, self.starts, self.goal_vertices, self.dist = neighbours, starts, goal_vertices, dist
        self.delays = delays  # without: no robot's distance is read until it is replanned
        self.paths, self.phi = list(paths), list(phi)
        self.res = Reservations(semantics)
        self.visitors: dict[int, set[int]] = {}  # v -> the robots whose trajectory visits v
        self.delay: dict[int, int] = {}  # robot -> arrival time less distance, if positive
        self.arriving: dict[int, set[int]] = {}  # arrival time -> the robots arriving then
        for i, p in enumerate(self.paths):
            self.res.add(i, p)
            for v in p:
                self.visitors.setdefault(v, set()).add(i)
            self._note(i)

    @property
    def makespan(self) -> int:
        """The latest arrival of the plan."""
        return max(self.arriving, default=0)

    def _note(self, k: int) -> None:
        """Record robot ``k``'s delay and arrival from its current path."""
        L = len(self.paths[k]) - 1
        self.arriving.setdefault(L, set()).add(k)
        if not self.delays:
            return
        d = L - int(self.dist[self.phi[k]][self.starts[k]])
        if d > 0:
            self.delay[k] = d
        else:
            self.delay.pop(k, None)

    def draw(self, rng: random.Random, late_first: bool) -> int:
        """A delayed robot, with probability proportional to its delay; with ``late_first``
        one of the delayed robots arriving at the makespan, if any, uniformly."""
        if late_first:
            late = sorted(self.arriving[self.makespan] & self.delay.keys())
            if late:
                return rng.choice(late)
        return rng.choices(list(self.delay), weights=list(self.delay.values()))[0]

    def group(self, rng: random.Random, s: int, size: int, reassign: bool) -> dict[int, int]:
        """``s`` and up to ``size - 1`` robots touching its canonical shortest path (those
        visiting its goal first), each with its goal: the group's goals redistributed by a
        minimum-distance assignment with random tie-breaking when ``reassign``."""
        from scipy.optimize import linear_sum_assignment

        phi, starts, dist = self.phi, self.starts, self.dist
        first = sorted(self.visitors.get(self.goal_vertices[phi[s]], set()) - {s})
        touching = set()
        for v in shortest_path(self.neighbours, dist[phi[s]], starts[s]):
            touching |= self.visitors.get(v, set())
        touching = sorted(touching - set(first) - {s})
        rng.shuffle(first)
        rng.shuffle(touching)
        members = ([s] + first + touching)[:size]
        goals = {k: phi[k] for k in members}
        if reassign and len(members) > 1:
            js = [phi[k] for k in members]
            cost = [[dist[j][starts[k]] + rng.random() / len(members) for j in js]
                    for k in members]
            rows, cols = linear_sum_assignment(cost)
            goals = {members[r]: js[c] for r, c in zip(rows, cols, strict=True)}
        return goals

    def replan(self, rng: random.Random, goals: dict[int, int], latest: int | None):
        """Replan the group in a random order against the rest, the group's total arrival time
        bounded by its old one (and every arrival by ``latest`` when given).  Returns the
        saving in the sum of costs and keeps the new trajectories, or ``None`` with the old
        ones restored."""
        members = list(goals)
        old = {k: self.res.remove(k) for k in members}
        before = budget = sum(len(p) - 1 for p in old.values())
        rng.shuffle(members)
        rest = sum(self.dist[goals[k]][self.starts[k]] for k in members)
        new = {}
        for k in members:
            rest -= self.dist[goals[k]][self.starts[k]]
            p = plan_path(self.neighbours, self.starts[k], self.goal_vertices[goals[k]], self.res,
                          self.dist[goals[k]], max_cost=budget - rest, max_time=latest)
            if p is None:
                break
            self.res.add(k, p)
            new[k] = p
            budget -= len(p) - 1
        if len(new) < len(members):
            for k in new:
                self.res.remove(k)
            for k, p in old.items():
                self.res.add(k, p)
            return None
        self.accept(new, goals)
        return before - budget

    def accept(self, new: dict[int, list[int]], goals: dict[int, int]) -> None:
        """Keep a group's new trajectories ``new`` (already reserved) and goals ``goals``."""
        for k, p in new.items():
            for v in self.paths[k]:
                self.visitors[v].discard(k)
            for v in p:
                self.visitors.setdefault(v, set()).add(k)
            L = len(self.paths[k]) - 1
            self.arriving[L].discard(k)
            if not self.arriving[L]:
                del self.arriving[L]
            self.paths[k], self.phi[k] = p, goals[k]
            self._note(k)


def improve(neighbours, starts, goal_vertices, phi, dist, paths, semantics: str, *,
            iterations: int | None = 60, group: int = 6, reassign: bool = True, seed: int = 0,
            deadline: float | None = None, patience: int | None = None,
            events: dict | None = None, objective: str = "sum") -> tuple[list[int], list]:
    """Large-neighbourhood search on the plan's objective (MAPF-LNS style), with goal exchanges.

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

    With ``objective="makespan"`` the score is ``(makespan, sum of costs)``: every search is
    also bounded by the current latest arrival (``max_time``), so neither figure ever grows,
    and every other iteration draws ``s`` among the delayed robots that arrive at the makespan
    (only they can lower it).  ``"sum"`` is the search above unchanged.

    Args:
      iterations: at most this many iterations (``None``: no bound).
      deadline: stop at this ``time.perf_counter()`` value.
      patience: stop after this many consecutive iterations that lowered neither figure of
        the score (``None``: never).  The search also stops when no robot is delayed.
      events: if given, a dict in which the run adds ``lns_iterations`` and ``lns_accepted``
        (iterations whose group was replaced).
      objective: ``"sum"`` or ``"makespan"``.

    Returns:
      ``(phi, paths)``.
    """
    rng = random.Random(seed)
    search = _Search(neighbours, starts, goal_vertices, phi, dist, paths, semantics)
    keep_makespan = objective == "makespan"
    ran = accepted = idle = 0
    while search.delay and (iterations is None or ran < iterations):
        if deadline is not None and time.perf_counter() > deadline:
            break
        if patience is not None and idle >= patience:
            break
        latest = search.makespan if keep_makespan else None
        s = search.draw(rng, late_first=keep_makespan and ran % 2 == 0)
        ran += 1
        goals = search.group(rng, s, group, reassign)
        saved = search.replan(rng, goals, latest)
        if saved is None:
            idle += 1
            continue
        accepted += 1
        improved = saved > 0 or (latest is not None and search.makespan < latest)
        idle = 0 if improved else idle + 1
    if events is not None:
        events["lns_iterations"] = events.get("lns_iterations", 0) + ran
        events["lns_accepted"] = events.get("lns_accepted", 0) + accepted
    return search.phi, search.paths


def _blocking_group(search: _Search, rng: random.Random, s: int, size: int) -> list[int]:
    """``s`` and up to ``size - 1`` robots that may hold it up, breadth first: those whose
    trajectories visit a member's canonical shortest path (a robot waiting on that path,
    then the robots holding that one up, ...), each member's in a random order."""
    members, seen, q = [s], {s}, 0
    while q < len(members) and len(members) < size:
        m = members[q]
        q += 1
        near = set()
        for v in shortest_path(search.neighbours, search.dist[search.phi[m]], search.starts[m]):
            near |= search.visitors.get(v, set())
        near = sorted(near - seen)
        rng.shuffle(near)
        for r in near[:size - len(members)]:
            members.append(r)
            seen.add(r)
    return members


def shorten(neighbours, starts, goal_vertices, phi, dist, paths, semantics: str, *,
            target: int, iterations: int, patience: int | None = None, group: int = 8,
            seed: int = 0, deadline: float | None = None, events: dict | None = None
            ) -> tuple[list[int], list]:
    """Large-neighbourhood search on the latest arrivals: lower the makespan towards
    ``target``, whatever it costs the sum of costs.

    Each iteration draws a robot ``s`` arriving at the makespan ``L`` and releases it with
    the robots that may hold it up (:func:`_blocking_group`: those on its shortest path,
    then those on theirs).  Every other iteration the group's goals are redistributed
    first: a minimum-distance assignment among the goals each robot reaches by ``L - 1``
    (random tie-breaking), kept only when every robot of the group gets such a goal.  The
    group is replanned with :func:`~jaxmrta.paths.spacetime.plan_path` against the rest,
    every search bounded by ``L - 1``: ``s`` first and the others in a random order, or
    (half of the iterations) in the reverse of the order they were found in, the robots
    furthest down the chain first.  The new goals and trajectories are kept when all are
    found, so the plan stays collision-free and the number of robots arriving at ``L``
    falls by at least one; otherwise the old ones stay.  It stops at ``target``, after
    ``iterations`` iterations, after ``patience`` consecutive iterations kept nothing
    (``None``: never), or at ``deadline`` (a ``time.perf_counter()`` value).  Only the
    released robots' distances are read (``dist`` may compute its rows on demand).  Seeded
    (``random.Random(seed)``): the result is a function of the input unless ``deadline``
    stops it.

    Args:
      dist: the goal distances, ``dist[j][v] = d(v, g_j)`` (rows read on demand).
      events: if given, a dict in which it adds ``shorten_iterations`` and
        ``shorten_accepted``.

    Returns:
      ``(phi, paths)``.
    """
    from scipy.optimize import linear_sum_assignment

    rng = random.Random(seed)
    patience = iterations if patience is None else patience
    search = _Search(neighbours, starts, goal_vertices, phi, dist, paths, semantics,
                     delays=False)
    ran = accepted = idle = 0
    while ran < iterations and idle < patience and search.makespan > target:
        if deadline is not None and time.perf_counter() > deadline:
            break
        L = search.makespan
        s = rng.choice(sorted(search.arriving[L]))
        members = _blocking_group(search, rng, s, group)
        goals = {k: search.phi[k] for k in members}
        if ran % 2 == 1 and len(members) > 1:
            js = [goals[k] for k in members]
            far = len(members) * (L + 1)
            cost = [[(dist[j][starts[k]] if dist[j][starts[k]] < L else far)
                     + rng.random() / len(members) for j in js] for k in members]
            rows, cols = linear_sum_assignment(cost)
            if all(dist[js[c]][starts[members[r]]] < L for r, c in zip(rows, cols, strict=True)):
                goals = {members[r]: js[c] for r, c in zip(rows, cols, strict=True)}
        order = (members[::-1] if ran % 4 >= 2
                 else [s, *rng.sample(members[1:], len(members) - 1)])
        ran += 1
        old = {k: search.res.remove(k) for k in members}
        new = {}
        for k in order:
            p = plan_path(neighbours, starts[k], goal_vertices[goals[k]], search.res,
                          dist[goals[k]], max_time=L - 1)
            if p is None:
                break
            search.res.add(k, p)
            new[k] = p
        if len(new) < len(members):
            for k in new:
                search.res.remove(k)
            for k, p in old.items():
                search.res.add(k, p)
            idle += 1
            continue
        accepted += 1
        idle = 0
        search.accept(new, goals)
    if events is not None:
        events["shorten_iterations"] = events.get("shorten_iterations", 0) + ran
        events["shorten_accepted"] = events.get("shorten_accepted", 0) + accepted
    return search.phi, search.paths
