"""Local graph modification (Algorithms 3, 4; Table 4.1)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from jaxmrta import make_instance, reference
from jaxmrta.assign import conflicting_pairs, solve_mdta
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.paths.avoidance import (
    TABLE_4_1,
    WAIT_OPTIONS,
    PathContext,
    RobotState,
    apply_option,
    best_candidate,
    edge_before_or_on,
    score_options,
    wait_before,
)
from jaxmrta.paths.collisions import Collision, first_collision
from jaxmrta.paths.graphs import canonical_path, distances_to
from jaxmrta.paths.modify import modify_graphs
from jaxmrta.testing import reference_evaluation


def context(instance, semantics="vanish", evaluation=True):
    ev = reference_evaluation(instance, semantics) if evaluation else None
    return PathContext(instance.roadmap.neighbours, instance.starts, instance.goals, ev,
                       semantics), ev


def random_instance(seed, n=4, m=4, N=5):
    rng = np.random.default_rng(seed)
    V = n * m
    return make_instance(grid(n, m), rng.permutation(V)[:N].tolist(),
                         rng.permutation(V)[:N].tolist())


def test_table_4_1():
    assert [(o.number, o.swap, o.modify) for o in TABLE_4_1] == [
        (1, False, None), (2, True, None), (3, False, 0), (4, False, 1), (5, True, 0),
        (6, True, 1)]


def test_edge_before_or_on():
    path = (0, 1, 2, 5)
    assert edge_before_or_on(path, Collision(2, 2, None)) == (1, 2)  # vertex at t = 2
    assert edge_before_or_on(path, Collision(3, -1, (2, 5))) == (2, 5)  # swap during 2..3
    assert edge_before_or_on(path, Collision(7, 5, None)) == (2, 5)  # parked ("stay")
    assert edge_before_or_on((4,), Collision(1, 4, None)) is None


def test_states_follow_the_evaluation_and_the_canonical_rule():
    inst = random_instance(0)
    ctx, ev = context(inst)
    nb = inst.roadmap.neighbours
    for i in range(inst.n_robots):
        for j in range(inst.n_robots):
            s = ctx.state(i, j)
            assert list(s.path) == ev.paths[i, j, : ev.D[i, j] + 1].tolist()
            removed = frozenset({(min(s.path[0], s.path[1]), max(s.path[0], s.path[1]))}) \
                if len(s.path) > 1 else frozenset()
            t = ctx.state(i, j, removed)
            d = distances_to(nb, int(inst.goals[j]), removed)
            assert t.path == (None if canonical_path(nb, d, int(inst.starts[i]), removed) is None
                              else tuple(canonical_path(nb, d, int(inst.starts[i]), removed)))
            if t.path is not None:
                for u, v in zip(t.path, t.path[1:], strict=False):
                    assert (min(u, v), max(u, v)) not in removed


def test_figure_b1_resolved_by_one_edge_removal():
    inst = make_instance(grid(2, 3), [4, 2], [1, 0])
    ctx, ev = context(inst)
    phi = solve_mdta(ev.D)
    states = [ctx.state(i, int(j)) for i, j in enumerate(phi)]
    col = ctx.first_collision(states[0], states[1])
    assert col is not None
    cands = score_options(ctx, states[0], states[1], col)
    assert all(c.option.number != 1 for c in cands)  # option 1 keeps the collision
    best = best_candidate(cands)
    assert best.removes_edge
    assert first_collision(best.state_i.path, best.state_k.path) is None
    res = modify_graphs(ctx, states)
    assert res.status == "ok" and res.collisions == () and res.edge_removals == 1


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_star_stops_with_a_reason(semantics):
    rm = from_edges(4, [(0, 1), (0, 2), (0, 3)], [[0, 0], [-1, 0], [1, 0], [0, 1]])
    inst = make_instance(rm, [1, 2], [0, 3])
    ctx, ev = context(inst, semantics)
    states = [ctx.state(0, 0), ctx.state(1, 1)]
    res = modify_graphs(ctx, states)
    assert res.status == "no_collision_free_plan"
    assert "robots 0 and 1" in res.reason and res.collisions == ((0, 1),)
    assert res.stuck[:2] == (0, 1)


def test_option_without_path_is_infeasible():
    # A path graph 0-1-2: removing the only edge leaves no path (Assumption 1 fails).
    rm = from_edges(3, [(0, 1), (1, 2)])
    inst = make_instance(rm, [0, 2], [2, 0])
    ctx, _ = context(inst)
    si, sk = ctx.state(0, 0), ctx.state(1, 1)
    col = ctx.first_collision(si, sk)
    assert col == Collision(1, 1, None)
    for option in TABLE_4_1[2:]:  # every removal disconnects (3, 4) or is not needed (5, 6)
        assert apply_option(ctx, option, si, sk, col) is None
    (only,) = score_options(ctx, si, sk, col)
    assert only.option.number == 2 and only.J == 0  # each robot takes the goal it stands on


def test_no_collision_means_only_keep_or_exchange():
    """With ``col=None`` (Algorithm 7's first branch) only options 1 and 2 can compete."""
    inst = random_instance(3)
    ctx, ev = context(inst)
    phi = solve_mdta(ev.D)
    s = [ctx.state(i, int(j)) for i, j in enumerate(phi)]
    for i in range(inst.n_robots):
        for k in range(i + 1, inst.n_robots):
            if ctx.first_collision(s[i], s[k]) is None:
                cands = score_options(ctx, s[i], s[k], None)
                assert {c.option.number for c in cands} <= {1, 2}
                assert cands[0].option.number == 1 and cands[0].J == s[i].length + s[k].length


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_random_instances_end_collision_free_or_say_why(semantics):
    for seed in range(40):
        inst = random_instance(seed, 4, 4, 6)
        ctx, ev = context(inst, semantics)
        phi = solve_mdta(ev.D)
        states = [ctx.state(i, int(j)) for i, j in enumerate(phi)]
        res = modify_graphs(ctx, states, initial_pairs=conflicting_pairs(ev.A, phi))
        paths = [list(s.path) for s in res.states]
        truth = [(i, k) for i in range(len(paths)) for k in range(i + 1, len(paths))
                 if reference.collide(paths[i], paths[k], semantics)]
        assert list(res.collisions) == truth
        if res.status == "ok":
            assert truth == []
        else:
            assert res.reason and truth
        assert sorted(s.goal for s in res.states) == list(range(inst.n_robots))
        for s in res.states:
            assert s.path[0] == inst.starts[s.robot] and s.path[-1] == inst.goals[s.goal]
            for u, v in zip(s.path, s.path[1:], strict=False):
                assert inst.roadmap.adjacency[u, v] and (min(u, v), max(u, v)) not in s.removed
        removed = sum(len(s.removed) for s in res.states)
        assert removed == res.edge_removals  # every removal is a new edge (monotone)


def test_goal_exchange_monitor_prevents_revisits():
    """Stripping every removal option leaves only exchanges: the loop must still end."""
    for seed in range(30):
        inst = random_instance(seed, 3, 4, 5)
        ctx, ev = context(inst)
        phi = solve_mdta(ev.D)
        states = [ctx.state(i, int(j)) for i, j in enumerate(phi)]
        res = modify_graphs(ctx, states, options=TABLE_4_1[:2])
        assert res.edge_removals == 0
        assert res.status in ("ok", "no_collision_free_plan")
        assert res.iterations <= 120  # at most N! assignments visited


@given(seed=st.integers(0, 10_000), semantics=st.sampled_from(["vanish", "stay"]))
def test_property_states_consistent(seed, semantics):
    inst = random_instance(seed, 3, 3, 4)
    ctx, ev = context(inst, semantics)
    phi = solve_mdta(ev.D)
    res = modify_graphs(ctx, [ctx.state(i, int(j)) for i, j in enumerate(phi)])
    for s in res.states:
        again = ctx.state(s.robot, s.goal, s.removed)
        assert again.path == s.path
    assert isinstance(res.states[0], RobotState)


@pytest.mark.parametrize("seed", range(30))
def test_distances_on_modified_graphs_match_the_oracle(seed):
    """distances_to (scipy BFS on the CSR arrays less the removed edges) against the
    plain-Python Dijkstra of the reference on the same modified graph."""
    import math
    import random

    from jaxmrta import reference
    from jaxmrta.constants import UNREACHABLE
    from jaxmrta.inputs.roadmap import from_edges
    from jaxmrta.paths.graphs import csr_arrays, distances_to, edge_key

    rng = random.Random(seed)
    V = rng.randint(1, 30)
    edges = sorted({edge_key(rng.randrange(V), rng.randrange(V)) for _ in range(2 * V)} - {(v, v) for v in range(V)})
    R = from_edges(V, edges)
    removed = frozenset(rng.sample(edges, min(len(edges), rng.randint(0, 5))))
    kept = [[w for w in map(int, R.neighbours[u]) if edge_key(u, w) not in removed] for u in range(V)]
    for target in rng.sample(range(V), min(V, 4)):
        want = [UNREACHABLE if math.isinf(d) else int(d) for d in reference.dijkstra(kept, target)[0]]
        assert distances_to(R.neighbours, target, removed).tolist() == want
        assert distances_to(R.neighbours, target, removed, csr_arrays(R.neighbours)).tolist() == want


def test_wait_option_and_loop():
    assert wait_before((5, 6, 7), 2) == (5, 6, 6, 7)
    assert wait_before((5, 6, 7), 3) is None and wait_before((5,), 1) is None
    # A crossing: 3 -> 4 -> 5 and 1 -> 4 -> 7 meet on the centre 4 of a 3x3 grid at t = 1.
    rm = grid(3, 3)
    inst = make_instance(rm, [3, 1], [5, 7])
    ctx = PathContext(rm.neighbours, [3, 1], [5, 7], None, "stay")
    states = [ctx.state(0, 0), ctx.state(1, 1)]
    assert first_collision(states[0].path, states[1].path, "stay") is not None
    res = modify_graphs(ctx, states, options=TABLE_4_1 + WAIT_OPTIONS)
    assert res.status == "ok" and res.stuck is None and res.iterations >= 1
    out = res.states
    assert first_collision(out[0].path, out[1].path, "stay") is None
    del inst
