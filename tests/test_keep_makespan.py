"""Planning that keeps the makespan: graph modification, its wait options and the space-time
layer under the objective "makespan" prefer resolutions that keep every robot within the
current latest arrival; under "sum" they are the thesis's choices unchanged."""

import pytest

from jaxmrta.errors import SolverError
from jaxmrta.paths.graphs import collisions
from jaxmrta.paths.modify import (
    TABLE_4_1,
    WAIT_OPTIONS,
    PathContext,
    best_candidate,
    evaluate_options,
    modify_graphs,
)
from jaxmrta.roadmap import from_edges

# A plus-shaped tree: centre 0; arms 1-2-3 (left), 4-5-6 (right), 7-8-9 (top), 10 (bottom).
PLUS = from_edges(11, [(0, 1), (1, 2), (2, 3), (0, 4), (4, 5), (5, 6), (0, 7), (7, 8), (8, 9),
                       (0, 10)])
# Robot 0 crosses left to right (6 steps, the latest arrival); robot 1 comes down from the top
# to the bottom (4 steps); both reach the centre at t = 3.  On a tree no edge removal leaves a
# path and the goal exchange keeps the collision, so only the waits resolve it, at equal J.
STARTS, GOALS = [3, 9], [6, 10]


def plus_states(semantics):
    ctx = PathContext(PLUS.neighbours, STARTS, GOALS, None, semantics)
    return ctx, [ctx.state(0, 0), ctx.state(1, 1)]


@pytest.mark.parametrize("semantics", ["stay", "vanish"])
def test_the_wait_goes_to_the_robot_with_slack(semantics):
    ctx, states = plus_states(semantics)
    assert [s.length for s in states] == [6, 4]
    (_, _, col), = collisions([s.path for s in states], semantics)
    cands = evaluate_options(ctx, states[0], states[1], col, TABLE_4_1 + WAIT_OPTIONS)
    assert sorted(c.option.number for c in cands) == [7, 8]
    assert cands[0].J == cands[1].J == 11
    # The thesis's score: ties to the lower number, robot 0 (the latest) waits.
    assert best_candidate(cands).option.number == 7
    # Kept within the latest arrival (6): robot 1 waits instead.
    assert best_candidate(cands, bound=6).option.number == 8
    by_objective = {}
    for objective in ("sum", "makespan"):
        res = modify_graphs(ctx, states, options=TABLE_4_1 + WAIT_OPTIONS, objective=objective)
        assert res.status == "ok" and not res.collisions
        assert not collisions([s.path for s in res.states], semantics)
        by_objective[objective] = [s.length for s in res.states]
    assert by_objective["sum"] == [7, 4]
    assert by_objective["makespan"] == [6, 5]
    assert sum(by_objective["sum"]) == sum(by_objective["makespan"])


def test_an_unknown_objective_is_refused():
    ctx, states = plus_states("stay")
    with pytest.raises(SolverError, match="unknown objective 'latest': use one of sum, makespan"):
        modify_graphs(ctx, states, objective="latest")


@pytest.mark.parametrize("seed", range(6))
def test_decremental_distances_match_a_fresh_search(seed):
    """distances_after_removal against distances_to on random removal sequences."""
    import numpy as np

    from jaxmrta.paths.graphs import distances_after_removal, distances_to, edge_key
    from jaxmrta.roadmap import obstacle_grid

    rng = np.random.default_rng(seed)
    rm = obstacle_grid(9, 9, 0.2, rng)
    nb = rm.neighbours
    edges = [edge_key(int(u), int(v)) for u, v in np.asarray(rm.edges)]
    for goal in rng.choice(rm.n_vertices, 3, replace=False).tolist():
        removed = frozenset()
        dist = distances_to(nb, goal)
        order = rng.permutation(len(edges))[: len(edges) // 2]
        for idx in order.tolist():
            removed = removed | {edges[idx]}
            dist = distances_after_removal(nb, dist, removed, edges[idx], limit=rm.n_vertices)
            assert dist.dtype == np.int32
            np.testing.assert_array_equal(dist, distances_to(nb, goal, removed))
