"""The bounded searches of large deployments: jaxmrta.paths.tables.LazyGoalTables and PathSearch
(the C searches ``near`` and ``path``) against the whole tables and canonical_path, and the
assignment on them (objectives.assign on LazyGoalTables) against the one on the dense ``D``."""

import random

import numpy as np
import pytest

from jaxmrta.assign import objectives
from jaxmrta.assign.objectives import assign
from jaxmrta.assign.transshipment import Network, transshipment_assignment, transshipment_walks
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.paths import graphs, tables
from jaxmrta.paths.avoidance import TABLE_4_1, WAIT_OPTIONS, PathContext
from jaxmrta.paths.graphs import (
    PathSearch,
    canonical_path,
    csr_arrays,
    distances_from_goals,
    distances_to,
    edge_key,
)
from jaxmrta.paths.modify import modify_graphs
from jaxmrta.paths.tables import GoalTables, LazyGoalTables, goal_tables

pytestmark = pytest.mark.skipif(graphs._bfs is None, reason="the C searches are not built here")


def random_roadmap(rng: random.Random, V: int):
    edges = sorted({edge_key(rng.randrange(V), rng.randrange(V)) for _ in range(2 * V)}
                   - {(v, v) for v in range(V)})
    return from_edges(V, edges), edges


def deployment(R, n: int, seed: int):
    rng = np.random.default_rng(seed)
    return (rng.choice(R.n_vertices, n, replace=False).astype(np.int32),
            rng.choice(R.n_vertices, n, replace=False).astype(np.int32))


@pytest.mark.parametrize("seed", range(40))
def test_path_search_is_canonical_path_with_removed_edges(seed):
    """PathSearch equals canonical_path on distances_to with the same removed edges, on random
    graphs with several components (None where the goal is unreachable)."""
    rng = random.Random(seed)
    V = rng.randint(2, 40)
    R, edges = random_roadmap(rng, V)
    search = PathSearch(*csr_arrays(R.neighbours))
    for _ in range(10):
        removed = frozenset(rng.sample(edges, min(len(edges), rng.randint(0, 5))))
        goal, start = rng.randrange(V), rng.randrange(V)
        p = canonical_path(R.neighbours, distances_to(R.neighbours, goal, removed), start, removed)
        assert search(goal, start, removed) == (None if p is None else tuple(p))
    assert (search._local.scratch == -1).all()  # left as found


@pytest.mark.parametrize("seed", range(6))
def test_lazy_tables_answer_as_the_whole_tables(seed, monkeypatch):
    """entries_within(r) lists the entries D_ij <= r row-major (as np.nonzero of D <= r), on
    several threads; path, row, D and dist equal GoalTables'."""
    R = grid(7 + seed, 11) if seed % 2 else random_roadmap(random.Random(seed), 60)[0]
    starts, goals = deployment(R, min(R.n_vertices, 40), seed)
    whole = GoalTables(R.neighbours, starts, goals, distances_from_goals(R, goals, narrow=True))
    monkeypatch.setattr(graphs, "_DEADLINE_STRIDE", 7)
    monkeypatch.setattr(graphs, "search_threads", lambda: 3)
    lazy = LazyGoalTables(R, starts, goals)
    D = whole.D
    for r in (0, 1, 3, 6, 2, 40):  # growing, then a smaller radius (filtered), then all
        rows, cols, vals = lazy.entries_within(r)
        i, j = np.nonzero(D <= r)
        assert rows.tolist() == i.tolist() and cols.tolist() == j.tolist()
        assert vals.tolist() == D[i, j].tolist()
    for i in range(len(starts)):
        for j in range(0, len(goals), 3):
            assert lazy.path(i, j) == whole.path(i, j)
    for j in range(0, len(goals), 5):
        np.testing.assert_array_equal(lazy.row(j), whole.dist[j])
        assert lazy.path(1, j) == whole.path(1, j)  # from the row now kept
    np.testing.assert_array_equal(lazy.D, D)
    np.testing.assert_array_equal(lazy.dist, whole.dist)


def test_goal_tables_are_lazy_above_the_limit(monkeypatch):
    R = grid(6, 6)
    starts, goals = deployment(R, 10, 0)
    assert isinstance(goal_tables(R, starts, goals, lazy=True), GoalTables)
    monkeypatch.setattr(tables, "LAZY_ABOVE", 9)
    assert isinstance(goal_tables(R, starts, goals, lazy=True), LazyGoalTables)
    assert isinstance(goal_tables(R, starts, goals), GoalTables)  # not asked for
    monkeypatch.setattr(graphs, "_bfs", None)  # no C searches: the whole tables
    assert isinstance(goal_tables(R, starts, goals, lazy=True), GoalTables)


def test_lazy_above_is_the_flow_limit():
    assert tables.LAZY_ABOVE == objectives.DENSE_LIMIT


@pytest.mark.parametrize("seed", range(6))
def test_walk_lengths_are_the_distances(seed):
    R = grid(12, 9)
    starts, goals = deployment(R, 50, seed)
    net = Network(np.asarray(R.indptr), np.asarray(R.indices), starts, goals)
    phi, lengths = transshipment_walks(*net)
    D = GoalTables(R.neighbours, starts, goals, distances_from_goals(R, goals)).D
    assert lengths.tolist() == D[np.arange(len(phi)), phi].tolist()
    phi2, total = transshipment_assignment(*net)
    assert phi2.tolist() == phi.tolist() and total == int(lengths.sum())


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("objective,slack", [("sum", None), ("makespan", 0), ("makespan", 1),
                                              ("makespan", 3)])
def test_assignment_on_lazy_tables_is_the_dense_one(seed, objective, slack, monkeypatch):
    """Above DENSE_LIMIT (lowered here) the assignment and both bounds from the entries within
    growing radii equal those from the dense D, starting radius 1 or the default."""
    monkeypatch.setattr(objectives, "DENSE_LIMIT", 20)
    if seed % 2:
        monkeypatch.setattr(objectives, "_NEAR_RADIUS", 1)
    if seed < 4:
        R = grid(9 + seed % 3, 10)
    else:  # a connected random graph: a chain and random chords
        rng = random.Random(seed)
        chords = {edge_key(rng.randrange(90), rng.randrange(90)) for _ in range(40)}
        R = from_edges(90, sorted(({(v, v + 1) for v in range(89)} | chords)
                                  - {(v, v) for v in range(90)}))
    starts, goals = deployment(R, 30 if seed < 4 else 25, seed)
    whole = GoalTables(R.neighbours, starts, goals, distances_from_goals(R, goals))
    net = Network(np.asarray(R.indptr), np.asarray(R.indices), starts, goals)
    want = assign(whole.D, objective, slack, net)
    got = assign(LazyGoalTables(R, starts, goals), objective, slack, net)
    assert got.phi.tolist() == want.phi.tolist()
    assert (got.lower_bound, got.makespan_lower_bound) == (want.lower_bound,
                                                           want.makespan_lower_bound)


@pytest.mark.parametrize("semantics", ["stay", "vanish"])
@pytest.mark.parametrize("objective", ["sum", "makespan"])
def test_graph_modification_same_with_and_without_the_bounded_paths(semantics, objective,
                                                                    monkeypatch):
    """PathContext's bounded C paths and its distance-based paths give the same run."""
    R = grid(8, 8)
    starts, goals = deployment(R, 24, 3)
    tables = GoalTables(R.neighbours, starts, goals, distances_from_goals(R, goals))
    phi = objectives.assign(tables.D, objective).phi
    options = TABLE_4_1 + WAIT_OPTIONS if semantics == "stay" else TABLE_4_1

    def run():
        ctx = PathContext(R.neighbours, starts, goals, tables, semantics)
        res = modify_graphs(ctx, [ctx.state(i, int(j)) for i, j in enumerate(phi)],
                            options=options, objective=objective)
        return res.status, [(s.goal, s.removed, s.path) for s in res.states], res.iterations

    fast = run()
    monkeypatch.setattr(PathSearch, "built", staticmethod(lambda: False))
    slow = run()
    assert fast == slow and fast[2] > 0


def test_no_assignment_on_lazy_tables_is_a_solver_error(monkeypatch):
    from jaxmrta.errors import SolverError

    monkeypatch.setattr(objectives, "DENSE_LIMIT", 1)
    R = from_edges(6, [(0, 1), (1, 2), (3, 4), (4, 5)])
    starts, goals = np.array([0, 1], np.int32), np.array([2, 5], np.int32)
    net = Network(np.asarray(R.indptr), np.asarray(R.indices), starts, goals)
    for objective in ("sum", "makespan"):
        with pytest.raises(SolverError, match="no assignment reaches every goal"):
            assign(LazyGoalTables(R, starts, goals), objective, None, net)


def test_a_small_solve_runs_without_the_scipy_optimize_package():
    """mdta+gm on a small instance in a fresh interpreter: the Hungarian is scipy's compiled
    linear_sum_assignment (hungarian.lsap), loaded without scipy.optimize's package init; the
    same function scipy.optimize exports."""
    import subprocess
    import sys

    code = ("import sys, numpy as np, jaxmrta\n"
            "inst = jaxmrta.make_instance(jaxmrta.grid(5, 5), [0, 1, 2, 3], [24, 23, 22, 21])\n"
            "plan = jaxmrta.solve(inst, 'mdta+gm', semantics='stay', allow_wait=True)\n"
            "print(plan.status, 'scipy.optimize' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.stdout.split() == ["ok", "False"], out.stderr
    import scipy.optimize

    from jaxmrta.assign.hungarian import lsap
    D = np.array([[4.0, 1.0, 3.0], [2.0, 0.0, 5.0], [3.0, 2.0, 2.0]])
    assert [a.tolist() for a in lsap()(D)] == [
        a.tolist() for a in scipy.optimize.linear_sum_assignment(D)]


@pytest.mark.parametrize("seed", range(12))
def test_the_flow_is_the_same_on_the_arcs_of_source_sink_paths_only(seed, monkeypatch):
    """min_cost_flow's phases on the admissible arcs that lie on a source-sink path give the
    same flow, arc for arc, as on every admissible arc (Dinic backs out of the others)."""
    from jaxmrta.assign import transshipment

    R = grid(10 + seed % 4, 12) if seed % 2 else random_roadmap(random.Random(seed), 120)[0]
    if not seed % 2:  # connect it
        R = from_edges(120, sorted({edge_key(int(u), int(v)) for u, v in R.edges.tolist()}
                                   | {(v, v + 1) for v in range(119)}))
    starts, goals = deployment(R, 40, seed)
    args = (np.asarray(R.indptr), np.asarray(R.indices), starts, goals)
    pruned = transshipment.min_cost_flow(*args)
    monkeypatch.setattr(transshipment, "_on_paths",
                        lambda V, tail, head, s, t: np.ones(len(tail), dtype=bool))
    np.testing.assert_array_equal(transshipment.min_cost_flow(*args), pruned)


@pytest.mark.parametrize("seed", range(10))
def test_the_c_matching_decides_as_the_maximum_flow(seed):
    """has_perfect_matching (Hopcroft-Karp in C) against objectives._matching (scipy's Dinic)
    on random bipartite graphs around the perfect-matching threshold, duplicates included."""
    rng = np.random.default_rng(seed)
    for _ in range(40):
        n = int(rng.integers(1, 30))
        m = int(rng.integers(0, 3 * n))
        r = np.concatenate([rng.integers(0, n, m), rng.permutation(n)[:int(rng.integers(0, n + 1))]])
        c = np.concatenate([rng.integers(0, n, m), rng.permutation(n)[:len(r) - m]])
        want = objectives._matching(n, r.astype(np.int32), c.astype(np.int32)) is not None
        assert tables.has_perfect_matching(n, r, c) == want


@pytest.mark.parametrize("objective", ["sum", "makespan"])
def test_solve_on_lazy_tables_gives_the_plan_of_the_whole_tables(objective, monkeypatch):
    """jaxmrta.solve above LAZY_ABOVE (lowered, with DENSE_LIMIT) computes LazyGoalTables and
    gives the plan that the whole tables give, stats and bounds included."""
    import jaxmrta
    from jaxmrta.methods import registry

    monkeypatch.setattr(objectives, "DENSE_LIMIT", 20)
    R = grid(9, 9)
    starts, goals = deployment(R, 30, 5)
    inst = jaxmrta.make_instance(R, starts.tolist(), goals.tolist())
    opts = dict(semantics="stay", allow_wait=True, objective=objective)
    whole = jaxmrta.solve(inst, "mdta+gm", **opts)
    monkeypatch.setattr(tables, "LAZY_ABOVE", 20)
    assert isinstance(registry.trajectory_source(inst, "trajectories"), LazyGoalTables)
    lazy = jaxmrta.solve(inst, "mdta+gm", **opts)
    assert lazy.assignment == whole.assignment and lazy.paths == whole.paths
    keep = ("initial_total_distance", "initial_collisions", "gm_iterations", "edge_removals")
    assert [lazy.stats[k] for k in keep] == [whole.stats[k] for k in keep]
    assert (lazy.lower_bound, lazy.makespan_lower_bound) == (whole.lower_bound,
                                                             whole.makespan_lower_bound)
    assert jaxmrta.check_plan(inst, lazy)[0]
