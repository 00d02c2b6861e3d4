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
from scipy.sparse.csgraph import breadth_first_order

from ..constants import UNREACHABLE
from .graphs import collisions
from .spacetime import Reservations, plan_path, trim

# ---------------------------------------------------------------------------------------------
# Helpers


def _symmetric_csr(roadmap) -> csr_matrix:
    """The roadmap as a symmetric ``V x V`` sparse matrix built from its edge list (``2 E``
    entries; never a dense table)."""
    V = roadmap.n_vertices
    e = np.asarray(roadmap.edges, dtype=np.int32).reshape(-1, 2)
    rows = np.concatenate([e[:, 0], e[:, 1]])
    cols = np.concatenate([e[:, 1], e[:, 0]])
    return csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(V, V))


def goal_distances(roadmap, goal_vertices: Sequence[int]) -> np.ndarray:
    """``int32[N, V]``: ``dist[j, v] = d(v, g_j)`` (``UNREACHABLE`` where there is no path).

    One breadth-first search per goal on the roadmap's sparse edge list
    (``scipy.sparse.csgraph.breadth_first_order``); the depth of each vertex in the search tree,
    its hop distance, comes from pointer jumping over the predecessors (``log2`` of the depth
    vectorized passes).  Memory ``O(N V)`` for the table and ``O(V + E)`` for the search.
    """
    graph = _symmetric_csr(roadmap)
    V = roadmap.n_vertices
    goals = [int(g) for g in goal_vertices]
    out = np.full((len(goals), V), UNREACHABLE, dtype=np.int32)
    for j, g in enumerate(goals):
        order, pred = breadth_first_order(graph, g, directed=True, return_predecessors=True)
        up = pred[order].astype(np.int64)  # the parent of each reached vertex, in BFS order
        up[0] = g
        index = np.full(V, -1, dtype=np.int64)
        index[order] = np.arange(len(order))
        nxt = index[up]  # position of the parent in ``order``
        depth = np.ones(len(order), dtype=np.int32)
        depth[0] = 0
        while True:  # list ranking: depth[v] += depth[nxt[v]], nxt[v] = nxt[nxt[v]]
            done = nxt == 0
            if done.all():
                break
            depth = depth + np.where(done, 0, depth[nxt])
            nxt = np.where(done, 0, nxt[nxt])
        out[j, order] = depth
    return out


def neighbour_lists(roadmap) -> list[list[int]]:
    """``nbrs[u]``: the neighbours of ``u`` in increasing index order, as Python lists (fast
    to iterate), from the roadmap's edge list."""
    graph = _symmetric_csr(roadmap)
    graph.sort_indices()
    ptr, idx = graph.indptr.tolist(), graph.indices.tolist()
    return [idx[ptr[u]:ptr[u + 1]] for u in range(roadmap.n_vertices)]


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
                *, restarts: int = 8, deadline: float | None = None,
                max_expansions: int | None = None):
    """Prioritized planning: robots in ``order`` each take the earliest-arrival trajectory
    (:func:`~jaxmrta.paths.spacetime.plan_path`) against those already planned.

    Default order (:func:`_priority_order`): robots whose goal fewer canonical paths cross go
    first, then shortest distance first.  When a robot
    finds no trajectory it moves to the front and planning restarts, at most ``restarts``
    times.  ``max_expansions`` bounds each search (:func:`~jaxmrta.paths.spacetime.plan_path`).

    Returns:
      ``(paths, attempts)``; ``paths`` is ``None`` on failure.
    """
    N = len(starts)
    if order is None:
        order = _priority_order(nbrs, starts, goal_vertices, phi, dist)
    order = list(order)
    for attempt in range(restarts + 1):
        res = Reservations(semantics)
        paths: list = [None] * N
        failed = None
        for i in order:
            p = plan_path(nbrs, starts[i], goal_vertices[phi[i]], res, dist[phi[i]],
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


def _priority_order(nbrs, starts, goal_vertices, phi, dist) -> list[int]:
    """Robots sorted by how many other robots' canonical paths cross their goal (after their
    start), then by distance, then by index.

    Under ``"stay"`` a robot parked on its goal blocks every later robot whose path crosses it,
    while a robot planned after them only waits until they have passed; so crossed goals are
    filled last.  Among equals the shortest distance goes first (on 10x10 grids it beats
    longest-first clearly: 1.14-1.17 against 1.24 times the Hungarian bound).
    """
    goal_at = {int(g): j for j, g in enumerate(goal_vertices)}
    crossed = [0] * len(goal_vertices)
    for i, s in enumerate(starts):
        for v in _shortest(nbrs, dist[phi[i]], s)[1:-1]:
            j = goal_at.get(v)
            if j is not None:
                crossed[j] += 1
    return sorted(range(len(starts)),
                  key=lambda i: (crossed[phi[i]], int(dist[phi[i]][starts[i]]), i))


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
        for v in _shortest(nbrs, dist[phi[s]], starts[s]):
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


def _shortest(nbrs, dist: Sequence[int], v: int) -> list[int]:
    """The canonical shortest path from ``v`` to the goal of ``dist``."""
    out = [v]
    while dist[v] > 0:
        v = _next_vertex(nbrs, dist, v)
        out.append(v)
    return out


def untangle(nbrs, starts: Sequence[int], goal_vertices: Sequence[int], phi: Sequence[int],
             dist) -> list[int]:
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

    Returns:
      the new assignment ``phi``.
    """
    N = len(starts)
    phi = [int(j) for j in phi]
    goal_at = {int(g): j for j, g in enumerate(goal_vertices)}
    owner = {j: i for i, j in enumerate(phi)}
    paths = [_shortest(nbrs, dist[phi[i]], starts[i]) for i in range(N)]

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
            new_i = _shortest(nbrs, dist[phi[k]], starts[i])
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


def plan_complete(nbrs, starts, goal_vertices, phi, dist, semantics: str, *, initial=None,
                  restarts: int = 8, lns_iterations: int = 60, deadline: float | None = None,
                  exchange: bool = True, max_expansions: int | None = None):
    """Layer 3: goal exchanges (:func:`untangle`, with ``exchange``); from ``initial``
    trajectories (if given; robots whose goal was exchanged start from their canonical path)
    a space-time :func:`repair`; else, or if it fails, prioritized planning; if that fails,
    TSWAP; then :func:`improve`.

    Args:
      max_expansions: per search of the repair and of prioritized planning (a failing search
        then costs at most this much before the next layer is tried); default none.

    Returns:
      ``(phi, paths, how)``: ``how`` is ``"repair"``, ``"prioritized"``, ``"tswap"``, or
      ``"failed"`` (with ``paths = None``; TSWAP ran out of ``max_steps``, which its
      completeness rules out).
    """
    phi = [int(j) for j in phi]
    if exchange:
        new = untangle(nbrs, starts, goal_vertices, phi, dist)
        if initial is not None:
            initial = [p if new[i] == phi[i] else _shortest(nbrs, dist[new[i]], starts[i])
                       for i, p in enumerate(initial)]
        phi = new
    paths, how = None, "repair"
    if initial is not None:
        paths = repair(nbrs, goal_vertices, phi, dist, initial, semantics,
                       max_expansions=max_expansions)
    if paths is None:
        paths, _ = prioritized(nbrs, starts, goal_vertices, phi, dist, semantics,
                               restarts=restarts, deadline=deadline,
                               max_expansions=max_expansions)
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


def _colliding_robots(paths, semantics: str) -> set[int]:
    """The robots in at least one colliding pair (Definition 1 under ``semantics``), from a
    space-time occupancy table: ``O(sum_i |xi_i|)`` time and memory instead of a check of
    every pair.

    A robot is on ``xi^t`` for ``t <= L = |xi| - 1``; under ``"stay"`` it is then parked on
    ``xi^L`` for ever, under ``"vanish"`` it is gone.  Two robots collide on one vertex at one
    time, or by crossing one edge in opposite directions during ``(t, t + 1)``.
    """
    at: dict[tuple[int, int], int] = {}
    moves: set[tuple[int, int, int]] = set()
    mover: dict[tuple[int, int, int], int] = {}
    out: set[int] = set()
    for i, p in enumerate(paths):
        for t, v in enumerate(p):
            k = at.setdefault((v, t), i)
            if k != i:
                out.update((i, k))
            if t and p[t - 1] != v:
                if (v, p[t - 1], t - 1) in moves:
                    out.update((i, mover[(v, p[t - 1], t - 1)]))
                moves.add((p[t - 1], v, t - 1))
                mover[(p[t - 1], v, t - 1)] = i
    if semantics == "stay":
        parked: dict[int, list[tuple[int, int]]] = {}  # v -> [(arrival, robot)]
        for i, p in enumerate(paths):
            parked.setdefault(p[-1], []).append((len(p) - 1, i))
        for i, p in enumerate(paths):
            for t, v in enumerate(p):
                for L, k in parked.get(v, ()):
                    if k != i and t >= L:
                        out.update((i, k))
    return out


def repair(nbrs, goal_vertices, phi, dist, paths, semantics: str, *,
           max_expansions: int | None = None):
    """Layer 2: release every robot in a colliding pair and replan them one by one in
    space-time (longest first) against the others' fixed trajectories.

    Args:
      max_expansions: per search, as in :func:`~jaxmrta.paths.spacetime.plan_path`.

    Returns:
      the new paths, or ``None`` when one of them finds no trajectory.
    """
    involved = sorted(_colliding_robots(paths, semantics),
                      key=lambda i: (-(len(paths[i]) - 1), i))
    fixed = set(involved)
    res = Reservations(semantics)
    for i, p in enumerate(paths):
        if i not in fixed:
            res.add(i, p)
    out = list(paths)
    for i in involved:
        p = plan_path(nbrs, paths[i][0], goal_vertices[phi[i]], res, dist[phi[i]],
                      max_expansions=max_expansions)
        if p is None:
            return None
        res.add(i, p)
        out[i] = p
    return out
