"""MCTA specifics: the lexicographic objective, infeasibility, time limits, size refusal."""

import numpy as np
import pytest

from jaxmrta import SolverError, make_instance
from jaxmrta.assign import programs, solve_mcta, solve_mdta
from jaxmrta.assign.mcta import FORMULATIONS, PRODUCT_MAX_N, occupancy_cliques
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.status import MctaOutcome
from jaxmrta.testing import reference_evaluation


def star_instance():
    """Centre 0, leaves 1, 2, 3; robots on leaves 1 and 2; goals at the centre and leaf 3."""
    rm = from_edges(4, [(0, 1), (0, 2), (0, 3)], [[0, 0], [-1, 0], [1, 0], [0, 1]])
    return make_instance(rm, [1, 2], [0, 3])


def figure_b1_instance():
    """Figure B.1's situation on a 2x3 grid: both assignments collide at the first move."""
    return make_instance(grid(2, 3), [4, 2], [1, 0])


@pytest.mark.parametrize("formulation",
                         ["lazy", "lazy-cliques", "adjacency", "incidence", "product"])
def test_unavoidable_collision_is_minimized_not_refused(formulation):
    ev = reference_evaluation(star_instance())
    r = solve_mcta(ev.D, ev.A, formulation=formulation, paths=ev.paths)
    assert r.outcome == MctaOutcome.OPTIMAL and r.collisions == 1
    # Among the 1-collision assignments (both), the shorter total: 1 + 2 = 3 either way.
    assert r.total == 3


@pytest.mark.parametrize("instance", [star_instance, figure_b1_instance])
def test_conflict_free_reports_infeasible(instance):
    ev = reference_evaluation(instance())
    r = solve_mcta(ev.D, ev.A, formulation="conflict-free")
    assert r.outcome == MctaOutcome.INFEASIBLE
    assert sorted(r.phi.tolist()) == [0, 1]  # still an assignment (MDTA's)


def test_lexicographic_fewest_collisions_first():
    """MCTA takes a longer assignment over a shorter colliding one."""
    for seed in range(40):
        rng = np.random.default_rng(seed)
        inst = make_instance(grid(3, 4), rng.permutation(12)[:5].tolist(),
                             rng.permutation(12)[:5].tolist())
        ev = reference_evaluation(inst)
        mdta = solve_mdta(ev.D)
        from jaxmrta.assign import count_conflicts, total_distance

        r = solve_mcta(ev.D, ev.A)
        assert r.collisions <= count_conflicts(ev.A, mdta)
        assert r.total >= total_distance(ev.D, mdta)
        if count_conflicts(ev.A, mdta) == 0:
            assert r.rounds == 0 and r.total == total_distance(ev.D, mdta)


def test_product_refused_for_large_n():
    N = PRODUCT_MAX_N + 1
    D = np.ones((N, N), dtype=np.int32)
    A = np.zeros((N, N, N, N), dtype=bool)
    with pytest.raises(SolverError, match="product"):
        solve_mcta(D, A, formulation="product")


def test_unknown_formulation():
    ev = reference_evaluation(star_instance())
    with pytest.raises(SolverError, match="lazy, adjacency"):
        solve_mcta(ev.D, ev.A, formulation="quadratic")


def test_a_full_graph_program_above_its_budget_is_refused_in_one_line_before_it_is_built(
        monkeypatch):
    import jaxmrta.assign.mcta as mcta

    ev = reference_evaluation(star_instance())
    N = ev.D.shape[0]
    pairs = int(np.asarray(ev.A).sum())
    built = []
    for name in ("build_adjacency", "build_incidence", "build_product", "build_conflict_free"):
        monkeypatch.setattr(mcta, name, lambda *a, **k: built.append(1))
    for formulation in ("adjacency", "incidence", "product", "conflict-free"):
        need = programs.program_nonzeros(formulation, N, pairs)
        monkeypatch.setattr(mcta, "FULL_PROGRAM_NONZEROS", need - 1)
        with pytest.raises(SolverError, match=rf"{formulation}.*{need:,} nonzeros") as err:
            solve_mcta(ev.D, ev.A, formulation=formulation)
        assert "\n" not in str(err.value) and "lazy-cliques" in str(err.value)
    assert not built
    monkeypatch.undo()
    monkeypatch.setattr(mcta, "FULL_PROGRAM_NONZEROS",
                        programs.program_nonzeros("adjacency", N, pairs))
    assert solve_mcta(ev.D, ev.A, formulation="adjacency").outcome == MctaOutcome.OPTIMAL


def test_the_stage_refuses_a_program_too_large_before_it_unpacks_the_conflict_graph(
        monkeypatch):
    """``solve`` counts the program from the packed graph (:func:`jaxmrta.types.count_bits`)
    and refuses it in one line without unpacking ``A``; one nonzero more and it runs."""
    import jaxmrta.assign.mcta as mcta
    from jaxmrta import solve
    from jaxmrta.types import Evaluation

    inst = figure_b1_instance()
    pairs = int(np.asarray(reference_evaluation(inst).A).sum())
    assert pairs > 0
    need = programs.program_nonzeros("incidence", 2, pairs)
    real = Evaluation.A
    unpacked = []
    monkeypatch.setattr(Evaluation, "A", property(lambda ev: unpacked.append(1) or real.fget(ev)))
    monkeypatch.setattr(mcta, "FULL_PROGRAM_NONZEROS", need - 1)
    for method in ("mcta", "mcta+gm"):
        with pytest.raises(SolverError, match=rf"'incidence'.*{need:,} nonzeros") as err:
            solve(inst, method, formulation="incidence")
        assert "\n" not in str(err.value)
    assert not unpacked
    monkeypatch.setattr(mcta, "FULL_PROGRAM_NONZEROS", need)
    assert solve(inst, "mcta", formulation="incidence").stats["mcta_status"] == "optimal"
    assert unpacked


@pytest.mark.parametrize("seed", range(6))
def test_count_bits_counts_the_nonzeros_of_the_graph(seed):
    from jaxmrta.types import count_bits, pack_bits

    rng = np.random.default_rng(seed)
    N = int(rng.integers(1, 12))
    A = rng.random((N, N, N, N)) < rng.random()
    assert count_bits(pack_bits(A)) == int(A.sum())
    assert count_bits(pack_bits(A[None])) == int(A.sum())


@pytest.mark.parametrize("formulation", ["adjacency", "incidence", "conflict-free"])
def test_a_program_built_after_the_deadline_is_not_passed_to_highs(monkeypatch, formulation):
    """A fake slow build: the deadline passes while the program is built, so HiGHS (which
    passes and presolves a program before it reads its limit) is never started."""
    import time

    import jaxmrta.assign.mcta as mcta

    ev = reference_evaluation(figure_b1_instance())
    name = "build_" + formulation.replace("-", "_")
    real = getattr(mcta, name)

    def slow(*args):
        time.sleep(0.2)
        return real(*args)

    started = []
    monkeypatch.setattr(mcta, name, slow)
    monkeypatch.setattr(mcta, "run_program", lambda *a, **k: started.append(1))
    r = solve_mcta(ev.D, ev.A, formulation=formulation, time_limit=0.05)
    assert not started
    assert r.outcome == MctaOutcome.TIME_LIMIT and r.mip_gap == np.inf
    assert r.phi.tolist() == solve_mdta(ev.D).tolist()


def test_an_unknown_formulation_is_refused_before_any_work(monkeypatch):
    """The method's stage refuses it before its inputs are computed (an unknown name is not
    lazy, so it would otherwise compute the whole conflict graph first)."""
    import jaxmrta.methods.registry as registry
    from jaxmrta import solve
    from jaxmrta.methods.assignment import MCTA

    computed = []
    monkeypatch.setattr(registry, "trajectory_source", lambda *a, **k: computed.append(1))
    inst = star_instance()
    for method in ("mcta", "mcta+gm"):
        with pytest.raises(SolverError, match="unknown MCTA formulation 'quadratic'") as err:
            solve(inst, method, formulation="quadratic")
        assert "\n" not in str(err.value)
    with pytest.raises(SolverError, match="unknown MCTA formulation 'quadratic'"):
        MCTA(formulation="quadratic").needs({})
    assert not computed


def test_time_limit_returns_an_assignment_with_status():
    rng = np.random.default_rng(5)
    inst = make_instance(grid(6, 6), rng.permutation(36)[:14].tolist(),
                         rng.permutation(36)[:14].tolist())
    ev = reference_evaluation(inst)
    for formulation in ("adjacency", "lazy", "lazy-cliques"):
        r = solve_mcta(ev.D, ev.A, formulation=formulation, time_limit=0.01, paths=ev.paths)
        assert r.outcome in (MctaOutcome.TIME_LIMIT, MctaOutcome.OPTIMAL)
        assert sorted(r.phi.tolist()) == list(range(14))
        if r.outcome == "time_limit":
            assert r.mip_gap > 0
        assert r.solve_time < 1.0


def test_unreachable_goals_are_never_assigned():
    # Two components: {0, 1} and {2, 3}; robot 0 can only reach goal 0, robot 1 only goal 1.
    rm = from_edges(4, [(0, 1), (2, 3)])
    inst = make_instance(rm, [0, 2], [1, 3])
    ev = reference_evaluation(inst)
    for formulation in FORMULATIONS:
        r = solve_mcta(ev.D, ev.A, formulation=formulation, paths=ev.paths)
        assert r.phi.tolist() == [0, 1] and r.total == 2


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_occupancy_cliques_are_cliques(semantics):
    """Every two trajectories of a clique of "lazy-cliques" collide (A) or share a robot or
    a goal, so the row sum <= 1 holds for every collision-free assignment; every pair of
    trajectories of different robots and goals at one vertex at one time is in some clique,
    and no clique is of one robot or one goal alone."""
    for seed in range(30):
        rng = np.random.default_rng(seed)
        inst = make_instance(grid(4, 5), rng.permutation(20)[:6].tolist(),
                             rng.permutation(20)[:6].tolist())
        ev = reference_evaluation(inst, semantics)
        N = ev.D.shape[0]
        A = np.asarray(ev.A).reshape(N * N, N * N)
        members, starts = occupancy_cliques(ev.paths)
        assert len(starts) > 1
        together = np.zeros_like(A)
        for c in range(len(starts) - 1):
            q = members[starts[c]:starts[c + 1]]
            assert len(q) == len(np.unique(q)) >= 2
            i, j = np.divmod(q, N)
            same = (i[:, None] == i[None, :]) | (j[:, None] == j[None, :])
            assert (A[q[:, None], q[None, :]] | same).all(), (seed, c)
            assert len(np.unique(i)) > 1 and len(np.unique(j)) > 1
            together[q[:, None], q[None, :]] = True
        P = ev.paths.reshape(N * N, -1)
        for t in range(P.shape[1]):
            for v in np.unique(P[:, t][P[:, t] >= 0]):
                q = np.flatnonzero(P[:, t] == v)
                i, j = np.divmod(q, N)
                apart = (i[:, None] != i[None, :]) & (j[:, None] != j[None, :])
                assert together[q[:, None], q[None, :]][apart].all()


def test_lazy_cliques_same_optimum_as_lazy():
    """On 10x10, N = 30 deployments (the kernels' evaluation), both lazy formulations reach
    the same (collisions, distance), from the conflict graph or from ``conflicts``."""
    from jaxmrta import evaluate, sample_deployments

    rm = grid(10, 10)
    S, G = sample_deployments(3, rm, 30, 6)
    ev = evaluate(rm, S, G)
    for b in range(6):
        e = ev[b]
        lazy = solve_mcta(e.D, e.A)
        fast = solve_mcta(e.D, formulation="lazy-cliques", paths=e.paths,
                          conflicts=e.assignment_conflicts)
        assert fast.outcome == lazy.outcome == MctaOutcome.OPTIMAL
        assert fast.formulation == "lazy-cliques" and lazy.formulation == "lazy"
        assert (fast.collisions, fast.total) == (lazy.collisions, lazy.total), b
        assert fast.collisions == len(np.nonzero(np.triu(e.assignment_conflicts(fast.phi), 1))[0])


def test_lazy_cliques_needs_paths():
    ev = reference_evaluation(star_instance())
    with pytest.raises(SolverError, match="paths"):
        solve_mcta(ev.D, ev.A, formulation="lazy-cliques")
    with pytest.raises(SolverError, match="paths"):
        solve_mcta(ev.D, ev.A, formulation="lazy-cliques", paths=ev.paths[0])


def test_default_formulation_is_lazy_cliques_and_lazy_above_the_table_budget(monkeypatch):
    """``None`` runs ``"lazy-cliques"`` given the trajectories (``"lazy"`` without them), and
    ``"lazy-cliques"`` runs as ``"lazy"`` above the trajectory table's budget."""
    import jaxmrta.assign.mcta as mcta

    ev = reference_evaluation(star_instance())
    assert mcta.DEFAULT_FORMULATION == "lazy-cliques"
    assert solve_mcta(ev.D, ev.A, paths=ev.paths).formulation == "lazy-cliques"
    assert solve_mcta(ev.D, ev.A).formulation == "lazy"
    assert mcta.default_formulation(ev.D) == "lazy-cliques"
    assert mcta.default_formulation(ev.D, "adjacency") == "adjacency"
    N, T1 = ev.D.shape[0], int(ev.D.max()) + 1
    monkeypatch.setattr(mcta, "CLIQUE_TABLE_BUDGET", 4 * N * N * T1)
    assert mcta.default_formulation(ev.D) == "lazy-cliques"
    monkeypatch.setattr(mcta, "CLIQUE_TABLE_BUDGET", 4 * N * N * T1 - 1)
    assert mcta.default_formulation(ev.D) == mcta.default_formulation(ev.D, "lazy-cliques") \
        == "lazy"


def test_mcta_above_its_size_is_refused_in_one_line_before_any_work(monkeypatch):
    """Above ``MAX_N`` robots the MCTA methods say so at once (no distance table is
    computed), in one line; the CLI exits 2 with it."""
    import jaxmrta.assign.mcta as mcta
    import jaxmrta.methods.registry as registry
    from jaxmrta import solve

    computed = []
    monkeypatch.setattr(registry, "goal_tables", lambda *a, **k: computed.append(1))
    monkeypatch.setattr(mcta, "MAX_N", 1)
    inst = star_instance()
    for method in ("mcta", "mcta+gm"):
        with pytest.raises(SolverError, match=r"MCTA takes at most 1 robots \(got N = 2") as err:
            solve(inst, method, time_limit=5)
        assert "\n" not in str(err.value) and "mdta+gm" in str(err.value)
    ev = reference_evaluation(inst)
    with pytest.raises(SolverError, match="at most 1 robots"):
        solve_mcta(ev.D, ev.A)
    assert not computed


def test_lazy_cliques_under_stay_reads_the_semantics():
    """``semantics="stay"`` gives "lazy-cliques" the cliques of robots waiting on their goals;
    its optimum is "lazy"'s and "adjacency"'s on the "stay" conflict graph."""
    for seed in range(8):
        rng = np.random.default_rng(seed)
        inst = make_instance(grid(4, 4), rng.permutation(16)[:8].tolist(),
                             rng.permutation(16)[:8].tolist())
        ev = reference_evaluation(inst, "stay")
        want = solve_mcta(ev.D, ev.A, formulation="adjacency")
        for semantics in ("stay", "vanish"):  # "vanish"'s cliques: valid under "stay", weaker
            got = solve_mcta(ev.D, ev.A, formulation="lazy-cliques", paths=ev.paths,
                             semantics=semantics)
            assert got.outcome == want.outcome == MctaOutcome.OPTIMAL
            assert (got.collisions, got.total) == (want.collisions, want.total), seed
