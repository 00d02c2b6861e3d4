"""paths/lns.py: the large-neighbourhood search never raises the sum of costs and keeps the
plan valid."""


from cases import random_instance

from jaxmrta import reference
from jaxmrta.paths import lns
from jaxmrta.paths.fields import neighbour_lists
from jaxmrta.paths.graphs import distances_from_goals
from jaxmrta.paths.tswap import tswap
from jaxmrta.roadmap import grid


def test_improve_never_raises_the_sum_of_costs():
    rm = grid(6, 6)
    nbrs = neighbour_lists(rm)
    inst = random_instance(rm, 14, 3, disjoint=True)
    starts, gv = inst.starts.tolist(), inst.goals.tolist()
    dist = distances_from_goals(rm, gv)
    out = tswap(nbrs, starts, gv, list(range(14)), dist)
    phi, paths = out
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
    rm = grid(6, 6)
    nbrs = neighbour_lists(rm)
    inst = random_instance(rm, 16, 5, disjoint=True)
    starts, gv = inst.starts.tolist(), inst.goals.tolist()
    dist = distances_from_goals(rm, gv)
    phi, paths = tswap(nbrs, starts, gv, list(range(16)), dist)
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
