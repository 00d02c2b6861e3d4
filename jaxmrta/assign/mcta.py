"""Minimum Collision Task Assignment (MCTA, Section 4.2) and the conflict-free program (B.6),
as integer programs on HiGHS (``highspy``).

Every MCTA formulation minimizes ``J = w1 f(phi) + w2 h(phi)`` with ``f`` the total distance
(eq. 4.4) and ``h`` the number of colliding robot pairs (eq. 4.3 / 4.20).  We take ``w1 = 1``
and ``w2`` larger than any possible total distance (``sum_i max_j D_ij + 1``, rounded up to a
multiple of 4 so that every coefficient is an integer).  One collision more then always costs
more than any distance saved, so the objective is *exactly lexicographic*: fewest collisions
first, then the shortest total among those.  HiGHS runs with ``mip_rel_gap = 0`` and an
absolute gap below 1 (objectives are integers), so "optimal" means exactly optimal.

Formulations (``formulation=``):

``"adjacency"``
    (4.25)-(4.30), the thesis's choice: ``b_ij`` from the adjacency matrix (4.19), linearized
    with ``z_ij >= |b_ij - N (1 - phi_ij)|``.  ``z`` is continuous (it is minimized, so it equals
    the absolute value at every optimum; the thesis leaves its domain open).
``"incidence"``
    (4.12)-(4.18): one binary ``z_k`` per conflict-graph edge.
``"product"``
    (4.31)-(4.39): one binary ``y_ijkh`` per pair of assignments (up to ``N^4``; only the
    pairs adjacent in the conflict graph are created, the others are idle); refused
    (``SolverError``) above :data:`PRODUCT_MAX_N` robots.
``"conflict-free"``
    (B.6)-(B.10) of the thesis's reference [10]: minimum distance subject to
    ``I(S)^T phi <= 1``; outcome :attr:`MctaOutcome.INFEASIBLE` when every assignment
    collides (Figure B.1, the program is infeasible).
``"lazy"`` (the default, :data:`DEFAULT_FORMULATION`)
    Exact, same optimum as the others, and much faster (see ``experiments/BENCHMARKS.md``).
    Conflict constraints are generated lazily, from the conflict edges among the pairs that a
    solution uses (the *working set* ``S``):

    1. MDTA (Hungarian).  With no collision it is already MCTA-optimal (0 collisions, least
       distance): return it without any program.  Otherwise ``S`` starts as the conflict edges
       among the pairs MDTA uses.
    2. Phase 1, the conflict-free program (B.6) restricted to ``S``: ``min f(phi)`` with
       ``phi_a + phi_b <= 1`` for ``e = (a, b)`` in ``S``.  Its optimum is a lower bound on the
       distance of every collision-free assignment.  If the solution has no collision it is
       therefore the MCTA optimum.  Otherwise the conflict edges among its pairs join ``S``
       and it is re-solved.  One HiGHS model serves all rounds: rows are added and the LP
       re-solved from the previous basis; a round is solved as a MIP only when its LP optimum
       is fractional.  If the restricted program is infeasible, every assignment collides:
    3. Phase 2, the penalty program over ``S``: ``min f(phi) + w2 sum_{e in S} y_e`` with
       ``y_e >= phi_a + phi_b - 1``, ``0 <= y_e <= 1``; dropping edges only lowers the
       objective, so its optimum bounds the true one from below; HiGHS starts from the best
       assignment so far.  When the solution's collisions all lie in ``S`` its objective is
       the true one: optimal.  Otherwise add them and re-solve.

    ``S`` grows every round and is finite, so both phases end.

    Which optimum HiGHS returns where several assignments tie depends on the exact sequence
    of programs, bases and options above, and stored study rows (makespan, rounds) depend on
    it: a change to any of them is a change of results, not only of speed.
``"lazy-cliques"``
    ``"lazy"`` with stronger phase-1 rows, read from the trajectories ``paths`` the conflict
    graph was built from: every trajectory at vertex ``v`` at time ``t`` (Definition 1(a)),
    and every trajectory moving along the undirected edge ``{u, v}`` during ``t -> t+1`` (in
    opposite directions a swap, Definition 1(b); in the same one a shared vertex at ``t``),
    pairwise collide or share a robot or a goal, so at most one of them is chosen by a
    collision-free assignment: ``sum_{q in C} phi_q <= 1`` (a clique of the conflict graph
    with the assignment constraints).  These rows are valid for every collision-free
    assignment, so the restricted program stays a relaxation of (B.6) and the phase-1
    argument is unchanged.  After each LP solve the cliques it violates
    (``sum_{q in C} x_q > 1``) are added and the LP re-solved, before the integrality test:
    the odd cycles of edge rows that make ``"lazy"``'s LP fractional are cut, so most rounds
    end integral without a MIP.  HiGHS runs without presolve here (on Figure 6.3's 500
    deployments its presolve and probing cost more than they saved: 4.1 s of CPU in all
    without, 6.0 s with).  Same optimum as ``"lazy"``; where optima tie it may return
    another assignment.  Phase 2 (a collision unavoidable) is ``"lazy"``'s.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import scipy.sparse as sp

from ..constants import UNREACHABLE
from ..errors import SolverError
from ..status import MctaOutcome
from .highs import Program, hold_deadline, new_highs, pass_model
from .highs import run as run_program
from .hungarian import assignment_conflicts, count_conflicts, solve_mdta, total_distance

#: Formulation names; ``None`` selects :data:`DEFAULT_FORMULATION`.
FORMULATIONS: tuple[str, ...] = ("lazy", "adjacency", "incidence", "product", "conflict-free",
                                 "lazy-cliques")
DEFAULT_FORMULATION = "lazy"
#: The product linearization has ``N^4`` binaries and ``3 N^4`` rows; refused above this.
PRODUCT_MAX_N = 16


@dataclasses.dataclass(frozen=True)
class MctaResult:
    """Result of one MCTA (or conflict-free) solve.

    Attributes:
      phi: ``int[N]`` goal of each robot (the best found; MDTA when nothing better was found or
        the program is infeasible).
      total: ``f(phi)``.
      collisions: ``h(phi)``, colliding robot pairs (true count from ``A``, or from the
        ``conflicts`` function of the lazy formulation).
      outcome: how the program ended (:class:`~jaxmrta.status.MctaOutcome`):
        ``OPTIMAL``, ``TIME_LIMIT`` (``phi`` is the best found, ``mip_gap`` its gap) or
        ``INFEASIBLE`` (the conflict-free program: every assignment collides).
      formulation: the formulation used.
      mip_gap: relative gap of the returned objective to the proven bound (0 when optimal).
      build_time: seconds spent building programs (arrays and ``passModel``).
      solve_time: seconds inside HiGHS.
      rounds: integer programs solved (``"lazy"``: 0 when MDTA was collision-free).
    """

    phi: np.ndarray
    total: int
    collisions: int
    outcome: MctaOutcome
    formulation: str
    mip_gap: float = 0.0
    build_time: float = 0.0
    solve_time: float = 0.0
    rounds: int = 1


def penalty_weight(D: np.ndarray) -> int:
    """``w2``: above any possible total distance, a multiple of 4 (see the module docstring)."""
    D = np.asarray(D, dtype=np.int64)
    finite = np.where(D < UNREACHABLE, D, 0)
    bound = int(finite.max(axis=1).sum()) + 1
    return 4 * math.ceil(bound / 4)


def conflict_edges(A: np.ndarray) -> np.ndarray:
    """``int[E_S, 2]`` edges ``(q, r)``, ``q < r``, of the conflict graph, ``q = i N + j``."""
    N = A.shape[0]
    Aq = np.asarray(A, dtype=bool).reshape(N * N, N * N)
    q, r = np.nonzero(np.triu(Aq, 1))
    return np.stack([q, r], axis=1)


def _assignment_rows(N: int, n_cols: int) -> tuple[sp.csr_matrix, np.ndarray]:
    """(4.28), (4.29): each goal to one robot, each robot to one goal, over ``phi`` columns."""
    Q = N * N
    q = np.arange(Q)
    i, j = np.divmod(q, N)
    rows = np.concatenate([i, N + j])
    M = sp.csr_matrix((np.ones(2 * Q), (rows, np.concatenate([q, q]))), shape=(2 * N, n_cols))
    return M, np.ones(2 * N)


def _phi_bounds(D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Binary bounds of ``phi``; an unreachable goal is fixed at 0."""
    hi = (np.asarray(D).reshape(-1) < UNREACHABLE).astype(np.float64)
    return np.zeros_like(hi), hi


def _decode(x: np.ndarray, N: int) -> np.ndarray:
    return np.argmax(x[: N * N].reshape(N, N), axis=1)


def _program(D, n_extra: int, extra_cost, offset, rows_le, extra_lo, extra_hi, extra_int,
             assign_cost=None) -> Program:
    """Assemble: ``phi`` columns then ``n_extra`` columns; ``rows_le`` is a list of
    ``(matrix over all columns, lo, hi)`` blocks, the assignment rows are appended."""
    N = D.shape[0]
    Q = N * N
    n = Q + n_extra
    cost = np.asarray(D, dtype=np.float64).reshape(-1).copy()
    if assign_cost is not None:
        cost = cost + assign_cost
    c = np.concatenate([np.where(cost < UNREACHABLE, cost, 0.0), np.asarray(extra_cost, float)])
    Ma, ra = _assignment_rows(N, n)
    blocks = [b[0] for b in rows_le] + [Ma]
    lo = np.concatenate([b[1] for b in rows_le] + [ra])
    hi = np.concatenate([b[2] for b in rows_le] + [ra])
    plo, phi_hi = _phi_bounds(D)
    return Program(
        c=c, offset=offset, M=sp.vstack(blocks, format="csc"), row_lo=lo, row_hi=hi,
        col_lo=np.concatenate([plo, extra_lo]), col_hi=np.concatenate([phi_hi, extra_hi]),
        integer=np.concatenate([np.ones(Q, bool), np.asarray(extra_int, bool)]),
    )


def _build_adjacency(D, A, W) -> Program:
    """(4.25)-(4.30)."""
    N = D.shape[0]
    Q = N * N
    Aq = sp.csr_matrix(np.asarray(A, dtype=bool).reshape(Q, Q).astype(np.float64))
    I = sp.identity(Q, format="csr")
    left = Aq + N * I
    block1 = sp.hstack([left, -I])  # b - N(1 - phi) - z <= 0  <=>  b + N phi - z <= N
    block2 = sp.hstack([left, I])   # b - N(1 - phi) + z >= 0  <=>  b + N phi + z >= N
    inf = np.full(Q, np.inf)
    col_sum = np.asarray(Aq.sum(axis=0)).reshape(-1)
    # h_A = 1/4 sum_q (z_q + b_q + N phi_q - N)
    return _program(
        D, Q, np.full(Q, W / 4), -W / 4 * N * Q,
        [(block1, -inf, np.full(Q, N)), (block2, np.full(Q, N), inf)],
        np.zeros(Q), inf, np.zeros(Q, bool), assign_cost=W / 4 * (col_sum + N),
    )


def _edge_matrix(edges: np.ndarray, Q: int, n_extra: int, sign: float) -> sp.csr_matrix:
    """Rows ``phi_a + phi_b + sign * x_e`` for each edge ``e = (a, b)``."""
    E = len(edges)
    e = np.arange(E)
    rows = np.concatenate([e, e, e])
    cols = np.concatenate([edges[:, 0], edges[:, 1], Q + e])
    vals = np.concatenate([np.ones(2 * E), np.full(E, sign)])
    return sp.csr_matrix((vals, (rows, cols)), shape=(E, Q + n_extra))


def _build_incidence(D, A, W) -> Program:
    """(4.12)-(4.18)."""
    N = D.shape[0]
    Q = N * N
    edges = conflict_edges(A)
    E = len(edges)
    deg = np.bincount(edges.reshape(-1), minlength=Q).astype(np.float64)
    # h = 1/2 sum_e (z_e + phi_a + phi_b - 1)
    return _program(
        D, E, np.full(E, W / 2), -W / 2 * E,
        [(_edge_matrix(edges, Q, E, -1.0), np.full(E, -np.inf), np.ones(E)),
         (_edge_matrix(edges, Q, E, +1.0), np.ones(E), np.full(E, np.inf))],
        np.zeros(E), np.ones(E), np.ones(E, bool), assign_cost=W / 2 * deg,
    )


def _build_product(D, A, W) -> Program:
    """(4.31)-(4.39) with ``y_{q,r}`` for the ordered pairs of assignments ``q, r`` that are
    adjacent in the conflict graph.  A pair with ``a_qr = 0`` has no cost and its constraints
    (4.35)-(4.37) hold for ``y = phi_q phi_r`` whatever ``phi``: leaving its ``y`` out changes
    no optimum (HiGHS is many times slower with the ``N^4 - |E(S)|`` idle binaries)."""
    N = D.shape[0]
    Q = N * N
    q, r = np.nonzero(np.asarray(A, dtype=bool).reshape(Q, Q))
    P = len(q)
    p = np.arange(P)
    ycol = Q + p
    ones = np.ones(P)
    # (4.35): phi_q + phi_r - y <= 1
    m1 = sp.csr_matrix((np.concatenate([ones, ones, -ones]),
                        (np.concatenate([p, p, p]), np.concatenate([q, r, ycol]))),
                       shape=(P, Q + P))
    # (4.36), (4.37): phi_q - y >= 0, phi_r - y >= 0
    m2 = sp.csr_matrix((np.concatenate([ones, -ones]), (np.concatenate([p, p]),
                        np.concatenate([q, ycol]))), shape=(P, Q + P))
    m3 = sp.csr_matrix((np.concatenate([ones, -ones]), (np.concatenate([p, p]),
                        np.concatenate([r, ycol]))), shape=(P, Q + P))
    return _program(
        D, P, np.full(P, W / 2), 0.0,
        [(m1, np.full(P, -np.inf), np.ones(P)), (m2, np.zeros(P), np.full(P, np.inf)),
         (m3, np.zeros(P), np.full(P, np.inf))],
        np.zeros(P), np.ones(P), np.ones(P, bool),
    )


def _build_conflict_free(D, A) -> Program:
    """(B.6)-(B.10): ``phi_a + phi_b <= 1`` for every conflict edge."""
    return _packing(D, conflict_edges(A))


def _packing(D, edges: np.ndarray) -> Program:
    """(B.6) restricted to ``edges``: ``phi_a + phi_b <= 1``."""
    N = D.shape[0]
    Q = N * N
    E = len(edges)
    e = np.arange(E)
    M = sp.csr_matrix((np.ones(2 * E), (np.concatenate([e, e]), edges.T.reshape(-1))),
                      shape=(E, Q))
    return _program(D, 0, np.zeros(0), 0.0, [(M, np.full(E, -np.inf), np.ones(E))],
                    np.zeros(0), np.zeros(0), np.zeros(0, bool))


def _build_lazy(D, W, edges: np.ndarray) -> Program:
    N = D.shape[0]
    Q = N * N
    E = len(edges)
    return _program(
        D, E, np.full(E, float(W)), 0.0,
        [(_edge_matrix(edges, Q, E, -1.0), np.full(E, -np.inf), np.ones(E))],
        np.zeros(E), np.ones(E), np.zeros(E, bool),
    )


def _start_vector(phi: np.ndarray, N: int, n_extra: int, extra=None) -> np.ndarray:
    x = np.zeros(N * N + n_extra)
    x[np.arange(N) * N + phi] = 1.0
    if extra is not None:
        x[N * N:] = extra
    return x


def _count(conflicts, phi: np.ndarray) -> int:
    """``h(phi)``, eq. (4.20), from ``conflicts(phi)`` (``bool[N, N]``, symmetric)."""
    return int(np.triu(conflicts(phi), 1).sum())


def _used_edges(conflicts, phi: np.ndarray) -> set[tuple[int, int]]:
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
    prog = _packing(D, edges)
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
            # HiGHS compares this with its run clock, which adds up over the rounds on this
            # model: a conservative limit (a large MIP checks it only now and then, so the
            # deadline callbacks stop it at the deadline too).
            h.setOptionValue("time_limit", float(remaining))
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
        phi = _decode(x, N)
        if _count(conflicts, phi) == 0:
            return phi, build, solve, rounds, MctaOutcome.OPTIMAL
        if is_mip:  # back to the LP for the next round
            _set_integer(h, Q, False)
            is_mip = False
        new = _used_edges(conflicts, phi) - working
        working |= new
        t1 = time.perf_counter()
        _add_edges(h, new)
        build += time.perf_counter() - t1


def _solve_lazy(D, conflicts, deadline, paths=None) -> MctaResult:
    """``"lazy"``, or ``"lazy-cliques"`` with the trajectories ``paths`` (module docstring);
    the result names ``"lazy"`` (:func:`solve_mcta` names the formulation asked for)."""
    N = D.shape[0]
    phi0 = solve_mdta(D)
    h0 = _count(conflicts, phi0)
    if h0 == 0:
        return MctaResult(phi0, total_distance(D, phi0), 0, MctaOutcome.OPTIMAL, "lazy", rounds=0)
    W = penalty_weight(D)
    best_phi, best_obj = phi0, total_distance(D, phi0) + W * h0
    working = _used_edges(conflicts, phi0)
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
        prog = _build_lazy(D, W, edges)
        # Warm start: the best assignment so far, with its y_e = phi_a phi_b.
        xb = _start_vector(best_phi, N, 0)
        start = _start_vector(best_phi, N, len(edges), xb[edges[:, 0]] * xb[edges[:, 1]])
        x, code, obj, gap, tb, ts = run_program(prog, remaining, start)
        build, solve, rounds = build + tb, solve + ts, rounds + 1
        if x is None:  # time limit before any solution: keep the best so far
            return _lazy_result(D, conflicts, best_phi, MctaOutcome.TIME_LIMIT, math.inf, build, solve, rounds)
        phi = _decode(x, N)
        true_obj = total_distance(D, phi) + W * _count(conflicts, phi)
        if true_obj < best_obj:
            best_phi, best_obj = phi, true_obj
        if code == MctaOutcome.OPTIMAL:
            lower = max(lower, round(obj))
        if code != MctaOutcome.OPTIMAL:
            gap = (best_obj - lower) / max(abs(best_obj), 1.0) if lower > -math.inf else gap
            return _lazy_result(D, conflicts, best_phi, MctaOutcome.TIME_LIMIT, gap, build, solve, rounds)
        new = _used_edges(conflicts, phi) - working
        if not new or best_obj <= lower:
            return _lazy_result(D, conflicts, best_phi, MctaOutcome.OPTIMAL, 0.0, build, solve, rounds)
        working |= new


def _lazy_result(D, conflicts, phi, outcome, gap, build, solve, rounds) -> MctaResult:
    return MctaResult(phi, total_distance(D, phi), _count(conflicts, phi), outcome, "lazy",
                      float(gap), build, solve, rounds)


def _check_paths(paths, N: int) -> np.ndarray:
    """``paths`` as an integer ``[N, N, T+1]`` array, or :class:`SolverError`."""
    if paths is None:
        raise SolverError("the 'lazy-cliques' formulation needs the trajectories (paths)")
    paths = np.asarray(paths)
    if paths.ndim != 3 or paths.shape[:2] != (N, N) or paths.shape[2] < 1 or \
            not np.issubdtype(paths.dtype, np.integer):
        raise SolverError(f"paths must be an integer [N, N, T+1] array with N = {N}, got "
                          f"{paths.dtype}{list(paths.shape)}")
    return paths


def solve_mcta(D: np.ndarray, A: np.ndarray | None = None, *, formulation: str | None = None,
               time_limit: float | None = None, conflicts=None, paths=None) -> MctaResult:
    """Solve MCTA (or the conflict-free program) for one deployment.

    Args:
      D: ``int[N, N]`` distances (eq. 4.4).
      A: ``bool[N, N, N, N]`` conflict-graph adjacency (eq. 4.19); every formulation but
        the lazy ones needs it.
      conflicts: for ``"lazy"`` and ``"lazy-cliques"`` instead of ``A``: ``conflicts(phi) ->
        bool[N, N]``, the conflict graph restricted to the pairs ``(i, phi_i)``
        (``A[i, phi_i, k, phi_k]``), the only rows that the lazy programs use.
      paths: for ``"lazy-cliques"`` (and only read by it): ``int[N, N, T+1]`` the
        trajectories ``xi_ij^t`` (``-1`` after arrival) that ``A`` or ``conflicts`` was built
        from (the :class:`~jaxmrta.types.Evaluation` layout).
      formulation: one of :data:`FORMULATIONS`; ``None`` is :data:`DEFAULT_FORMULATION`.
      time_limit: seconds for the whole solve (HiGHS's ``time_limit``); ``None`` for none.

    Returns:
      :class:`MctaResult`.  At a time limit, ``phi`` is the best assignment found (MDTA if
      HiGHS found none) with :attr:`MctaOutcome.TIME_LIMIT` and its gap.

    Raises:
      SolverError: unknown formulation, a formulation other than the lazy ones without
        ``A``, ``"lazy-cliques"`` without ``paths`` (or with another shape than ``[N, N,
        T+1]``), or ``"product"`` with more than :data:`PRODUCT_MAX_N` robots.
    """
    formulation = DEFAULT_FORMULATION if formulation is None else formulation
    if formulation not in FORMULATIONS:
        raise SolverError(f"unknown MCTA formulation {formulation!r}: use one of "
                          f"{', '.join(FORMULATIONS)}")
    D = np.asarray(D)
    N = D.shape[0]
    lazy = formulation in ("lazy", "lazy-cliques")
    if formulation == "lazy-cliques":
        paths = _check_paths(paths, N)
    else:
        paths = None
    if lazy and conflicts is not None:
        r = _solve_lazy(D, conflicts, None if time_limit is None
                        else time.perf_counter() + time_limit, paths)
        return dataclasses.replace(r, formulation=formulation)
    if A is None:
        raise SolverError(f"the {formulation!r} formulation needs the conflict graph A")
    A = np.asarray(A, dtype=bool)
    if formulation == "product" and N > PRODUCT_MAX_N:
        raise SolverError(f"the product formulation (4.31) has N^4 = {N ** 4} binaries: "
                          f"refused above N = {PRODUCT_MAX_N} robots (got N = {N}); use "
                          "'lazy', 'adjacency' or 'incidence'")
    deadline = None if time_limit is None else time.perf_counter() + time_limit
    if lazy:
        r = _solve_lazy(D, lambda phi: assignment_conflicts(A, phi), deadline, paths)
        return dataclasses.replace(r, formulation=formulation)
    t0 = time.perf_counter()
    W = penalty_weight(D)
    if formulation == "adjacency":
        prog = _build_adjacency(D, A, W)
    elif formulation == "incidence":
        prog = _build_incidence(D, A, W)
    elif formulation == "product":
        prog = _build_product(D, A, W)
    else:
        prog = _build_conflict_free(D, A)
    t_arrays = time.perf_counter() - t0
    remaining = None if deadline is None else max(deadline - time.perf_counter(), 1e-3)
    x, code, obj, gap, tb, ts = run_program(prog, remaining)
    build = t_arrays + tb
    if x is None:
        phi = solve_mdta(D)
        if code == MctaOutcome.OPTIMAL:  # cannot happen: optimal always has a solution
            code = MctaOutcome.TIME_LIMIT
        gap = 0.0 if code == MctaOutcome.INFEASIBLE else math.inf
    else:
        phi = _decode(x, N)
    return MctaResult(phi, total_distance(D, phi), count_conflicts(A, phi), code, formulation,
                      float(gap), build, ts)
