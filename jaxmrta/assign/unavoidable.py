"""Phase 2 of ``"lazy-cliques"`` where a collision is unavoidable (:mod:`jaxmrta.assign.mcta`):
a lower bound on the collisions from disjoint sets of robots that collide among themselves
under every assignment, and the exact program over the columns that reduced-cost fixing
leaves, whose optimum is MCTA's (eq. 4.20, fewest colliding pairs, then least distance) when
it meets that bound.

The cliques (``cliques``, the occupancy cliques of :mod:`jaxmrta.assign.lazy`) are the
conflict graph: two trajectories of different robots and goals collide exactly when they share
one.  Three programs, all on HiGHS:

1. *Unavoidable sets.*  The LP of (B.6) with the clique rows, over the robots not yet in a
   set (each to one goal, each goal at most once): when it is infeasible, the robots whose
   assignment rows carry its dual ray form a set ``S``; the same LP over ``S`` alone is then
   infeasible, so every assignment of ``S`` to distinct goals has a colliding pair inside
   ``S``.  ``S`` is set aside and the LP re-solved without it.  Sets are disjoint, their
   pairs distinct: ``h(phi) >= L``, the number of sets, for every assignment.
2. *The relaxed LP* of the assignments with ``h = L``: those collide only inside the sets,
   one pair in each, so a clique holds either at most one chosen trajectory or two of one
   set; ``sum_{q in C} w_q phi_q <= 1`` with ``w_q = 1/2`` on the sets' robots, ``1``
   elsewhere, is valid for them.  Its optimum ``z`` bounds their distance from below.
3. *The penalty program over the free columns* ``F`` (reduced cost at most ``t - z`` in that
   LP, or in its support): ``min f(phi) + w2 sum_{(i,k)} y_ik`` with ``y_ik >= sum_{q in C,
   robot i} phi_q + sum_{r in C, robot k} phi_r - 1`` for every clique ``C`` and pair of
   robots in it (``y_ik`` continuous: at an optimum the indicator that ``i`` and ``k``
   collide, so ``sum y = h``).  Exact over ``F``.  An assignment outside ``F`` with ``h = L``
   has ``f > t``; with ``h > L`` it is worse anyway.  So an optimum with ``h = L`` and
   ``f <= t`` is MCTA's.  With ``h = L`` and ``f > t`` it is solved once more with ``t = f``;
   with ``h > L`` with the next allowance, up to :data:`PENALTY_ALLOWANCES`, after which
   the caller's rounds go on from the best assignment found.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import scipy.sparse as sp

from ..status import MctaOutcome
from .highs import Program, hold_deadline, new_highs, pass_model
from .highs import run as run_program

#: The allowances above the relaxed LP's bound that :func:`search` tries.
PENALTY_ALLOWANCES = (0, 2, 6, 14)
#: :func:`search` gives up (to the caller's rounds) before a penalty program of more rows.
PENALTY_ROWS_BUDGET = 1_000_000


@dataclasses.dataclass
class Searched:
    """What :func:`search` found: ``phi`` (the best assignment of its programs, or ``None``),
    whether it is ``proven`` MCTA's optimum, the lower bound ``bound`` on the collisions,
    seconds building and solving, programs solved (``runs``) and whether the deadline passed
    (``timed_out``)."""

    phi: np.ndarray | None
    proven: bool
    bound: int
    build: float
    solve: float
    runs: int
    timed_out: bool = False


def _lp(D, reachable: np.ndarray):
    """A quiet HiGHS LP (no presolve): the assignment rows over the ``reachable`` columns
    (robot ``i``'s row is row ``i``, goal ``j``'s row ``N + j``), ``min f``."""
    N = D.shape[0]
    Q = N * N
    q = np.arange(Q)
    i, j = np.divmod(q, N)
    M = sp.csc_matrix((np.ones(2 * Q), (np.concatenate([i, N + j]), np.concatenate([q, q]))),
                      shape=(2 * N, Q))
    prog = Program(c=np.where(reachable, np.asarray(D, dtype=np.float64).reshape(-1), 0.0),
                   offset=0.0, M=M, row_lo=np.ones(2 * N), row_hi=np.ones(2 * N),
                   col_lo=np.zeros(Q), col_hi=reachable.astype(np.float64),
                   integer=np.zeros(Q, dtype=bool))
    h = new_highs(None)
    h.setOptionValue("presolve", "off")
    pass_model(h, prog)
    return h


def _separate(h, cliques, weight: np.ndarray, added: np.ndarray, deadline, stopped=()):
    """Re-solve the LP ``h``, adding the clique rows ``sum_{q in C} weight_q phi_q <= 1`` that
    its solutions violate, until none is: ``"optimal"``, ``"infeasible"`` or ``"time_limit"``
    (``stopped``: :func:`~jaxmrta.assign.highs.hold_deadline`'s list for ``h``)."""
    import highspy

    MS = highspy.HighsModelStatus
    while True:
        if deadline is not None and time.perf_counter() > deadline:
            return "time_limit"
        h.run()
        status = h.getModelStatus()
        if status in (MS.kInfeasible, MS.kUnboundedOrInfeasible):
            return "infeasible"
        if stopped or status != MS.kOptimal:
            return "time_limit"
        x = np.asarray(h.getSolution().col_value)
        w = weight[cliques.members]
        load = np.bincount(cliques.of, weights=w * x[cliques.members], minlength=len(added))
        new = np.flatnonzero((load > 1 + 1e-6) & ~added)
        if not len(new):
            return "optimal"
        added[new] = True
        lo, hi = cliques.starts[new], cliques.starts[new + 1]
        idx = np.concatenate([np.arange(a, b) for a, b in zip(lo, hi, strict=True)])
        n = len(new)
        h.addRows(n, np.full(n, -np.inf), np.ones(n), len(idx),
                  np.concatenate([[0], np.cumsum(hi - lo)[:-1]]).astype(np.int32),
                  cliques.members[idx].astype(np.int32), w[idx])


def _collides_alone(D, cliques, reachable: np.ndarray, S: np.ndarray, deadline) -> bool:
    """Whether the LP of (B.6) over the robots ``S`` alone (goals at most once) with every
    clique among their columns is infeasible: then ``S`` collides under every assignment
    (``False`` also when the deadline passes)."""
    N = D.shape[0]
    own = reachable & np.isin(np.arange(N * N) // N, S)
    h = _lp(D, own)
    others = np.setdiff1d(np.arange(N), S)
    h.changeRowsBounds(len(others), others.astype(np.int32), np.zeros(len(others)),
                       np.zeros(len(others)))
    h.changeRowsBounds(N, np.arange(N, 2 * N, dtype=np.int32), np.zeros(N), np.ones(N))
    added = np.zeros(len(cliques.added), dtype=bool)
    stopped = [] if deadline is None else hold_deadline(h, deadline)
    return _separate(h, cliques, own.astype(np.float64), added, deadline, stopped) == "infeasible"


def unavoidable_sets(D, cliques, reachable: np.ndarray, deadline) -> list[np.ndarray] | None:
    """The disjoint robot sets of step 1 (module docstring), each colliding under every
    assignment; ``None`` when the deadline passed."""
    N = D.shape[0]
    h = _lp(D, reachable)
    stopped = [] if deadline is None else hold_deadline(h, deadline)
    added = np.zeros(len(cliques.added), dtype=bool)
    weight = np.ones(N * N)
    sets: list[np.ndarray] = []
    while True:
        status = _separate(h, cliques, weight, added, deadline, stopped)
        if status == "time_limit":
            return None
        if status == "optimal":
            return sets
        _, has_ray, ray = h.getDualRay()
        if not has_ray:
            return sets
        S = np.flatnonzero(np.abs(np.asarray(ray)[:N]) > 1e-9)
        if not len(S) or not _collides_alone(D, cliques, reachable, S, deadline):
            return sets
        sets.append(S)
        cols = (S[:, None] * N + np.arange(N)[None, :]).reshape(-1).astype(np.int32)
        h.changeColsBounds(len(cols), cols, np.zeros(len(cols)), np.zeros(len(cols)))
        h.changeRowsBounds(len(S), S.astype(np.int32), np.zeros(len(S)), np.zeros(len(S)))
        if len(sets) == 1:  # fewer robots than goals from now on
            h.changeRowsBounds(N, np.arange(N, 2 * N, dtype=np.int32), np.zeros(N), np.ones(N))


def penalty_rows(D, cliques, free: np.ndarray) -> int:
    """How many rows :func:`penalty_program` would have over the columns ``free``."""
    N = D.shape[0]
    members, starts, _ = cliques.among(free)
    clique = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    groups = np.unique(clique * N + members // N) // N
    per = np.bincount(groups, minlength=len(starts) - 1)
    return int((per * (per - 1) // 2).sum()) + 2 * N


def penalty_program(D, cols: np.ndarray, cliques, free: np.ndarray, W: int) -> Program:
    """Step 3's program (module docstring) over the columns ``cols`` (``free`` marks them):
    ``phi`` over ``cols``, then one continuous ``y`` per pair of robots that share a clique
    there; ``W`` is ``w2``."""
    N = D.shape[0]
    n = len(cols)
    members, starts, _ = cliques.among(free)
    where = np.full(N * N, -1, dtype=np.int64)
    where[cols] = np.arange(n)
    clique = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    # Groups: the members of one robot in one clique (members are sorted by clique).
    key = clique * N + members // N
    order = np.lexsort((key,))
    key, members = key[order], members[order]
    first = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
    group_clique, group_robot = key[first] // N, key[first] % N
    # Pairs of groups in one clique: one row each.
    bounds = np.flatnonzero(np.concatenate([[True], group_clique[1:] != group_clique[:-1],
                                            [True]]))
    ga, gb = [], []
    for a, b in zip(bounds[:-1], bounds[1:], strict=True):
        if b - a >= 2:
            u, v = np.triu_indices(b - a, 1)
            ga.append(a + u)
            gb.append(a + v)
    ga = np.concatenate(ga) if ga else np.zeros(0, dtype=np.int64)
    gb = np.concatenate(gb) if gb else np.zeros(0, dtype=np.int64)
    E = len(ga)
    pair_key = np.minimum(group_robot[ga], group_robot[gb]) * N + \
        np.maximum(group_robot[ga], group_robot[gb])
    pairs, pair_of = np.unique(pair_key, return_inverse=True)
    P = len(pairs)
    sizes = np.diff(np.append(first, len(key)))

    def spread(groups):
        reps = sizes[groups]
        rows = np.repeat(np.arange(len(groups)), reps)
        offset = np.arange(reps.sum()) - np.repeat(np.cumsum(reps) - reps, reps)
        return rows, where[members[np.repeat(first[groups], reps) + offset]]

    ra, ca = spread(ga)
    rb, cb = spread(gb)
    i, j = np.divmod(cols, N)
    rows = np.concatenate([ra, rb, np.arange(E), E + i, E + N + j])
    index = np.concatenate([ca, cb, n + pair_of, np.arange(n), np.arange(n)])
    vals = np.concatenate([np.ones(len(ra) + len(rb)), -np.ones(E), np.ones(2 * n)])
    return Program(
        c=np.concatenate([np.asarray(D, dtype=np.float64).reshape(-1)[cols], np.full(P, float(W))]),
        offset=0.0, M=sp.csc_matrix((vals, (rows, index)), shape=(E + 2 * N, n + P)),
        row_lo=np.concatenate([np.full(E, -np.inf), np.ones(2 * N)]), row_hi=np.ones(E + 2 * N),
        col_lo=np.zeros(n + P), col_hi=np.ones(n + P),
        integer=np.concatenate([np.ones(n, dtype=bool), np.zeros(P, dtype=bool)]))


def search(D, cliques, reachable: np.ndarray, count_hits, W: int, deadline) -> Searched:
    """Steps 1 to 3 (module docstring) on distances ``D`` (``reachable``: ``bool[N^2]``, the
    columns a program may use), ``count_hits(phi)`` the true ``h``, ``W`` the penalty
    weight: :class:`Searched`."""
    N = D.shape[0]
    t0 = time.perf_counter()
    sets = unavoidable_sets(D, cliques, reachable, deadline)
    solve = time.perf_counter() - t0
    if sets is None:
        return Searched(None, False, 0, 0.0, solve, 0, timed_out=True)
    L = len(sets)
    if L == 0:  # the LP bounds nothing: the caller's rounds
        return Searched(None, False, 0, 0.0, solve, 0)
    weight = np.ones(N)
    for S in sets:
        weight[S] = 0.5
    h = _lp(D, reachable)
    stopped = [] if deadline is None else hold_deadline(h, deadline)
    t1 = time.perf_counter()
    status = _separate(h, cliques, np.repeat(weight, N), np.zeros(len(cliques.added), dtype=bool),
                       deadline, stopped)
    solve += time.perf_counter() - t1
    if status != "optimal":  # infeasible: no assignment has h = L (then L is not tight)
        return Searched(None, False, L, 0.0, solve, 0, timed_out=status == "time_limit")
    z = float(h.getInfo().objective_function_value)
    d = np.asarray(h.getSolution().col_dual)
    x = np.asarray(h.getSolution().col_value)
    base = math.ceil(z - 1e-6)
    build, runs, k, target = 0.0, 0, 0, base
    best, best_key = None, (math.inf, math.inf)
    while True:
        remaining = None if deadline is None else deadline - time.perf_counter()
        if remaining is not None and remaining <= 0:
            return Searched(best, False, L, build, solve, runs, timed_out=True)
        free = reachable & ((d <= target - z + 1e-6) | (x > 1e-9))
        cols = np.flatnonzero(free)
        t1 = time.perf_counter()
        too_big = penalty_rows(D, cliques, free) > PENALTY_ROWS_BUDGET
        if too_big or (deadline is not None and time.perf_counter() > deadline):
            return Searched(best, False, L, build + time.perf_counter() - t1, solve, runs,
                            timed_out=not too_big)
        prog = penalty_program(D, cols, cliques, free, W)
        build += time.perf_counter() - t1
        y, code, _, _, tb, ts = run_program(prog, remaining)
        build, solve, runs = build + tb, solve + ts, runs + 1
        if y is None:
            return Searched(best, False, L, build, solve, runs, timed_out=True)
        phi = np.zeros(N, dtype=np.int64)
        chosen = cols[y[:len(cols)] > 0.5]
        phi[chosen // N] = chosen % N
        hits, f = count_hits(phi), int(np.asarray(D).reshape(-1)[N * np.arange(N) + phi].sum())
        if (hits, f) < best_key:
            best, best_key = phi, (hits, f)
        if code != MctaOutcome.OPTIMAL:
            return Searched(best, False, L, build, solve, runs, timed_out=True)
        if hits == L and f <= target:
            return Searched(phi, True, L, build, solve, runs)
        if hits == L:
            target = f
            continue
        k += 1
        if k >= len(PENALTY_ALLOWANCES):
            return Searched(best, False, L, build, solve, runs)
        target = base + PENALTY_ALLOWANCES[k]
