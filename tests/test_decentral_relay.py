"""resolution="relay" of the decentralized methods (beyond the thesis): the flood's hop
distances and messages worked by hand, the relayed pairs, a parked robot sent on before the
robot that wants its vertex comes near, valid plans with every message counted, and the
refusals."""

import numpy as np
import pytest
from cases import assert_counted_stay_plan, grid_instances

from jaxmrta import grid
from jaxmrta.decentral import (
    CARRIED,
    DecentralOptions,
    MessageCounter,
    neighbourhoods,
    simulate,
)
from jaxmrta.decentral.relay import RELAY_HOPS, hop_distances, relay_pairs
from jaxmrta.errors import JaxmrtaError, SolverError
from jaxmrta.inputs.instance import make_instance
from jaxmrta.inputs.roadmap import from_edges
from jaxmrta.methods.decentralized import solve_decentralized

RELAY = {"semantics": "stay", "allow_wait": True, "resolution": "relay"}


def comb():
    """A corridor ``0 - 1 - ... - 8`` on ``y = 0`` and dead-end teeth ``9, 10, 11`` at
    ``(1, 1), (3, 1), (5, 1)``, hanging from 1, 3 and 5: robots parked on the teeth relay
    between the corridor's ends (``R_com = 2``) and lie on no corridor path."""
    coords = [[x, 0] for x in range(9)] + [[1, 1], [3, 1], [5, 1]]
    edges = [(v, v + 1) for v in range(8)] + [(1, 9), (3, 10), (5, 11)]
    return from_edges(12, edges, coords=np.array(coords, dtype=float))


def comb_instance():
    """Robot 0 at v0 for v8; robot 1 parked on its goal v6, on robot 0's path and four hops
    away (0 - 2 - 3 - 4 - 1 over the teeth's robots 2, 3, 4, parked on 9, 10, 11)."""
    return make_instance(comb(), [0, 6, 9, 10, 11], [8, 6, 9, 10, 11])


def test_hop_distances_and_messages_hand_worked():
    """The comb's communication graph at t = 0 (``R_com = 2``) is the path 0 - 2 - 3 - 4 - 1.
    From robot 0 over 2 hops: robots 0, 2, 3 at 0, 1, 2 hops; round 1 robot 0 sends to its
    one neighbour, round 2 robot 2 to its two: 3 messages of one intention each.  Over every
    hop the flood ends after round 5 (robot 1 forwards to its one neighbour): 8 messages.
    Two sources at the ends for one hop: each sends to its one neighbour."""
    r, inst = comb(), comb_instance()
    nbrs = neighbourhoods(r.coords, inst.starts, [True] * 5, 2.0)
    assert [sorted(n) for n in nbrs] == [[2], [4], [0, 3], [2, 4], [1, 3]]
    H, messages, parts = hop_distances(nbrs, [0], 2)
    assert (H.toarray() - 1).tolist() == [[0, -1, 1, 2, -1]]
    assert (messages, parts) == (3, 3)
    H, messages, parts = hop_distances(nbrs, [0], RELAY_HOPS)
    assert (H.toarray() - 1).tolist() == [[0, 4, 1, 2, 3]]
    assert (messages, parts) == (8, 8)
    H, messages, parts = hop_distances(nbrs, [0, 1], 1)
    assert (H.toarray() - 1).tolist() == [[0, -1, 1, -1, -1], [-1, 0, -1, -1, 1]]
    assert (messages, parts) == (2, 2)
    assert hop_distances(nbrs, [], 3)[1:] == (0, 0)


def test_relay_pairs_hand_worked():
    """Robot 1 parked on v6 lies on robot 0's plan, 4 hops away: one relayed pair.  Not
    within the hops, or a neighbour (met directly), or not on the plan: no pair.  Of two
    plans through its vertex the one reaching it first."""
    r, inst = comb(), comb_instance()
    nbrs = neighbourhoods(r.coords, inst.starts, [True] * 5, 2.0)
    x = list(inst.starts)
    paths = [tuple(range(9)), (6,), (9,), (10,), (11,)]
    moving, parked = [True] + [False] * 4, [False] + [True] * 4
    out = relay_pairs(nbrs, x, paths, moving, parked)
    assert out.pairs == [(1, 0, 4)] and out.messages == 8 == out.parts
    assert relay_pairs(nbrs, x, paths, moving, parked, hops=3).pairs == []
    assert relay_pairs(nbrs, x, [(0, 1, 2)] + paths[1:], moving, parked).pairs == []
    # robot 4 (on v11, a neighbour of robot 1) with a plan through v6, sooner than robot 0's
    paths2 = paths[:4] + [(11, 5, 6, 7)]
    out = relay_pairs(nbrs, x, paths2, [True, False, False, False, True], parked[:4] + [False])
    assert out.pairs == [(1, 0, 4)]  # robot 4 is robot 1's neighbour: met directly
    far = [[0, 0], [1, 0], [2, 0], [3, 0]]
    line = neighbourhoods(np.array(far, dtype=float), [0, 1, 2, 3], [True] * 4, 1.0)
    out = relay_pairs(line, [0, 1, 2, 3], [(0, 1, 2, 3), (1, 2, 3), (2,), (3,)],
                      [True, True, False, False], [False, False, True, True])
    assert out.pairs == [(2, 0, 2), (3, 1, 2)]  # robot 3: robot 1 reaches v3 first


def test_parked_robot_is_sent_on_before_the_robot_comes_near():
    """The comb under "stay" with waits, robot 0 assigned v8 and robot 1 v6 (execution from
    this assignment).  ``"local"``: robot 1 learns of robot 0 when it is two cells away, at
    t = 4, and they exchange goals: robot 1 arrives on v8 at t = 6, robot 0 on v6 at t = 6,
    sum of costs 12.  ``"relay"``: robot 1 learns of robot 0's plan at t = 0 over the teeth
    and they exchange at once: 2 + 6 = 8, the bound; the flood and the relayed meeting are
    counted."""
    inst = comb_instance()
    socs = {}
    for resolution in ("local", "relay"):
        counter = MessageCounter()
        opts = DecentralOptions(rcom=2.0, **dict(RELAY, resolution=resolution))
        ex = simulate(inst, np.arange(5), opts, counter=counter)
        assert ex.status == "ok" and ex.counters["fallback_step"] == -1
        assert [inst.goals[j] for j in ex.assignment] == [6, 8, 9, 10, 11]
        socs[resolution] = sum(len(p) - 1 for p in ex.paths)
        if resolution == "relay":
            assert [list(p) for p in ex.paths[:2]] == [list(range(7)), [6, 7, 8]]
            assert ex.counters["relayed_meetings"] == 1
            # t = 0: 8 flood messages and the meeting's 3 sends forwarded over 3 more hops
            assert counter.counts["relay"] >= 8 + 9
        else:
            assert list(ex.paths[1]) == [6, 6, 6, 6, 6, 7, 8]
            assert counter.counts["relay"] == 0 == ex.counters["relayed_meetings"]
        assert counter.total == sum(n for k, n in counter.counts.items() if k not in CARRIED)
    assert socs == {"local": 12, "relay": 8}
    # over 3 hops robot 1 hears of robot 0 at t = 2, when robot 0 on v2 has robot 3 (on
    # v10) as a neighbour: 0 - 3 - 4 - 1
    opts = DecentralOptions(rcom=2.0, relay_hops=3, **RELAY)
    ex = simulate(inst, np.arange(5), opts)
    assert list(ex.paths[1]) == [6, 6, 6, 7, 8]


def test_relay_plans_are_valid_and_every_message_counted():
    """Seeded crowded grids and obstacle grids, CBAA and the auction: every plan passes the
    independent check, the total is the sum of the kinds, requests equal replies, and
    relayed meetings happen."""
    runs, relayed = 0, 0
    for instance in grid_instances(5, 12, density=0.2, max_robots=18, share=1):
        for assignment in ("cbaa", "auction"):
            opts = dict(RELAY, rcom=2.0, assignment=assignment)
            try:
                plan = solve_decentralized(instance, None, opts, "mdta")
            except JaxmrtaError as e:
                assert "disconnected" in str(e)
                break
            s = assert_counted_stay_plan(instance, plan)
            assert (s["messages_relay"] > 0) == (s["messages_relay_path"] > 0)
            runs += 1
            relayed += s["relayed_meetings"]
    assert runs >= 8 and relayed > 0


def test_relay_refusals():
    instance = make_instance(grid(2, 2), [0, 3], [1, 2])
    with pytest.raises(SolverError, match="needs allow_wait"):
        solve_decentralized(instance, None, {"rcom": 2.0, "resolution": "relay"}, "mdta")
    with pytest.raises(SolverError, match='needs semantics="stay"'):
        solve_decentralized(instance, None, {"rcom": 2.0, "resolution": "relay",
                                             "allow_wait": True}, "mdta")
    with pytest.raises(SolverError, match="use one of thesis, swap, local, relay"):
        solve_decentralized(instance, None, {"rcom": 2.0, "resolution": "relays"}, "mdta")
    for bad in (0, -1, 2.5, True, "3"):
        with pytest.raises(SolverError, match="relay_hops must be a positive whole number"):
            DecentralOptions(rcom=2.0, relay_hops=bad, **RELAY)


def test_relay_hops_reach_the_method_through_solve():
    """``jaxmrta.solve`` passes ``relay_hops`` on: on the comb (the test above) one hop
    relays nothing beyond the neighbours, and robot 1 hears of robot 0 only when it is near;
    the default hops give the bound.  A bad count is refused."""
    import jaxmrta

    inst = comb_instance()
    plans = {hops: jaxmrta.solve(inst, "dec-mdta+gm", rcom=2.0, relay_hops=hops, **RELAY)
             for hops in (1, RELAY_HOPS)}
    socs = {hops: sum(len(p) - 1 for p in plan.paths[:2]) for hops, plan in plans.items()}
    assert socs[RELAY_HOPS] == 8 < socs[1], socs
    with pytest.raises(SolverError, match="relay_hops must be a positive whole number"):
        jaxmrta.solve(inst, "dec-mdta+gm", rcom=2.0, relay_hops=0, **RELAY)


def _relay_pairs_by_sources(nbrs, vertices, paths, moving, parked, hops):
    """The relay's pairs as the module docstring states them, source by source from
    :func:`hop_distances` (the reference for the table and the vertex index)."""
    sources = [i for i, m in enumerate(moving) if m and paths[i] is not None]
    H, messages, parts = hop_distances(nbrs, sources, hops)
    H = H.toarray() - 1
    pairs = []
    for p in [i for i, q in enumerate(parked) if q]:
        best = None
        for si, a in enumerate(sources):
            h = int(H[si, p])
            if h >= 2 and vertices[p] in paths[a]:
                key = (paths[a].index(vertices[p]), a)
                if best is None or key < best[0]:
                    best = (key, a, h)
        if best is not None:
            pairs.append((p, best[1], best[2]))
    return pairs, messages, parts


@pytest.mark.parametrize("seed", range(20))
def test_the_hop_table_and_pairs_agree_with_the_flood_source_by_source(seed):
    """Random communication graphs and plans: :func:`hop_table`'s distances, messages and parts
    are :func:`hop_distances`'s, and :func:`relay_pairs` (lossless: the table and an index of
    the plans' vertices) gives the reference's pairs."""
    from jaxmrta.decentral.relay import hop_table

    rng = np.random.default_rng(seed)
    N, V = int(rng.integers(2, 30)), int(rng.integers(3, 15))
    xy = rng.uniform(0, 6, (N, 2))
    nbrs = neighbourhoods(xy, list(range(N)), [True] * N, float(rng.uniform(0.8, 2.5)))
    hops = int(rng.integers(1, 8))
    moving = rng.random(N) < 0.6
    sources = np.flatnonzero(moving).tolist()
    H, messages, parts = hop_distances(nbrs, sources, hops)
    dist, m2, p2 = hop_table(nbrs, sources, hops)
    assert np.array_equal(dist, H.toarray() - 1) and (m2, p2) == (messages, parts)
    vertices = rng.integers(0, V, N).tolist()
    paths = [tuple(rng.integers(0, V, int(rng.integers(1, 8))).tolist()) if m else (v,)
             for m, v in zip(moving, vertices, strict=True)]
    parked = (~moving) & (rng.random(N) < 0.8)
    out = relay_pairs(nbrs, vertices, paths, moving.tolist(), parked.tolist(), hops)
    assert (out.pairs, out.messages, out.parts) == _relay_pairs_by_sources(
        nbrs, vertices, paths, moving.tolist(), parked.tolist(), hops)
