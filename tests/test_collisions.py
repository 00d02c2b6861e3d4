"""The one host collision check and the goal-rooted tables (jaxmrta.paths.graphs), against the
plain-Python oracle (jaxmrta.reference); what solve() computes for each method's needs."""

import importlib
import random

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jaxmrta import make_instance, reference, solve
from jaxmrta.check import check_plan, colliding_pairs
from jaxmrta.errors import SolverError
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.paths.avoidance import TABLE_4_1, WAIT_OPTIONS, edge_before_or_on
from jaxmrta.paths.collisions import Collision, collisions, collisions_at, first_collision
from jaxmrta.paths.graphs import distances_from_goals
from jaxmrta.paths.tables import goal_tables
from jaxmrta.testing import reference_evaluation


def random_paths(rng: random.Random, V: int, N: int, max_len: int, wait: float = 0.25):
    """Trajectories with waits (repeated vertices) and unequal lengths; the moves need not be
    edges of any roadmap (Definition 1 does not ask)."""
    out = []
    for _ in range(N):
        p = [rng.randrange(V)]
        for _ in range(rng.randint(0, max_len - 1)):
            p.append(p[-1] if rng.random() < wait else rng.randrange(V))
        out.append(p)
    return out


def pairwise(paths, semantics):
    """The old all-pairs loop over first_collision."""
    N = len(paths)
    out = []
    for i in range(N):
        for k in range(i + 1, N):
            c = first_collision(paths[i], paths[k], semantics)
            if c is not None:
                out.append((i, k, c))
    return out


def reference_pairs(paths, semantics):
    N = len(paths)
    return [(i, k) for i in range(N) for k in range(i + 1, N)
            if reference.collide(paths[i], paths[k], semantics)]


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_collisions_exact_on_seeded_cases(semantics):
    rng = random.Random(semantics)
    for _ in range(1500):
        V, N = rng.randint(2, 9), rng.randint(1, 8)
        paths = random_paths(rng, V, N, rng.randint(1, 10))
        got = collisions(paths, semantics)
        assert got == pairwise(paths, semantics), paths
        assert [(i, k) for i, k, _ in got] == reference_pairs(paths, semantics), paths


@settings(max_examples=300)
@given(seed=st.integers(0, 10**6), V=st.integers(1, 12), N=st.integers(0, 10),
       max_len=st.integers(1, 14), semantics=st.sampled_from(["vanish", "stay"]))
def test_collisions_exact_property(seed, V, N, max_len, semantics):
    paths = random_paths(random.Random(seed), V, N, max_len)
    got = collisions(paths, semantics)
    assert got == pairwise(paths, semantics)
    assert [(i, k) for i, k, _ in got] == reference_pairs(paths, semantics)
    assert colliding_pairs(paths, semantics) == reference_pairs(paths, semantics)


def test_collision_points_and_semantics():
    # A swap on edge 1-2 during 1..2 comes before the vertex collision that follows.
    assert collisions([[0, 1, 2, 2], [3, 2, 1, 2]], "vanish") == [(0, 1, Collision(2, -1, (1, 2)))]
    # A robot arrived on 5 at t = 1: it vanishes, or it stays and is hit at t = 2.
    paths = [[4, 5], [3, 6, 5, 7]]
    assert collisions(paths, "vanish") == []
    assert collisions(paths, "stay") == [(0, 1, Collision(2, 5, None))]
    # Waiting on a vertex that another robot enters.
    assert collisions([[1, 1, 1], [0, 2, 1]], "vanish") == [(0, 1, Collision(2, 1, None))]
    assert collisions([], "stay") == [] and collisions([[3]], "stay") == []


def test_collisions_at_is_every_collision_of_a_step():
    rng = random.Random(3)
    for _ in range(300):
        semantics = rng.choice(["vanish", "stay"])
        paths = random_paths(rng, rng.randint(2, 6), rng.randint(1, 6), 8)
        T = max(len(p) for p in paths) + 1

        def pos(p, t, semantics=semantics):
            return p[t] if t < len(p) else (p[-1] if semantics == "stay" else -1)

        for t in range(T):
            vertices, edges = set(), set()
            for i in range(len(paths)):
                for k in range(i + 1, len(paths)):
                    a, b = pos(paths[i], t), pos(paths[k], t)
                    if a != -1 and a == b:
                        vertices.add(a)
                    if t > 0:
                        a0, b0 = pos(paths[i], t - 1), pos(paths[k], t - 1)
                        if -1 not in (a, b, a0, b0) and a == b0 and b == a0 and a != a0:
                            edges.add((min(a, b), max(a, b)))
            assert collisions_at(paths, t, semantics) == (vertices, edges), (paths, t)


def random_roadmap(seed: int, V: int):
    rng = random.Random(seed)
    edges = {(min(u, v), max(u, v)) for u, v in
             (rng.sample(range(V), 2) for _ in range(rng.randrange(2 * V)))}
    return from_edges(V, sorted(edges))


def test_goal_tables_match_the_oracle():
    for seed in range(40):
        V = 3 + seed % 9
        rm = random_roadmap(seed, V)
        rng = random.Random(seed)
        goals = rng.sample(range(V), min(V, 1 + seed % 4))
        starts = rng.sample(range(V), len(goals))
        nbrs = reference.adjacency_lists(rm.adjacency)
        dist = distances_from_goals(rm, goals)
        assert dist.dtype == np.int32 and dist.shape == (len(goals), V)
        tables = goal_tables(rm, starts, goals)
        for j, g in enumerate(goals):
            want, _ = reference.dijkstra(nbrs, g)
            assert [d if d < 2**20 else float("inf") for d in dist[j].tolist()] == want
            for i, s in enumerate(starts):
                p = reference.canonical_path(nbrs, want, s)
                assert tables.path(i, j) == (None if p is None else tuple(p))
                assert tables.D[i, j] == dist[j, s]


def test_edge_before_or_on_never_returns_a_loop():
    assert edge_before_or_on((0, 1, 1, 2), Collision(2, 1, None)) is None  # waiting at t = 2
    assert edge_before_or_on((0, 1, 1, 2), Collision(3, 2, None)) == (1, 2)
    assert edge_before_or_on((0, 1, 1, 2), Collision(1, 1, None)) == (0, 1)
    assert [o.wait for o in TABLE_4_1] == [False] * 6
    assert [(o.number, o.modify, o.wait) for o in WAIT_OPTIONS] == [(7, 0, True), (8, 1, True)]


def test_trajectory_methods_run_no_kernel_and_build_no_conflict_graph(monkeypatch):
    import jaxmrta.evaluation

    inst = make_instance(grid(4, 4), [0, 3, 12, 15, 5], [15, 12, 3, 0, 10])
    ev = {s: reference_evaluation(inst, s) for s in ("vanish", "stay")}

    def refuse(*args, **kwargs):
        raise AssertionError("the kernels ran")

    monkeypatch.setattr(jaxmrta.evaluation, "evaluate", refuse)
    for semantics in ("vanish", "stay"):
        for method, kw in [("mdta", {}), ("mdta+gm", {}), ("mdta+gm", {"allow_wait": True}),
                           ("mdta+st", {})]:
            plan = solve(inst, method, semantics=semantics, **kw)
            full = solve(inst, method, semantics=semantics, evaluation=ev[semantics], **kw)
            assert (plan.assignment, plan.paths, plan.status) == \
                (full.assignment, full.paths, full.status)
            assert plan.stats["initial_collisions"] == full.stats["initial_collisions"]
            if method != "mdta":
                assert check_plan(inst, plan)[0]
    solve(inst, "mcta", semantics="stay")  # the lazy formulation needs no A either
    with pytest.raises(AssertionError, match="kernels ran"):
        solve(inst, "mcta", semantics="stay", formulation="adjacency")


def test_conflict_graph_budget_refuses_in_one_line(monkeypatch):
    inst = make_instance(grid(4, 4), [0, 3, 12, 15], [15, 12, 3, 0])
    monkeypatch.setattr(importlib.import_module("jaxmrta.limits"), "CONFLICT_GRAPH_BUDGET", 100)
    with pytest.raises(SolverError, match=r"needs the conflict graph A: N\^4 = 256 bytes") as e:
        solve(inst, "mcta+gm", formulation="incidence")
    assert "\n" not in str(e.value)
    assert solve(inst, "mdta+gm").status == solve(inst, "mcta+gm").status == "ok"  # need no A


def test_lazy_mcta_conflict_rows_from_trajectories_equal_the_conflict_graph():
    from jaxmrta.assign.hungarian import assignment_conflicts
    from jaxmrta.assign.mcta import solve_mcta
    from jaxmrta.paths.collisions import chosen_conflicts

    for seed in range(12):
        inst = random_instance(seed)
        for semantics in ("vanish", "stay"):
            ev = reference_evaluation(inst, semantics)
            tables = goal_tables(inst.roadmap, inst.starts, inst.goals)
            assert not tables.has_conflict_graph  # the occupancy check, not the graph

            def conflicts(phi, tables=tables, semantics=semantics):
                return chosen_conflicts(tables, phi, semantics)

            rng = np.random.default_rng(seed)
            for _ in range(5):
                phi = rng.permutation(inst.n_robots)
                assert np.array_equal(conflicts(phi), assignment_conflicts(ev.A, phi))
            a = solve_mcta(ev.D, ev.A)
            b = solve_mcta(ev.D, conflicts=conflicts)
            assert (a.phi.tolist(), a.outcome, a.collisions) == (b.phi.tolist(), b.outcome,
                                                                b.collisions)
            for method in ("mcta", "mcta+gm"):
                p = solve(inst, method, semantics=semantics)
                q = solve(inst, method, semantics=semantics, evaluation=ev)
                assert (p.assignment, p.paths, p.status) == (q.assignment, q.paths, q.status)


def random_instance(seed, n=4, m=4, N=6):
    rng = np.random.default_rng(seed)
    return make_instance(grid(n, m), rng.permutation(n * m)[:N].tolist(),
                         rng.permutation(n * m)[:N].tolist())


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_cross_conflicts_is_the_oracle_on_every_pair_across_two_lists(semantics):
    from jaxmrta.paths.collisions import cross_conflicts

    rng = random.Random(11)
    for _ in range(60):
        a = random_paths(rng, 6, rng.randint(0, 5), 6)
        b = random_paths(rng, 6, rng.randint(0, 5), 6)
        expected = np.array([[reference.collide(p, q, semantics) for q in b] for p in a],
                            dtype=bool).reshape(len(a), len(b))
        assert np.array_equal(cross_conflicts(a, b, semantics), expected)
        # the same trajectories as rows padded with -1 (a trajectory table's layout)
        width = max((len(p) for p in a + b), default=0) + 2
        rows = [np.array(p + [-1] * (width - len(p))) for p in a + b]
        assert np.array_equal(cross_conflicts(rows[:len(a)], rows[len(a):], semantics),
                              expected)
    empty = np.full(4, -1)
    assert not cross_conflicts([empty], [np.array([0, -1, -1, -1])], "stay").any()


def test_conflict_pairs_and_chosen_conflicts_from_the_graph_or_the_trajectories():
    from jaxmrta.paths.collisions import chosen_conflicts, conflict_pairs

    assert conflict_pairs(np.zeros((3, 3), dtype=bool)) == []
    m = np.zeros((4, 4), dtype=bool)
    m[0, 3] = m[3, 0] = m[1, 2] = m[2, 1] = True
    assert conflict_pairs(m) == [(0, 3), (1, 2)]
    for seed in range(10):
        inst = random_instance(seed)
        for semantics in ("vanish", "stay"):
            ev = reference_evaluation(inst, semantics)
            tables = goal_tables(inst.roadmap, inst.starts, inst.goals)
            rng = np.random.default_rng(seed)
            for _ in range(4):
                phi = rng.permutation(inst.n_robots)
                graph = chosen_conflicts(ev, phi, semantics)
                assert np.array_equal(graph, chosen_conflicts(tables, phi, semantics))
                paths = [ev.path(i, int(j)) for i, j in enumerate(phi)]
                assert conflict_pairs(graph) == [
                    (i, k) for i in range(len(paths)) for k in range(i + 1, len(paths))
                    if reference.collide(list(paths[i]), list(paths[k]), semantics)]
