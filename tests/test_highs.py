"""assign/highs.py: the HiGHS plumbing solves a Program as scipy's milp does (optimum,
infeasibility), warm starts change no optimum, a passed deadline is a time limit, and the
solver is silent."""

import dataclasses
import time

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.optimize import Bounds, LinearConstraint, milp

from jaxmrta.assign import highs
from jaxmrta.status import MctaOutcome


def random_program(seed: int) -> highs.Program:
    """A small mixed-integer program: 4-9 columns (some continuous, some unbounded above),
    3-7 rows with lower, upper or both bounds; some are infeasible.  Integer costs on the
    integer columns only, so that every objective is an integer, as in the MCTA programs
    (:func:`highs.new_highs` stops within 0.5 of the optimum)."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(4, 10)), int(rng.integers(3, 8))
    M = rng.integers(-3, 4, size=(m, n)) * (rng.random((m, n)) < 0.6)
    kind = rng.integers(0, 3, size=m)  # 0: <=, 1: >=, 2: both
    mid = rng.integers(-4, 8, size=m).astype(float)
    row_lo = np.where(kind == 0, -np.inf, mid)
    row_hi = np.where(kind == 1, np.inf, mid + np.where(kind == 2, rng.integers(0, 3, m), 0))
    col_hi = np.where(rng.random(n) < 0.2, np.inf, rng.integers(1, 4, n).astype(float))
    integer = rng.random(n) < 0.7
    cost = np.where(np.isfinite(col_hi), rng.integers(-2, 9, size=n), 1) * integer
    return highs.Program(
        c=cost.astype(float),
        offset=float(rng.integers(-5, 6)),
        M=sp.csc_matrix(M.astype(float)), row_lo=row_lo, row_hi=row_hi,
        col_lo=np.zeros(n), col_hi=col_hi, integer=integer,
    )


def scipy_answer(prog: highs.Program):
    res = milp(prog.c, integrality=prog.integer.astype(int), bounds=Bounds(prog.col_lo, prog.col_hi),
               constraints=LinearConstraint(prog.M.toarray(), prog.row_lo, prog.row_hi))
    assert res.status in (0, 2), res.message
    return None if res.status == 2 else res.fun + prog.offset


def assert_feasible(prog: highs.Program, x: np.ndarray) -> None:
    tol = 1e-6
    assert (x >= prog.col_lo - tol).all() and (x <= prog.col_hi + tol).all()
    Mx = prog.M @ x
    assert (Mx >= prog.row_lo - tol).all() and (Mx <= prog.row_hi + tol).all()
    assert np.allclose(x[prog.integer], np.round(x[prog.integer]), atol=tol)


@pytest.mark.parametrize("seed", range(30))
def test_run_agrees_with_scipy_milp(seed):
    prog = random_program(seed)
    expected = scipy_answer(prog)
    x, outcome, obj, gap, build, solve = highs.run(prog, None)
    assert build >= 0 and solve >= 0
    if expected is None:
        assert outcome == MctaOutcome.INFEASIBLE and x is None
        assert obj == np.inf and gap == np.inf
        return
    assert outcome == MctaOutcome.OPTIMAL and gap == 0.0
    assert obj == pytest.approx(expected, abs=1e-6)
    assert_feasible(prog, x)
    assert prog.c @ x + prog.offset == pytest.approx(obj, abs=1e-6)



@pytest.mark.parametrize("seed", range(30))
def test_without_heuristics_the_same_optimum(seed, monkeypatch):
    """``heuristics=False`` sets every option of :data:`highs.NO_HEURISTICS` on the solver and
    changes no answer: scipy's optimum, or infeasible."""
    made = []

    def recording(time_limit):
        made.append(new_highs(time_limit))
        return made[-1]

    new_highs = highs.new_highs
    monkeypatch.setattr(highs, "new_highs", recording)
    prog = random_program(seed)
    x, outcome, obj, *_ = highs.run(prog, None, heuristics=False)
    for option, value in highs.NO_HEURISTICS.items():
        assert made[-1].getOptionValue(option)[1] == value, option
    assert made[-1].getOptionValue("mip_heuristic_effort")[1] == 0.0
    expected = scipy_answer(prog)
    if expected is None:
        assert outcome == MctaOutcome.INFEASIBLE and x is None
    else:
        assert outcome == MctaOutcome.OPTIMAL and obj == pytest.approx(expected, abs=1e-6)
        assert_feasible(prog, x)
    highs.run(prog, None)
    assert made[-1].getOptionValue("mip_heuristic_effort")[1] > 0

def test_seeded_programs_include_infeasible_ones():
    answers = [scipy_answer(random_program(seed)) for seed in range(30)]
    assert 3 <= sum(a is None for a in answers) <= 27  # both branches above are exercised


def assignment_program(D: np.ndarray) -> highs.Program:
    """The assignment polytope over ``D``: ``N^2`` binaries, each row and column summing to 1."""
    N = D.shape[0]
    q = np.arange(N * N)
    i, j = np.divmod(q, N)
    M = sp.csc_matrix((np.ones(2 * N * N), (np.concatenate([i, N + j]), np.concatenate([q, q]))),
                      shape=(2 * N, N * N))
    return highs.Program(c=D.reshape(-1).astype(float), offset=0.0, M=M, row_lo=np.ones(2 * N),
                         row_hi=np.ones(2 * N), col_lo=np.zeros(N * N), col_hi=np.ones(N * N),
                         integer=np.ones(N * N, bool))


@pytest.mark.parametrize("seed", range(5))
def test_a_warm_start_changes_no_optimum(seed):
    from scipy.optimize import linear_sum_assignment

    rng = np.random.default_rng(seed)
    D = rng.integers(0, 20, size=(5, 5))
    prog = assignment_program(D)
    rows, cols = linear_sum_assignment(D)
    cold = highs.run(prog, None)
    for phi in (rng.permutation(5), cols):  # a poor start and the optimum
        start = np.zeros(25)
        start[np.arange(5) * 5 + phi] = 1.0
        warm = highs.run(prog, None, start)
        assert warm[1] == cold[1] == MctaOutcome.OPTIMAL
        assert warm[2] == cold[2] == D[rows, cols].sum()


def set_cover(seed: int = 0) -> highs.Program:
    """A set-cover program that HiGHS's presolve does not finish (it branches)."""
    rng = np.random.default_rng(seed)
    n, m = 60, 80
    M = sp.csc_matrix((rng.random((m, n)) < 0.1).astype(float))
    return highs.Program(c=rng.integers(1, 20, n).astype(float), offset=0.0, M=M,
                         row_lo=np.ones(m), row_hi=np.full(m, np.inf), col_lo=np.zeros(n),
                         col_hi=np.ones(n), integer=np.ones(n, bool))


def test_a_passed_deadline_stops_every_run_as_a_time_limit():
    prog = set_cover()
    assert highs.run(prog, None)[1] == MctaOutcome.OPTIMAL
    h = highs.new_highs(None)
    highs.pass_model(h, prog)
    stopped = highs.hold_deadline(h, time.perf_counter() - 1.0)
    assert not stopped
    for _ in range(2):  # every later run of the model
        h.run()
        assert stopped and h.getModelStatus().name == "kInterrupt"
    x, outcome, obj, gap, *_ = highs.run(prog, 1e-9)
    assert outcome == MctaOutcome.TIME_LIMIT
    if x is None:
        assert obj == gap == np.inf
    else:  # a solution found before the stop: feasible, with its gap
        assert_feasible(prog, x)
        assert gap >= 0


def option(h, name: str):
    value = h.getOptionValue(name)  # (status, value) in some highspy versions
    return value[1] if isinstance(value, tuple) else value


def test_new_highs_is_quiet_exact_and_single_threaded(capfd):
    h = highs.new_highs(5.0)
    assert option(h, "output_flag") is False
    assert option(h, "threads") == 1
    assert option(h, "presolve_rule_off") == 1 << 16  # Enumeration, which overruns its limit
    assert option(h, "mip_rel_gap") == 0.0
    assert option(h, "time_limit") == 5.0
    assert option(highs.new_highs(None), "time_limit") == np.inf
    highs.run(set_cover(1), None)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("relaxed", [False, True])
def test_pass_model_loads_the_program_as_given(seed, relaxed):
    prog = random_program(seed)
    if relaxed:  # what the lazy programs' LP rounds pass
        prog = dataclasses.replace(prog, integer=np.zeros_like(prog.integer))
    h = highs.new_highs(None)
    highs.pass_model(h, prog)
    lp = h.getLp()
    assert (lp.num_col_, lp.num_row_) == (len(prog.c), len(prog.row_lo))
    np.testing.assert_array_equal(lp.col_cost_, prog.c)
    np.testing.assert_array_equal(lp.col_lower_, prog.col_lo)
    np.testing.assert_array_equal(lp.col_upper_, prog.col_hi)
    np.testing.assert_array_equal(lp.row_lower_, prog.row_lo)
    np.testing.assert_array_equal(lp.row_upper_, prog.row_hi)
    assert lp.offset_ == prog.offset
    dense = sp.csc_matrix((lp.a_matrix_.value_, lp.a_matrix_.index_, lp.a_matrix_.start_),
                          shape=(lp.num_row_, lp.num_col_)).toarray()
    np.testing.assert_array_equal(dense, prog.M.toarray())
    assert [int(t) for t in lp.integrality_] == [1 if b else 0 for b in prog.integer]
