"""Phase 2 of ``"lazy-cliques"`` where a collision is unavoidable (:mod:`jaxmrta.assign.mcta`):
a lower bound on the collisions from disjoint sets of robots that collide among themselves
under every assignment, and the program of the assignments meeting that bound over the
columns that reduced-cost fixing leaves, whose optimum is MCTA's (eq. 4.20, fewest colliding
pairs, then least distance) when it lies within the allowance.

The cliques (``cliques``, the occupancy cliques of :mod:`jaxmrta.assign.cliques`) are the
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
   elsewhere, is valid for them.  Its optimum ``z`` bounds their distance from below;
   infeasible, it proves ``h >= L + 1``.
3. *The program of the assignments with* ``h = L`` *over the free columns* ``F`` (reduced
   cost at most ``t - z`` in that LP, or in its support), binary ``phi`` over ``F``:
   ``min f(phi)`` subject to the assignment rows, step 2's clique rows, and for two robots
   ``i, k`` of sets with members in a clique ``C`` (``s_Ci = sum_{q in C, robot i} phi_q``):
   ``s_Ci + s_Ck <= 1`` where they are of different sets, ``s_Ci + s_Ck - y_ik <= 1`` where
   they are of one set, with ``sum y <= 1`` over each set's pairs (``y_ik`` continuous).  A
   solution collides only inside the sets (every conflict lies in a clique: two chosen
   trajectories in one are of one set) and at most once in each, so ``h = L``; every
   assignment over ``F`` with ``h = L`` satisfies the rows.  An assignment outside ``F`` with
   ``h = L`` has ``f > t``, so ``f >= t + 1`` (distances are integers), and every assignment
   has ``h >= L``: an optimum with ``f <= t + 1`` is MCTA's.  After an infeasible program
   the next allowance's is solved, up to :data:`ALLOWANCES`, after which the caller's rounds
   go on.  After an optimum ``v > t + 1`` every assignment over ``F`` with ``h = L`` has
   ``f >= v``; the next target is the next allowance's or ``v - 1``, whichever is smaller,
   for an assignment with ``f <= v - 1`` using a column outside the columns over which none
   is shorter than ``v``: optimal within its ``t + 1``, MCTA's; above, it takes ``v``'s
   place; infeasible, its columns join those, and at ``t = v - 1`` ``v`` is MCTA's.  The
   program has rows for the pairs of the sets' robots only, not for every pair of robots in
   a clique (under ``"stay"`` the robots parked on a goal make cliques of hundreds of
   robots).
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
from .hungarian import total_distance
from .programs import beyond, column_of, decode_columns, next_target

#: The allowances above the relaxed LP's bound that :func:`search` tries.
ALLOWANCES = (0, 2, 4, 6, 14)
#: :func:`search` gives up (to the caller's rounds) before a program holding more clique
#: entries than this.
ENTRIES_BUDGET = 4_000_000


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


def tight_program(D, cols: np.ndarray, restricted, sets: list[np.ndarray]) -> Program:
    """Step 3's program (module docstring) over the columns ``cols`` with the cliques among
    them (``restricted``: ``cliques.among`` of the columns) for the disjoint unavoidable
    ``sets``: ``phi`` over ``cols``, then one continuous ``y_ik`` per
    pair of robots of one set that share a clique there.  Rows: each clique's
    ``sum_{q in C} w_q phi_q <= 1``; for two robots ``i, k`` of sets with members in a clique,
    ``s_Ci + s_Ck <= 1`` (different sets) or ``s_Ci + s_Ck - y_ik <= 1`` (one set); each set's
    ``sum y <= 1``; the assignment rows."""
    N = D.shape[0]
    n = len(cols)
    members, starts, _ = restricted
    where = column_of(N, cols)
    K = len(starts) - 1
    set_of = np.full(N, -1, dtype=np.int64)
    for index, S in enumerate(sets):
        set_of[S] = index
    clique = np.repeat(np.arange(K), np.diff(starts))
    in_set = set_of[members // N] >= 0
    # Groups: the members of one set robot in one clique (members are sorted by clique).
    key = (clique * N + members // N)[in_set]
    grouped = members[in_set]
    order = np.argsort(key, kind="stable")
    key, grouped = key[order], grouped[order]
    first = np.flatnonzero(np.concatenate([[True], key[1:] != key[:-1]]))
    group_clique, group_robot = key[first] // N, key[first] % N
    sizes = np.diff(np.append(first, len(key)))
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
    ra, rb = group_robot[ga], group_robot[gb]
    same = set_of[ra] == set_of[rb]
    pairs, pair_of = np.unique((np.minimum(ra, rb) * N + np.maximum(ra, rb))[same],
                               return_inverse=True)
    P = len(pairs)

    def spread(groups):
        reps = sizes[groups]
        rows = np.repeat(np.arange(len(groups)), reps)
        offset = np.arange(reps.sum()) - np.repeat(np.cumsum(reps) - reps, reps)
        return rows, where[grouped[np.repeat(first[groups], reps) + offset]]

    r1, c1 = spread(ga)
    r2, c2 = spread(gb)
    i, j = np.divmod(cols, N)
    row_y = K + np.flatnonzero(same)
    row_sets = K + E + set_of[pairs // N]
    A = K + E + len(sets)  # the assignment rows follow
    rows = np.concatenate([clique, K + r1, K + r2, row_y, row_sets, A + i, A + N + j])
    index = np.concatenate([where[members], c1, c2, n + pair_of, n + np.arange(P),
                            np.arange(n), np.arange(n)])
    vals = np.concatenate([np.where(in_set, 0.5, 1.0), np.ones(len(c1) + len(c2)),
                           -np.ones(len(row_y)), np.ones(P), np.ones(2 * n)])
    m = A + 2 * N
    return Program(
        c=np.concatenate([np.asarray(D, dtype=np.float64).reshape(-1)[cols], np.zeros(P)]),
        offset=0.0, M=sp.csc_matrix((vals, (rows, index)), shape=(m, n + P)),
        row_lo=np.concatenate([np.full(A, -np.inf), np.ones(2 * N)]), row_hi=np.ones(m),
        col_lo=np.zeros(n + P), col_hi=np.ones(n + P),
        integer=np.concatenate([np.ones(n, dtype=bool), np.zeros(P, dtype=bool)]))


def search(D, cliques, reachable: np.ndarray, count_hits, deadline) -> Searched:
    """Steps 1 to 3 (module docstring) on distances ``D`` (``reachable``: ``bool[N^2]``, the
    columns a program may use), ``count_hits(phi)`` the true ``h``: :class:`Searched`."""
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
    if status != "optimal":  # infeasible: no assignment has h = L, so h >= L + 1
        return Searched(None, False, L + (status == "infeasible"), 0.0, solve, 0,
                        timed_out=status == "time_limit")
    z = float(h.getInfo().objective_function_value)
    d = np.asarray(h.getSolution().col_dual)
    x = np.asarray(h.getSolution().col_value)
    base = math.ceil(z - 1e-6)
    build, runs, k, target = 0.0, 0, 0, base
    best, last = None, None  # the last optimum (h = L), and columns over which none is shorter
    bound = math.inf  # an assignment with h = L shorter than ``best`` has ``f <= bound``
    while True:
        remaining = None if deadline is None else deadline - time.perf_counter()
        if remaining is not None and remaining <= 0:
            return Searched(best, False, L, build, solve, runs, timed_out=True)
        free = reachable & ((d <= target - z + 1e-6) | (x > 1e-9))
        cols = np.flatnonzero(free)
        restricted = cliques.among(free)
        if restricted[2] > ENTRIES_BUDGET:
            return Searched(best, False, L, build, solve, runs)
        t1 = time.perf_counter()
        prog = tight_program(D, cols, restricted, sets)
        if last is not None:  # shorter than the last optimum, with a column outside ``last``
            prog = beyond(prog, ~last[cols], bound)
        build += time.perf_counter() - t1
        y, code, _, _, tb, ts = run_program(prog, remaining, heuristics=last is None)
        build, solve, runs = build + tb, solve + ts, runs + 1
        if code == MctaOutcome.TIME_LIMIT:  # HiGHS's best (h = L) where it is shorter
            if y is not None:
                phi = decode_columns(y, cols, N)
                if count_hits(phi) == L and (best is None or
                                             total_distance(D, phi) < total_distance(D, best)):
                    best = phi
            return Searched(best, False, L, build, solve, runs, timed_out=True)
        if code == MctaOutcome.INFEASIBLE:  # none with h = L and f <= target but over ``last``
            if last is not None and target >= bound:  # nothing shorter: ``best`` is MCTA's
                return Searched(best, True, L, build, solve, runs)
        else:
            phi = decode_columns(y, cols, N)
            if count_hits(phi) != L:  # the program admits only h = L: HiGHS's tolerances failed
                return Searched(best, False, L, build, solve, runs)
            best, f = phi, total_distance(D, phi)
            if f <= target + 1:  # distances are integers: outside F, f >= target + 1
                return Searched(phi, True, L, build, solve, runs)
            bound = f - 1
        last = free if best is not None else None
        k += 1
        target = next_target([base + a for a in ALLOWANCES], k, bound)
        if target == math.inf:  # every allowance infeasible: the caller's rounds
            return Searched(best, False, L, build, solve, runs)
