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
``"lazy"``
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
``"lazy-cliques"`` (the default, :data:`DEFAULT_FORMULATION`)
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
    without, 6.0 s with).  Under ``"stay"`` a trajectory is also at its goal at every time
    after its arrival (the robot waits there), so the vertex-time cliques hold the robots
    parked there too.  Two trajectories collide exactly when they share a clique and
    neither a robot nor a goal: the cliques *are* the conflict graph.

    Where the LP optimum (bound ``z``) is fractional, reduced-cost fixing replaces the MIP
    over all ``N^2`` columns: an assignment with ``f <= t`` uses no column whose reduced
    cost exceeds ``t - z``, so for the targets ``t = ceil(z) + a`` (allowances ``a``) the
    binary program over the other columns with *every* clique among them (no round: its
    optimum is collision-free) is solved; an optimum ``v <= t + 1`` is (B.6)'s (distances are
    integers).  Above it the next program looks for a shorter assignment (``f <= v - 1``) with
    a column outside those already searched, over the columns of the next allowance or of
    ``f <= v - 1``, whichever is fewer; after an infeasible program, the next allowance, then
    every column (infeasible there: phase 2).  Past a size (``lazy.FIXED_ENTRIES_BUDGET``
    clique entries) the rounds of MIPs over all columns take over.

    Phase 2 (a collision unavoidable) first bounds the collisions from below by disjoint sets
    of robots that collide among themselves under every assignment (read from the dual rays of
    the infeasible clique LP), then solves the program of the assignments meeting that bound
    (collisions only inside the sets, one in each) over the columns that reduced-cost fixing
    leaves in their LP; an optimum within the allowance is MCTA's
    (:mod:`jaxmrta.assign.unavoidable`).
    Otherwise ``"lazy"``'s phase 2 goes on from the best assignment found.  Same optimum as
    ``"lazy"``; where optima tie it may return another assignment.

    The cliques are read from every trajectory, ``int32[N, N, T+1]``: above
    :data:`CLIQUE_TABLE_BUDGET` bytes of that table (``N^2 (T+1)`` entries, ``T`` the longest
    distance of ``D``) the methods (:mod:`jaxmrta.methods.centralized`) run ``"lazy"`` instead and
    name it in the plan's ``formulation`` stat.  :func:`solve_mcta` called without ``paths``
    and without a formulation runs ``"lazy"`` (its rows need only ``A`` or ``conflicts``).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ..constants import UNREACHABLE
from ..errors import SolverError
from ..semantics import Semantics
from ..status import MctaOutcome
from .cliques import occupancy_cliques
from .formulations import DEFAULT_FORMULATION, FORMULATIONS, check_formulation, is_lazy
from .highs import run as run_program
from .hungarian import assignment_conflicts, count_conflicts, solve_mdta, total_distance
from .lazy import check_paths, solve_lazy
from .programs import (
    MctaResult,
    build_adjacency,
    build_conflict_free,
    build_incidence,
    build_product,
    conflict_edges,
    decode,
    penalty_weight,
    program_nonzeros,
)

__all__ = ["CLIQUE_TABLE_BUDGET", "DEFAULT_FORMULATION", "FORMULATIONS", "FULL_PROGRAM_NONZEROS",
           "MAX_N", "PRODUCT_MAX_N",
           "MctaResult", "check_program", "check_size",
           "conflict_edges", "default_formulation", "occupancy_cliques", "penalty_weight",
           "solve_mcta"]

#: Bytes of the trajectory table (``int32[N, N, T+1]``) above which ``"lazy-cliques"`` runs
#: as ``"lazy"``: its cliques hold up to as many ``int64`` entries as the table (and an
#: ``int32`` clique number for each), so the process holds several times the table
#: (``experiments/BENCHMARKS.md``, "How far the exact MCTA goes").
CLIQUE_TABLE_BUDGET: int = 512 * 2**20
#: Nonzeros of a full-graph formulation's program (``"adjacency"``, ``"incidence"``,
#: ``"product"``, ``"conflict-free"``: :func:`~jaxmrta.assign.programs.program_nonzeros`) above
#: which it is refused before it is built.  Stopped at a 20 s limit, a solve held 70-360 bytes
#: a nonzero on ``room-32-32-4`` at N = 100-150, depending on how far HiGHS's presolve and
#: search had gone (one ``"incidence"`` program of 91 million nonzeros: 21.6 GB;
#: ``experiments/BENCHMARKS.md``, "The full-graph formulations' memory"), so this budget is
#: 1.4-7 GB.
FULL_PROGRAM_NONZEROS: int = 2 * 10**7
#: The product linearization has ``N^4`` binaries and ``3 N^4`` rows; refused above this.
PRODUCT_MAX_N = 16
#: The most robots any formulation takes (:func:`check_size`): every program has ``N^2``
#: assignment columns, and above this size the exact MCTA does not prove its optimum within
#: a minute on the benchmark maps (measured in ``experiments/BENCHMARKS.md``, "MCTA at
#: field sizes"), while building and passing the program alone takes seconds.
MAX_N = 1000


def check_size(N: int) -> None:
    """:class:`SolverError` (one line) for ``N`` above :data:`MAX_N` robots."""
    if N > MAX_N:
        raise SolverError(f"MCTA takes at most {MAX_N} robots (got N = {N}: its programs would "
                          f"have N^2 = {N * N:,} assignment columns, beyond what it solves "
                          "exactly within a minute); use mdta+gm, mdta+st or dec-mcta+gm")


def check_program(formulation: str, N: int, pairs: int) -> None:
    """:class:`SolverError` (one line) when the full-graph ``formulation``'s program for ``N``
    robots and a conflict graph of ``pairs`` nonzeros (each edge twice) would hold more than
    :data:`FULL_PROGRAM_NONZEROS` nonzeros (the callers ask only for the full-graph ones)."""
    nonzeros = program_nonzeros(formulation, N, pairs)
    if nonzeros > FULL_PROGRAM_NONZEROS:
        raise SolverError(f"the {formulation!r} formulation's program for N = {N} would hold "
                          f"{nonzeros:,} nonzeros ({pairs // 2:,} conflict edges), above "
                          f"{FULL_PROGRAM_NONZEROS:,} (HiGHS holds 70-360 bytes each): use "
                          "'lazy-cliques' (the default) or 'lazy'")


def default_formulation(D: np.ndarray, formulation: str | None = None) -> str:
    """The formulation that runs for ``formulation`` on distances ``D: int[N, N]``:
    :data:`DEFAULT_FORMULATION` for ``None``; ``"lazy"`` for ``"lazy-cliques"`` when its
    trajectory table (``N^2 (T+1)`` ``int32`` entries, ``T = max D`` over the reachable
    entries) exceeds :data:`CLIQUE_TABLE_BUDGET`; else ``formulation``."""
    formulation = DEFAULT_FORMULATION if formulation is None else formulation
    if formulation != "lazy-cliques":
        return formulation
    D = np.asarray(D)
    N = D.shape[0]
    finite = D[D < UNREACHABLE]
    T1 = int(finite.max()) + 1 if finite.size else 1
    return "lazy" if 4 * N * N * T1 > CLIQUE_TABLE_BUDGET else formulation


def solve_mcta(D: np.ndarray, A: np.ndarray | None = None, *, formulation: str | None = None,
               time_limit: float | None = None, conflicts=None, paths=None,
               semantics: Semantics | str = "vanish", on_better=None) -> MctaResult:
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
      semantics: the semantics ``A``, ``conflicts`` and ``paths`` were built under; only
        ``"lazy-cliques"`` reads it (under ``"stay"`` its cliques hold the robots waiting on
        their goals).
      formulation: one of :data:`FORMULATIONS`; ``None`` is :data:`DEFAULT_FORMULATION` when
        ``paths`` is given, else ``"lazy"``.
      time_limit: seconds for the whole solve (HiGHS's ``time_limit``); ``None`` for none.
      on_better: for the lazy formulations, ``on_better(phi)`` is called with each
        assignment found before the end that is better than MDTA's and every one before it
        (fewer collisions, then less distance): what a caller stopped by its own deadline
        can keep.

    Returns:
      :class:`MctaResult`.  At a time limit, ``phi`` is the best assignment found (MDTA if
      HiGHS found none) with :attr:`MctaOutcome.TIME_LIMIT` and its gap.
      A full-graph program finished after the deadline is not passed to HiGHS (which
      passes and presolves a program before it looks at its limit): MDTA's assignment
      with :attr:`MctaOutcome.TIME_LIMIT`.

    Raises:
      SolverError: more than :data:`MAX_N` robots, unknown formulation, a formulation other
        than the lazy ones without
        ``A``, ``"lazy-cliques"`` without ``paths`` (or with another shape than ``[N, N,
        T+1]``), or ``"product"`` with more than :data:`PRODUCT_MAX_N` robots.
    """
    if formulation is None:
        formulation = DEFAULT_FORMULATION if paths is not None else "lazy"
    check_formulation(formulation)
    D = np.asarray(D)
    N = D.shape[0]
    check_size(N)
    lazy = is_lazy(formulation)
    parks = Semantics.parse(semantics).parks
    if formulation == "lazy-cliques":
        paths = check_paths(paths, N)
    else:
        paths = None
    if lazy and conflicts is not None:
        r = solve_lazy(D, conflicts, None if time_limit is None
                        else time.perf_counter() + time_limit, paths, parks, on_better)
        return dataclasses.replace(r, formulation=formulation)
    if A is None:
        raise SolverError(f"the {formulation!r} formulation needs the conflict graph A")
    A = np.asarray(A, dtype=bool)
    if formulation == "product" and N > PRODUCT_MAX_N:
        raise SolverError(f"the product formulation (4.31) has N^4 = {N ** 4} binaries: "
                          f"refused above N = {PRODUCT_MAX_N} robots (got N = {N}); use "
                          "'lazy', 'adjacency' or 'incidence'")
    if not lazy:
        check_program(formulation, N, int(np.count_nonzero(A)))
    deadline = None if time_limit is None else time.perf_counter() + time_limit
    if lazy:
        r = solve_lazy(D, lambda phi: assignment_conflicts(A, phi), deadline, paths, parks,
                       on_better)
        return dataclasses.replace(r, formulation=formulation)
    t0 = time.perf_counter()
    W = penalty_weight(D)
    if formulation == "adjacency":
        prog = build_adjacency(D, A, W)
    elif formulation == "incidence":
        prog = build_incidence(D, A, W)
    elif formulation == "product":
        prog = build_product(D, A, W)
    else:
        prog = build_conflict_free(D, A)
    t_arrays = time.perf_counter() - t0
    remaining = None if deadline is None else deadline - time.perf_counter()
    if remaining is not None and remaining <= 0:
        # HiGHS would pass and presolve the program first, whatever its limit (seconds)
        x, code, gap, tb, ts = None, MctaOutcome.TIME_LIMIT, math.inf, 0.0, 0.0
    else:
        x, code, obj, gap, tb, ts = run_program(prog, remaining)
    build = t_arrays + tb
    if x is None:
        phi = solve_mdta(D)
        if code == MctaOutcome.OPTIMAL:  # cannot happen: optimal always has a solution
            code = MctaOutcome.TIME_LIMIT
        gap = 0.0 if code == MctaOutcome.INFEASIBLE else math.inf
    else:
        phi = decode(x, N)
    return MctaResult(phi, total_distance(D, phi), count_conflicts(A, phi), code, formulation,
                      float(gap), build, ts)
