"""One trial of a study (jaxmrta.study.trial): each method gets what the registry says it
needs, each need computed once and in the worker; the field's sizes run where the conflict
graph does not fit; a time limit is a status, not an error."""

import os
import pickle

import pytest

import jaxmrta.methods.registry as registry
from jaxmrta import limits, make_instance
from jaxmrta.errors import TimeLimitError
from jaxmrta.inputs.specs import parse_spec
from jaxmrta.paths.tables import GoalTables
from jaxmrta.study import Store, config_from_dict, run_study
from jaxmrta.study.trial import Task, TrialSources, mdta_collisions, run_trial
from jaxmrta.testing import reference_evaluation
from jaxmrta.types import Evaluation

MAP = "movingai:" + os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                              "experiments", "maps", "random-32-32-10.map")


@pytest.fixture
def counted(monkeypatch):
    """The needs :func:`registry.trajectory_source` was asked for, in order."""
    asked = []
    real = registry.trajectory_source

    def count(instance, needs, *args, **kwargs):
        asked.append(needs)
        return real(instance, needs, *args, **kwargs)

    monkeypatch.setattr(registry, "trajectory_source", count)
    return asked


def _instance(N=12, seed=0, spec="grid:6x6"):
    from jaxmrta.evaluation import sample_deployments

    rm = parse_spec(spec)
    s, g = sample_deployments(seed, rm, N, 1)
    return make_instance(rm, s[0].tolist(), g[0].tolist())


def test_each_need_is_computed_once_and_the_conflict_graph_serves_the_trajectory_methods(counted):
    inst = _instance()
    both = TrialSources(inst, "vanish", {"conflicts", "trajectories", "nothing"})
    ev, t_ev = both.get("conflicts", "mcta")
    again, t_again = both.get("trajectories", "mdta+gm")
    assert isinstance(ev, Evaluation) and again is ev and t_again == t_ev > 0
    assert both.get("nothing", "dec-mdta+gm") == (None, 0.0)
    assert counted == ["conflicts", "conflicts"]  # a compile run, then the timed one
    # Methods that need only trajectories get goal tables: no kernel runs.
    counted.clear()
    light = TrialSources(inst, "vanish", {"trajectories", "nothing"})
    gt, _ = light.get("trajectories", "mdta+gm")
    assert isinstance(gt, GoalTables) and light.get("trajectories", "mdta+st")[0] is gt
    assert counted == ["trajectories"]


def test_a_conflict_graph_above_the_budget_fails_only_the_methods_that_need_it(monkeypatch):
    monkeypatch.setattr(limits, "CONFLICT_GRAPH_BUDGET", 10**4)  # N^4 above it from N = 11
    inst = _instance(12)
    sources = TrialSources(inst, "vanish", {"conflicts", "trajectories"})
    assert isinstance(sources.get("trajectories", "mdta+gm")[0], GoalTables)
    with pytest.raises(registry.SolverError, match="method 'mcta'"):
        sources.get("conflicts", "mcta")


def test_kernel_tables_above_the_budget_leave_the_trajectory_methods_their_goal_tables(
        monkeypatch):
    import jaxmrta.evaluation

    def refuse(*args, **kwargs):
        raise registry.SolverError("evaluate needs the conflict graph A: ... above the budget")

    monkeypatch.setattr(jaxmrta.evaluation, "evaluate", refuse)
    sources = TrialSources(_instance(), "vanish", {"conflicts", "trajectories"})
    assert isinstance(sources.get("trajectories", "mdta+gm")[0], GoalTables)
    with pytest.raises(registry.SolverError, match="above the budget"):
        sources.get("conflicts", "mcta")


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_mdta_collisions_are_the_same_from_the_conflict_graph_and_the_goal_tables(semantics):
    for seed in range(8):
        inst = _instance(14, seed)
        from_graph = mdta_collisions(reference_evaluation(inst, semantics), semantics)
        tables = registry.trajectory_source(inst, "trajectories", semantics)
        assert mdta_collisions(tables, semantics) == from_graph


def test_the_field_case_runs_without_the_conflict_graph(tmp_path, monkeypatch):
    """The methods that need only trajectories at a size whose conflict graph is refused
    (the budget lowered to make N = 40 such a size): every row ok, no kernel evaluation; a
    method that needs the graph gets an error row naming it, and the others still run."""
    monkeypatch.setattr(limits, "CONFLICT_GRAPH_BUDGET", 10**6)

    def no_kernels(*args, **kwargs):
        raise AssertionError("the kernels ran for methods that need only trajectories")

    import jaxmrta.evaluation

    monkeypatch.setattr(jaxmrta.evaluation, "evaluate", no_kernels)
    cfg = config_from_dict(dict(
        name="field", trials=2, seed=1, semantics="stay", roadmaps=[MAP], robots=[40],
        methods=["mdta+gm", "mdta+st"], time_limit=60,
        options={"mdta+gm": {"allow_wait": True, "objective": "makespan"}}))
    res = run_study(cfg, tmp_path / "f.sqlite", executor="inline", progress=False)
    assert res.errors == 0
    with Store(tmp_path / "f.sqlite", readonly=True) as store:
        rows = store.rows("field")
    assert len(rows) == 4 and all(r["status"] == "ok" and r["collision_free"] for r in rows)
    assert all(r["mdta_collisions"] is not None for r in rows)
    monkeypatch.undo()
    monkeypatch.setattr(limits, "CONFLICT_GRAPH_BUDGET", 10**6)
    mixed = config_from_dict(dict(name="mixed", trials=1, roadmaps=["grid:10x10"], robots=[40],
                                  methods=["mdta+gm", "mcta"],
                                  options={"mcta": {"formulation": "adjacency"}}))
    run_study(mixed, tmp_path / "m.sqlite", executor="inline", progress=False)
    with Store(tmp_path / "m.sqlite", readonly=True) as store:
        by = {r["method"]: r for r in store.rows("mixed")}
    assert by["mdta+gm"]["status"] == "ok"
    assert by["mcta"]["status"] == "error" and "method 'mcta' needs the conflict graph" in by["mcta"]["error"]


def _task(runs, N=10, time_limit=None):
    inst = _instance(N)
    cfg = config_from_dict(dict(name="t", trials=1, roadmaps=["grid:6x6"], robots=[N],
                                methods=[m for m, _ in runs], options={m: o for m, o in runs if o}))
    return Task(study="t", trial=0, roadmap_spec="grid:6x6", roadmap=inst.roadmap,
                starts=inst.starts, goals=inst.goals, resamples=0, runs=cfg.groups()[0].runs,
                semantics="vanish", seed=0, time_limit=time_limit, solver=cfg.solver)


def test_a_task_carries_the_deployment_only():
    task = _task([("mdta", {}), ("mdta+gm", {})])
    extra = len(pickle.dumps(task)) - len(pickle.dumps(task.roadmap))
    assert extra < 4000  # a few N-vectors and the runs, no tables


def test_a_time_limit_error_is_stored_as_time_limit(monkeypatch):
    def late(*args, **kwargs):
        raise TimeLimitError("the time limit passed after the distance tables of 0 "
                                      "of 10 goals: no plan")

    monkeypatch.setattr(registry, "solve", late)
    rows = run_trial(_task([("mdta+gm", {})], time_limit=1.0))
    assert [r["status"] for r in rows] == ["time_limit"]
    assert "no plan" in rows[0]["reason"] and rows[0].get("error") is None


def test_a_plan_at_its_time_limit_is_stored_with_its_figures():
    rows = run_trial(_task([("mcta+gm", {})], N=14, time_limit=1e-4))
    (row,) = rows
    assert row["status"] == "time_limit", (row.get("error"), row.get("reason"))
    assert row["total_distance"] >= row["lower_bound"] and row["makespan"] is not None


def test_a_trial_on_lazy_tables_builds_no_dense_distances(tmp_path, monkeypatch):
    """Above LAZY_ABOVE (lowered with DENSE_LIMIT) a trial of mdta+gm passes its
    LazyGoalTables to the solve and counts MDTA's collisions on them without building the
    N x N ``D``: the solve's check and the trial's MDTA count read no ``D``, and the count is
    the one of the assignment mdta+gm starts from (the flow's, its ``initial_collisions``
    without graph modification's waits)."""
    pytest.importorskip("jaxmrta.paths._bfs")
    from jaxmrta.assign import objectives
    from jaxmrta.paths import tables

    monkeypatch.setattr(objectives, "DENSE_LIMIT", 20)
    monkeypatch.setattr(tables, "LAZY_ABOVE", 20)

    def no_dense(self):
        raise AssertionError("the trial built the dense D of its lazy tables")

    monkeypatch.setattr(tables.LazyGoalTables, "D", property(no_dense))
    cfg = config_from_dict(dict(name="lazy", trials=2, seed=3, semantics="vanish",
                                roadmaps=["grid:9x9"], robots=[30], methods=["mdta+gm"]))
    res = run_study(cfg, tmp_path / "l.sqlite", executor="inline", progress=False)
    assert res.errors == 0
    with Store(tmp_path / "l.sqlite", readonly=True) as store:
        rows = store.rows("lazy")
    assert len(rows) == 2 and all(r["status"] == "ok" for r in rows)
    assert all(r["mdta_collisions"] == r["initial_collisions"] for r in rows)
