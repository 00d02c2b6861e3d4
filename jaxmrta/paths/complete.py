"""Completion to a collision-free plan with waits: space-time repair, prioritized planning,
TSWAP and large-neighbourhood search, for the methods that allow waits.

Three layers, each used when the one before cannot finish:

1. **Graph modification with waits** (:func:`jaxmrta.paths.modify.modify_graphs` with
   ``options = TABLE_4_1 + WAIT_OPTIONS``; methods ``"mdta+gm"`` and ``"mcta+gm"`` with
   ``allow_wait=True``): Algorithm 3's loop with the six options of Table 4.1 and the two
   wait options 7 and 8 (robot ``i`` or ``k`` waits one step before ``p_col``).

2. **Space-time repair** (:func:`repair`): when no option resolves a collision, or the bound is
   reached, the robots involved in a remaining collision are released and replanned one by one
   with :func:`jaxmrta.paths.spacetime.plan_path` (A* on (vertex, time) with waits) against every
   other robot's fixed trajectory (the first step of :func:`plan_complete`).

3. **The complete fallback** (:func:`plan_complete`): a space-time repair of given
   trajectories if any; else prioritized planning in space-time from the assignment, with
   restarts that move a failing robot to the front of the order; and if that fails, TSWAP
   (:func:`tswap`), target swapping for unlabeled path finding (Okumura and Défago, "Solving
   simultaneously target assignment and path planning efficiently with time-independent
   execution", ICAPS 2022 / AIJ 2023).  Whichever succeeds, a seeded
   large-neighbourhood search (:func:`improve`, with goal exchanges inside each group) then
   lowers the sum of costs, never raising it and never introducing a collision.

Why the fallback is complete (``"stay"``, connected roadmap, distinct starts and goals).
TSWAP keeps one target per robot (a permutation, changed only by exchanges) and repeats, per
time step: (a) for each robot ``i`` not on its target, let ``u`` be the next vertex of its
canonical shortest path; if ``u`` holds a robot ``j`` on its own target, exchange their
targets; else if the robots ``i = a_0 -> a_1 -> ... -> a_{m-1} -> a_0``, each wanting the next
one's vertex, form a cycle (a deadlock), rotate the targets backward along it:
``a_{l+1}`` takes ``a_l``'s target; (b) each robot in turn moves to its next vertex if that
vertex is empty at that moment.  Moves into empty vertices, one robot at a time, never put two
robots on one vertex and never swap two (so Definition 1 holds under ``"stay"``, hence under
``"vanish"``).  With ``Phi = sum_i d(v_i, g_i)``: a move lowers ``Phi`` by one, an exchange with
a parked robot keeps it, a rotation of ``m`` robots lowers it by ``m``.  Okumura and Défago
prove TSWAP complete for any initial target assignment on connected graphs (Artificial
Intelligence 2023, 103946: every robot reaches a target in finitely many steps); this
implementation keeps their target-swap and deadlock-rotation rules and moves only into empty
vertices.  :func:`tswap` still bounds the steps (``max_steps``) and reports failure
instead of looping, and :func:`plan_complete` then says so in the plan's status (never observed
in the tests).  A plan collision-free under ``"stay"`` is collision-free under ``"vanish"``,
so the fallback serves both semantics.

The method ``"mdta+st"`` is layer 3 alone from the MDTA assignment and its canonical
trajectories (``allow_wait`` implied): a space-time planner without graph modification,
complete under ``"stay"`` (``experiments/BENCHMARKS.md``, "Waiting", compares it with the
``+gm`` methods).  Host code only: no JAX.
"""

from __future__ import annotations

import random
import time
from collections.abc import Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from ..types import UNREACHABLE
from .graphs import collisions
from .spacetime import Reservations, plan_path, trim

# ---------------------------------------------------------------------------------------------
# Helpers


def goal_distances(roadmap, goal_vertices: Sequence[int]) -> list[list[int]]:
    """``dist[j][v] = d(v, g_j)`` as Python lists (``UNREACHABLE`` where there is no path)."""
    d = shortest_path(csr_matrix(roadmap.adjacency, dtype=np.int8), unweighted=True,
                      directed=False, indices=np.asarray(goal_vertices, dtype=np.int64))
    d = np.where(np.isfinite(d), d, UNREACHABLE).astype(np.int64)
    return d.tolist()


def neighbour_lists(roadmap) -> list[list[int]]:
    """:attr:`Roadmap.neighbours` as Python lists (fast to iterate)."""
    return [a.tolist() for a in roadmap.neighbours]


def _next_vertex(nbrs, dist: Sequence[int], v: int) -> int:
    """The canonical next hop from ``v`` toward the goal of ``dist`` (lowest index)."""
    d = dist[v] - 1
    for w in nbrs[v]:
        if dist[w] == d:
            return w
    return v


# ---------------------------------------------------------------------------------------------
# Layer 3: prioritized planning in space-time, and TSWAP


def prioritized(nbrs, starts: Sequence[int], goal_vertices: Sequence[int], phi: Sequence[int],
                dist: Sequence[Sequence[int]], semantics: str, order: Sequence[int] | None = None,
                *, restarts: int = 8, deadline: float | None = None):
    """Prioritized planning: robots in ``order`` each take the earliest-arrival trajectory
    (:func:`~jaxmrta.paths.spacetime.plan_path`) against those already planned.

    Default order: shortest distance first (on 10x10 grids under ``"stay"`` it beats
    longest-first clearly: 1.14-1.17 against 1.24 times the Hungarian bound).  When a robot
    finds no trajectory it moves to the front and planning restarts, at most ``restarts``
    times.

    Returns:
      ``(paths, attempts)``; ``paths`` is ``None`` on failure.
    """
    N = len(starts)
    if order is None:
        order = sorted(range(N), key=lambda i: (dist[phi[i]][starts[i]], i))
    order = list(order)
    for attempt in range(restarts + 1):
        res = Reservations(semantics)
        paths: list = [None] * N
        failed = None
        for i in order:
            p = plan_path(nbrs, starts[i], goal_vertices[phi[i]], res, dist[phi[i]])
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


def tswap(nbrs, starts: Sequence[int], goal_vertices: Sequence[int], phi: Sequence[int],
          dist: Sequence[Sequence[int]], *, max_steps: int | None = None,
          events: dict | None = None):
    """TSWAP (module docstring): target swapping for unlabeled path finding with waits.

    Args:
      events: if given, a dict in which the run tallies (adding to counts already there):
        ``steps`` (time steps run), ``swaps`` (target exchanges with a robot on its target),
        ``rotations`` and ``rotated`` (deadlock rotations, and their members in all),
        ``chain_hops`` (robots reached while following a chain of who-wants-whose-vertex),
        ``moves``, and ``move_notices`` (per move, the robots then on vertices adjacent to the
        vertex moved to).  The decentralized fallback counts its messages from these.

    Returns:
      ``(phi, paths)`` with trailing waits trimmed, or ``None`` if ``max_steps`` (default
      ``10 V N + V``) pass first.
    """
    N, V = len(starts), len(nbrs)
    pos = [int(s) for s in starts]
    tgt = [int(j) for j in phi]
    where = {v: i for i, v in enumerate(pos)}
    traj = [[v] for v in pos]
    gv = [int(g) for g in goal_vertices]
    max_steps = 10 * V * N + V if max_steps is None else max_steps

    def wanted(i: int) -> int:
        return _next_vertex(nbrs, dist[tgt[i]], pos[i])

    n = dict.fromkeys(("steps", "swaps", "rotations", "rotated", "chain_hops", "moves",
                       "move_notices"), 0)
    out = None
    for _ in range(max_steps):
        if all(pos[i] == gv[tgt[i]] for i in range(N)):
            out = tgt, [trim(p) for p in traj]
            break
        n["steps"] += 1
        for i in range(N):
            if pos[i] == gv[tgt[i]]:
                continue
            j = where.get(wanted(i))
            if j is None:
                continue
            if pos[j] == gv[tgt[j]]:
                tgt[i], tgt[j] = tgt[j], tgt[i]
                n["swaps"] += 1
                continue
            cycle, seen = [i], {i}
            while True:  # follow who-wants-whose-vertex from i
                nxt = where.get(wanted(cycle[-1]))
                if nxt is not None:
                    n["chain_hops"] += 1
                if nxt is None or pos[nxt] == gv[tgt[nxt]] or (nxt in seen and nxt != i):
                    cycle = None
                    break
                if nxt == i:
                    break
                cycle.append(nxt)
                seen.add(nxt)
            if cycle is not None:  # a_{l+1} takes a_l's target
                old = [tgt[a] for a in cycle]
                for m in range(len(cycle)):
                    tgt[cycle[(m + 1) % len(cycle)]] = old[m]
                n["rotations"] += 1
                n["rotated"] += len(cycle)
        for i in range(N):
            if pos[i] == gv[tgt[i]]:
                continue
            u = wanted(i)
            if u not in where:
                del where[pos[i]]
                where[u] = i
                pos[i] = u
                n["moves"] += 1
                if events is not None:
                    n["move_notices"] += sum(w in where for w in nbrs[u])
        for i in range(N):
            traj[i].append(pos[i])
    if events is not None:
        for k, c in n.items():
            events[k] = events.get(k, 0) + c
    return out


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
    for i, p in enumerate(paths):
        res.add(i, p)
    paths, phi = list(paths), list(phi)
    for _ in range(iterations):
        if deadline is not None and time.perf_counter() > deadline:
            break
        lb = [dist[phi[i]][starts[i]] for i in range(N)]
        delayed = [i for i in range(N) if len(paths[i]) - 1 > lb[i]]
        if not delayed:
            break
        s = rng.choices(delayed, weights=[len(paths[i]) - 1 - lb[i] for i in delayed])[0]
        on_path = set(_shortest(nbrs, dist[phi[s]], starts[s]))
        touching = [k for k in range(N) if k != s and not on_path.isdisjoint(paths[k])]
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
                paths[k] = p
                phi[k] = goals[k]
        else:
            for k in new:
                res.remove(k)
            for k, p in old.items():
                res.add(k, p)
    return phi, paths


def _shortest(nbrs, dist: Sequence[int], v: int) -> list[int]:
    """The canonical shortest path from ``v`` to the goal of ``dist``."""
    out = [v]
    while dist[v] > 0:
        v = _next_vertex(nbrs, dist, v)
        out.append(v)
    return out


def plan_complete(nbrs, starts, goal_vertices, phi, dist, semantics: str, *, initial=None,
                  restarts: int = 8, lns_iterations: int = 60, deadline: float | None = None):
    """Layer 3: from ``initial`` trajectories (if given) a space-time :func:`repair`; else, or
    if it fails, prioritized planning; if that fails, TSWAP; then :func:`improve`.

    Returns:
      ``(phi, paths, how)``: ``how`` is ``"repair"``, ``"prioritized"``, ``"tswap"``, or
      ``"failed"`` (with ``paths = None``; TSWAP ran out of ``max_steps``, which its
      completeness rules out).
    """
    paths, how = None, "repair"
    if initial is not None:
        paths = repair(nbrs, goal_vertices, phi, dist, initial, semantics)
    if paths is None:
        paths, _ = prioritized(nbrs, starts, goal_vertices, phi, dist, semantics,
                               restarts=restarts, deadline=deadline)
        how = "prioritized"
    if paths is None:
        out = tswap(nbrs, starts, goal_vertices, phi, dist)
        if out is None:
            return list(phi), None, "failed"
        (phi, paths), how = out, "tswap"
    if lns_iterations:
        phi, paths = improve(nbrs, starts, goal_vertices, phi, dist, paths, semantics,
                             iterations=lns_iterations, deadline=deadline)
    return list(phi), paths, how


# ---------------------------------------------------------------------------------------------
# Layer 2: space-time repair


def colliding(paths, semantics: str) -> list[tuple[int, int]]:
    """Every colliding pair ``(i, k)``, ``i < k`` (Definition 1), by
    :func:`jaxmrta.paths.graphs.collisions`."""
    return [(i, k) for i, k, _ in collisions(paths, semantics)]


def repair(nbrs, goal_vertices, phi, dist, paths, semantics: str):
    """Layer 2: release every robot in a colliding pair and replan them one by one in
    space-time (longest first) against the others' fixed trajectories.

    Returns:
      the new paths, or ``None`` when one of them finds no trajectory.
    """
    involved = sorted({r for pair in colliding(paths, semantics) for r in pair},
                      key=lambda i: (-(len(paths[i]) - 1), i))
    res = Reservations(semantics)
    for i, p in enumerate(paths):
        if i not in involved:
            res.add(i, p)
    out = list(paths)
    for i in involved:
        p = plan_path(nbrs, paths[i][0], goal_vertices[phi[i]], res, dist[phi[i]])
        if p is None:
            return None
        res.add(i, p)
        out[i] = p
    return out
