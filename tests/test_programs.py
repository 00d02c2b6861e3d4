"""assign/programs.py: each integer program encodes its objective exactly.  With the assignment
columns fixed to a permutation ``phi``, the least objective over the extra columns is
``f(phi) + w2 h(phi)`` (the conflict-free program: ``f(phi)``, feasible iff ``h(phi) = 0``),
``h`` counted by the plain-Python reference; solved free, each reaches the least over all
permutations."""

import dataclasses
import itertools

import numpy as np
import pytest

from jaxmrta import make_instance, reference
from jaxmrta.assign import programs
from jaxmrta.assign.highs import run
from jaxmrta.constants import UNREACHABLE
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.status import MctaOutcome
from jaxmrta.testing import reference_evaluation


def instance(seed: int):
    """Three or four robots on a 3x3 grid or a 7-vertex line (where collisions are common)."""
    rng = np.random.default_rng(seed)
    rm = grid(3, 3) if seed % 2 else from_edges(7, [(v, v + 1) for v in range(6)])
    N = 3 + seed % 3 // 2
    return make_instance(rm, rng.permutation(rm.n_vertices)[:N].tolist(),
                         rng.permutation(rm.n_vertices)[:N].tolist())


def h_reference(ev, phi, semantics) -> int:
    """Colliding robot pairs of the trajectories ``xi_{i, phi_i}`` (Definition 1, reference)."""
    P = np.asarray(ev.paths)
    xi = [[int(v) for v in P[i, j] if v >= 0] for i, j in enumerate(phi)]
    return reference.count_collisions(xi, semantics)


def fixed(prog, phi):
    """``prog`` with the assignment columns fixed at ``phi``."""
    N = len(phi)
    x = np.zeros(N * N)
    x[np.arange(N) * N + np.asarray(phi)] = 1.0
    lo, hi = prog.col_lo.copy(), prog.col_hi.copy()
    lo[: N * N] = hi[: N * N] = x
    return dataclasses.replace(prog, col_lo=lo, col_hi=hi)


BUILDERS = {
    "adjacency": lambda D, A, W: programs.build_adjacency(D, A, W),
    "incidence": lambda D, A, W: programs.build_incidence(D, A, W),
    "product": lambda D, A, W: programs.build_product(D, A, W),
    "lazy, every edge": lambda D, A, W: programs.build_lazy(D, W, programs.conflict_edges(A)),
}


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
@pytest.mark.parametrize("seed", range(4))
def test_each_program_prices_every_permutation_at_f_plus_w2_h(seed, semantics):
    ev = reference_evaluation(instance(seed), semantics)
    D, A = np.asarray(ev.D), np.asarray(ev.A)
    N = D.shape[0]
    W = programs.penalty_weight(D)
    perms = list(itertools.permutations(range(N)))
    price = {phi: int(D[np.arange(N), phi].sum()) + W * h_reference(ev, phi, semantics)
             for phi in perms}
    assert any(p >= W for p in price.values())  # some permutation collides
    for name, build in BUILDERS.items():
        prog = build(D, A, W)
        assert prog.integer[: N * N].all()
        for phi in perms:
            x, outcome, obj, *_ = run(fixed(prog, phi), None)
            assert outcome == MctaOutcome.OPTIMAL, (name, phi)
            assert round(obj) == price[phi], (name, phi)
            assert programs.decode(x, N).tolist() == list(phi)
        x, outcome, obj, *_ = run(prog, None)
        assert outcome == MctaOutcome.OPTIMAL and round(obj) == min(price.values()), name
        assert price[tuple(programs.decode(x, N).tolist())] == min(price.values())


@pytest.mark.parametrize("seed", range(4))
def test_the_conflict_free_program_admits_exactly_the_collision_free_permutations(seed):
    ev = reference_evaluation(instance(seed), "stay")
    D, A = np.asarray(ev.D), np.asarray(ev.A)
    N = D.shape[0]
    prog = programs.build_conflict_free(D, A)
    assert len(prog.c) == N * N  # no extra columns
    free = []
    for phi in itertools.permutations(range(N)):
        _, outcome, obj, *_ = run(fixed(prog, phi), None)
        if h_reference(ev, phi, "stay") == 0:
            assert outcome == MctaOutcome.OPTIMAL and round(obj) == D[np.arange(N), phi].sum()
            free.append(round(obj))
        else:
            assert outcome == MctaOutcome.INFEASIBLE, phi
    outcome, obj = run(prog, None)[1:3]
    if free:
        assert outcome == MctaOutcome.OPTIMAL and round(obj) == min(free)
    else:
        assert outcome == MctaOutcome.INFEASIBLE


def test_the_assignment_rows_make_every_program_a_permutation():
    ev = reference_evaluation(instance(1))
    D, A = np.asarray(ev.D), np.asarray(ev.A)
    N = D.shape[0]
    prog = programs.build_conflict_free(D, A)
    bad = np.zeros(N * N)
    bad[[0, 1]] = 1.0  # robot 0 on two goals
    bad[N * np.arange(2, N)] = 1.0
    Mx = prog.M @ bad
    assert ((Mx < prog.row_lo) | (Mx > prog.row_hi)).any()


def test_conflict_edges_are_the_upper_triangle_of_the_conflict_graph():
    ev = reference_evaluation(instance(2), "stay")
    A = np.asarray(ev.A)
    N = A.shape[0]
    edges = programs.conflict_edges(A)
    assert edges.shape[1] == 2 and (edges[:, 0] < edges[:, 1]).all()
    listed = {(int(q), int(r)) for q, r in edges}
    i, j, k, h = np.nonzero(A)
    assert listed == {(a * N + b, c * N + d) for a, b, c, d in zip(i, j, k, h, strict=True)
                      if a * N + b < c * N + d}
    assert len(listed) == len(edges) == int(A.sum()) // 2  # A is symmetric
    assert programs.conflict_edges(np.zeros((2, 2, 2, 2), bool)).shape == (0, 2)


def random_graph(rng, N: int, density: float) -> np.ndarray:
    """A symmetric ``bool[N, N, N, N]`` with no edge between two assignments of one robot or
    of one goal, as a conflict graph has."""
    A = rng.random((N, N, N, N)) < density
    A = A | A.transpose(2, 3, 0, 1)
    r = np.arange(N)
    A[r, :, r, :] = False
    A[:, r, :, r] = False
    return A


@pytest.mark.parametrize("seed", range(12))
def test_conflict_pairs_read_in_blocks_are_the_nonzeros_in_row_major_order(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    N = int(rng.integers(1, 8))
    A = random_graph(rng, N, float(rng.random()))
    monkeypatch.setattr(programs, "ROW_BLOCK_ENTRIES", int(rng.integers(1, 60)))
    Aq = A.reshape(N * N, N * N)
    q, r = programs.conflict_pairs(A)
    assert np.array_equal(np.stack([q, r]), np.stack(np.nonzero(Aq)))
    q, r = programs.conflict_pairs(A, upper=True)
    assert np.array_equal(np.stack([q, r]), np.stack(np.nonzero(np.triu(Aq, 1))))
    assert np.array_equal(programs.conflict_edges(A), np.stack([q, r], axis=1))


@pytest.mark.parametrize("seed", range(8))
def test_program_nonzeros_counts_each_full_graph_program_before_it_is_built(seed):
    rng = np.random.default_rng(seed)
    N = int(rng.integers(1, 7))
    A = random_graph(rng, N, float(rng.random()))
    D = rng.integers(1, 9, (N, N))
    W = programs.penalty_weight(D)
    pairs = int(A.sum())
    built = {"adjacency": programs.build_adjacency(D, A, W),
             "incidence": programs.build_incidence(D, A, W),
             "product": programs.build_product(D, A, W),
             "conflict-free": programs.build_conflict_free(D, A)}
    for name, prog in built.items():
        assert programs.program_nonzeros(name, N, pairs) == prog.M.nnz, name


def test_penalty_weight_exceeds_every_total_and_is_a_multiple_of_four():
    rng = np.random.default_rng(0)
    for _ in range(20):
        N = int(rng.integers(1, 6))
        D = rng.integers(0, 30, size=(N, N))
        D[rng.random((N, N)) < 0.2] = UNREACHABLE
        W = programs.penalty_weight(D)
        assert W % 4 == 0 and W > 0
        finite = np.where(D < UNREACHABLE, D, 0)
        worst = max(finite[np.arange(N), p].sum() for p in itertools.permutations(range(N)))
        assert W > worst


def test_an_unreachable_goal_is_fixed_at_zero_in_every_program():
    inst = make_instance(from_edges(4, [(0, 1), (2, 3)]), [0, 2], [1, 3])
    ev = reference_evaluation(inst)
    D, A = np.asarray(ev.D), np.asarray(ev.A)
    W = programs.penalty_weight(D)
    for prog in [b(D, A, W) for b in BUILDERS.values()] + [programs.build_conflict_free(D, A)]:
        assert prog.col_hi[:4].tolist() == [1, 0, 0, 1]
        assert np.isfinite(prog.c).all()
        x, outcome, obj, *_ = run(prog, None)
        assert outcome == MctaOutcome.OPTIMAL and programs.decode(x, 2).tolist() == [0, 1]
        assert round(obj) == 2


def test_start_vector_and_decode_round_trip():
    for phi in itertools.permutations(range(4)):
        x = programs.start_vector(np.array(phi), 4, 3, np.array([0.0, 1.0, 0.0]))
        assert len(x) == 19 and x[:16].sum() == 4 and x[16:].tolist() == [0.0, 1.0, 0.0]
        assert programs.decode(x, 4).tolist() == list(phi)
    one = programs.start_vector(np.array([0]), 1, 0)
    assert one.tolist() == [1.0] and programs.decode(one, 1).tolist() == [0]
