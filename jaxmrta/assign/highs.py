"""HiGHS plumbing for the integer programs of :mod:`jaxmrta.assign.mcta`: a quiet solver
object with exact gaps and a time limit, a program held as sparse arrays, one solve that maps
HiGHS's end to a :class:`~jaxmrta.status.Status`."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import time

import numpy as np
import scipy.sparse as sp

from ..errors import SolverError
from ..status import MctaOutcome

_BANNER_SHOWN = False

#: HiGHS's presolve rule *Enumeration* (``kPresolveRuleEnumeration``, bit 16 of
#: ``presolve_rule_off``, HiGHS 1.13 and later) is switched off: on the restricted programs of
#: several thousand binaries it runs on past the time limit, which HiGHS does not check while
#: it enumerates (``experiments/BENCHMARKS.md``, "MCTA on room-32-32-4: limits that hold").
PRESOLVE_RULES_OFF: int = 1 << 16
#: The HiGHS options that switch its primal heuristics off, for a program whose answer is
#: expected to be a proof that nothing better exists (:func:`run` with ``heuristics=False``:
#: the programs of a shorter assignment with a new column of :mod:`jaxmrta.assign.lazy` and
#: :mod:`jaxmrta.assign.unavoidable`, nearly always infeasible): there the heuristics look for
#: solutions that do not exist (``experiments/BENCHMARKS.md``, "MCTA on room-32-32-4: integer
#: distances").
NO_HEURISTICS: dict = {
    "mip_heuristic_effort": 0.0, "mip_heuristic_run_feasibility_jump": False,
    "mip_heuristic_run_rens": False, "mip_heuristic_run_rins": False,
    "mip_heuristic_run_root_reduced_cost": False, "mip_heuristic_run_zi_round": False,
    "mip_heuristic_run_shifting": False,
}


@contextlib.contextmanager
def _quiet_fd1():
    """Swallow what C++ writes on stdout (HiGHS prints a banner at its first construction)."""
    try:
        fd = os.dup(1)
    except OSError:  # no stdout to protect
        yield
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(fd, 1)
        os.close(fd)


def new_highs(time_limit: float | None):
    """A quiet HiGHS object: exact MIP gaps, the time limit, one thread (``threads = 1``:
    these programs are small and solved one per process at a time; HiGHS's default pool
    of worker threads spins beside the solve, which on a machine whose cores the study's
    other workers hold costs CPU and gives nothing), and the presolve rules of
    :data:`PRESOLVE_RULES_OFF` off."""
    global _BANNER_SHOWN
    import highspy

    if not _BANNER_SHOWN:
        import sys

        sys.stdout.flush()
        with _quiet_fd1():
            h = highspy.Highs()
        _BANNER_SHOWN = True
    else:
        h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("threads", 1)
    h.setOptionValue("mip_rel_gap", 0.0)
    h.setOptionValue("mip_abs_gap", 0.5)  # objectives are integers
    h.setOptionValue("presolve_rule_off", PRESOLVE_RULES_OFF)
    if time_limit is not None:
        h.setOptionValue("time_limit", float(max(time_limit, 1e-3)))
    return h


@dataclasses.dataclass
class Program:
    """A mixed-integer program ``min c x + offset``, ``row_lo <= M x <= row_hi``."""

    c: np.ndarray
    offset: float
    M: sp.csc_matrix
    row_lo: np.ndarray
    row_hi: np.ndarray
    col_lo: np.ndarray
    col_hi: np.ndarray
    integer: np.ndarray  # bool[n]


def pass_model(h, prog: Program) -> None:
    """Load ``prog`` into the Highs object ``h``, column-wise, from contiguous arrays
    (highspy's array overload of ``passModel``, which HiGHS copies in C++; a ``HighsLp`` set
    field by field converts each array holding the GIL, for long enough at millions of
    nonzeros to keep a thread waiting on a deadline from running)."""
    import highspy

    M = prog.M.tocsc()
    M.sort_indices()
    n, m = len(prog.c), len(prog.row_lo)

    def floats(x):
        return np.ascontiguousarray(x, dtype=np.float64)

    def ints(x):
        return np.ascontiguousarray(x, dtype=np.int32)

    status = h.passModel(n, m, M.nnz, int(highspy.MatrixFormat.kColwise),
                         int(highspy.ObjSense.kMinimize), float(prog.offset),
                         floats(prog.c), floats(prog.col_lo), floats(prog.col_hi),
                         floats(prog.row_lo), floats(prog.row_hi),
                         ints(M.indptr), ints(M.indices), floats(M.data),
                         ints(np.where(prog.integer, int(highspy.HighsVarType.kInteger),
                                       int(highspy.HighsVarType.kContinuous))))
    if status == highspy.HighsStatus.kError:
        raise SolverError(f"HiGHS refused a program of {n} columns, {m} rows and {M.nnz} nonzeros")


def hold_deadline(h, deadline: float) -> list:
    """Stop ``h`` at the wall-clock ``deadline`` (``time.perf_counter()``), over every later
    ``run()`` of this model: HiGHS's own ``time_limit`` is on its run clock, checked between
    phases; its interrupt callbacks come often enough to hold the deadline within a few
    percent.  Returns a list that becomes non-empty once the deadline has stopped a run (the
    run then ends ``kInterrupt``: a time limit)."""
    stopped: list = []

    def stop_at_deadline(event) -> None:
        if time.perf_counter() > deadline:
            stopped.append(True)
            event.interrupt()

    for callback in (h.cbMipInterrupt, h.cbSimplexInterrupt, h.cbIpmInterrupt):
        callback.subscribe(stop_at_deadline)
    return stopped


def run(prog: Program, time_limit: float | None, start: np.ndarray | None = None, *,
        heuristics: bool = True):
    """Solve; returns ``(x or None, outcome, objective, gap, build_time, solve_time)``.
    ``heuristics=False``: HiGHS's primal heuristics off (:data:`NO_HEURISTICS`).

    HiGHS's time limit, or the deadline ``time_limit`` after the call began (held by the
    interrupt callbacks), is :attr:`MctaOutcome.TIME_LIMIT`; an infeasible program
    :attr:`MctaOutcome.INFEASIBLE`; any other end (an iteration or solution limit, an
    interrupt: none is ever set here) raises :class:`SolverError` naming it."""
    import highspy

    t0 = time.perf_counter()
    h = new_highs(time_limit)
    if not heuristics:
        for option, value in NO_HEURISTICS.items():
            h.setOptionValue(option, value)
    pass_model(h, prog)  # passing the model counts against the limit
    stopped = [] if time_limit is None else hold_deadline(h, t0 + time_limit)
    if start is not None:
        sol = highspy.HighsSolution()
        sol.col_value = start.astype(np.float64).tolist()
        sol.value_valid = True
        h.setSolution(sol)
    t1 = time.perf_counter()
    h.run()
    t2 = time.perf_counter()
    status = h.getModelStatus()
    info = h.getInfo()
    MS = highspy.HighsModelStatus
    if status == MS.kOptimal:
        code = MctaOutcome.OPTIMAL
    elif status in (MS.kInfeasible, MS.kUnboundedOrInfeasible):
        code = MctaOutcome.INFEASIBLE
    elif status == MS.kTimeLimit or (status == MS.kInterrupt and stopped):
        code = MctaOutcome.TIME_LIMIT
    else:
        raise SolverError(f"HiGHS ended with status {h.modelStatusToString(status)!r}")
    has_x = info.primal_solution_status == 2  # kSolutionStatusFeasible
    x = (np.asarray(h.getSolution().col_value)
         if has_x and code != MctaOutcome.INFEASIBLE else None)
    obj = float(info.objective_function_value) if x is not None else math.inf
    gap = 0.0 if code == MctaOutcome.OPTIMAL else (float(info.mip_gap) if x is not None else math.inf)
    return x, code, obj, gap, t1 - t0, t2 - t1
