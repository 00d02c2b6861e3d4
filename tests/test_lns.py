"""paths/lns.py: the large-neighbourhood search never raises the sum of costs and keeps the
plan valid."""


import pytest
from cases import random_instance

from jaxmrta import reference
from jaxmrta.inputs.roadmap import grid
from jaxmrta.paths import lns
from jaxmrta.paths.fields import neighbour_lists, shortest_path
from jaxmrta.paths.graphs import distances_from_goals
from jaxmrta.paths.tswap import tswap


def tswap_start(n: int, seed: int):
    """``(nbrs, starts, goals, dist, phi, paths)``: TSWAP's plan for ``n`` robots on a 6x6
    grid, seeded (distinct starts and goals), where the searches start."""
    rm = grid(6, 6)
    nbrs = neighbour_lists(rm)
    inst = random_instance(rm, n, seed, disjoint=True)
    starts, gv = inst.starts.tolist(), inst.goals.tolist()
    dist = distances_from_goals(rm, gv)
    phi, paths = tswap(nbrs, starts, gv, list(range(n)), dist)
    return nbrs, starts, gv, dist, phi, paths


def test_improve_never_raises_the_sum_of_costs():
    nbrs, starts, gv, dist, phi, paths = tswap_start(14, 3)
    before = sum(len(p) - 1 for p in paths)
    for reassign in (False, True):
        phi2, better = lns.improve(nbrs, starts, gv, phi, dist, paths, "stay", iterations=40,
                               reassign=reassign)
        assert sum(len(p) - 1 for p in better) <= before
        assert sorted(phi2) == list(range(14)) and (reassign or phi2 == list(phi))
        assert all(p[-1] == gv[phi2[i]] for i, p in enumerate(better))
        assert reference.count_collisions([list(p) for p in better], "stay") == 0
    assert reference.count_collisions([list(p) for p in better], "stay") == 0


def test_improve_with_patience_stops_and_keeps_the_plan_valid():
    """With no iteration bound the search stops after ``patience`` idle iterations (or when
    no robot is delayed), never raises the sum of costs, and tallies its iterations."""
    nbrs, starts, gv, dist, phi, paths = tswap_start(16, 5)
    before = sum(len(p) - 1 for p in paths)
    events = {}
    phi2, better = lns.improve(nbrs, starts, gv, phi, dist, paths, "stay", iterations=None,
                           patience=10, events=events)
    after = sum(len(p) - 1 for p in better)
    assert after <= before and events["lns_iterations"] >= 1
    assert events["lns_accepted"] <= events["lns_iterations"]
    delayed = [i for i, p in enumerate(better) if len(p) - 1 > dist[phi2[i]][starts[i]]]
    assert not delayed or events["lns_iterations"] >= 10
    assert all(p[-1] == gv[phi2[i]] for i, p in enumerate(better))
    assert reference.count_collisions([list(p) for p in better], "stay") == 0


def _tswap_start(n, seed, size=6):
    rm = grid(size, size)
    inst = random_instance(rm, n, seed, disjoint=True)
    starts, gv = inst.starts.tolist(), inst.goals.tolist()
    dist = distances_from_goals(rm, gv)
    phi, paths = tswap(neighbour_lists(rm), starts, gv, list(range(n)), dist)
    return neighbour_lists(rm), starts, gv, phi, dist, paths


def test_improve_is_seeded():
    args = _tswap_start(12, 7)
    runs = [lns.improve(*args, "stay", iterations=30, seed=s) for s in (4, 4, 5)]
    assert runs[0] == runs[1]
    for _, paths in runs:
        assert reference.count_collisions([list(p) for p in paths], "stay") == 0


def test_improve_with_no_delayed_robot_or_no_iteration_changes_nothing():
    """Shortest paths that do not collide leave nothing to improve; ``iterations=0`` runs
    none."""
    rm = grid(4, 4)
    nbrs = neighbour_lists(rm)
    starts, gv = [0, 15], [3, 12]
    dist = distances_from_goals(rm, gv)
    paths = [shortest_path(nbrs, dist[j], s) for j, s in enumerate(starts)]
    events = {}
    assert lns.improve(nbrs, starts, gv, [0, 1], dist, paths, "vanish", events=events) == ([0, 1], paths)
    assert events == {"lns_iterations": 0, "lns_accepted": 0}
    args = _tswap_start(12, 7)
    events = {}
    assert lns.improve(*args, "stay", iterations=0, events=events) == (args[3], args[5])
    assert events["lns_iterations"] == 0


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_improve_for_the_makespan_never_raises_either_figure(semantics):
    nbrs, starts, gv, phi, dist, paths = _tswap_start(14, 2)
    before = (max(len(p) - 1 for p in paths), sum(len(p) - 1 for p in paths))
    phi2, better = lns.improve(nbrs, starts, gv, phi, dist, paths, semantics, iterations=40,
                               objective="makespan")
    assert max(len(p) - 1 for p in better) <= before[0]
    assert sum(len(p) - 1 for p in better) <= before[1]
    assert all(p[0] == starts[i] and p[-1] == gv[phi2[i]] for i, p in enumerate(better))
    assert reference.count_collisions([list(p) for p in better], semantics) == 0


@pytest.mark.parametrize("seed", range(4))
def test_shorten_lowers_the_makespan_and_keeps_the_plan_valid(seed):
    """shorten on TSWAP's plans: every goal held once and reached, collision-free, the
    makespan never above the start's and here always lower; seeded."""
    nbrs, starts, gv, dist, phi, paths = tswap_start(14, seed)
    before = max(len(p) - 1 for p in paths)
    events = {}
    phi2, shorter = lns.shorten(nbrs, starts, gv, phi, dist, paths, "stay", target=0,
                                iterations=60, events=events)
    assert sorted(phi2) == list(range(14))
    assert all(p[0] == starts[i] and p[-1] == gv[phi2[i]] for i, p in enumerate(shorter))
    assert reference.count_collisions([list(p) for p in shorter], "stay") == 0
    assert max(len(p) - 1 for p in shorter) < before
    assert events["shorten_iterations"] <= 60 and events["shorten_accepted"] >= 1
    again = lns.shorten(nbrs, starts, gv, phi, dist, paths, "stay", target=0, iterations=60)
    assert again == (phi2, shorter)


def test_shorten_stops_at_its_target():
    nbrs, starts, gv, dist, phi, paths = tswap_start(14, 1)
    makespan = max(len(p) - 1 for p in paths)
    events = {}
    assert lns.shorten(nbrs, starts, gv, phi, dist, paths, "stay", target=makespan,
                       iterations=60, events=events) == (list(phi), list(paths))
    assert events["shorten_iterations"] == 0
    _, shorter = lns.shorten(nbrs, starts, gv, phi, dist, paths, "stay", target=makespan - 1,
                             iterations=60)
    assert max(len(p) - 1 for p in shorter) == makespan - 1
