"""Assignment objectives: the thesis's minimum total distance and the lexicographic bottleneck
assignment, and the two lower bounds every plan states.

``"sum"`` (the default, :data:`DEFAULT_OBJECTIVE`)
    MDTA, eq. (B.1): ``min_phi sum_i D_{i, phi_i}`` (:func:`jaxmrta.assign.hungarian.solve_mdta`,
    the Hungarian).  Its total is the plan's ``lower_bound``: no plan travels less.
``"makespan"``
    The *lexicographic bottleneck assignment*: first the least possible longest distance

    ``b = min_phi max_i D_{i, phi_i}``  (:func:`bottleneck`),

    then the least total among the assignments whose every distance is at most ``b + slack``
    (:func:`bottleneck_assignment`).  ``slack`` (an integer ``>= 0``, default
    :data:`DEFAULT_SLACK`) trades a longer longest trajectory for a smaller total: at
    ``slack = 0`` the longest canonical trajectory is exactly ``b``; a large slack gives MDTA
    back.  ``b`` is the plan's ``makespan_lower_bound``: every trajectory from ``x_i`` to its
    goal has at least ``D_{i, f_i}`` steps, so no plan, with or without waits, under either
    semantics, finishes before ``t = b``.

How ``b`` is found: a perfect matching of robots to goals using only entries ``D_ij <= t``
exists exactly when ``t >= b``, so ``b`` is the least distance value ``t`` for which one
exists.  The search starts at ``max(max_i min_j D_ij, max_j min_i D_ij)`` (every robot and
every goal needs one entry within ``t``) and walks the distinct values of ``D`` upward in
doubling steps, then bisects, so no probed threshold graph is much denser than the one at
``b``.  Each probe is a maximum flow (``scipy.sparse.csgraph.maximum_flow``, Dinic) on source
-> robots -> goals -> sink with unit capacities, in ``O(E sqrt(N))`` for ``E`` allowed
entries.  (``scipy.sparse.csgraph.maximum_bipartite_matching`` and with it
``min_weight_full_bipartite_matching``, which checks feasibility with it first, take time
exponential in the depth of layered graphs, and the threshold graphs of grid distances are
such graphs: see ``experiments/OBJECTIVES.md``.)  The least total within the threshold is
scipy's ``linear_sum_assignment`` with the entries above it forbidden (``inf``).

CPU only; imports no JAX.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_flow

from ..constants import UNREACHABLE
from ..errors import SolverError
from .hungarian import solve_mdta, total_distance

#: The assignment objectives, in the order the command line lists them.
OBJECTIVES: tuple[str, ...] = ("sum", "makespan")

#: The thesis's objective (eq. B.1).
DEFAULT_OBJECTIVE: str = "sum"

#: Steps above ``b`` that the ``"makespan"`` objective allows a distance to take.
DEFAULT_SLACK: int = 0


class Assignment(NamedTuple):
    """An assignment and the two bounds of its deployment.

    Attributes:
      phi: ``int64[N]``, the goal of each robot.
      lower_bound: ``min_phi sum_i D_{i, phi_i}``, the MDTA total (eq. B.1).
      makespan_lower_bound: ``b = min_phi max_i D_{i, phi_i}`` (:func:`bottleneck`).
    """

    phi: np.ndarray
    lower_bound: int
    makespan_lower_bound: int


def check_objective(objective, slack=None) -> tuple[str, int]:
    """``(objective, slack)`` when valid (``slack`` ``None`` -> :data:`DEFAULT_SLACK`);
    :class:`SolverError` (one line, listing the objectives) otherwise.  ``slack`` applies
    only to ``"makespan"``.  The one place an objective is validated."""
    if objective not in OBJECTIVES:
        raise SolverError(f"unknown objective {objective!r}: use one of "
                          f"{', '.join(OBJECTIVES)}")
    if slack is None:
        return objective, DEFAULT_SLACK
    if isinstance(slack, bool) or not isinstance(slack, int | np.integer) or slack < 0:
        raise SolverError(f"slack must be an integer >= 0, got {slack!r}")
    if objective != "makespan":
        raise SolverError(f"slack applies to the objective 'makespan' only, not {objective!r}")
    return objective, int(slack)


def _allowed(D: np.ndarray, t: int) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` of the entries ``D_ij <= t``, row-major."""
    return np.nonzero(D <= t)


def threshold_matching(D: np.ndarray, t: int) -> np.ndarray | None:
    """A perfect matching using only entries ``D_ij <= t``: ``int64[N]`` (robot -> goal), or
    ``None`` when none exists.  A unit-capacity maximum flow (Dinic) from a source through the
    robots and goals to a sink; memory ``O(N + E)`` for the ``E`` allowed entries."""
    D = np.asarray(D)
    N = D.shape[0]
    r, c = _allowed(D, t)
    if len(np.unique(r)) < N or len(np.unique(c)) < N:
        return None
    s, z = 2 * N, 2 * N + 1
    src = np.concatenate([np.full(N, s), r, np.arange(N, 2 * N)]).astype(np.int32)
    dst = np.concatenate([np.arange(N), N + c, np.full(N, z)]).astype(np.int32)
    graph = csr_matrix((np.ones(len(src), dtype=np.int32), (src, dst)), shape=(2 * N + 2,) * 2)
    res = maximum_flow(graph, s, z, method="dinic")
    if res.flow_value < N:
        return None
    flow = res.flow.tocoo()
    used = (flow.data > 0) & (flow.row < N) & (flow.col >= N) & (flow.col < 2 * N)
    phi = np.empty(N, dtype=np.int64)
    phi[flow.row[used]] = flow.col[used] - N
    return phi


def bottleneck(D: np.ndarray) -> int:
    """``b = min_phi max_i D_{i, phi_i}``: the least longest distance of any assignment (the
    plan's ``makespan_lower_bound``); search described in the module docstring.

    ``D: int[N, N]`` may hold ``UNREACHABLE`` entries (never within ``b`` when a finite
    assignment exists, which instances guarantee).
    """
    D = np.asarray(D)
    if D.shape[0] == 0:
        return 0
    lo = max(int(D.min(axis=1).max()), int(D.min(axis=0).max()))
    values = np.unique(D[(D >= lo) & (D < UNREACHABLE)])
    bad, k, step = -1, 0, 1  # values[bad] fails (-1: below lo), values[k] to be probed
    while k < len(values) and threshold_matching(D, int(values[k])) is None:
        if k == len(values) - 1:
            raise SolverError("no assignment reaches every goal: D has no finite perfect "
                              "matching")
        bad, k, step = k, min(k + step, len(values) - 1), 2 * step
    if k >= len(values):
        raise SolverError("no assignment reaches every goal: D has no finite perfect matching")
    good = k
    while good - bad > 1:
        mid = (bad + good) // 2
        if threshold_matching(D, int(values[mid])) is None:
            bad = mid
        else:
            good = mid
    return int(values[good])


def bottleneck_assignment(D: np.ndarray, slack: int = DEFAULT_SLACK,
                          b: int | None = None) -> np.ndarray:
    """``int64[N]``: the least-total assignment among those with every ``D_{i, phi_i} <=
    b + slack`` (``b`` from :func:`bottleneck` unless given): scipy's
    ``linear_sum_assignment`` with the other entries forbidden."""
    D = np.asarray(D)
    b = bottleneck(D) if b is None else b
    cost = D.astype(np.float64)
    cost[D > b + slack] = np.inf
    rows, cols = linear_sum_assignment(cost)
    phi = np.empty(len(rows), dtype=np.int64)
    phi[rows] = cols
    return phi


def assign(D: np.ndarray, objective: str = DEFAULT_OBJECTIVE,
           slack: int | None = None) -> Assignment:
    """The assignment of ``objective`` (module docstring) with both bounds, each computed
    once: for ``"sum"`` the Hungarian's total is ``lower_bound``; for ``"makespan"`` its
    ``b`` is ``makespan_lower_bound``."""
    objective, slack = check_objective(objective, slack)
    D = np.asarray(D)
    b = bottleneck(D)
    if objective == "sum":
        phi = solve_mdta(D)
        return Assignment(phi, total_distance(D, phi), b)
    phi = bottleneck_assignment(D, slack, b)
    return Assignment(phi, total_distance(D, solve_mdta(D)), b)


def bounds(D: np.ndarray) -> tuple[int, int]:
    """``(lower_bound, makespan_lower_bound)`` of a deployment: the MDTA total (eq. B.1) and
    ``b`` (:func:`bottleneck`), for the methods whose assignment is neither objective's."""
    a = assign(D)
    return a.lower_bound, a.makespan_lower_bound


def restrict(D: np.ndarray, objective: str = DEFAULT_OBJECTIVE, slack: int | None = None,
             b: int | None = None) -> np.ndarray:
    """``D`` for an assignment program that minimizes its own objective among the
    assignments ``objective`` admits: itself for ``"sum"``; for ``"makespan"`` a copy with
    every entry above ``b + slack`` (``b`` from :func:`bottleneck` unless given) set to
    ``UNREACHABLE`` (MCTA forbids those)."""
    objective, slack = check_objective(objective, slack)
    D = np.asarray(D)
    if objective == "sum":
        return D
    b = bottleneck(D) if b is None else b
    return np.where(D <= b + slack, D, UNREACHABLE).astype(D.dtype)
