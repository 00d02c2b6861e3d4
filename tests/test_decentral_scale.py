"""The decentralized methods without the full conflict graph: each robot's local conflict rows
(exact against A), the host trajectories (exact against the evaluation), an evaluation with
only ``D`` and ``path(i, j)``, the connectivity refusal before any trajectory is computed, the
sparse radius guarantee, and a 200-robot run on a 32x32 obstacle map."""

import importlib

import numpy as np
import pytest

import jaxmrta
from jaxmrta import grid, hexagonal
from jaxmrta.check import check_plan
from jaxmrta.decentral import (
    DisconnectedError,
    check_connected_at,
    components,
    local_conflict_rows,
    neighbourhoods,
    required_rcom,
)
from jaxmrta.inputs.instance import make_instance
from jaxmrta.inputs.roadmap import obstacle_grid
from jaxmrta.methods.decentralized import solve_decentralized
from jaxmrta.paths.tables import goal_tables
from jaxmrta.source import table_from_paths
from jaxmrta.testing import reference_evaluation

methods_module = importlib.import_module("jaxmrta.methods.decentralized")


def draw(rng, roadmap, N):
    v = rng.permutation(roadmap.n_vertices)
    goals = v[N : 2 * N] if rng.random() < 0.5 else rng.permutation(roadmap.n_vertices)[:N]
    return make_instance(roadmap, v[:N].tolist(), goals.tolist())


def instances(seed, count):
    rng = np.random.default_rng(seed)
    for trial in range(count):
        r = obstacle_grid(6, 6, 0.2, rng) if trial % 2 else grid(4, 5)
        if r.n_vertices < 6:
            continue
        yield draw(rng, r, int(rng.integers(2, min(9, r.n_vertices // 2) + 1)))


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_local_conflict_rows_are_exactly_the_full_graphs_rows(semantics):
    """Robot i's rows A[i, :, N_i, :] built from its and its neighbours' trajectories equal
    the oracle's full A, for every robot and neighbourhood (all others, and a subset)."""
    checked = 0
    for instance in instances(7, 16):
        ev = reference_evaluation(instance, semantics)
        A = np.asarray(ev.A)
        N = instance.n_robots
        for i in range(N):
            for ks in ([k for k in range(N) if k != i], [k for k in range(N) if k % 2 != i % 2]):
                table = ev.trajectory_table([i, *ks])
                rows = local_conflict_rows(table[0], table[1:], semantics)
                np.testing.assert_array_equal(rows, A[i][:, ks, :])
                host = goal_tables(instance.roadmap, instance.starts,
                                   instance.goals).trajectory_table([i, *ks])
                np.testing.assert_array_equal(
                    local_conflict_rows(host[0], host[1:], semantics), rows)
                checked += rows.sum()
    assert checked > 0


def test_host_evaluation_matches_the_oracle():
    for instance in instances(3, 12):
        ev = reference_evaluation(instance, "vanish")
        host = goal_tables(instance.roadmap, instance.starts, instance.goals)
        np.testing.assert_array_equal(host.D, np.asarray(ev.D))
        np.testing.assert_array_equal(host.starts, np.asarray(ev.starts))
        N = instance.n_robots
        for i in range(N):
            for j in range(N):
                assert host.path(i, j) == ev.path(i, j)


class PathsOnly:
    """A trajectory source that answers ``path(i, j)`` only (no paths array, no A, no goal
    distances)."""

    has_conflict_graph = False

    def __init__(self, ev):
        self.D = np.asarray(ev.D)
        self.starts = np.asarray(ev.starts)
        self._ev = ev

    def path(self, i, j):
        return self._ev.path(i, j)

    def trajectory_table(self, robots):
        return table_from_paths(self, robots)

    def goal_distances(self, j):
        return None

    def assignment_conflicts(self, phi):
        raise AssertionError("no conflict graph")

    @property
    def A(self):
        raise AssertionError("no conflict graph")


@pytest.mark.parametrize("allow_wait", [False, True])
def test_an_evaluation_with_paths_only_gives_the_same_plans(allow_wait):
    """The same plans and statistics from a full Evaluation, from an object with D and
    path(i, j), and with no evaluation (host trajectories), for every initial assignment."""
    for instance in instances(11, 10):
        for semantics in ("vanish", "stay"):
            ev = reference_evaluation(instance, semantics)
            for initial in ("mdta", "mcta", "random"):
                opts = {"rcom": 3.0, "semantics": semantics, "allow_wait": allow_wait}
                try:
                    full = solve_decentralized(instance, ev, opts, initial)
                except DisconnectedError:
                    continue
                for other in (PathsOnly(ev), None):
                    plan = solve_decentralized(instance, other, opts, initial)
                    assert (plan.assignment, plan.paths, plan.status) == \
                        (full.assignment, full.paths, full.status)
                    same = ("initial_collisions", "initial_total_distance", "messages",
                            "steps", "cbaa_rounds", "alg7_calls")
                    assert {k: plan.stats[k] for k in same} == {k: full.stats[k] for k in same}


def test_connectivity_from_coordinates_agrees_with_the_neighbourhoods():
    rng = np.random.default_rng(4)
    r = grid(8, 8)
    for _ in range(40):
        N = int(rng.integers(1, 20))
        pos = rng.choice(64, size=N, replace=False).tolist()
        rcom = float(rng.choice([1.0, 1.5, 2.0, 3.0]))
        connected = len(components(neighbourhoods(r.coords, pos, [True] * N, rcom))) == 1
        if connected:
            check_connected_at(r.coords, pos, rcom)
        else:
            with pytest.raises(DisconnectedError, match="components of sizes"):
                check_connected_at(r.coords, pos, rcom)


def test_disconnected_refusal_comes_before_any_trajectory(monkeypatch):
    """CBAA's refusal reads only the start coordinates: neither the host trajectories nor the
    kernels are asked for anything (solve() leaves the evaluation to the method)."""
    def forbidden(*args, **kwargs):
        raise AssertionError("computed trajectories before checking the network")

    monkeypatch.setattr(methods_module, "OwnPlanning", forbidden)
    monkeypatch.setattr(importlib.import_module("jaxmrta.evaluation"), "evaluate", forbidden)
    instance = make_instance(grid(1, 9), [0, 8], [4, 5])
    for initial in ("mdta", "mcta"):
        with pytest.raises(DisconnectedError, match="2 components"):
            solve_decentralized(instance, None, {"rcom": 2.0}, initial)
        with pytest.raises(DisconnectedError):
            jaxmrta.solve(instance, f"dec-{initial}+gm", rcom=2.0)


def _required_rcom_dense(roadmap):
    adj = np.asarray(roadmap.adjacency, dtype=np.int32)
    if not adj.any():
        return 0.0
    within2 = (adj > 0) | ((adj @ adj) > 0)
    np.fill_diagonal(within2, False)
    us, vs = np.nonzero(np.triu(within2, k=1))
    c = np.asarray(roadmap.coords, dtype=np.float64)
    return float(np.max(np.linalg.norm(c[us] - c[vs], axis=1)))


def test_required_rcom_matches_the_dense_two_hop_definition():
    rng = np.random.default_rng(9)
    roadmaps = [grid(1, 1), grid(1, 2), grid(3, 4), hexagonal(3, 3)]
    roadmaps += [obstacle_grid(7, 7, 0.3, rng) for _ in range(6)]
    for r in roadmaps:
        assert required_rcom(r) == pytest.approx(_required_rcom_dense(r))


def test_two_hundred_robots_on_a_32x32_obstacle_map():
    """dec-mdta+gm with waits at N = 200 on a seeded 32x32 grid with a tenth of the cells
    blocked (the size of random-32-32-10), R_com the smallest radius at which the start
    positions' network is connected, no A built: the network just below that radius is
    refused, and at it the run ends ok under "vanish" and passes the independent checker."""
    from scipy.sparse.csgraph import minimum_spanning_tree
    from scipy.spatial import distance_matrix

    rng = np.random.default_rng(1)
    r = obstacle_grid(32, 32, 0.1, rng)
    instance = draw(rng, r, 200)
    xy = np.asarray(r.coords, dtype=np.float64)[instance.starts]
    rcom = max(float(minimum_spanning_tree(distance_matrix(xy, xy)).max()), required_rcom(r))
    assert rcom > 2.0
    with pytest.raises(DisconnectedError):
        solve_decentralized(instance, None, {"rcom": rcom * 0.99}, "mdta")
    plan = solve_decentralized(instance, None, {"rcom": rcom, "allow_wait": True}, "mdta")
    assert plan.status == "ok", plan.reason
    ok, problem = check_plan(instance, plan)
    assert ok, problem
    assert plan.stats["messages"] > 0 and plan.stats["cbaa_rounds"] > 0
