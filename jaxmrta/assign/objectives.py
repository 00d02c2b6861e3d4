"""Assignment objectives: the thesis's minimum total distance and the lexicographic bottleneck
assignment, and the two lower bounds every plan states.

``"sum"`` (the default, :data:`DEFAULT_OBJECTIVE`)
    MDTA, eq. (B.1): ``min_phi sum_i D_{i, phi_i}`` (:func:`jaxmrta.assign.hungarian.solve_mdta`,
    the Hungarian).  Its total is the plan's ``lower_bound``: no plan travels less.
``"makespan"``
    The *lexicographic bottleneck assignment*: first the least possible longest distance

    ``b = min_phi max_i D_{i, phi_i}``  (:func:`bottleneck`),

    then the least total among the assignments whose every distance is at most ``b + slack``
    (:func:`bottleneck_assignment`).  ``slack`` (an integer ``>= 0``) trades a longer longest
    trajectory for a smaller total: ``slack = 0`` is the lexicographic bottleneck assignment
    itself, whose longest canonical trajectory is exactly ``b``; a large slack gives MDTA
    back.  The default, :data:`DEFAULT_SLACK` ``= 1``, is the one that keeps plans near both
    bounds: on the MovingAI benchmark cases of ``experiments/BENCHMARKS.md`` one step of slack
    lowers the sum of costs from up to 1.062 to at most 1.026 times ``lower_bound``, while the
    planned makespan stays within ``max(b + 2, 1.1 b)`` (it is the planning, not the
    assignment, that sets it there); two steps lengthen the makespan.  ``b`` is the plan's
    ``makespan_lower_bound``: every trajectory from ``x_i`` to its goal has at least
    ``D_{i, f_i}`` steps, so no plan, with or without waits, under either semantics, finishes
    before ``t = b``.

How ``b`` is found: a perfect matching of robots to goals using only entries ``D_ij <= t``
exists exactly when ``t >= b``, so ``b`` is the least distance value ``t`` for which one
exists.  The search starts at ``max(max_i min_j D_ij, max_j min_i D_ij)`` (every robot and
every goal needs one entry within ``t``) and walks the integer thresholds upward in
doubling steps, then bisects (the distance values are integers: the least feasible integer
is one of them), so no probed threshold graph is much denser than the one at ``b``.  Each
probe is a maximum flow (``scipy.sparse.csgraph.maximum_flow``, Dinic) on source -> robots
-> goals -> sink with unit capacities, in ``O(E sqrt(N))`` for ``E`` allowed entries.
(``scipy.sparse.csgraph.maximum_bipartite_matching``, and with it
``min_weight_full_bipartite_matching``, which checks feasibility with it first, take time
exponential in the depth of layered graphs, and the threshold graphs of grid distances are
such graphs: see ``experiments/OBJECTIVES.md``.)  The least total within the threshold is
scipy's ``min_weight_full_bipartite_matching`` on the allowed entries, exact, given the
perfect matching the search found first in each row (:func:`sparse_assignment`).

Above :data:`DENSE_LIMIT` robots, on distances served near the goals (:class:`NearDistances`,
:class:`jaxmrta.paths.tables.LazyGoalTables`), no dense ``D`` is made: the minimum-cost flow
runs first, and its longest walk bounds ``b`` from above; the search reads the entries within
a radius that grows as its probes need (:func:`_bottleneck_near`), its probes tested by a
compiled Hopcroft-Karp; the matching at ``b``, and with it the assignment, is the one the
dense search gives (it depends on the entries within ``b`` alone).

How the ``"sum"`` optimum is found: the dense Hungarian on ``D`` for ``N <=``
:data:`DENSE_LIMIT` robots, or whenever no roadmap is given; above, with the roadmap given
(``network=``, a :class:`~jaxmrta.assign.transshipment.Network`), the minimum-cost flow on
the roadmap (:func:`jaxmrta.assign.transshipment.transshipment_assignment`), which has the
same optimal total in ``O(V + E)`` memory instead of the Hungarian's ``float64[N, N]`` copy
and ``O(N^3)`` time.  Both are exact: ``lower_bound`` is the same number either way; where
several assignments reach it, the ``"sum"`` assignment above the limit may be another optimal
one than the Hungarian's.

CPU only; imports no JAX.
"""

from __future__ import annotations

import hashlib
import threading
from typing import NamedTuple, Protocol

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_flow, min_weight_full_bipartite_matching

from ..constants import UNREACHABLE
from ..errors import SolverError
from .hungarian import solve_mdta, total_distance
from .transshipment import Network, transshipment_assignment, transshipment_walks

#: The assignment objectives, in the order the command line lists them.
OBJECTIVES: tuple[str, ...] = ("sum", "makespan")

#: The thesis's objective (eq. B.1).
DEFAULT_OBJECTIVE: str = "sum"

#: Steps above ``b`` that the ``"makespan"`` objective allows a distance to take unless told
#: (module docstring: why one).
DEFAULT_SLACK: int = 1

#: The most robots whose ``"sum"`` assignment and ``lower_bound`` come from the dense Hungarian
#: when a roadmap is given; above, from the minimum-cost flow on it (module docstring).
DENSE_LIMIT: int = 2048

#: Distance levels above the search's start value that its first scan of ``D`` collects
#: (at most twice the start value): the probes up to there need no second scan.
_SCAN_AHEAD = 8

#: Rows of ``D`` compared with a threshold at once (a boolean block of ``_BLOCK x N``).
_BLOCK = 1024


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


def _entries(D: np.ndarray, t: int) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` (``int32``) of the entries ``D_ij <= t``, row-major, scanned in blocks
    of rows so that no ``N x N`` temporary but a boolean block is made."""
    rows, cols = [], []
    for a in range(0, D.shape[0], _BLOCK):
        i, j = np.nonzero(D[a:a + _BLOCK] <= t)
        rows.append((i + a).astype(np.int32))
        cols.append(j.astype(np.int32))
    return np.concatenate(rows), np.concatenate(cols)


def _matching(N: int, r: np.ndarray, c: np.ndarray) -> np.ndarray | None:
    """A perfect matching on the entries ``(r, c)``, or ``None``: a unit-capacity maximum
    flow (Dinic) source -> robots -> goals -> sink."""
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


def threshold_matching(D: np.ndarray, t: int) -> np.ndarray | None:
    """A perfect matching using only entries ``D_ij <= t``: ``int64[N]`` (robot -> goal), or
    ``None`` when none exists (module docstring); memory ``O(N + E)`` for the ``E`` allowed
    entries."""
    D = np.asarray(D)
    return _matching(D.shape[0], *_entries(D, t))


def _finite_max(D: np.ndarray) -> int:
    """The largest entry of ``D`` below ``UNREACHABLE``, scanned in blocks of rows."""
    return max(int(np.where(block < UNREACHABLE, block, -1).max())
               for block in (D[a:a + _BLOCK] for a in range(0, D.shape[0], _BLOCK)))


def _bottleneck(D: np.ndarray, slack: int = 0
                ) -> tuple[int, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """``(b, a perfect matching within b, the entries D_ij <= b + slack)``: the search of the
    module docstring, over the integers from the start value ``lo`` to the largest finite
    entry (a threshold between two distance values allows what the lower one does, so the
    least feasible integer is a distance value).  One scan of ``D`` collects the entries up to
    ``max(t, min(2 lo, lo + 8))`` (:data:`_SCAN_AHEAD`) and every probe (and ``b + slack``) up
    to there filters them; a walk past it first finds the largest finite entry (the walk's
    end), then scans again.  The probes are tested by :func:`_fast_perfect`; the matching
    returned is :func:`_matching`'s on the entries ``D_ij <= b`` in row-major order, whichever
    thresholds were probed before."""
    N = D.shape[0]
    lo = max(int(D.min(axis=1).max()), int(D.min(axis=0).max()))
    hi = None  # the largest finite entry, found once a probe fails
    bad, t, step = lo - 1, lo, 1  # bad: a threshold known to fail; t: the next probe
    scanned = -1  # R, C, E: the entries D_ij <= scanned, row-major, and their values
    perfect = _fast_perfect()
    while True:
        if t > scanned:
            scanned = max(t, min(2 * lo, lo + _SCAN_AHEAD))
            R, C = _entries(D, scanned)
            E = D[R, C]
        keep = E <= t
        if perfect(N, R[keep], C[keep]):
            break
        if hi is None and t + step > scanned:  # the walk leaves the scan: bound it first
            hi = _finite_max(D)
        if hi is not None and t >= hi:
            raise SolverError("no assignment reaches every goal: D has no finite perfect "
                              "matching")
        bad, t, step = t, t + step if hi is None else min(t + step, hi), 2 * step
    good, phi, r, c = _bisect(N, perfect, bad, t, R[keep], C[keep], E[keep])
    if slack == 0:
        return int(good), phi, (r, c)
    if good + slack <= scanned:
        keep = E <= good + slack
        return int(good), phi, (R[keep], C[keep])
    return int(good), phi, _entries(D, good + slack)


def _bisect(N: int, perfect, bad: int, good: int, r: np.ndarray, c: np.ndarray,
            d: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """The bisection of the bottleneck searches between a failing threshold ``bad`` and a
    passing one ``good`` whose entries ``(r, c)`` (row-major, values ``d``) are given:
    ``(b``, :func:`_matching`'s perfect matching on the entries ``D_ij <= b``, those entries'
    rows and columns``)``.  ``perfect`` tests each probe."""
    while good - bad > 1:
        mid = (bad + good) // 2
        keep = d <= mid
        if perfect(N, r[keep], c[keep]):
            good, r, c, d = mid, r[keep], c[keep], d[keep]
        else:
            bad = mid
    phi = _matching(N, r, c)
    if phi is None:  # cannot happen: ``perfect`` found one
        raise SolverError("the matching within the bottleneck disagrees with its test")
    return good, phi, r, c


def bottleneck(D: np.ndarray) -> int:
    """``b = min_phi max_i D_{i, phi_i}``: the least longest distance of any assignment (the
    plan's ``makespan_lower_bound``); search described in the module docstring.

    ``D: int[N, N]`` may hold ``UNREACHABLE`` entries (never within ``b`` when a finite
    assignment exists, which instances guarantee).
    """
    D = np.asarray(D)
    if D.shape[0] == 0:
        return 0
    return _bottleneck(D)[0]


def sparse_assignment(D: np.ndarray, r: np.ndarray, c: np.ndarray,
                      phi: np.ndarray) -> np.ndarray:
    """``int64[N]``: the least-total perfect matching on the entries ``(r, c)`` of ``D``
    (``min_weight_full_bipartite_matching``, LAPJVsp; weights ``D_ij + 1``, since it reads a
    zero as no entry, which adds ``N`` to every total alike).  ``phi``, a perfect matching on
    these entries, is put first in each robot's row: scipy's feasibility test
    (``maximum_bipartite_matching``) then finds a perfect matching in its first phase instead
    of searching the layered threshold graph."""
    return _sparse_assignment(D.shape[0], r, c, np.asarray(D)[r, c], phi)


def _sparse_assignment(N: int, r: np.ndarray, c: np.ndarray, values: np.ndarray,
                       phi: np.ndarray) -> np.ndarray:
    """:func:`sparse_assignment` on the entries ``(r, c)`` of values ``values``."""
    first = np.where(c == phi[r], -1, c)
    order = np.lexsort((first, r))
    r, c, values = r[order], c[order], values[order]
    indptr = np.zeros(N + 1, dtype=np.int64)
    np.cumsum(np.bincount(r, minlength=N), out=indptr[1:])
    graph = csr_matrix((values.astype(np.float64) + 1.0, c, indptr), shape=(N, N))
    rows, cols = min_weight_full_bipartite_matching(graph)
    out = np.empty(N, dtype=np.int64)
    out[rows] = cols
    return out


def bottleneck_assignment(D: np.ndarray, slack: int = DEFAULT_SLACK,
                          b: int | None = None) -> np.ndarray:
    """``int64[N]``: the least-total assignment among those with every ``D_{i, phi_i} <=
    b + slack`` (``b`` from :func:`bottleneck` unless given): :func:`sparse_assignment` on
    the allowed entries, which hold a perfect matching found within ``b``."""
    D = np.asarray(D)
    N = D.shape[0]
    if N == 0:
        return np.zeros(0, dtype=np.int64)
    b, phi, entries = _bottleneck(D, slack) if b is None else (b, None, None)
    if phi is None:
        entries = _entries(D, b + slack)
        phi = _matching(N, *entries)
    if phi is None:
        raise SolverError(f"no assignment has every distance <= {b + slack}")
    return sparse_assignment(D, *entries, phi)


def mdta(D: np.ndarray, network: Network | None = None) -> tuple[np.ndarray, int]:
    """``(phi, lower_bound)``: an MDTA assignment (eq. B.1) and its total, by the size rule of
    the module docstring (the Hungarian, or the flow on ``network`` above
    :data:`DENSE_LIMIT` robots)."""
    D = np.asarray(D)
    if network is None or D.shape[0] <= DENSE_LIMIT:
        phi = solve_mdta(D)
        return phi, total_distance(D, phi)
    phi, total = transshipment_assignment(*network)
    if total_distance(D, phi) != total:
        raise SolverError("the flow's assignment disagrees with D: D is not the roadmap's "
                          "hop distances between these starts and goals")
    return phi, total


def assign(D: np.ndarray, objective: str = DEFAULT_OBJECTIVE, slack: int | None = None,
           network: Network | None = None) -> Assignment:
    """The assignment of ``objective`` (module docstring) with both bounds, each computed
    once: for ``"sum"`` the MDTA total is ``lower_bound``; for ``"makespan"`` its ``b`` is
    ``makespan_lower_bound``.  ``network``: the roadmap, starts and goals that ``D`` measures,
    for the size rule of :func:`mdta`.

    Up to :data:`DENSE_LIMIT` robots (where ``network`` changes nothing) the last
    :data:`MEMO_SIZE` answers are kept, keyed by the bytes of ``D`` and the objective: the
    methods of one trial, each of which states both bounds, share one computation."""
    objective, slack = check_objective(objective, slack)
    if hasattr(D, "entries_within"):  # NearDistances
        if network is not None and D.n_robots > DENSE_LIMIT:
            return _assign_near(D, objective, slack, network)
        D = D.D
    D = np.asarray(D)
    if D.shape[0] == 0:
        return Assignment(np.zeros(0, dtype=np.int64), 0, 0)
    if D.shape[0] > DENSE_LIMIT:
        return _assign(D, objective, slack, network)
    key = (D.shape, D.dtype.str, objective, slack,
           hashlib.blake2b(np.ascontiguousarray(D).data, digest_size=16).digest())
    with _MEMO_LOCK:  # a call abandoned at a time limit may still be running beside this one
        a = _MEMO.get(key)
    if a is None:
        a = _assign(D, objective, slack, network)
        with _MEMO_LOCK:
            while len(_MEMO) >= MEMO_SIZE:
                del _MEMO[next(iter(_MEMO))]
            _MEMO[key] = a
    return a._replace(phi=a.phi.copy())


#: Answers of :func:`assign` kept (oldest first).
MEMO_SIZE: int = 4
_MEMO: dict[tuple, Assignment] = {}
_MEMO_LOCK = threading.Lock()


class NearDistances(Protocol):
    """Distances served near the goals instead of a dense ``D``
    (:class:`jaxmrta.paths.tables.LazyGoalTables`): the number of robots, the dense ``D`` on
    demand, and the entries within a radius."""

    @property
    def n_robots(self) -> int:
        """``N``."""
        ...

    @property
    def D(self) -> np.ndarray:
        """``int32[N, N]`` (eq. 4.4), computed when asked for."""
        ...

    def entries_within(self, radius: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, cols, values)``: every entry ``D_ij <= radius``, row-major."""
        ...

    @property
    def perfect(self):
        """``None``, or a faster test ``perfect(N, rows, cols) -> bool`` of whether the
        entries hold a perfect matching (compiled Hopcroft-Karp)."""
        ...


def _perfect(N: int, r: np.ndarray, c: np.ndarray) -> bool:
    """Whether the entries ``(r, c)`` hold a perfect matching (:func:`_matching`)."""
    return _matching(N, r, c) is not None


def _fast_perfect():
    """The test of the searches' probes: the compiled Hopcroft-Karp
    (:func:`jaxmrta.paths.tables.has_perfect_matching`) where it is built, else
    :func:`_perfect`.  Either decides the same; the matching returned at ``b`` is always
    :func:`_matching`'s."""
    from ..paths.graphs import PathSearch
    from ..paths.tables import has_perfect_matching

    return has_perfect_matching if PathSearch.built() else _perfect


#: The first radius :func:`_assign_near` asks its distances for.
_NEAR_RADIUS = 8


def _bottleneck_near(near: NearDistances, slack: int, hi: int
                     ) -> tuple[int, np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """:func:`_bottleneck` on the entries of ``near`` within growing radii, given ``hi``, a
    threshold known to be feasible (the longest distance of an MDTA assignment): ``(b``, the
    perfect matching on the entries ``D_ij <= b`` in row-major order, the entries ``D_ij <= b
    + slack)``, the same three as :func:`_bottleneck` on the dense ``D``, whose matching
    depends on ``b`` alone.  The radius starts at :data:`_NEAR_RADIUS` and doubles (at most
    ``hi``) while some robot or goal has no entry within it; then the probes of
    :func:`_bottleneck` from its start value (upward in doubling steps, then bisecting), the
    radius growing to the next probe where one passes it, each probe by ``near.perfect``
    where it has one; the matching at ``b`` is then :func:`_matching`'s."""
    N = near.n_robots
    radius = min(_NEAR_RADIUS, hi)
    while True:
        R, C, E = near.entries_within(radius)
        if len(np.unique(R)) == N and len(np.unique(C)) == N:
            break
        if radius >= hi:
            raise SolverError("no assignment reaches every goal within the longest distance "
                              "of the flow's assignment")
        radius = min(2 * radius, hi)
    heads = np.flatnonzero(np.r_[True, R[1:] != R[:-1]])  # each robot's first entry
    lo = max(int(np.minimum.reduceat(E, heads).max()), int(_column_min(N, C, E).max()))
    perfect = _fast_perfect() if near.perfect is None else near.perfect
    bad, t, step = lo - 1, lo, 1
    while True:
        if t > radius:
            radius = min(max(t, 2 * radius), hi)
            R, C, E = near.entries_within(radius)
        keep = E <= t
        if perfect(N, R[keep], C[keep]):
            break
        if t >= hi:
            raise SolverError("no assignment reaches every goal within the longest distance "
                              "of the flow's assignment")
        bad, t, step = t, min(t + step, hi), 2 * step
    good, phi, _, _ = _bisect(N, perfect, bad, t, R[keep], C[keep], E[keep])
    if good + slack <= radius:
        keep = E <= good + slack
        return int(good), phi, (R[keep], C[keep], E[keep])
    return int(good), phi, near.entries_within(good + slack)


def _column_min(N: int, C: np.ndarray, E: np.ndarray) -> np.ndarray:
    """``min_i D_ij`` per goal ``j`` over the entries ``(C, E)`` (every goal has one)."""
    out = np.full(N, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(out, C, E)
    return out


def _assign_near(near: NearDistances, objective: str, slack: int,
                 network: Network) -> Assignment:
    """:func:`assign` above :data:`DENSE_LIMIT` on distances served near the goals: the
    minimum-cost flow first (the MDTA total, and for ``"sum"`` the assignment), whose longest
    walk bounds ``b``; then ``b`` and for ``"makespan"`` the least-total assignment within
    ``b + slack`` from the entries within a radius (:func:`_bottleneck_near`).  The same
    assignment and bounds as on the dense ``D``."""
    phi_f, lengths = transshipment_walks(*network)
    b, phi_b, (r, c, e) = _bottleneck_near(near, slack if objective == "makespan" else 0,
                                           int(lengths.max()))
    if objective == "sum":
        return Assignment(phi_f, int(lengths.sum()), b)
    return Assignment(_sparse_assignment(near.n_robots, r, c, e, phi_b), int(lengths.sum()), b)


def _assign(D: np.ndarray, objective: str, slack: int,
            network: Network | None) -> Assignment:
    """:func:`assign` of a checked objective, computed."""
    b, phi_b, entries = _bottleneck(D, slack)
    if objective == "sum":
        phi, lower = mdta(D, network)
        return Assignment(phi, lower, b)
    phi = sparse_assignment(D, *entries, phi_b)
    return Assignment(phi, mdta(D, network)[1], b)


def bounds(D: np.ndarray, network: Network | None = None) -> tuple[int, int]:
    """``(lower_bound, makespan_lower_bound)`` of a deployment: the MDTA total (eq. B.1) and
    ``b`` (:func:`bottleneck`), for the methods whose assignment is neither objective's."""
    a = assign(D, network=network)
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
