"""Algorithm 2's goal, exactly: Problem 2 by exhaustive search, for tiny instances only.

Every canonical path on some edge-subgraph ``gamma_i`` is a shortest path there, hence a simple
path; conversely a simple path is the unique (so canonical) path on the subgraph made of its
own edges.  The trajectories reachable by graph modification are therefore exactly the simple
paths from ``x_i`` to ``g_j``, and Problem 2 (eq. 4.2) is: choose an assignment and one simple
path per robot, pairwise collision-free, of least total length.  We enumerate the simple paths
of every (robot, goal) pair, then search assignments and paths depth-first in order of length
with a lower bound (each remaining robot's shortest distance to a free goal), which finds the
optimum while visiting far fewer than the ``2^{N|E|}`` graph combinations of Algorithm 2.

No waiting: a plan is a permutation and simple paths only.
"""

from __future__ import annotations

import dataclasses

import networkx as nx

from ..errors import SolverError

#: Refuse instances with more robots than this.
MAX_ROBOTS = 6
#: Refuse when the simple paths of all (robot, goal) pairs number more than this.
MAX_PATHS = 20_000
#: Refuse when the search visits more nodes than this.
MAX_NODES = 2_000_000


@dataclasses.dataclass(frozen=True)
class BruteForceResult:
    """``phi`` (goal per robot) and ``paths`` of the optimum, or ``None`` for both when no
    collision-free plan without waiting exists; ``nodes`` visited; ``n_paths`` enumerated."""

    phi: tuple[int, ...] | None
    paths: tuple[tuple[int, ...], ...] | None
    total: int | None
    nodes: int
    n_paths: int


def simple_paths(G: nx.Graph, source: int, target: int, budget: int) -> list[tuple[int, ...]]:
    """All simple paths from ``source`` to ``target``, shortest first (then lexicographic);
    raises :class:`SolverError` beyond ``budget`` paths."""
    if source == target:
        return [(source,)]
    out = []
    for p in nx.all_simple_paths(G, source, target):
        out.append(tuple(int(v) for v in p))
        if len(out) > budget:
            raise SolverError(
                f"brute force refused: more than {MAX_PATHS} simple paths between the robots "
                "and goals; it is for tiny instances only"
            )
    out.sort(key=lambda p: (len(p), p))
    return out


def _candidate_paths(roadmap, starts, goals) -> tuple[list[list[list]], int]:
    """``(P, n)``: ``P[i][j]`` the simple paths from robot ``i``'s start to goal ``j``,
    shortest first (:func:`simple_paths`), and ``n`` their number, at most :data:`MAX_PATHS`
    in all."""
    G = roadmap.to_networkx()
    budget = MAX_PATHS
    P = []
    for s in starts:
        row = []
        for g in goals:
            paths = simple_paths(G, int(s), int(g), budget)
            budget -= len(paths)
            row.append(paths)
        P.append(row)
    return P, MAX_PATHS - budget


def _bound(shortest, used, i: int) -> int | None:
    """A lower bound of the length still to come after robot ``i - 1``: each remaining robot's
    shortest path to its nearest unused goal; ``None`` when one has none."""
    N = len(shortest)
    total = 0
    for r in range(i, N):
        m = [shortest[r][j] for j in range(N) if not used[j] and shortest[r][j] is not None]
        if not m:
            return None
        total += min(m)
    return total


def solve_brute_force(roadmap, starts, goals, collide) -> BruteForceResult:
    """Exact Problem 2 (see the module docstring).

    Args:
      roadmap: the :class:`~jaxmrta.inputs.roadmap.Roadmap`.
      starts, goals: vertex lists of length ``N``.
      collide: ``collide(p, q) -> bool``, Definition 1 under the chosen semantics.

    Raises:
      SolverError: more than :data:`MAX_ROBOTS` robots, more than :data:`MAX_PATHS` simple
        paths, or more than :data:`MAX_NODES` search nodes.
    """
    N = len(starts)
    if N > MAX_ROBOTS:
        raise SolverError(f"brute force refused: {N} robots, at most {MAX_ROBOTS}")
    P, n_paths = _candidate_paths(roadmap, starts, goals)
    shortest = [[len(P[i][j][0]) - 1 if P[i][j] else None for j in range(N)] for i in range(N)]
    cache: dict = {}

    def clash(a, b) -> bool:
        key = (a, b) if a <= b else (b, a)
        r = cache.get(key)
        if r is None:
            r = cache[key] = collide(list(a), list(b))
        return r

    best_total = [None]
    best = [None]
    chosen: list = []
    used = [False] * N
    nodes = [0]

    def bound(i: int) -> int | None:
        return _bound(shortest, used, i)

    def search(i: int, total: int) -> None:
        nodes[0] += 1
        if nodes[0] > MAX_NODES:
            raise SolverError(f"brute force refused: more than {MAX_NODES} search nodes")
        if i == N:
            if best_total[0] is None or total < best_total[0]:
                best_total[0] = total
                best[0] = list(chosen)
            return
        rest = bound(i)
        if rest is None or (best_total[0] is not None and total + rest >= best_total[0]):
            return
        for j in range(N):
            if used[j]:
                continue
            used[j] = True
            after = bound(i + 1)
            for p in P[i][j] if after is not None else ():
                length = len(p) - 1
                if best_total[0] is not None and total + length + after >= best_total[0]:
                    break  # paths are sorted by length
                if any(clash(p, q) for _, q in chosen):
                    continue
                chosen.append((j, p))
                search(i + 1, total + length)
                chosen.pop()
            used[j] = False

    search(0, 0)
    if best[0] is None:
        return BruteForceResult(None, None, None, nodes[0], n_paths)
    return BruteForceResult(tuple(j for j, _ in best[0]), tuple(p for _, p in best[0]),
                            best_total[0], nodes[0], n_paths)
