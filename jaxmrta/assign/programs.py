"""The integer programs of MCTA (Section 4.2) and of the conflict-free program (B.6), built as
:class:`~jaxmrta.assign.highs.Program` arrays for HiGHS, and :class:`MctaResult`.

Columns: the ``N^2`` assignment variables ``phi_ij`` (``q = i N + j``), then each
formulation's extra columns; the assignment rows (4.28), (4.29) close every program.  Which
program serves which formulation, and the penalty weight ``w2``, are described in
:mod:`jaxmrta.assign.mcta`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.sparse as sp

from ..constants import UNREACHABLE
from ..status import MctaOutcome
from .highs import Program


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


#: Rows of ``A`` (as a ``bool[N^2, N^2]`` matrix) read at a time by :func:`conflict_pairs`:
#: its working memory is that of one block, not of a copy of ``A``.
ROW_BLOCK_ENTRIES: int = 1 << 24


def conflict_pairs(A: np.ndarray, upper: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The nonzeros ``(q, r)`` of ``A: bool[N, N, N, N]`` (eq. 4.19) as a ``[N^2, N^2]`` matrix
    over the assignments ``q = i N + j``, in row-major order (only ``q < r`` with ``upper``):
    two ``int64`` arrays, read one block of :data:`ROW_BLOCK_ENTRIES` entries' rows at a
    time."""
    N = A.shape[0]
    Q = N * N
    Aq = np.asarray(A, dtype=bool).reshape(Q, Q)
    step = max(1, ROW_BLOCK_ENTRIES // max(Q, 1))
    rows, cols = [np.zeros(0, dtype=np.int64)], [np.zeros(0, dtype=np.int64)]
    for lo in range(0, Q, step):
        q, r = np.nonzero(Aq[lo:lo + step])
        q += lo
        if upper:
            q, r = q[r > q], r[r > q]
        rows.append(q)
        cols.append(r)
    return np.concatenate(rows), np.concatenate(cols)


def conflict_edges(A: np.ndarray) -> np.ndarray:
    """``int[E_S, 2]`` edges ``(q, r)``, ``q < r``, of the conflict graph, ``q = i N + j``."""
    return np.stack(conflict_pairs(A, upper=True), axis=1)


def program_nonzeros(formulation: str, N: int, pairs: int) -> int:
    """Nonzeros of the full-graph formulation's program (``"adjacency"``, ``"incidence"``,
    ``"product"`` or ``"conflict-free"``) for ``N`` robots whose conflict graph has ``pairs``
    nonzeros ``A[i, j, k, h]`` (each edge twice), before it is built: (4.25)-(4.27)'s two
    blocks ``[A + N I, -+I]``, (4.12)-(4.14)'s three per edge in each of two blocks,
    (4.35)-(4.37)'s seven per ordered pair, (B.7)'s two per edge; and the assignment rows'
    ``2 N^2``."""
    Q = N * N
    per = {"adjacency": 2 * pairs + 4 * Q, "incidence": 3 * pairs, "product": 7 * pairs,
           "conflict-free": pairs}
    return per[formulation] + 2 * Q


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


def decode(x: np.ndarray, N: int) -> np.ndarray:
    """The assignment ``int[N]`` (goal of each robot) read from a solution vector ``x`` of a
    program here: the first ``N^2`` entries are ``phi_ij`` (``q = i N + j``), and each robot
    takes the goal of its largest one (``argmax`` over ``j``; the others' columns are ignored)."""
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


def build_adjacency(D, A, W) -> Program:
    """(4.25)-(4.30)."""
    N = D.shape[0]
    Q = N * N
    q, r = conflict_pairs(A)
    Aq = sp.csr_matrix((np.ones(len(q)), (q, r)), shape=(Q, Q))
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


def build_incidence(D, A, W) -> Program:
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


def build_product(D, A, W) -> Program:
    """(4.31)-(4.39) with ``y_{q,r}`` for the ordered pairs of assignments ``q, r`` that are
    adjacent in the conflict graph.  A pair with ``a_qr = 0`` has no cost and its constraints
    (4.35)-(4.37) hold for ``y = phi_q phi_r`` whatever ``phi``: leaving its ``y`` out changes
    no optimum (HiGHS is many times slower with the ``N^4 - |E(S)|`` idle binaries)."""
    N = D.shape[0]
    Q = N * N
    q, r = conflict_pairs(A)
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


def build_conflict_free(D, A) -> Program:
    """(B.6)-(B.10): ``phi_a + phi_b <= 1`` for every conflict edge."""
    return packing(D, conflict_edges(A))


def packing(D, edges: np.ndarray) -> Program:
    """(B.6) restricted to ``edges``: ``phi_a + phi_b <= 1``."""
    N = D.shape[0]
    Q = N * N
    E = len(edges)
    e = np.arange(E)
    M = sp.csr_matrix((np.ones(2 * E), (np.concatenate([e, e]), edges.T.reshape(-1))),
                      shape=(E, Q))
    return _program(D, 0, np.zeros(0), 0.0, [(M, np.full(E, -np.inf), np.ones(E))],
                    np.zeros(0), np.zeros(0), np.zeros(0, bool))


def build_lazy(D, W, edges: np.ndarray) -> Program:
    """Phase 2 of the lazy formulations (:mod:`jaxmrta.assign.mcta`): the penalty program
    ``min f(phi) + W sum_{e in S} y_e`` with ``y_e >= phi_a + phi_b - 1``, ``0 <= y_e <= 1``
    (continuous), over the conflict edges ``edges`` (``int[E, 2]``, ``S``).  ``W`` is
    ``w2`` (:func:`penalty_weight`); columns ``phi`` then one ``y_e`` per edge."""
    N = D.shape[0]
    Q = N * N
    E = len(edges)
    return _program(
        D, E, np.full(E, float(W)), 0.0,
        [(_edge_matrix(edges, Q, E, -1.0), np.full(E, -np.inf), np.ones(E))],
        np.zeros(E), np.ones(E), np.zeros(E, bool),
    )


def start_vector(phi: np.ndarray, N: int, n_extra: int, extra=None) -> np.ndarray:
    """A warm start for HiGHS: ``float[N^2 + n_extra]`` with ``phi_{i, phi[i]} = 1`` for each
    robot, the ``n_extra`` extra columns ``extra`` (zeros when ``None``)."""
    x = np.zeros(N * N + n_extra)
    x[np.arange(N) * N + phi] = 1.0
    if extra is not None:
        x[N * N:] = extra
    return x


def beyond(prog: Program, new: np.ndarray, bound: float) -> Program:
    """``prog`` restricted to the solutions that use a column marked in ``new`` (``bool`` over
    its first ``len(new)`` columns) and cost at most ``bound``: the rows ``sum_{new} x >= 1``
    and ``c x <= bound`` appended."""
    n = len(prog.c)
    lead = np.zeros(n)
    lead[:len(new)] = new
    rows = sp.csr_matrix(np.vstack([lead, prog.c]))
    return dataclasses.replace(
        prog, M=sp.vstack([prog.M, rows], format="csc"),
        row_lo=np.concatenate([prog.row_lo, [1.0, -np.inf]]),
        row_hi=np.concatenate([prog.row_hi, [np.inf, bound - prog.offset]]))


def next_target(targets, k: int, bound: float) -> float:
    """The target after the ``k``-th of a search through reduced-cost fixing (phase 1's and
    phase 2's): the ``k``-th of ``targets`` (increasing; past the last, ``bound``) or
    ``bound``, whichever is smaller.  ``bound`` is ``v - 1`` once an optimum ``v`` above its
    target was found (``inf`` before): a program over fewer columns than those of ``f <= v
    - 1`` is tried first, with :func:`beyond`'s rows for an assignment shorter than ``v``."""
    return min(bound, targets[k]) if k < len(targets) else bound


def column_of(N: int, cols: np.ndarray) -> np.ndarray:
    """``int64[N^2]``: the column of a program over the columns ``cols`` (``q = i N + j``) that
    holds ``q``, ``-1`` outside ``cols``."""
    where = np.full(N * N, -1, dtype=np.int64)
    where[cols] = np.arange(len(cols))
    return where


def decode_columns(y: np.ndarray, cols: np.ndarray, N: int) -> np.ndarray:
    """The assignment ``int[N]`` of a solution ``y`` of a program whose first columns are
    ``cols`` (``q = i N + j``)."""
    phi = np.zeros(N, dtype=np.int64)
    chosen = cols[y[:len(cols)] > 0.5]
    phi[chosen // N] = chosen % N
    return phi
