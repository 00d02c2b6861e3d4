"""The lazy MCTA formulations, ``"lazy"`` and ``"lazy-cliques"`` (described in
:mod:`jaxmrta.assign.mcta`): conflict rows generated from the assignments the programs use,
one HiGHS model re-solved as rows are added.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import scipy.sparse as sp

from ..constants import UNREACHABLE
from ..errors import SolverError, TimeLimitError
from ..paths.collisions import conflict_pairs
from ..status import MctaOutcome
from . import unavoidable
from .cliques import Cliques
from .highs import Program, hold_deadline, new_highs, pass_model
from .highs import run as run_program
from .hungarian import solve_mdta, total_distance
from .programs import (
    MctaResult,
    beyond,
    build_lazy,
    column_of,
    decode,
    decode_columns,
    next_target,
    packing,
    penalty_weight,
    start_vector,
)


def count_hits(conflicts, phi: np.ndarray) -> int:
    """``h(phi)``, eq. (4.20), from ``conflicts(phi)`` (``bool[N, N]``, symmetric)."""
    return len(conflict_pairs(conflicts(phi)))


def used_edges(conflicts, phi: np.ndarray) -> set[tuple[int, int]]:
    """Conflict edges ``(q, r)``, ``q < r``, among the assignment pairs ``phi`` uses."""
    N = len(phi)
    i, k = np.nonzero(np.triu(conflicts(phi), 1))
    q1, q2 = i * N + phi[i], k * N + phi[k]
    return {(int(min(a, b)), int(max(a, b))) for a, b in zip(q1, q2, strict=True)}


def _set_integer(h, Q: int, integer: bool) -> None:
    """Make the ``Q`` assignment columns integer or continuous (``uint8`` type codes: the
    same call as a list of ``HighsVarType``, without converting ``Q`` Python objects)."""
    import highspy

    kind = highspy.HighsVarType.kInteger if integer else highspy.HighsVarType.kContinuous
    h.changeColsIntegrality(Q, np.arange(Q, dtype=np.int32), np.full(Q, int(kind), np.uint8))


def _add_edges(h, edges) -> None:
    """Rows ``phi_a + phi_b <= 1`` for the edges ``(a, b)`` (sorted)."""
    add = np.array(sorted(edges), dtype=np.int64).reshape(-1, 2)
    E = len(add)
    h.addRows(E, np.full(E, -np.inf), np.ones(E), 2 * E, np.arange(0, 2 * E, 2, dtype=np.int32),
              add.reshape(-1).astype(np.int32), np.ones(2 * E))


#: The reduced-cost search (:func:`_fixed_search`) hands over to the MIP on every column
#: once its restricted program would hold more clique entries than this (``"lazy-cliques"``).
FIXED_ENTRIES_BUDGET = 4_000_000
#: The allowances above the LP bound that :func:`_fixed_search` tries in turn, before the
#: last one: every column.
ALLOWANCES = (0, 2, 6, 14, 30)


def _restricted(D, cols: np.ndarray, restricted) -> Program:
    """(B.6) over the columns ``cols`` (``q = i N + j``, sorted; the others fixed at 0) with
    every occupancy clique among them (``restricted``: ``Cliques.among`` of the columns):
    ``min f`` subject to the assignment rows and ``sum_{q in C} phi_q <= 1``, binaries."""
    N = D.shape[0]
    n = len(cols)
    members, starts, _ = restricted
    where = column_of(N, cols)
    K = len(starts) - 1
    i, j = np.divmod(cols, N)
    rows = np.concatenate([np.repeat(np.arange(K), np.diff(starts)), K + i, K + N + j])
    index = np.concatenate([where[members], np.arange(n), np.arange(n)])
    M = sp.csc_matrix((np.ones(len(rows)), (rows, index)), shape=(K + 2 * N, n))
    return Program(
        c=np.asarray(D, dtype=np.float64).reshape(-1)[cols], offset=0.0, M=M,
        row_lo=np.concatenate([np.full(K, -np.inf), np.ones(2 * N)]),
        row_hi=np.ones(K + 2 * N), col_lo=np.zeros(n), col_hi=np.ones(n),
        integer=np.ones(n, dtype=bool))


def _fixed_search(h, D, cliques: Cliques, deadline, reachable: np.ndarray, report=None):
    """Reduced-cost fixing from the optimal LP in ``h`` (bound ``z``, reduced costs ``d``),
    then the exact program over what is left (:func:`_restricted`).

    Every assignment satisfying the LP's rows with ``f <= t`` has ``phi_q = 0`` where
    ``d_q > t - z`` (``f(phi) >= z + d_q phi_q`` for every nonbasic column at its lower
    bound), so the program over the other columns holds every assignment with ``f <= t``.
    It holds every clique among its columns, and every conflict of two trajectories lies in a
    clique (module :mod:`jaxmrta.assign.mcta`), so its optimum ``v`` is collision-free.
    Distances are integers: ``v <= t + 1`` makes ``v`` the optimum of (B.6), and an
    infeasible program or ``v > t + 1`` proves ``f >= t + 1`` for every collision-free
    assignment.  The targets are ``t = ceil(z) + a`` for the allowances ``a`` of
    :data:`ALLOWANCES`, then every reachable column (``reachable``: infeasible there, (B.6)
    is).  After an optimum ``v > t + 1`` every assignment over its columns has ``f >= v``,
    and the next target is the next allowance's or ``v - 1``, whichever is smaller, with the
    rows of :func:`~jaxmrta.assign.programs.beyond`: ``f <= v - 1`` and a column outside the
    columns over which none is shorter than ``v``.  Its optimum ``v' <= t + 1`` is (B.6)'s;
    above, it takes ``v``'s place; infeasible, its columns join those over which none is
    shorter, and at ``t = v - 1`` it leaves ``v`` (B.6)'s optimum.  Returns ``(phi | None,
    outcome | None, build, solve, runs, floor)``: ``(phi, OPTIMAL)``, ``(None, INFEASIBLE)``,
    ``(phi | None, TIME_LIMIT)``, or ``(None, None)`` where the restricted program outgrows
    :data:`FIXED_ENTRIES_BUDGET`;
    ``floor`` is the largest ``t + 1`` proven as above (``-inf``: none), a lower bound on
    every collision-free assignment's distance beside ``z``.  At the time limit ``phi`` is the
    least-distance solution that a restricted program gave (an optimum not yet proven, or the
    program's incumbent when it stopped), collision-free like every solution of those
    programs; ``None`` when none gave one; one whose distance is at most ``floor`` is (B.6)'s
    optimum, returned ``OPTIMAL``.  ``report(phi)``, when given, is called with each
    restricted optimum not yet proven as soon as it is solved."""
    Q = len(reachable)
    z = float(h.getInfo().objective_function_value)
    d = np.asarray(h.getSolution().col_dual)[:Q]
    x = np.asarray(h.getSolution().col_value)[:Q]
    base = math.ceil(z - 1e-6)
    steps = [base + a for a in ALLOWANCES] + [math.inf]
    build = solve = 0.0
    runs = 0
    k = 0
    target = steps[0]
    chosen, last = None, None  # the last optimum, and columns over which none is shorter
    bound = math.inf  # an assignment shorter than ``chosen`` has ``f <= bound``
    floor = -math.inf
    N = D.shape[0]
    while True:
        free = reachable & ((d <= target - z + 1e-6) | (x > 1e-9))
        restricted = cliques.among(free)
        if restricted[2] > FIXED_ENTRIES_BUDGET:
            return None, None, build, solve, runs, floor
        remaining = None if deadline is None else deadline - time.perf_counter()
        if remaining is not None and remaining <= 0:
            return chosen, MctaOutcome.TIME_LIMIT, build, solve, runs, floor
        t0 = time.perf_counter()
        cols = np.flatnonzero(free)
        prog = _restricted(D, cols, restricted)
        if last is not None:  # shorter than the last optimum, with a column outside ``last``
            prog = beyond(prog, ~last[cols], bound)
        build += time.perf_counter() - t0
        y, code, obj, _, tb, ts = run_program(prog, remaining, heuristics=last is None)
        build, solve, runs = build + tb, solve + ts, runs + 1
        if code == MctaOutcome.TIME_LIMIT:
            # ``beyond`` keeps only solutions below ``chosen``'s: the incumbent is better.
            found = chosen if y is None else decode_columns(y, cols, N)
            if found is not None and total_distance(D, found) <= floor:  # none is shorter
                code = MctaOutcome.OPTIMAL
            return found, code, build, solve, runs, floor
        everything = not (reachable & ~free).any()
        if code == MctaOutcome.OPTIMAL:
            found = decode_columns(y, cols, N)
            if round(obj) <= target + 1 or everything:
                return found, MctaOutcome.OPTIMAL, build, solve, runs, floor
            chosen, bound = found, round(obj) - 1
            if report is not None:
                report(chosen)
        elif last is not None and (target >= bound or everything):
            return chosen, MctaOutcome.OPTIMAL, build, solve, runs, floor  # none shorter
        elif everything:  # infeasible over every reachable column
            return None, MctaOutcome.INFEASIBLE, build, solve, runs, floor
        floor = max(floor, target + 1)  # no assignment with f <= target but over ``last``
        last = free if chosen is not None else None
        k += 1
        target = next_target(steps, k, bound)


#: A MIP round of phase 1 over every column starts only with this many times the last LP
#: round's time left: its set-up (presolve, the root LP again) answers no time limit, and it
#: takes about three LP rounds of the same model (``experiments/BENCHMARKS.md``, "MCTA on
#: room-32-32-4: limits that hold").
MIP_ROUND_LPS: float = 3.0


def _packing_rounds(D, conflicts, working, deadline, cliques: Cliques | None = None,
                    report=None):
    """Phase 1 of ``"lazy"`` (with ``cliques``: of ``"lazy-cliques"``): ``(phi | None, build,
    solve, rounds, outcome, bound)``; ``phi`` is None when the conflict-free program is
    infeasible (at least one collision is unavoidable).  At the time limit ``phi`` is the best
    collision-free assignment found (empty: none), and ``bound`` a lower bound on every
    collision-free assignment's distance: the largest optimal LP value, or the restricted
    programs' ``floor`` (:func:`_fixed_search`) where larger (``-inf``: none solved).
    ``report(phi)`` is called with each collision-free assignment found before the end
    (:func:`_fixed_search`)."""
    import highspy

    N = D.shape[0]
    Q = N * N
    t0 = time.perf_counter()
    edges = np.array(sorted(working), dtype=np.int64).reshape(-1, 2)
    prog = packing(D, edges)
    h = new_highs(None)
    if cliques is not None:  # small programs re-solved many times: presolve costs more
        h.setOptionValue("presolve", "off")
    pass_model(h, dataclasses.replace(prog, integer=np.zeros_like(prog.integer)))
    stopped = [] if deadline is None else hold_deadline(h, deadline)
    build = time.perf_counter() - t0
    solve, rounds, is_mip, last_lp = 0.0, 0, False, 0.0
    reachable = prog.col_hi[:Q] > 0
    fixed_failed = False
    bound = -math.inf
    MS = highspy.HighsModelStatus

    def stopped_at_limit(phi=None):
        found = np.zeros(0, dtype=np.int64) if phi is None else phi
        return found, build, solve, rounds, MctaOutcome.TIME_LIMIT, bound

    while True:
        if deadline is not None:
            remaining = deadline - time.perf_counter()
            # A MIP round solves the root LP again, and HiGHS's MIP set-up answers neither
            # its time limit nor the deadline callbacks: start one only when the time left
            # exceeds MIP_ROUND_LPS times the last LP round's.
            if remaining <= 0 or (is_mip and remaining <= MIP_ROUND_LPS * last_lp):
                return stopped_at_limit()
            # HiGHS compares its limit with its run clock, which adds up the runs of this
            # model (and only them): the limit is that clock now plus the time left (a large
            # MIP checks it only now and then, so the deadline callbacks stop it at the
            # deadline too).
            h.setOptionValue("time_limit", float(h.getRunTime() + remaining))
        t1 = time.perf_counter()
        h.run()
        solve += time.perf_counter() - t1
        last_lp = last_lp if is_mip else time.perf_counter() - t1
        rounds += 1
        status = h.getModelStatus()
        if status in (MS.kInfeasible, MS.kUnboundedOrInfeasible):
            return None, build, solve, rounds, MctaOutcome.INFEASIBLE, bound
        if status == MS.kTimeLimit or (status == MS.kInterrupt and stopped):
            if is_mip and h.getInfo().primal_solution_status == 2:  # the MIP's incumbent
                phi = decode(np.asarray(h.getSolution().col_value), N)
                if count_hits(conflicts, phi) == 0:
                    return stopped_at_limit(phi)
            return stopped_at_limit()
        if status != MS.kOptimal:
            raise SolverError(f"HiGHS ended with status {h.modelStatusToString(status)!r}")
        if not is_mip:
            bound = max(bound, float(h.getInfo().objective_function_value))
        x = np.asarray(h.getSolution().col_value)[:Q]
        if not is_mip and cliques is not None and cliques.add_violated(h, x):
            continue
        if not is_mip and np.abs(x - np.round(x)).max() > 1e-6:
            if cliques is not None and not fixed_failed:
                phi, outcome, tb, ts, runs, floor = _fixed_search(h, D, cliques, deadline,
                                                                  reachable, report)
                build, solve, rounds = build + tb, solve + ts, rounds + runs
                bound = max(bound, floor)
                if outcome == MctaOutcome.OPTIMAL and count_hits(conflicts, phi) == 0:
                    return phi, build, solve, rounds, outcome, bound
                if outcome == MctaOutcome.INFEASIBLE:
                    return None, build, solve, rounds, outcome, bound
                if outcome == MctaOutcome.TIME_LIMIT:
                    return stopped_at_limit(
                        phi if phi is not None and count_hits(conflicts, phi) == 0 else None)
                fixed_failed = True  # too large (or a collision the cliques missed): the MIP
            _set_integer(h, Q, True)
            is_mip = True
            continue
        phi = decode(x, N)
        if count_hits(conflicts, phi) == 0:
            return phi, build, solve, rounds, MctaOutcome.OPTIMAL, bound
        if is_mip:  # back to the LP for the next round
            _set_integer(h, Q, False)
            is_mip = False
        new = used_edges(conflicts, phi) - working
        working |= new
        t1 = time.perf_counter()
        _add_edges(h, new)
        build += time.perf_counter() - t1


def solve_lazy(D, conflicts, deadline, paths=None, parks: bool = False,
               on_better=None) -> MctaResult:
    """``"lazy"``, or ``"lazy-cliques"`` with the trajectories ``paths`` (module docstring),
    their cliques read with ``parks`` (:func:`~jaxmrta.assign.cliques.occupancy_cliques`:
    ``"stay"``'s); the result names ``"lazy"`` (:func:`solve_mcta` names the formulation asked
    for).  ``on_better(phi)``, when given, is called with each assignment found before the end
    that is better than MDTA's and every one before it (fewer collisions, then less
    distance)."""
    N = D.shape[0]
    phi0 = solve_mdta(D)
    h0 = count_hits(conflicts, phi0)
    if h0 == 0:
        return MctaResult(phi0, total_distance(D, phi0), 0, MctaOutcome.OPTIMAL, "lazy", rounds=0)
    W = penalty_weight(D)
    best_phi, best_obj = phi0, total_distance(D, phi0) + W * h0
    working = used_edges(conflicts, phi0)
    build = solve = 0.0
    rounds = 0
    # Phase 1: the conflict-free program (B.6) over the working set.  A collision-free optimum
    # of the restricted program is the MCTA optimum (0 collisions, and no shorter assignment
    # avoids even the working set's conflicts).  Infeasible: at least one collision, phase 2.
    # One HiGHS model throughout: rows are added and the LP re-solved from the last basis; it is
    # made integer only once its LP optimum is fractional.
    t0 = time.perf_counter()
    try:
        cliques = None if paths is None else Cliques(paths, parks, deadline)
    except TimeLimitError:  # MDTA's, as when no program ended
        return _lazy_result(D, conflicts, phi0, MctaOutcome.TIME_LIMIT, math.inf,
                            time.perf_counter() - t0, 0.0, 0)
    t_cliques = time.perf_counter() - t0
    phi, build, solve, rounds, outcome, bound = _packing_rounds(D, conflicts, working, deadline,
                                                                cliques, on_better)
    build += t_cliques
    if outcome == MctaOutcome.OPTIMAL:
        return _lazy_result(D, conflicts, phi, outcome, 0.0, build, solve, rounds)
    if outcome == MctaOutcome.TIME_LIMIT:
        # The bound holds for every assignment: a collision costs more than any distance.  A
        # collision-free assignment that meets it is the optimum, proven when the limit came.
        gap = math.inf
        if len(phi):
            best_phi, best_obj = phi, total_distance(D, phi)
            gap = (best_obj - math.ceil(bound - 1e-6)) / max(best_obj, 1.0)
            if gap <= 0:
                outcome, gap = MctaOutcome.OPTIMAL, 0.0
        return _lazy_result(D, conflicts, best_phi, outcome, gap, build, solve, rounds)
    # Phase 2 (at least one collision is unavoidable): with the cliques, the unavoidable sets
    # and the exact program over the columns left by reduced-cost fixing (jaxmrta.assign.
    # unavoidable); then (or without the cliques) the penalty program over the working set.
    lower = -math.inf
    if cliques is not None:
        reachable = np.asarray(D).reshape(-1) < UNREACHABLE
        s = unavoidable.search(D, cliques, reachable, lambda phi: count_hits(conflicts, phi),
                               deadline)
        build, solve, rounds = build + s.build, solve + s.solve, rounds + s.runs
        if s.proven:
            return _lazy_result(D, conflicts, s.phi, MctaOutcome.OPTIMAL, 0.0, build, solve, rounds)
        lower = W * s.bound + total_distance(D, phi0) if s.bound else lower
        if s.phi is not None:
            obj = total_distance(D, s.phi) + W * count_hits(conflicts, s.phi)
            if obj < best_obj:
                best_phi, best_obj = s.phi, obj
                if on_better is not None:
                    on_better(best_phi)
            working |= used_edges(conflicts, s.phi)
    while True:
        remaining = None if deadline is None else deadline - time.perf_counter()
        if remaining is not None and remaining <= 0:
            if best_obj <= lower:  # the best assignment meets the bound: proven
                return _lazy_result(D, conflicts, best_phi, MctaOutcome.OPTIMAL, 0.0, build, solve,
                                    rounds)
            gap = (best_obj - lower) / max(abs(best_obj), 1.0)
            return _lazy_result(D, conflicts, best_phi, MctaOutcome.TIME_LIMIT, gap, build, solve, rounds)
        edges = np.array(sorted(working), dtype=np.int64).reshape(-1, 2)
        prog = build_lazy(D, W, edges)
        # Warm start: the best assignment so far, with its y_e = phi_a phi_b.
        xb = start_vector(best_phi, N, 0)
        start = start_vector(best_phi, N, len(edges), xb[edges[:, 0]] * xb[edges[:, 1]])
        x, code, obj, gap, tb, ts = run_program(prog, remaining, start)
        build, solve, rounds = build + tb, solve + ts, rounds + 1
        if x is None:  # time limit before any solution: keep the best so far
            return _lazy_result(D, conflicts, best_phi, MctaOutcome.TIME_LIMIT, math.inf, build, solve, rounds)
        phi = decode(x, N)
        true_obj = total_distance(D, phi) + W * count_hits(conflicts, phi)
        if true_obj < best_obj:
            best_phi, best_obj = phi, true_obj
            if on_better is not None:
                on_better(best_phi)
        if code == MctaOutcome.OPTIMAL:
            lower = max(lower, round(obj))
        if code != MctaOutcome.OPTIMAL:
            gap = (best_obj - lower) / max(abs(best_obj), 1.0) if lower > -math.inf else gap
            return _lazy_result(D, conflicts, best_phi, MctaOutcome.TIME_LIMIT, gap, build, solve, rounds)
        new = used_edges(conflicts, phi) - working
        if not new or best_obj <= lower:
            return _lazy_result(D, conflicts, best_phi, MctaOutcome.OPTIMAL, 0.0, build, solve, rounds)
        working |= new


def _lazy_result(D, conflicts, phi, outcome, gap, build, solve, rounds) -> MctaResult:
    return MctaResult(phi, total_distance(D, phi), count_hits(conflicts, phi), outcome, "lazy",
                      float(gap), build, solve, rounds)


def check_paths(paths, N: int) -> np.ndarray:
    """``paths`` as an integer ``[N, N, T+1]`` array, or :class:`SolverError`."""
    if paths is None:
        raise SolverError("the 'lazy-cliques' formulation needs the trajectories (paths)")
    paths = np.asarray(paths)
    if paths.ndim != 3 or paths.shape[:2] != (N, N) or paths.shape[2] < 1 or \
            not np.issubdtype(paths.dtype, np.integer):
        raise SolverError(f"paths must be an integer [N, N, T+1] array with N = {N}, got "
                          f"{paths.dtype}{list(paths.shape)}")
    return paths
