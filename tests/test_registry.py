"""The method registry and the properties every plan must have."""


import networkx as nx
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import jaxmrta
from jaxmrta import Plan, SolverError, check_plan, make_instance, solve
from jaxmrta.inputs.roadmap import from_edges, from_networkx, grid
from jaxmrta.methods.registry import METHODS, register_method
from jaxmrta.testing import reference_evaluation

CENTRAL = ("mdta", "mcta", "mdta+gm", "mcta+gm")


def star_instance():
    rm = from_edges(4, [(0, 1), (0, 2), (0, 3)], [[0, 0], [-1, 0], [1, 0], [0, 1]])
    return make_instance(rm, [1, 2], [0, 3])


def tiny_instance(seed):
    rng = np.random.default_rng(seed)
    if seed % 3 == 2:
        rm = from_networkx(nx.random_labeled_tree(int(rng.integers(5, 8)), seed=seed))
    else:
        rm = grid(*[(3, 3), (2, 4)][seed % 2])
    V = rm.n_vertices
    N = int(rng.integers(2, 5))
    return make_instance(rm, rng.permutation(V)[:N].tolist(), rng.permutation(V)[:N].tolist())


def test_registry_lists_every_method():
    for name in CENTRAL + ("brute-force", "dec-mdta+gm", "dec-mcta+gm", "dec-random+gm"):
        assert name in METHODS
    with pytest.raises(SolverError, match="mdta, mcta, mdta\\+gm"):
        solve(star_instance(), "cbs")


def test_unknown_options_are_rejected_and_known_passed_through():
    inst = star_instance()
    ev = reference_evaluation(inst)
    with pytest.raises(SolverError, match="colour"):
        solve(inst, "mdta+gm", evaluation=ev, colour=3)
    with pytest.raises(SolverError, match="formulation"):
        solve(inst, "mdta", evaluation=ev, formulation="adjacency")
    with pytest.raises(SolverError, match="allow_wait"):  # waits: +gm methods (issue 6)
        solve(inst, "mdta", evaluation=ev, allow_wait=True)
    solve(inst, "mdta+gm", evaluation=ev, allow_wait=False, max_iterations=5)
    seen = {}

    def fake(instance, evaluation, options):
        seen.update(options)
        return solve(instance, "mdta", evaluation=evaluation)

    register_method("fake", fake, ("rcom",))
    try:
        solve(inst, "fake", evaluation=ev, rcom=2.5)
        assert seen["rcom"] == 2.5 and seen["semantics"] == "vanish"
    finally:
        del METHODS["fake"]


def test_given_evaluation_is_used_not_recomputed(monkeypatch):
    """Neither the kernels' evaluation nor the host's goal tables run when an evaluation is
    given: both are replaced by a function that fails the test."""
    import jaxmrta.evaluation as pipeline
    import jaxmrta.methods.registry as registry
    import jaxmrta.paths.tables as tables

    def boom(*args, **kwargs):
        raise AssertionError("nothing may be computed when an evaluation is given")

    monkeypatch.setattr(pipeline, "evaluate", boom)
    monkeypatch.setattr(tables, "goal_tables", boom)
    monkeypatch.setattr(registry, "goal_tables", boom)
    inst = tiny_instance(0)
    ev = reference_evaluation(inst)
    for method in CENTRAL:
        solve(inst, method, evaluation=ev)


def test_bad_evaluation_is_refused():
    inst = tiny_instance(0)
    other = reference_evaluation(tiny_instance(3))
    with pytest.raises(SolverError):
        solve(inst, "mdta", evaluation=other)


def test_solve_computes_the_evaluation_with_the_kernels():
    inst = make_instance(grid(3, 3), [0, 2, 6], [8, 6, 1])
    for semantics in ("vanish", "stay"):
        a = solve(inst, "mdta+gm", semantics=semantics)
        b = solve(inst, "mdta+gm", semantics=semantics,
                  evaluation=reference_evaluation(inst, semantics))
        assert a.to_json()["paths"] == b.to_json()["paths"]


def test_star_ends_without_plan_at_once():
    """The star's collision is unavoidable: graph modification gives up without an iteration
    and the exhaustive search visits each of its few assignments once (counts, not time)."""
    inst = star_instance()
    for semantics in ("vanish", "stay"):
        ev = reference_evaluation(inst, semantics)
        for method in ("mdta+gm", "mcta+gm", "brute-force"):
            plan = solve(inst, method, semantics=semantics, evaluation=ev)
            assert plan.stats["gm_iterations"] == 0 and plan.stats["edge_removals"] == 0
            assert plan.stats.get("search_nodes", 0) <= 4
            assert plan.status == "no_collision_free_plan" and plan.reason
            assert not plan.collision_free
            assert check_plan(inst, plan.to_json())[0] is False


def test_figure_b1_conflict_free_infeasible_but_graph_modification_succeeds():
    inst = make_instance(grid(2, 3), [4, 2], [1, 0])
    ev = reference_evaluation(inst)
    cf = solve(inst, "mcta", evaluation=ev, formulation="conflict-free")
    assert cf.status == "no_collision_free_plan" and "infeasible" in cf.reason
    for method in ("mdta+gm", "mcta+gm"):
        plan = solve(inst, method, evaluation=ev)
        assert plan.status == "ok" and plan.collision_free
        assert plan.stats["edge_removals"] >= 1 and plan.stats["initial_collisions"] == 1
        assert check_plan(inst, plan) == (True, "")
    plan = solve(inst, "mcta+gm", evaluation=ev, formulation="conflict-free")
    assert plan.collision_free and plan.status == "ok"
    bf = solve(inst, "brute-force", evaluation=ev)
    assert bf.collision_free and bf.total_distance == bf.lower_bound == 3  # no loss here


def test_brute_force_refuses_large_instances():
    inst = make_instance(grid(5, 5), list(range(7)), list(range(18, 25)))
    with pytest.raises(SolverError, match="brute force"):
        solve(inst, "brute-force", evaluation=reference_evaluation(inst))


def test_plan_stats_are_json_numbers():
    import json

    inst = tiny_instance(4)
    ev = reference_evaluation(inst)
    for method in CENTRAL + ("brute-force",):
        data = solve(inst, method, evaluation=ev).to_json()
        json.dumps(data)
        for key in ("wall_time", "assign_time", "gm_time", "ilp_build_time", "ilp_solve_time",
                    "edge_removals", "goal_exchanges", "gm_iterations",
                    "initial_total_distance", "initial_collisions"):
            assert isinstance(data["stats"][key], int | float), (method, key)
        assert data["loss"] == data["total_distance"] - data["lower_bound"]


def test_time_limit_status():
    rng = np.random.default_rng(1)
    inst = make_instance(grid(6, 6), rng.permutation(36)[:14].tolist(),
                         rng.permutation(36)[:14].tolist())
    ev = reference_evaluation(inst)
    plan = solve(inst, "mcta+gm", evaluation=ev, time_limit=1e-4, formulation="adjacency")
    assert plan.status in ("time_limit", "ok")
    assert check_plan(inst, plan)[1] == "" or not plan.collision_free


@given(seed=st.integers(0, 100_000), semantics=st.sampled_from(["vanish", "stay"]))
def test_properties_of_every_plan(seed, semantics):
    inst = tiny_instance(seed)
    ev = reference_evaluation(inst, semantics)
    plans = {m: solve(inst, m, semantics=semantics, evaluation=ev)
             for m in CENTRAL + ("brute-force",)}
    lower = plans["mdta"].total_distance
    for method, plan in plans.items():
        assert plan.lower_bound == lower
        assert plan.total_distance >= lower, method  # nothing below the Hungarian optimum
        ok, problem = check_plan(inst, plan.to_json(), semantics)
        if plan.collision_free:
            assert ok, (method, problem)  # every collision-free plan passes check
        else:
            assert problem.startswith("robots"), (method, problem)  # valid, but collides
        rt = Plan.from_json(plan.to_json())
        assert rt.to_json() == plan.to_json()
    assert len(plans["mcta"].collisions) <= len(plans["mdta"].collisions)
    for method in ("mdta+gm", "mcta+gm"):
        plan = plans[method]
        assert plan.collision_free == (plan.status == "ok")  # collision-free, or says why
        if not plan.collision_free:
            assert plan.reason
    bf = plans["brute-force"]
    for method in ("mdta+gm", "mcta+gm"):
        if plans[method].collision_free:  # a graph-modification plan is feasible for Problem 2
            assert bf.collision_free and bf.total_distance <= plans[method].total_distance
    if bf.collision_free and plans["mcta"].collision_free:
        assert bf.total_distance <= plans["mcta"].total_distance


def test_public_api():
    assert jaxmrta.solve is solve and jaxmrta.Plan is Plan and jaxmrta.check_plan is check_plan


def test_unknown_option_lists_every_accepted_one_formulation_included():
    from jaxmrta import SolverError, make_instance, solve
    from jaxmrta.inputs.roadmap import grid

    inst = make_instance(grid(3, 3), [0, 8], [2, 6])
    with pytest.raises(SolverError, match=r"\(accepted: allow_wait, formulation, "
                                          r"max_iterations, objective, slack\)"):
        solve(inst, "mcta+gm", bogus=1)
    with pytest.raises(SolverError, match=r"\(accepted: allow_wait, max_iterations, "
                                          r"objective, slack\)"):
        solve(inst, "mdta+gm", bogus=1)


def test_a_single_solve_reports_its_evaluation_time():
    from jaxmrta import make_instance, solve
    from jaxmrta.inputs.roadmap import grid
    from jaxmrta.testing import reference_evaluation

    inst = make_instance(grid(3, 3), [0, 8], [2, 6])
    for method in ("mdta+gm", "mcta+gm"):
        assert solve(inst, method).stats["evaluation_time"] > 0
    assert "evaluation_time" not in solve(inst, "mdta+gm", evaluation=reference_evaluation(inst)).stats


def test_mdta_conflicts_counts_the_conflict_graph_and_keeps_the_budget(monkeypatch):
    import importlib

    from jaxmrta.assign.hungarian import conflicting_pairs
    from jaxmrta.methods.registry import mdta_conflicts

    for seed in range(4):
        inst = tiny_instance(seed)
        for semantics in ("vanish", "stay"):
            summary, paths = mdta_conflicts(inst, semantics)
            ev = reference_evaluation(inst, semantics)
            A = np.asarray(ev.A)
            assert summary["conflict_edges"] == int(A.sum()) // 2
            phi = summary["mdta_assignment"]
            assert summary["mdta_colliding_pairs"] == [list(p) for p in conflicting_pairs(A, phi)]
            assert paths == [list(ev.path(i, j)) for i, j in enumerate(phi)]
    monkeypatch.setattr(importlib.import_module("jaxmrta.limits"), "CONFLICT_GRAPH_BUDGET", 10)
    with pytest.raises(SolverError, match="the conflict summary needs the conflict graph A"):
        mdta_conflicts(tiny_instance(0))


def test_time_limit_bounds_the_conflict_graph_evaluation(monkeypatch):
    """An evaluation that is not ready by the limit is abandoned: the plan is the MDTA
    trajectories with status time_limit (the fake evaluation would block for 30 s)."""
    import jaxmrta.evaluation

    release = __import__("threading").Event()

    def slow_evaluate(*args, **kwargs):
        release.wait(30)
        raise AssertionError("solve waited for the abandoned evaluation")

    monkeypatch.setattr(jaxmrta.evaluation, "evaluate", slow_evaluate)
    rng = np.random.default_rng(3)
    inst = make_instance(grid(5, 5), rng.permutation(25)[:8].tolist(),
                         rng.permutation(25)[:8].tolist())
    try:
        plan = solve(inst, "mcta", formulation="adjacency", time_limit=0.2)
    finally:
        release.set()
    assert plan.status == "time_limit"
    assert "conflict graph" in plan.reason
    mdta = solve(inst, "mdta")
    assert plan.assignment == mdta.assignment and plan.paths == mdta.paths
    ok, problem = check_plan(inst, plan)
    assert ok == plan.collision_free and ("collide" in problem or ok), problem
    assert plan.stats["evaluation_time"] >= 0.2


def test_an_evaluation_error_is_raised_under_a_time_limit(monkeypatch):
    import jaxmrta.evaluation

    def failing(*args, **kwargs):
        raise SolverError("kernel refused")

    monkeypatch.setattr(jaxmrta.evaluation, "evaluate", failing)
    with pytest.raises(SolverError, match="kernel refused"):
        solve(star_instance(), "rmcta", time_limit=30)


def test_mcta_gets_its_share_of_the_limit_when_graph_modification_follows(monkeypatch):
    import jaxmrta.assign.mcta as mcta
    from jaxmrta.methods.centralized import MCTA_SHARE

    given_limits = []
    real = mcta.solve_mcta

    def spy(*args, **kwargs):
        given_limits.append(kwargs.get("time_limit"))
        return real(*args, **kwargs)

    monkeypatch.setattr(mcta, "solve_mcta", spy)
    inst = star_instance()
    ev = reference_evaluation(inst)
    solve(inst, "mcta+gm", evaluation=ev, time_limit=8.0)
    solve(inst, "mcta", evaluation=ev, time_limit=8.0)
    # the stage's limit, less what it spent before the program (bounds, MDTA: milliseconds)
    share, whole = given_limits
    assert 0 < share <= MCTA_SHARE * 8.0 < whole <= 8.0


def test_a_time_limit_spent_on_the_distance_tables_raises_time_limit_error():
    """No plan can be made without the distance tables: past the limit while they are
    computed, solve() raises TimeLimitError (a SolverError) and the CLI exits 3."""
    rng = np.random.default_rng(5)
    inst = make_instance(grid(15, 15), rng.permutation(225)[:100].tolist(),
                         rng.permutation(225)[:100].tolist())
    with pytest.raises(jaxmrta.TimeLimitError, match="distance tables of 64 of 100 goals"):
        solve(inst, "mdta+gm", time_limit=1e-9)
    assert issubclass(jaxmrta.TimeLimitError, SolverError)
    assert solve(inst, "mdta+gm", time_limit=60).status in ("ok", "no_collision_free_plan")
    small = make_instance(grid(6, 6), list(range(10)), list(range(26, 36)))
    assert solve(small, "mdta+gm", time_limit=1e-9).status in ("ok", "time_limit")  # one stride


def test_the_cli_answers_a_time_limit_without_a_plan_with_exit_3(tmp_path, capsys):
    from jaxmrta.cli import main

    inst = tmp_path / "i.json"
    assert main(["instance", "--roadmap", "grid:15x15", "--robots", "100", "-o", str(inst)]) == 0
    capsys.readouterr()
    assert main(["solve", str(inst), "--method", "mdta", "--time-limit", "1e-9",
                 "-o", str(tmp_path / "p.json")]) == 3
    err = capsys.readouterr().err.strip()
    assert err.startswith("jaxmrta: the time limit passed") and "\n" not in err
    assert not (tmp_path / "p.json").exists()


def test_the_field_preset_is_dec_mdta_with_its_options():
    """dec-auction+relay is dec-mdta+gm with the balanced auction, the balancing exchanges,
    the relay and waits (the local resolution under "vanish"); a caller's option overrides
    the preset's."""
    inst = make_instance(grid(6, 6), [0, 1, 2, 6, 7, 8], [35, 34, 33, 29, 28, 27])
    balanced = dict(assignment="auction", auction_epsilon=0.25, balance=0.05,
                    balance_exchanges=True)
    for semantics, resolution in (("stay", "relay"), ("vanish", "local")):
        got = solve(inst, "dec-auction+relay", semantics=semantics, rcom=3.0)
        want = solve(inst, "dec-mdta+gm", semantics=semantics, rcom=3.0, allow_wait=True,
                     resolution=resolution, **balanced)
        assert got.method == "dec-auction+relay" and got.paths == want.paths
        assert got.stats["messages"] == want.stats["messages"]
    mine = solve(inst, "dec-auction+relay", semantics="stay", rcom=3.0, resolution="local")
    assert mine.paths == solve(inst, "dec-mdta+gm", semantics="stay", rcom=3.0,
                               allow_wait=True, resolution="local", **balanced).paths
    assert METHODS["dec-auction+relay"].decentralized
