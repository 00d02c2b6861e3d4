"""Layers 2 and 3 of planning with waits (:mod:`jaxmrta.paths.complete`): space-time repair
of given trajectories, and the complete fallback :func:`plan_complete`.

Host code only: no JAX.
"""

from __future__ import annotations

import time

from .fields import shortest_path
from .graphs import first_collision
from .lns import improve
from .prioritized import prioritized, untangle
from .spacetime import Reservations, plan_path
from .tswap import tswap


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
            initial = [p if new[i] == phi[i] else shortest_path(nbrs, dist[new[i]], starts[i])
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


def colliding(paths, semantics: str) -> list[tuple[int, int]]:
    """Every colliding pair ``(i, k)``, ``i < k`` (Definition 1)."""
    N = len(paths)
    return [(i, k) for i in range(N) for k in range(i + 1, N)
            if first_collision(paths[i], paths[k], semantics) is not None]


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
