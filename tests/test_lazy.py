"""assign/lazy.py: the lazy MCTA formulations reach the optimum of an exhaustive search over
the assignments, with collisions counted by the plain-Python reference (never by the conflict
graph), and their helpers count and cover collisions exactly."""

import dataclasses
import functools
import itertools
import math
import time

import highspy
import numpy as np
import pytest
from cases import STAR

from jaxmrta import make_instance, reference
from jaxmrta.assign import lazy
from jaxmrta.assign.cliques import Cliques
from jaxmrta.assign.hungarian import solve_mdta
from jaxmrta.errors import SolverError
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.status import MctaOutcome
from jaxmrta.testing import reference_evaluation


def reference_conflicts(ev, semantics):
    """``conflicts(phi) -> bool[N, N]`` by Definition 1 on the chosen trajectories."""
    P = np.asarray(ev.paths)
    N = P.shape[0]

    def conflicts(phi):
        xi = [[int(v) for v in P[i, j] if v >= 0] for i, j in enumerate(phi)]
        out = np.zeros((N, N), bool)
        for i, k in itertools.combinations(range(N), 2):
            out[i, k] = out[k, i] = reference.collide(xi[i], xi[k], semantics)
        return out

    return conflicts


def small(seed: int):
    """Four robots on a 3x3 grid, a 2x4 grid or a 6-vertex corridor with one chord."""
    rng = np.random.default_rng(seed)
    rm = [grid(3, 3), grid(2, 4), from_edges(6, [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (1, 4)])][seed % 3]
    return make_instance(rm, rng.permutation(rm.n_vertices)[:4].tolist(),
                         rng.permutation(rm.n_vertices)[:4].tolist())


@functools.cache
def instances(semantics: str) -> tuple:
    """``(evaluation, conflicts)`` of six seeded instances: the first four where MDTA collides
    (so that the programs run) and two more."""
    out, colliding = [], 0
    for seed in range(200):
        ev = reference_evaluation(small(seed), semantics)
        conflicts = reference_conflicts(ev, semantics)
        if lazy.count_hits(conflicts, solve_mdta(ev.D)) > 0 and colliding < 4:
            colliding += 1
        elif len(out) - colliding >= 2:
            continue
        out.append((ev, conflicts))
        if len(out) == 6 and colliding == 4:
            return tuple(out)
    raise AssertionError("too few seeded instances where MDTA collides")


def exhaustive(D, conflicts):
    """The least ``(h, f)`` over every assignment: MCTA's optimum (``w2`` above any ``f``)."""
    N = D.shape[0]
    return min((lazy.count_hits(conflicts, np.array(p)), int(D[np.arange(N), p].sum()))
               for p in itertools.permutations(range(N)))


@pytest.mark.parametrize("cliques", [False, True], ids=["lazy", "lazy-cliques"])
@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_solve_lazy_reaches_the_exhaustive_optimum(semantics, cliques):
    for ev, conflicts in instances(semantics):
        D = np.asarray(ev.D)
        res = lazy.solve_lazy(D, conflicts, None, ev.paths if cliques else None,
                              parks=cliques and semantics == "stay")
        assert res.outcome == MctaOutcome.OPTIMAL and res.mip_gap == 0.0
        assert sorted(res.phi.tolist()) == list(range(len(D)))
        assert (res.collisions, res.total) == exhaustive(D, conflicts)
        assert res.collisions == lazy.count_hits(conflicts, res.phi)
        assert res.total == D[np.arange(len(D)), res.phi].sum()
        assert res.formulation == "lazy"


def test_a_collision_free_mdta_is_returned_without_a_program():
    inst = make_instance(grid(3, 3), [0, 2], [6, 8])
    ev = reference_evaluation(inst)
    res = lazy.solve_lazy(np.asarray(ev.D), reference_conflicts(ev, "vanish"), None)
    assert res.rounds == 0 and res.collisions == 0
    assert res.phi.tolist() == solve_mdta(ev.D).tolist() and res.total == 4


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_an_unavoidable_collision_is_minimised(semantics):
    """On the star every assignment collides (phase 2: the penalty program)."""
    ev = reference_evaluation(make_instance(STAR, [1, 2], [0, 3]), semantics)
    conflicts = reference_conflicts(ev, semantics)
    for paths in (None, ev.paths):
        res = lazy.solve_lazy(np.asarray(ev.D), conflicts, None, paths)
        assert res.outcome == MctaOutcome.OPTIMAL
        assert (res.collisions, res.total) == exhaustive(np.asarray(ev.D), conflicts) == (1, 3)


def test_one_robot():
    ev = reference_evaluation(make_instance(grid(2, 2), [0], [3]))
    res = lazy.solve_lazy(np.asarray(ev.D), reference_conflicts(ev, "vanish"), None, ev.paths)
    assert res.phi.tolist() == [0] and (res.total, res.collisions, res.rounds) == (2, 0, 0)


@pytest.mark.parametrize("cliques", [False, True], ids=["lazy", "lazy-cliques"])
def test_a_passed_deadline_keeps_the_best_assignment_so_far(cliques):
    """With the deadline passed before the programs (for "lazy-cliques" already while its
    cliques are read), MDTA's assignment at the time limit."""
    ev, conflicts = next((ev, c) for ev, c in instances("stay")
                         if lazy.count_hits(c, solve_mdta(ev.D)) > 0)
    phi0 = solve_mdta(ev.D)
    res = lazy.solve_lazy(np.asarray(ev.D), conflicts, time.perf_counter() - 1.0,
                          ev.paths if cliques else None, parks=True)
    assert res.outcome == MctaOutcome.TIME_LIMIT and res.mip_gap > 0
    assert res.phi.tolist() == phi0.tolist()
    assert res.collisions == lazy.count_hits(conflicts, phi0) > 0
    assert res.solve_time == 0.0 or not cliques  # no program ran


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_count_hits_and_used_edges_agree_with_the_reference(semantics):
    ev, conflicts = next((ev, c) for ev, c in instances(semantics)
                         if lazy.count_hits(c, solve_mdta(ev.D)) > 0)
    P = np.asarray(ev.paths)
    N = P.shape[0]
    for phi in itertools.permutations(range(N)):
        phi = np.array(phi)
        xi = [[int(v) for v in P[i, j] if v >= 0] for i, j in enumerate(phi)]
        assert lazy.count_hits(conflicts, phi) == reference.count_collisions(xi, semantics)
        edges = lazy.used_edges(conflicts, phi)
        pairs = {(i, k) for i, k in itertools.combinations(range(N), 2)
                 if reference.collide(xi[i], xi[k], semantics)}
        assert edges == {(i * N + phi[i], k * N + phi[k]) for i, k in pairs}
        assert all(q < r for q, r in edges)


def test_check_paths_refuses_what_is_not_an_integer_n_n_t_array():
    good = np.zeros((3, 3, 4), np.int32)
    assert lazy.check_paths(good, 3) is not None
    for bad in (None, np.zeros((3, 3)), np.zeros((2, 3, 4), np.int32), np.zeros((3, 3, 0), np.int32),
                np.zeros((3, 3, 4), np.float32)):
        with pytest.raises(SolverError) as err:
            lazy.check_paths(bad, 3)
        assert "paths" in str(err.value) and "\n" not in str(err.value)


def grid_instance(rows: int, cols: int, N: int, seed: int):
    """``N`` robots with random distinct starts and goals on a ``rows`` x ``cols`` grid."""
    rng = np.random.default_rng(seed)
    V = rows * cols
    return make_instance(grid(rows, cols), rng.permutation(V)[:N].tolist(),
                         rng.permutation(V)[:N].tolist())


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_reduced_cost_fixing_keeps_the_optimum(semantics, monkeypatch):
    """"lazy-cliques" (its LP, then the restricted program after reduced-cost fixing) reaches
    "lazy"'s optimum (edge rows and MIP rounds over every column) on seeded instances, with
    one allowance or several, and with the rounds of MIPs where the restricted program is
    refused (no budget); on the six-robot ones also the exhaustive optimum.  The restricted
    program runs on some of them (counted)."""
    ran = []
    search = lazy._fixed_search

    def counted(*args):
        out = search(*args)
        ran.append(out[1])
        return out

    monkeypatch.setattr(lazy, "_fixed_search", counted)
    cases = [(3, 4, 6, seed) for seed in range(12)] + [(4, 4, 8, seed) for seed in range(25)] + \
        [(5, 5, 10, seed) for seed in range(25)]
    for rows, cols, N, seed in cases:
        ev = reference_evaluation(grid_instance(rows, cols, N, seed), semantics)
        D, conflicts = np.asarray(ev.D), ev.assignment_conflicts
        want = lazy.solve_lazy(D, conflicts, None)
        assert want.outcome == MctaOutcome.OPTIMAL
        for allowances, budget in (((0, 2, 6, 14, 30), 4_000_000), ((0,), 4_000_000), ((0,), 0)):
            monkeypatch.setattr(lazy, "ALLOWANCES", allowances)
            monkeypatch.setattr(lazy, "FIXED_ENTRIES_BUDGET", budget)
            got = lazy.solve_lazy(D, conflicts, None, ev.paths, parks=semantics == "stay")
            assert got.outcome == MctaOutcome.OPTIMAL, (rows, cols, N, seed)
            assert (got.collisions, got.total) == (want.collisions, want.total), (N, seed)
            assert got.collisions == lazy.count_hits(conflicts, got.phi)
            assert sorted(got.phi.tolist()) == list(range(N))
        if N == 6:
            assert (want.collisions, want.total) == exhaustive(D, reference_conflicts(ev, semantics))
    assert semantics == "vanish" or ran.count(MctaOutcome.OPTIMAL) >= 2, ran


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_the_restricted_program_after_any_lp_is_the_optimum(semantics, monkeypatch):
    """:func:`lazy._fixed_search` from the LP of (B.6) with every clique (integral or not),
    with one allowance and with several, returns "lazy"'s collision-free optimum, or
    ``INFEASIBLE`` where "lazy" finds every assignment colliding (phase 2)."""
    from jaxmrta.assign.highs import new_highs, pass_model

    seen = set()
    cases = [grid_instance(3, 4, 6, s) for s in range(10)] + \
        [grid_instance(4, 4, 8, s) for s in range(15)] + \
        [make_instance(STAR, [1, 2], [0, 3]), make_instance(grid(2, 3), [4, 2], [1, 0])]
    for seed, inst in enumerate(cases):
        ev = reference_evaluation(inst, semantics)
        D, conflicts = np.asarray(ev.D), ev.assignment_conflicts
        N = D.shape[0]
        want = lazy.solve_lazy(D, conflicts, None)
        cliques = Cliques(ev.paths, semantics == "stay")
        reachable = D.reshape(-1) < 2**20
        for allowances in ((0, 2, 6, 14, 30), (0,)):
            monkeypatch.setattr(lazy, "ALLOWANCES", allowances)
            prog = lazy._restricted(D, np.flatnonzero(reachable), cliques.among(reachable))
            h = new_highs(None)
            pass_model(h, dataclasses.replace(prog, integer=np.zeros_like(prog.integer)))
            h.run()
            if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
                assert want.collisions > 0  # the LP proves a collision unavoidable
                seen.add("lp infeasible")
                continue
            phi, outcome, *_ = lazy._fixed_search(h, D, cliques, None, reachable)
            if want.collisions:
                assert outcome == MctaOutcome.INFEASIBLE and phi is None, (N, seed)
                seen.add("infeasible")
            else:
                assert outcome == MctaOutcome.OPTIMAL, (N, seed)
                assert lazy.count_hits(conflicts, phi) == 0
                assert D[np.arange(N), phi].sum() == want.total, (N, seed)
                seen.add("optimal")
    assert "optimal" in seen and seen & {"infeasible", "lp infeasible"}, seen


def test_a_restricted_optimum_above_its_target_is_proven_by_the_larger_program(monkeypatch):
    """A first target below the LP bound (only the LP's support free) makes the restricted
    optimum ``v`` exceed it on some instances: the program over the columns of ``f <= v``
    then looks for a shorter assignment with a new column
    (:func:`~jaxmrta.assign.programs.beyond`, without HiGHS's heuristics), and the result is
    still "lazy"'s optimum."""
    from jaxmrta.assign import highs, programs

    calls, runs = [], []

    def counted(*args):
        calls.append(args[2])
        return programs.beyond(*args)

    def run(prog, remaining, *rest, heuristics=True):
        # The programs of a shorter assignment (two rows appended) run without heuristics.
        runs.append((prog.row_lo[-2:].tolist() == [1.0, -np.inf], heuristics))
        return highs.run(prog, remaining, *rest, heuristics=heuristics)

    monkeypatch.setattr(lazy, "beyond", counted)
    monkeypatch.setattr(lazy, "run_program", run)
    monkeypatch.setattr(lazy, "ALLOWANCES", (-3, 0, 2, 6))
    for semantics in ("vanish", "stay"):
        for seed in range(25):
            ev = reference_evaluation(grid_instance(4, 4, 8, seed), semantics)
            D, conflicts = np.asarray(ev.D), ev.assignment_conflicts
            want = lazy.solve_lazy(D, conflicts, None)
            got = lazy.solve_lazy(D, conflicts, None, ev.paths, parks=semantics == "stay")
            assert got.outcome == MctaOutcome.OPTIMAL
            assert (got.collisions, got.total) == (want.collisions, want.total), seed
            assert got.collisions == lazy.count_hits(conflicts, got.phi)
    assert calls
    assert all(shorter != heuristics for shorter, heuristics in runs)
    assert sum(shorter for shorter, _ in runs) == len(calls)


def test_after_an_optimum_above_its_target_the_next_allowance_comes_first(monkeypatch):
    """Fine allowances: after a restricted optimum ``v`` above its target plus one, the next
    program is the next allowance's (its columns fewer than those of ``f <= v - 1``) with the
    bound ``v - 1`` and a column outside the last program, so that one search may solve
    several programs of a shorter assignment; the result is still "lazy"'s optimum."""
    from jaxmrta.assign import programs

    per_search = []
    search = lazy._fixed_search

    def counted(*args):
        per_search.append(0)
        return search(*args)

    def shorter(prog, new, bound):
        per_search[-1] += 1
        return programs.beyond(prog, new, bound)

    monkeypatch.setattr(lazy, "_fixed_search", counted)
    monkeypatch.setattr(lazy, "beyond", shorter)
    monkeypatch.setattr(lazy, "ALLOWANCES", (-3, -2, -1, 0, 1, 2, 4, 6))
    for semantics, _, seed, ev in grid_cases():
        D, conflicts = np.asarray(ev.D), ev.assignment_conflicts
        want = lazy.solve_lazy(D, conflicts, None)
        got = lazy.solve_lazy(D, conflicts, None, ev.paths, parks=semantics == "stay")
        assert got.outcome == MctaOutcome.OPTIMAL
        assert (got.collisions, got.total) == (want.collisions, want.total), (semantics, seed)
    assert max(per_search) >= 2, per_search


def grid_cases():
    """``(semantics, N, seed, evaluation)`` of 25 seeded instances of 8 robots on a 4x4 grid
    and 25 of 10 on a 5x5 grid, under both semantics."""
    for semantics in ("vanish", "stay"):
        for rows, N, seed in [(4, 8, s) for s in range(25)] + [(5, 10, s) for s in range(25)]:
            yield semantics, N, seed, reference_evaluation(grid_instance(rows, rows, N, seed),
                                                           semantics)


def stopping(when):
    """``(run, calls)``: ``run`` solves each program with HiGHS (as ``lazy.run_program``) and
    appends how it ended to ``calls``; where ``when(calls, solution)`` gives a solution or
    ``None`` instead of ``False`` it answers ``TIME_LIMIT`` with that."""
    from jaxmrta.assign import highs

    calls = []

    def run(prog, remaining, *rest, **options):
        out = highs.run(prog, remaining, *rest, **options)
        calls.append(out[1])
        y = when(calls, out[0])
        return out if y is False else (y, MctaOutcome.TIME_LIMIT, *out[2:])

    return run, calls


@pytest.mark.parametrize("stop_at", [1, 2], ids=["first program", "after an optimum"])
def test_a_restricted_program_stopped_at_its_limit_keeps_its_collision_free_solution(
        stop_at, monkeypatch, tmp_path):
    """Phase 1 stopped by the time limit in the ``stop_at``-th restricted program (the first,
    with the incumbent it had; or the larger one after a restricted optimum above its target,
    with none) returns ``TIME_LIMIT`` with a collision-free assignment, not MDTA's, and a
    finite gap whose bound holds: ``total - gap * total`` (the rounded-up LP value) is at most
    the proven optimum; ``OPTIMAL`` where that assignment meets the bound.  On small room maps
    (tests/test_unavoidable.py's), where the optimum may lie above the LP's bound."""
    from test_unavoidable import rooms

    from jaxmrta import evaluate
    from jaxmrta.assign import highs

    monkeypatch.setattr(lazy, "ALLOWANCES", (-3, 0, 2, 6))
    stopped = proven = 0
    for (N, seed), semantics in itertools.product(itertools.product((30, 40), range(4)),
                                                  ("vanish", "stay")):
        inst = rooms(tmp_path, 4, N, seed)
        ev = evaluate(inst.roadmap, inst.starts, inst.goals, semantics)
        D, conflicts, parks = np.asarray(ev.D), ev.assignment_conflicts, semantics == "stay"
        want = lazy.solve_lazy(D, conflicts, None, ev.paths, parks)
        run, calls = stopping(lambda calls, y: len(calls) >= stop_at and
                              (y if stop_at == 1 else None))
        monkeypatch.setattr(lazy, "run_program", run)
        got = lazy.solve_lazy(D, conflicts, None, ev.paths, parks)
        monkeypatch.setattr(lazy, "run_program", highs.run)
        if want.collisions or len(calls) < stop_at or calls[0] != MctaOutcome.OPTIMAL:
            continue  # no restricted program, phase 2, or too few to stop the second
        assert got.collisions == lazy.count_hits(conflicts, got.phi) == 0, seed
        assert sorted(got.phi.tolist()) == list(range(N))
        if got.outcome == MctaOutcome.OPTIMAL:  # its incumbent meets the bound: proven
            assert (got.total, got.mip_gap) == (want.total, 0.0), seed
            proven += 1
            continue
        stopped += 1
        assert got.outcome == MctaOutcome.TIME_LIMIT, seed
        assert got.total >= want.total
        assert 0 < got.mip_gap < 1
        assert got.total - got.mip_gap * got.total <= want.total + 1e-6, seed
    assert stopped >= 2 and proven >= 2, (stopped, proven)


def test_on_better_hears_each_better_assignment_before_the_end(monkeypatch):
    """``on_better`` hears a restricted optimum not yet proven (a first target below the LP
    bound makes some) at once: each assignment it hears is a collision-free permutation,
    shorter than the one before, and none shorter than the optimum returned."""
    monkeypatch.setattr(lazy, "ALLOWANCES", (-3, 0, 2, 6))
    heard_on = 0
    for semantics, N, seed, ev in grid_cases():
        D, conflicts = np.asarray(ev.D), ev.assignment_conflicts
        heard = []
        got = lazy.solve_lazy(D, conflicts, None, ev.paths, parks=semantics == "stay",
                              on_better=lambda phi, heard=heard: heard.append(phi.copy()))
        assert got.outcome == MctaOutcome.OPTIMAL
        totals = [int(D[np.arange(N), phi].sum()) for phi in heard]
        assert all(lazy.count_hits(conflicts, phi) == 0 for phi in heard), seed
        assert all(sorted(phi.tolist()) == list(range(N)) for phi in heard)
        assert totals == sorted(set(totals), reverse=True)
        assert all(t >= got.total for t in totals)
        heard_on += bool(heard)
    assert heard_on >= 2, heard_on


def test_the_programs_that_end_raise_the_bound_a_time_limit_reports(monkeypatch):
    """Stopped at a later program, :func:`lazy._fixed_search` still proves what the programs
    before it did: its ``floor`` is one more than the target of the last program that ended
    infeasible or with an optimum above the target plus one (the first program's, ``ceil(z)
    - 3``, when stopped at the second), at most the optimum; an optimum of the target plus
    one is proven by its own program; and ``solve_lazy``'s gap at a time limit counts from
    the floor where it exceeds the rounded-up LP bound (an assignment at the floor is then
    ``OPTIMAL``)."""
    from jaxmrta.assign import highs
    from jaxmrta.assign.highs import new_highs, pass_model

    def search(D, cliques, reachable, stop_at=None):
        """``(outcome, floor, programs, ceil z)`` of a search from the LP with every clique,
        its ``stop_at``-th program stopped at the time limit with no solution."""
        prog = lazy._restricted(D, np.flatnonzero(reachable), cliques.among(reachable))
        h = new_highs(None)
        pass_model(h, dataclasses.replace(prog, integer=np.zeros_like(prog.integer)))
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return None, None, 0, None
        calls = []

        def run(prog, remaining, *rest, **options):
            calls.append(prog)
            if len(calls) == stop_at:
                return None, MctaOutcome.TIME_LIMIT, math.inf, math.inf, 0.0, 0.0
            return highs.run(prog, remaining, *rest, **options)

        monkeypatch.setattr(lazy, "run_program", run)
        _, outcome, *_, floor = lazy._fixed_search(h, D, cliques, None, reachable)
        monkeypatch.setattr(lazy, "run_program", highs.run)
        return outcome, floor, len(calls), math.ceil(h.getInfo().objective_function_value - 1e-6)

    monkeypatch.setattr(lazy, "ALLOWANCES", (-3, 0, 2, 6))
    later = 0
    for semantics, N, seed, ev in grid_cases():
        D, conflicts = np.asarray(ev.D), ev.assignment_conflicts
        want = lazy.solve_lazy(D, conflicts, None)
        if want.collisions:
            continue
        cliques = Cliques(ev.paths, semantics == "stay")
        reachable = D.reshape(-1) < 2**20
        outcome, floor, n, z = search(D, cliques, reachable)
        assert outcome in (None, MctaOutcome.OPTIMAL)
        if n < 2:
            continue
        later += 1
        assert floor <= want.total, (semantics, N, seed)
        outcome, floor, _, _ = search(D, cliques, reachable, stop_at=2)
        assert (outcome, floor) == (MctaOutcome.TIME_LIMIT, z - 2), (semantics, N, seed)
        outcome, floor, _, _ = search(D, cliques, reachable, stop_at=n)
        assert outcome == MctaOutcome.TIME_LIMIT and floor <= want.total, (semantics, N, seed)
    assert later >= 5, later

    # The one of 400 seeded grid instances whose optimum (27) exceeds the rounded-up LP bound.
    monkeypatch.setattr(lazy, "ALLOWANCES", (0, 2, 6, 14, 30))
    ev = reference_evaluation(grid_instance(7, 7, 20, 21), "stay")
    D, conflicts = np.asarray(ev.D), ev.assignment_conflicts
    want = lazy.solve_lazy(D, conflicts, None)
    assert (want.collisions, want.total) == (0, 27)
    cliques = Cliques(ev.paths, parks=True)
    reachable = D.reshape(-1) < 2**20
    outcome, floor, n, z = search(D, cliques, reachable)
    # The first program (target 26) gives 27: proven at once, no program of f <= 26.
    assert (outcome, floor, n, z) == (MctaOutcome.OPTIMAL, -math.inf, 1, 26)
    search_fixed = lazy._fixed_search
    for floor in (-math.inf, 27):
        def stopped(*args, floor=floor):
            phi, _, *times, _ = search_fixed(*args)
            return phi, MctaOutcome.TIME_LIMIT, *times, floor

        monkeypatch.setattr(lazy, "_fixed_search", stopped)
        got = lazy.solve_lazy(D, conflicts, None, ev.paths, parks=True)
        # At the floor 27 the assignment meets the bound: proven when the limit came.
        assert (got.outcome, got.collisions, got.total) == (
            MctaOutcome.OPTIMAL if floor == 27 else MctaOutcome.TIME_LIMIT, 0, 27)
        assert got.mip_gap == pytest.approx(0.0 if floor == 27 else 1 / 27)


def test_an_incumbent_at_the_floor_is_the_optimum(monkeypatch):
    """A program stopped at its limit with an incumbent whose distance meets the floor proven
    by the programs before it (the first target, ``ceil(z) - 1``, ended infeasible) is the
    optimum: ``OPTIMAL``, "lazy"'s distance, collision-free."""
    from jaxmrta.assign import highs

    monkeypatch.setattr(lazy, "ALLOWANCES", (-1, 0, 2, 6))
    proven = 0
    for semantics, N, seed, ev in grid_cases():
        D, conflicts = np.asarray(ev.D), ev.assignment_conflicts
        want = lazy.solve_lazy(D, conflicts, None)
        run, calls = stopping(lambda calls, y: len(calls) == 2 and y is not None and
                              calls[0] == MctaOutcome.INFEASIBLE and y)
        monkeypatch.setattr(lazy, "run_program", run)
        got = lazy.solve_lazy(D, conflicts, None, ev.paths, parks=semantics == "stay")
        monkeypatch.setattr(lazy, "run_program", highs.run)
        if want.collisions or calls[:1] != [MctaOutcome.INFEASIBLE] or len(calls) < 2:
            continue
        proven += 1
        assert got.outcome == MctaOutcome.OPTIMAL, (semantics, N, seed)
        assert (got.collisions, got.total) == (0, want.total), (semantics, N, seed)
    assert proven >= 2, proven
