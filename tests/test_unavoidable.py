"""assign/unavoidable.py: the unavoidable sets collide under every assignment, the program of
step 3 admits exactly the assignments meeting their bound, and phase 2 of "lazy-cliques"
reaches the exhaustive optimum (fewest collisions, then least distance) where a collision is
unavoidable."""

import dataclasses
import functools
import itertools

import highspy
import numpy as np
import pytest
from test_lazy import exhaustive, reference_conflicts

from jaxmrta import make_instance
from jaxmrta.assign import lazy, unavoidable
from jaxmrta.assign.cliques import Cliques
from jaxmrta.assign.highs import new_highs, pass_model
from jaxmrta.inputs.gridmap import from_movingai
from jaxmrta.inputs.roadmap import from_edges
from jaxmrta.status import MctaOutcome
from jaxmrta.testing import reference_evaluation


def dense(seed: int):
    """Four or five robots on a random tree of eight vertices (one path between any two
    vertices: collisions are often unavoidable)."""
    rng = np.random.default_rng(seed)
    V, N = 8, 4 + seed % 2
    edges = [(int(rng.integers(v)), v) for v in range(1, V)]
    return make_instance(from_edges(V, edges), rng.permutation(V)[:N].tolist(),
                         rng.permutation(V)[:N].tolist())


@functools.cache
def unavoidable_cases(semantics: str) -> tuple:
    """``(evaluation, conflicts, optimum)`` of seeded dense instances where every assignment
    collides (the exhaustive optimum has a collision)."""
    out = []
    for seed in range(60):
        ev = reference_evaluation(dense(seed), semantics)
        conflicts = reference_conflicts(ev, semantics)
        best = exhaustive(np.asarray(ev.D), conflicts)
        if best[0] > 0:
            out.append((ev, conflicts, best))
        if len(out) == 8:
            break
    assert len(out) >= 4
    return tuple(out)


def proofs_of_search(monkeypatch) -> list:
    """A list that collects, from now on, whether each :func:`unavoidable.search` proved its
    optimum."""
    proven = []
    search = unavoidable.search

    def counted(*args):
        out = search(*args)
        proven.append(out.proven)
        return out

    monkeypatch.setattr(unavoidable, "search", counted)
    return proven


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_phase_2_reaches_the_exhaustive_optimum(semantics, monkeypatch):
    proven = proofs_of_search(monkeypatch)
    for ev, conflicts, best in unavoidable_cases(semantics):
        D = np.asarray(ev.D)
        res = lazy.solve_lazy(D, conflicts, None, ev.paths, parks=semantics == "stay")
        assert res.outcome == MctaOutcome.OPTIMAL
        assert (res.collisions, res.total) == best
        assert res.collisions == lazy.count_hits(conflicts, res.phi)
        assert sorted(res.phi.tolist()) == list(range(len(D)))
        plain = lazy.solve_lazy(D, conflicts, None)  # "lazy": edge rows, its own phase 2
        assert (plain.collisions, plain.total) == best
    assert any(proven), proven


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_each_unavoidable_set_collides_under_every_assignment(semantics):
    seen = 0
    for ev, conflicts, best in unavoidable_cases(semantics):
        D = np.asarray(ev.D)
        N = D.shape[0]
        cliques = Cliques(ev.paths, semantics == "stay")
        sets = unavoidable.unavoidable_sets(D, cliques, D.reshape(-1) < 2**20, None)
        assert len(sets) <= best[0]
        members = [int(i) for S in sets for i in S]
        assert len(members) == len(set(members))  # disjoint
        for S in sets:
            seen += 1
            for goals in itertools.permutations(range(N), len(S)):
                phi = np.arange(N)  # the other robots do not matter: only pairs inside S
                phi[S] = goals
                inside = conflicts(phi)[np.ix_(S, S)]
                assert inside.any(), (S.tolist(), goals)
    assert seen > 0


def test_the_tight_program_admits_exactly_the_assignments_meeting_the_bound():
    """With ``phi`` fixed, the program of step 3 is feasible exactly when ``h(phi)`` equals
    the number of unavoidable sets, and its objective is then ``f(phi)``."""
    seen = set()
    for semantics in ("vanish", "stay"):
        for ev, conflicts, _ in unavoidable_cases(semantics):
            D = np.asarray(ev.D)
            N = D.shape[0]
            cliques = Cliques(ev.paths, semantics == "stay")
            free = D.reshape(-1) < 2**20
            sets = unavoidable.unavoidable_sets(D, cliques, free, None)
            if not sets:
                continue
            cols = np.flatnonzero(free)
            prog = unavoidable.tight_program(D, cols, cliques.among(free), sets)
            for phi in itertools.permutations(range(N)):
                phi = np.array(phi)
                fixed = np.isin(cols, np.arange(N) * N + phi).astype(np.float64)
                lo, hi = prog.col_lo.copy(), prog.col_hi.copy()
                lo[:len(cols)] = hi[:len(cols)] = fixed
                h = new_highs(None)
                pass_model(h, dataclasses.replace(prog, col_lo=lo, col_hi=hi))
                h.run()
                meets = lazy.count_hits(conflicts, phi) == len(sets)
                seen.add(meets)
                if meets:
                    assert h.getModelStatus() == highspy.HighsModelStatus.kOptimal
                    assert round(h.getInfo().objective_function_value) == D[np.arange(N), phi].sum()
                else:
                    assert h.getModelStatus() == highspy.HighsModelStatus.kInfeasible
    assert seen == {True, False}


def test_beyond_keeps_the_solutions_with_a_new_column_within_the_bound():
    """``beyond``'s optimum over a 3 x 3 assignment program is the least cost of the
    assignments that use a marked column and cost at most the bound (infeasible: none)."""
    from jaxmrta.assign.highs import run
    from jaxmrta.assign.programs import beyond, packing

    rng = np.random.default_rng(0)
    for _ in range(20):
        D = rng.integers(1, 9, (3, 3))
        prog = packing(D, np.zeros((0, 2), dtype=np.int64))
        new = rng.random(9) < 0.3
        bound = int(rng.integers(6, 20))
        costs = [int(D[np.arange(3), p].sum()) for p in itertools.permutations(range(3))
                 if new[np.arange(3) * 3 + np.array(p)].any()]
        costs = [c for c in costs if c <= bound]
        _, code, obj, *_ = run(beyond(prog, new, bound), None)
        if costs:
            assert code == MctaOutcome.OPTIMAL and round(obj) == min(costs)
        else:
            assert code == MctaOutcome.INFEASIBLE


def cyclic(seed: int):
    """Six to eight robots on a random tree of 14 vertices with up to three chords."""
    rng = np.random.default_rng(1000 + seed)
    V, N = 14, 6 + seed % 3
    edges = [(int(rng.integers(v)), v) for v in range(1, V)] + \
        [(int(rng.integers(V)), int(rng.integers(V))) for _ in range(3)]
    edges = sorted({(min(a, b), max(a, b)) for a, b in edges if a != b})
    return make_instance(from_edges(V, edges), rng.permutation(V)[:N].tolist(),
                         rng.permutation(V)[:N].tolist())


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_phase_2_reaches_lazys_optimum_on_larger_instances(semantics, monkeypatch):
    """"lazy-cliques" (the unavoidable sets and the program of the assignments meeting their
    bound) and "lazy" (edge rows, its own penalty rounds) reach the same (collisions,
    distance) on 25 seeded instances of six to eight robots; phase 2's program proves some."""
    proven = proofs_of_search(monkeypatch)
    for seed in range(25):
        ev = reference_evaluation(cyclic(seed), semantics)
        D, conflicts = np.asarray(ev.D), ev.assignment_conflicts
        want = lazy.solve_lazy(D, conflicts, None)
        got = lazy.solve_lazy(D, conflicts, None, ev.paths, parks=semantics == "stay")
        assert got.outcome == want.outcome == MctaOutcome.OPTIMAL
        assert (got.collisions, got.total) == (want.collisions, want.total), seed
        assert got.collisions == lazy.count_hits(conflicts, got.phi)
    assert any(proven), proven


def rooms(folder, k: int, N: int, seed: int):
    """``N`` robots on ``k`` x ``k`` rooms of 3 x 3 cells (room-32-32-4 in small, written as a
    MovingAI map in ``folder`` and read back), each room joined to its right and lower
    neighbour by a one-cell door at a seeded place, with seeded distinct starts and goals."""
    rng = np.random.default_rng(seed)
    n = 4 * k + 1
    cells = np.full((n, n), ".")
    cells[::4, :] = cells[:, ::4] = "@"
    for r, c in itertools.product(range(k), range(k)):
        if c + 1 < k:
            cells[4 * r + 1 + rng.integers(3), 4 * (c + 1)] = "."
        if r + 1 < k:
            cells[4 * (r + 1), 4 * c + 1 + rng.integers(3)] = "."
    path = folder / f"rooms-{k}-{seed}.map"
    path.write_text(f"type octile\nheight {n}\nwidth {n}\nmap\n" +
                    "".join("".join(row) + "\n" for row in cells))
    roadmap = from_movingai(path)
    rng = np.random.default_rng(seed)
    V = roadmap.n_vertices
    return make_instance(roadmap, rng.permutation(V)[:N].tolist(), rng.permutation(V)[:N].tolist())


def test_after_an_optimum_above_its_target_the_next_allowance_comes_first(tmp_path, monkeypatch):
    """Phase 2 with fine allowances on 20 seeded room maps of 50 robots under "stay": after an
    optimum ``v`` above its target plus one the next allowance's program comes first, with
    the bound ``v - 1`` and a column outside the last program, so that one search solves
    several programs of a shorter assignment; the result is the (collisions, distance) of
    the default allowances, every search proven."""
    from jaxmrta import evaluate
    from jaxmrta.assign import programs

    per_search, proven = [], []
    search = unavoidable.search

    def counted(*args):
        per_search.append(0)
        out = search(*args)
        proven.append(out.proven)
        return out

    def shorter(prog, new, bound):
        per_search[-1] += 1
        return programs.beyond(prog, new, bound)

    monkeypatch.setattr(unavoidable, "search", counted)
    monkeypatch.setattr(unavoidable, "beyond", shorter)
    default = unavoidable.ALLOWANCES
    for seed in range(20):
        inst = rooms(tmp_path, 4, 50, seed)
        ev = evaluate(inst.roadmap, inst.starts, inst.goals, "stay")
        D, conflicts = np.asarray(ev.D), ev.assignment_conflicts
        got = {}
        for allowances in ((-3, -2, -1, 0, 1, 2, 4, 6), default):
            monkeypatch.setattr(unavoidable, "ALLOWANCES", allowances)
            res = lazy.solve_lazy(D, conflicts, None, ev.paths, parks=True)
            assert res.outcome == MctaOutcome.OPTIMAL
            assert res.collisions == lazy.count_hits(conflicts, res.phi)
            got[allowances] = (res.collisions, res.total)
        assert len(set(got.values())) == 1, (seed, got)
    assert max(per_search) >= 2 and all(proven), (per_search, proven)
