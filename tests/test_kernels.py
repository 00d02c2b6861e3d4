"""Kernels held exactly against the plain-Python oracle (jaxmrta.reference)."""

import itertools

import jax
import jax.numpy as jnp
import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from jaxmrta import reference
from jaxmrta.evaluation import evaluate, iter_evaluate, sample_deployments
from jaxmrta.inputs import gridmap
from jaxmrta.inputs import roadmap as rm
from jaxmrta.kernels import (
    assignment_collisions,
    conflict_bits_batch,
    evaluate_batch,
    evaluate_deployment,
    mdta_batch,
    roadmap_tables,
    unpack_conflicts,
)
from jaxmrta.types import UNREACHABLE

MAP_WITH_OBSTACLES = """type octile
height 6
width 7
map
...@...
.@...T.
.@.@...
...@.@.
.T.....
...@..G
"""


def movingai_roadmap(tmp_path_factory=None):
    import tempfile

    with tempfile.NamedTemporaryFile("w", suffix=".map", delete=False) as f:
        f.write(MAP_WITH_OBSTACLES)
    return gridmap.from_movingai(f.name)


ROADMAPS = {
    "grid5x6": lambda: rm.grid(5, 6),
    "hex3x3": lambda: rm.hexagonal(3, 3),
    "movingai": movingai_roadmap,
    "line7": lambda: rm.from_edges(7, [(v, v + 1) for v in range(6)]),
}


def oracle(R, starts, goals, semantics):
    nbrs = reference.adjacency_lists(R.adjacency.tolist())
    xi = reference.trajectories(nbrs, starts, goals)
    N = len(starts)
    A = np.zeros((N,) * 4, dtype=bool)
    for key in reference.conflict_graph(xi, semantics):
        A[key] = True
    return xi, A


def assert_matches_oracle(R, starts, goals, semantics):
    ev = evaluate(R, starts, goals, semantics)
    xi, A = oracle(R, list(starts), list(goals), semantics)
    N = len(starts)
    D, P = np.asarray(ev.D), np.asarray(ev.paths)
    for i, j in itertools.product(range(N), range(N)):
        path = xi[i][j]
        assert D[i, j] == len(path) - 1
        assert P[i, j, : len(path)].tolist() == path
        assert (P[i, j, len(path) :] == -1).all()
    np.testing.assert_array_equal(np.asarray(ev.A), A)
    return ev, xi


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
@pytest.mark.parametrize("name", sorted(ROADMAPS))
def test_kernels_equal_oracle_on_roadmaps(name, semantics):
    R = ROADMAPS[name]()
    N = min(6, R.n_vertices // 2)
    s, g = sample_deployments(3, R, N, 4)
    for b in range(4):
        ev, xi = assert_matches_oracle(R, np.asarray(s[b]).tolist(), np.asarray(g[b]).tolist(), semantics)
        for phi in itertools.islice(itertools.permutations(range(N)), 10):
            paths = [xi[i][phi[i]] for i in range(N)]
            want = reference.count_collisions(paths, semantics)
            assert int(assignment_collisions(ev.A, jnp.asarray(phi))) == want
            assert int(assignment_collisions(jnp.asarray(ev.bits), jnp.asarray(phi))) == want


@st.composite
def connected_instances(draw):
    V = draw(st.integers(4, 14))
    seed = draw(st.integers(0, 10_000))
    p = draw(st.floats(0.15, 0.6))
    G = nx.gnp_random_graph(V, p, seed=seed)
    # Connect the components in a chain so the graph is connected.
    comps = [min(c) for c in nx.connected_components(G)]
    G.add_edges_from(zip(comps, comps[1:], strict=False))
    N = draw(st.integers(1, V // 2))
    perm = draw(st.permutations(range(V)))
    goal_on_start = draw(st.booleans())
    starts = list(perm[:N])
    goals = list(perm[N : 2 * N]) if not goal_on_start else list(perm[N // 2 : N // 2 + N])
    return rm.from_networkx(G), starts, goals


@given(connected_instances(), st.sampled_from(["vanish", "stay"]))
def test_kernels_equal_oracle_on_random_graphs(case, semantics):
    R, starts, goals = case
    assert_matches_oracle(R, starts, goals, semantics)


def test_distances_equal_networkx_and_unreachable_sentinel():
    R = rm.from_edges(6, [(0, 1), (1, 2), (3, 4)])
    dist = np.asarray(roadmap_tables(R).dist)
    lengths = dict(nx.all_pairs_shortest_path_length(R.to_networkx()))
    for u, v in itertools.product(range(6), range(6)):
        assert dist[u, v] == lengths[u].get(v, UNREACHABLE)
    assert roadmap_tables(R).horizon == 2


def test_canonical_rule_lowest_index_neighbour():
    # 2x2 grid: 0-1 / 2-3; from 0 to 3 both 1 and 2 are shortest; the rule takes 1.
    ev = evaluate(rm.grid(2, 2), [0], [3])
    assert np.asarray(ev.paths)[0, 0].tolist() == [0, 1, 3]


def test_semantics_differ_for_a_parked_robot():
    # Line 0-1-2-3: robot 0 goes 0 -> 1 and parks; robot 1 goes 3 -> 0 through 1 later.
    R = rm.from_edges(4, [(0, 1), (1, 2), (2, 3)])
    vanish = np.asarray(evaluate(R, [0, 3], [1, 0], "vanish").A)
    stay = np.asarray(evaluate(R, [0, 3], [1, 0], "stay").A)
    assert not vanish[0, 0, 1, 1] and stay[0, 0, 1, 1] and stay[1, 1, 0, 0]


def test_vmap_of_the_per_deployment_function_equals_single_calls():
    R = rm.grid(4, 4)
    tables = roadmap_tables(R)
    s, g = sample_deployments(11, R, 5, 6)
    batched = jax.vmap(evaluate_deployment, in_axes=(None, 0, 0, None))(tables, s, g, "vanish")
    single = jax.jit(evaluate_deployment, static_argnames="semantics")
    for b in range(6):
        one = single(tables, s[b], g[b], semantics="vanish")
        for field in ("D", "paths", "A"):
            np.testing.assert_array_equal(getattr(batched, field)[b], getattr(one, field))


def test_no_retrace_for_equal_shapes():
    R = rm.grid(4, 4)
    tables = roadmap_tables(R)
    s, g = sample_deployments(0, R, 5, 8)
    evaluate_batch(tables, s, g, "vanish")
    size = evaluate_batch._cache_size()
    s2, g2 = sample_deployments(1, R, 5, 8)
    evaluate_batch(tables, s2, g2, "vanish")
    evaluate(R, s2, g2)
    assert evaluate_batch._cache_size() == size


@pytest.mark.parametrize("workers", [1, 3])
def test_iter_evaluate_chunks_equal_one_batch(workers):
    """In order, every deployment once, whether chunks run one at a time or in threads."""
    R = rm.grid(4, 5)
    s, g = sample_deployments(5, R, 4, 10)
    whole = evaluate(R, s, g, "stay")
    slices = []
    for sl, ev in iter_evaluate(R, s, g, "stay", chunk=4, workers=workers):
        np.testing.assert_array_equal(ev.A, whole.A[sl])
        np.testing.assert_array_equal(ev.paths, whole.paths[sl])
        slices.append((sl.start, sl.stop))
    assert slices == [(0, 4), (4, 8), (8, 10)]


def test_iter_evaluate_default_chunk_and_bad_arguments():
    from jaxmrta.errors import JaxmrtaError
    from jaxmrta.evaluation import CHUNK_BYTES, DEFAULT_CHUNK, default_chunk

    assert default_chunk(4) == DEFAULT_CHUNK and default_chunk(1000) == 1
    assert default_chunk(30) == default_chunk(40) == DEFAULT_CHUNK
    for n in (50, 60, 100, 200):  # the chunk's packed graphs, 4 N^2 ceil(N^2 / 32) bytes each
        packed = 4 * n * n * -(-n * n // 32)
        assert 1 <= default_chunk(n) < DEFAULT_CHUNK
        assert default_chunk(n) == 1 or default_chunk(n) * packed <= CHUNK_BYTES < (default_chunk(n) + 1) * packed
    R = rm.grid(3, 3)
    s, g = sample_deployments(0, R, 2, 3)
    for bad in ({"chunk": 0}, {"workers": 0}):
        with pytest.raises(JaxmrtaError, match="must be positive"):
            next(iter_evaluate(R, s, g, **bad))


def test_packed_batch_unpacks_to_the_boolean_graph():  # noqa: D103
    R = rm.grid(5, 6)
    s, g = sample_deployments(8, R, 7, 5)
    for semantics in ("vanish", "stay"):
        bits = conflict_bits_batch(roadmap_tables(R), s, g, semantics)
        A = evaluate(R, s, g, semantics).A
        assert bits.dtype == jnp.uint32 and bits.shape == (5, 7, 7, 2)  # 49 bits: 2 words
        np.testing.assert_array_equal(jax.vmap(unpack_conflicts)(bits), A)
        np.testing.assert_array_equal(unpack_conflicts(bits), A)  # batch axes
        assert not (np.asarray(bits[..., 1]) >> (49 - 32)).any()  # padding bits clear


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_mdta_batch_equals_scipy_and_the_oracle_from_bits_or_booleans(semantics):
    """The README's loop: ``mdta_batch(ev.D, ev.bits)`` on iter_evaluate's device arrays
    equals the boolean graph's answer, scipy's optimum and the reference's collision count."""
    R = rm.grid(6, 6)
    s, g = sample_deployments(9, R, 8, 16)
    nbrs = reference.adjacency_lists(R.adjacency.tolist())
    seen = 0
    for sl, ev in iter_evaluate(R, s, g, semantics, chunk=5):
        assert isinstance(ev.bits, jax.Array) and ev.bits.dtype == jnp.uint32
        phi, total, collisions = mdta_batch(ev.D, ev.bits)
        for got, want in zip((phi, total, collisions), mdta_batch(ev.D, ev.A), strict=True):
            np.testing.assert_array_equal(got, want)
        for b, t in enumerate(range(sl.start, sl.stop)):
            D = np.asarray(ev.D[b])
            rows, cols = linear_sum_assignment(D)
            assert int(total[b]) == int(D[rows, cols].sum())
            assert sorted(np.asarray(phi[b]).tolist()) == list(range(8))
            xi = reference.trajectories(nbrs, np.asarray(s[t]).tolist(), np.asarray(g[t]).tolist())
            paths = [xi[i][int(phi[b, i])] for i in range(8)]
            assert int(collisions[b]) == reference.count_collisions(paths, semantics)
            seen += int(collisions[b]) > 0
    assert seen > 0  # some MDTA assignments do collide


def test_device_unpacking_is_one_jitted_kernel_equal_to_the_oracle():
    """``ev.A`` of a device evaluation unpacks in a jitted kernel (compiled once per shape)
    and equals the reference's graph; the host path (NumPy) gives the same booleans."""
    from jaxmrta.types import _unpack_device

    R = rm.grid(5, 5)
    s, g = sample_deployments(2, R, 6, 6)
    for sl, ev in iter_evaluate(R, s, g, "stay", chunk=3):
        A = ev.A
        assert isinstance(A, jax.Array) and A.dtype == jnp.bool_ and A.shape == (3,) + (6,) * 4
        size = _unpack_device._cache_size()
        np.testing.assert_array_equal(ev.A, np.asarray(ev.to_numpy().A))
        assert _unpack_device._cache_size() == size  # no retrace for the same shape
        for b, t in enumerate(range(sl.start, sl.stop)):
            _, want = oracle(R, np.asarray(s[t]).tolist(), np.asarray(g[t]).tolist(), "stay")
            np.testing.assert_array_equal(np.asarray(A[b]), want)


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_vmapped_evaluation_holds_less_than_ten_times_its_output(semantics):
    """XLA's memory analysis of the README's ``vmap(evaluate_deployment)``: its temporary
    buffers stay below 6x the output (the docstring's figures are 3.2x and 4.7x)."""
    R = rm.grid(10, 10)
    tables = roadmap_tables(R)
    s, g = sample_deployments(0, R, 30, 8)
    f = jax.jit(jax.vmap(evaluate_deployment, in_axes=(None, 0, 0, None)), static_argnums=3)
    memory = f.lower(tables, s, g, semantics).compile().memory_analysis()
    assert memory.output_size_in_bytes >= 8 * 4 * 30 * 30 * 2  # D, paths, bits
    assert memory.temp_size_in_bytes < 6 * memory.output_size_in_bytes


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_unreachable_trajectories_have_no_conflicts(semantics):
    """Two components, a 3x3 grid (robots 0, 1, 3; goals 0, 1, 3) and a path 9-12 (robot 2,
    goal 2): a finite assignment exists while ``D_2j`` and ``D_i2`` are unreachable for the
    others.  Those trajectories conflict with nothing (under "stay" a robot that never
    arrives never parks); every entry of ``A`` equals the oracle's (unreachable: ``None``)."""
    grid_edges = [(u, v) for u, v in rm.grid(3, 3).edges.tolist()]
    R = rm.from_edges(13, grid_edges + [(9, 10), (10, 11), (11, 12)])
    starts, goals = [0, 8, 9, 4], [2, 6, 12, 1]
    ev = evaluate(R, starts, goals, semantics)
    nbrs = reference.adjacency_lists(R.adjacency.tolist())
    xi = reference.trajectories(nbrs, starts, goals)
    A = np.asarray(ev.A)
    for i, j, k, h in itertools.product(range(4), repeat=4):
        p, q = xi[i][j], xi[k][h]
        want = (i != k and j != h and p is not None and q is not None
                and reference.collide(p, q, semantics))
        assert A[i, j, k, h] == want, (i, j, k, h)
    assert np.asarray(ev.D)[2, 0] == UNREACHABLE and xi[2][0] is None
    assert A[2, :2].sum() == 0 and A[:, :, 2, :2].sum() == 0
    assert A.sum() > 0  # the grid's trajectories do conflict


@st.composite
def any_instances(draw):
    """Random roadmaps, disconnected ones included, with any distinct starts and goals (a
    goal may be unreachable from some starts)."""
    V = draw(st.integers(2, 16))
    G = nx.gnp_random_graph(V, draw(st.floats(0.05, 0.5)), seed=draw(st.integers(0, 10_000)))
    N = draw(st.integers(1, V // 2))
    perm = draw(st.permutations(range(V)))
    return rm.from_networkx(G), np.asarray(perm[:N], np.int32), np.asarray(perm[N : 2 * N], np.int32)


@settings(max_examples=12)  # each example compiles four kernels
@given(any_instances(), st.sampled_from(["vanish", "stay"]))
def test_goal_rooted_tables_equal_all_pairs(case, semantics):
    """Same D, paths (up to the shorter horizon; the rest is -1) and conflict bits from the
    all-pairs and the goal-rooted tables, and the same distances as networkx."""
    from jaxmrta.kernels import goal_rooted_tables

    R, s, g = case
    dense, rooted = roadmap_tables(R), goal_rooted_tables(R, g)
    lengths = dict(nx.all_pairs_shortest_path_length(R.to_networkx()))
    want = [[lengths[u].get(int(v), UNREACHABLE) for v in g] for u in range(R.n_vertices)]
    np.testing.assert_array_equal(np.asarray(rooted.dist).T, want)
    one = jax.jit(evaluate_deployment, static_argnames="semantics")
    a = one(dense, jnp.asarray(s), jnp.asarray(g), semantics=semantics)
    b = one(rooted, jnp.asarray(s), jnp.asarray(g), semantics=semantics)
    T = rooted.horizon
    assert T <= dense.horizon and (np.asarray(a.paths)[..., T + 1 :] == -1).all()
    np.testing.assert_array_equal(a.D, b.D)
    np.testing.assert_array_equal(np.asarray(a.paths)[..., : T + 1], b.paths)
    np.testing.assert_array_equal(a.bits, b.bits)


def test_goal_rooted_next_hops_follow_the_canonical_rule():
    from jaxmrta.kernels import goal_rooted_tables

    R = rm.grid(2, 2)  # 0-1 / 2-3: from 0 toward 3 both 1 and 2 are one step closer: 1
    t = goal_rooted_tables(R, [3, 0])
    assert np.asarray(t.next_hop).tolist() == [[1, 3, 3, -1], [-1, 0, 0, 1]]


def test_assigned_trajectories_are_the_chosen_rows():
    from jaxmrta.kernels import assigned_trajectories, goal_rooted_tables

    R = rm.grid(5, 6)
    s, g = (np.asarray(x[0]) for x in sample_deployments(4, R, 6, 1))
    phi = np.asarray([2, 0, 1, 5, 3, 4], np.int32)
    tables = roadmap_tables(R)
    full = np.asarray(evaluate_deployment(tables, jnp.asarray(s), jnp.asarray(g)).paths)
    for t in (tables, goal_rooted_tables(R, g)):
        got = np.asarray(assigned_trajectories(t, jnp.asarray(s), jnp.asarray(g), jnp.asarray(phi)))
        np.testing.assert_array_equal(got, full[np.arange(6), phi, : t.horizon + 1])


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_bucketed_single_deployment_equals_exact_shapes(semantics):
    """evaluate() pads N, V and T to buckets for one deployment: no entry changes."""
    from jaxmrta.kernels import bucket

    for R, N in ((rm.grid(5, 6), 9), (ROADMAPS["movingai"](), 11), (rm.grid(4, 4), 8)):
        s, g = sample_deployments(7, R, N, 3)
        exact = evaluate_batch(roadmap_tables(R), s, g, semantics)
        assert (bucket(N) > N) == (N != 8) and bucket(R.n_vertices + 1) > R.n_vertices
        for b in range(3):
            one = evaluate(R, np.asarray(s[b]), np.asarray(g[b]), semantics)
            np.testing.assert_array_equal(one.D, exact.D[b])
            np.testing.assert_array_equal(one.paths, exact.paths[b])
            np.testing.assert_array_equal(one.bits, exact.bits[b])


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_large_roadmap_path_equals_dense_path(monkeypatch, semantics):
    """Above the dense budget evaluate/iter_evaluate use goal-rooted tables per deployment,
    with identical D, paths and A; the unreachable part of a disconnected roadmap included."""
    import jaxmrta.kernels.tables as tables_module

    grid_edges = rm.grid(3, 3).edges.tolist()
    R = rm.from_edges(13, grid_edges + [(9, 10), (10, 11), (11, 12)])
    s = np.asarray([[0, 8, 9, 4], [1, 2, 3, 10]], np.int32)
    g = np.asarray([[2, 6, 12, 1], [4, 5, 11, 0]], np.int32)
    dense = evaluate(R, s, g, semantics)
    monkeypatch.setattr(tables_module, "DENSE_TABLE_BYTES", 0)
    assert not tables_module.dense_tables_fit(R.n_vertices)
    rooted = evaluate(R, s, g, semantics)
    for field in ("D", "bits", "A"):
        np.testing.assert_array_equal(getattr(rooted, field), getattr(dense, field))
    T = rooted.paths.shape[-1]
    np.testing.assert_array_equal(rooted.paths, dense.paths[..., :T])
    assert (dense.paths[..., T:] == -1).all()
    for sl, ev in iter_evaluate(R, s, g, semantics):
        np.testing.assert_array_equal(ev.bits, dense.bits[sl])
        one = evaluate(R, s[sl.start], g[sl.start], semantics)
        np.testing.assert_array_equal(one.paths, ev.paths[0])


def test_evaluation_accessors_read_the_bits():
    """A, conflict_row and assignment_conflicts agree, on host and device arrays."""
    from jaxmrta.types import Evaluation

    R = rm.grid(5, 5)
    s, g = sample_deployments(0, R, 7, 1)
    ev = evaluate(R, np.asarray(s[0]), np.asarray(g[0]), "stay")
    A = ev.A
    assert ev.bits.dtype == np.uint32 and ev.bits.shape == (7, 7, 2) and A.dtype == bool
    r = np.arange(7)
    for host in (ev, Evaluation(D=jnp.asarray(ev.D), paths=jnp.asarray(ev.paths),
                                bits=jnp.asarray(ev.bits))):
        for phi in itertools.islice(itertools.permutations(range(7)), 0, 5000, 500):
            phi = np.asarray(phi)
            want = A[r[:, None], phi[:, None], r[None, :], phi[None, :]]
            np.testing.assert_array_equal(np.asarray(host.assignment_conflicts(phi)), want)
        for i, j in ((0, 0), (3, 5), (6, 1)):
            np.testing.assert_array_equal(np.asarray(host.conflict_row(i, j)), A[i, j])
        np.testing.assert_array_equal(np.asarray(host.A), A)
    again = Evaluation(D=ev.D, paths=ev.paths, A=A)  # a boolean graph is packed on the host
    np.testing.assert_array_equal(again.bits, ev.bits)
    assert A.sum() > 0


@pytest.mark.parametrize("N", [1, 2, 3, 5, 8, 31, 32, 33])
def test_row_masks_hold_the_bits_of_one_robot_or_one_goal_in_two_small_factors(N):
    """The bits Section 4.2 excludes from row ``(i, j)`` (``k = i`` or ``h = j``) are the OR
    of two ``[N, W]`` factors, never an ``[N, N, W]`` (or ``N^4``) host constant."""
    from jaxmrta.kernels import conflicts
    from jaxmrta.types import unpack_bits

    same_k, same_h = conflicts._row_masks(N)
    assert same_k.shape == same_h.shape == (N, conflicts.bit_words(N))
    i, j, k, h = np.indices((N,) * 4)
    assert np.array_equal(unpack_bits(same_k[:, None, :] | same_h[None, :, :]),
                          (i == k) | (j == h))


@pytest.mark.parametrize("blocked", [1, 64, 1 << 26])
def test_unpad_bits_keeps_the_first_robots_and_goals_a_block_at_a_time(blocked, monkeypatch):
    """A bucket's packed graph cut to its first ``N`` robots and goals, block by block, is the
    packed graph of those robots and goals."""
    from jaxmrta import evaluation
    from jaxmrta.types import pack_bits

    monkeypatch.setattr(evaluation, "UNPAD_BLOCK_ENTRIES", blocked)
    rng = np.random.default_rng(blocked)
    for M, N in [(5, 1), (8, 5), (12, 12), (16, 9), (28, 25)]:
        A = rng.random((M, M, M, M)) < 0.3
        assert np.array_equal(evaluation.unpad_bits(pack_bits(A), N),
                              pack_bits(A[:N, :N, :N, :N])), (M, N)
