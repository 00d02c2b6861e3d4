"""paths/prioritized.py: goal exchanges (untangle) keep the total and lower goal crossings."""


import pytest
from cases import random_instance

from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.paths.fields import neighbour_lists
from jaxmrta.paths.graphs import canonical_path, distances_from_goals
from jaxmrta.paths.prioritized import untangle


def crossings(nbrs, starts, gv, phi, dist):
    goal_set = set(gv)
    return sum(v in goal_set for i, s in enumerate(starts)
               for v in canonical_path(nbrs, dist[phi[i]], s)[1:-1])


@pytest.mark.parametrize("seed", range(12))
def test_untangle_keeps_the_total_and_lowers_goal_crossings(seed):
    rm = grid(7, 7)
    inst = random_instance(rm, 20, seed)
    starts, gv = inst.starts.tolist(), inst.goals.tolist()
    nbrs, dist = neighbour_lists(rm), distances_from_goals(rm, gv)
    from jaxmrta.assign.hungarian import solve_mdta

    phi = solve_mdta(dist[:, starts].T).tolist()
    new = untangle(nbrs, starts, gv, phi, dist)
    assert sorted(new) == list(range(20))
    total = lambda f: sum(int(dist[f[i]][s]) for i, s in enumerate(starts))  # noqa: E731
    assert total(new) == total(phi)  # still an MDTA assignment
    assert crossings(nbrs, starts, gv, new, dist) <= crossings(nbrs, starts, gv, phi, dist)
    # No exchange is left that would lower the crossings at equal total.
    assert untangle(nbrs, starts, gv, new, dist) == new


def test_untangle_lets_a_robot_stop_on_the_goal_it_crosses():
    line = from_edges(3, [(0, 1), (1, 2)])  # robot 0 at 0 -> 2 crosses goal 1 of robot 1 at 2
    nbrs, dist = neighbour_lists(line), distances_from_goals(line, [2, 1])
    assert untangle(nbrs, [0, 2], [2, 1], [0, 1], dist) == [1, 0]
