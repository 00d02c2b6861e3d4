"""The lazy MCTA formulations, ``"lazy"`` and ``"lazy-cliques"`` (described in
:mod:`jaxmrta.assign.mcta`): conflict rows generated from the assignments the programs use,
one HiGHS model re-solved as rows are added.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..errors import SolverError
from ..paths.collisions import conflict_pairs
from ..status import MctaOutcome
from .highs import hold_deadline, new_highs, pass_model
from .highs import run as run_program
from .hungarian import solve_mdta, total_distance
from .programs import MctaResult, build_lazy, decode, packing, penalty_weight, start_vector


def count_hits(conflicts, phi: np.ndarray) -> int:
    """``h(phi)``, eq. (4.20), from ``conflicts(phi)`` (``bool[N, N]``, symmetric)."""
    return len(conflict_pairs(conflicts(phi)))


def used_edges(conflicts, phi: np.ndarray) -> set[tuple[int, int]]:
    """Conflict edges ``(q, r)``, ``q < r``, among the assignment pairs ``phi`` uses."""
    N = len(phi)
    i, k = np.nonzero(np.triu(conflicts(phi), 1))
    q1, q2 = i * N + phi[i], k * N + phi[k]
    return {(int(min(a, b)), int(max(a, b))) for a, b in zip(q1, q2, strict=True)}


def occupancy_cliques(paths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cliques of ``"lazy-cliques"`` (module docstring) from ``paths: int[N, N, T+1]``
    (``xi_ij^t``, ``-1`` after arrival): ``(members, starts)``, ``int64``; clique ``c`` is
    the trajectories ``q = i N + j`` in ``members[starts[c]:starts[c + 1]]``.  Groups of
    one trajectory (never violated) are left out."""
    paths = np.asarray(paths)
    N, T1 = paths.shape[0], paths.shape[-1]
    P = paths.reshape(N * N, T1).astype(np.int64)
    q, t = np.nonzero(P >= 0)
    V = int(P.max()) + 1 if len(q) else 1
    here = P[q, t] * T1 + t  # vertex-time groups: [0, V T1)
    more = t + 1 < T1
    qm, tm = q[more], t[more]
    a, b = P[qm, tm], P[qm, tm + 1]
    moves = (b >= 0) & (a != b)
    qm, tm, a, b = qm[moves], tm[moves], a[moves], b[moves]
    along = V * T1 + (np.minimum(a, b) * V + np.maximum(a, b)) * T1 + tm  # edge-time groups
    key = np.concatenate([here, along])
    order = np.argsort(key, kind="stable")
    key, members = key[order], np.concatenate([q, qm])[order]
    bounds = np.flatnonzero(np.diff(key)) + 1
    starts = np.concatenate([[0], bounds, [len(key)]])
    big = np.diff(starts) > 1
    keep = np.repeat(big, np.diff(starts))
    sizes = np.diff(starts)[big]
    return members[keep], np.concatenate([[0], np.cumsum(sizes)])


class _Cliques:
    """Separation of the occupancy cliques over one deployment: :meth:`add_violated` adds
    to the HiGHS model the rows of the cliques that an LP solution violates."""

    def __init__(self, paths: np.ndarray):
        self.members, self.starts = occupancy_cliques(paths)
        self.of = np.repeat(np.arange(len(self.starts) - 1), np.diff(self.starts))
        self.added = np.zeros(len(self.starts) - 1, dtype=bool)

    def add_violated(self, h, x: np.ndarray) -> bool:
        """Add the cliques with ``sum x > 1`` not yet in the model; whether any was."""
        load = np.bincount(self.of, weights=x[self.members], minlength=len(self.added))
        new = np.flatnonzero((load > 1 + 1e-6) & ~self.added)
        if not len(new):
            return False
        self.added[new] = True
        lo, hi = self.starts[new], self.starts[new + 1]
        idx = np.concatenate([self.members[a:b] for a, b in zip(lo, hi, strict=True)])
        n = len(new)
        h.addRows(n, np.full(n, -np.inf), np.ones(n), len(idx),
                  np.concatenate([[0], np.cumsum(hi - lo)[:-1]]).astype(np.int32),
                  idx.astype(np.int32), np.ones(len(idx)))
        return True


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


def _packing_rounds(D, conflicts, working, deadline, cliques: _Cliques | None = None):
    """Phase 1 of ``"lazy"`` (with ``cliques``: of ``"lazy-cliques"``): ``(phi | None, build,
    solve, rounds, outcome)``; ``phi`` is None when the conflict-free program is infeasible
    (at least one collision is unavoidable)."""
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
    MS = highspy.HighsModelStatus
    while True:
        if deadline is not None:
            remaining = deadline - time.perf_counter()
            # A MIP round solves the root LP again, and HiGHS's MIP set-up answers neither
            # its time limit nor the deadline callbacks: start one only when the time left
            # exceeds the last LP round's.
            if remaining <= 0 or (is_mip and remaining <= last_lp):
                return np.zeros(0), build, solve, rounds, MctaOutcome.TIME_LIMIT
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
            return None, build, solve, rounds, MctaOutcome.INFEASIBLE
        if status == MS.kTimeLimit or (status == MS.kInterrupt and stopped):
            return np.zeros(0), build, solve, rounds, MctaOutcome.TIME_LIMIT
        if status != MS.kOptimal:
            raise SolverError(f"HiGHS ended with status {h.modelStatusToString(status)!r}")
        x = np.asarray(h.getSolution().col_value)[:Q]
        if not is_mip and cliques is not None and cliques.add_violated(h, x):
            continue
        if not is_mip and np.abs(x - np.round(x)).max() > 1e-6:
            _set_integer(h, Q, True)
            is_mip = True
            continue
        phi = decode(x, N)
        if count_hits(conflicts, phi) == 0:
            return phi, build, solve, rounds, MctaOutcome.OPTIMAL
        if is_mip:  # back to the LP for the next round
            _set_integer(h, Q, False)
            is_mip = False
        new = used_edges(conflicts, phi) - working
        working |= new
        t1 = time.perf_counter()
        _add_edges(h, new)
        build += time.perf_counter() - t1


def solve_lazy(D, conflicts, deadline, paths=None) -> MctaResult:
    """``"lazy"``, or ``"lazy-cliques"`` with the trajectories ``paths`` (module docstring);
    the result names ``"lazy"`` (:func:`solve_mcta` names the formulation asked for)."""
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
    cliques = None if paths is None else _Cliques(paths)
    t_cliques = time.perf_counter() - t0
    result = _packing_rounds(D, conflicts, working, deadline, cliques)
    build, solve, rounds = result[1] + t_cliques, result[2], result[3]
    if result[0] is not None:
        phi, outcome = result[0], result[4]
        optimal = outcome == MctaOutcome.OPTIMAL
        return _lazy_result(D, conflicts, phi if optimal else best_phi, outcome,
                            0.0 if optimal else math.inf, build, solve, rounds)
    # Phase 2: the penalty program over the working set (at least one collision is unavoidable).
    lower = -math.inf
    while True:
        remaining = None if deadline is None else deadline - time.perf_counter()
        if remaining is not None and remaining <= 0:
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
