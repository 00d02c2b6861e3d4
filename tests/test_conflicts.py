"""kernels/conflicts.py: the per-deployment kernels (distances D, canonical trajectories, the
bit-packed conflict graph A, h(phi)) equal the plain-Python reference under both semantics
and both table forms, edge cases included (one robot, an unreachable goal, goals sharing a
vertex as bucket padding makes them); vmap of them equals their single calls, and a jitted
kernel is traced once per shape.

Compiling is what costs here, so every case has one shape: ``V = 12`` vertices, ``N = 3``
robots (one case ``N = 1``), tables with one horizon ``T = 11`` (any horizon at least the
longest distance is valid)."""

import dataclasses
import functools
import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxmrta import reference
from jaxmrta.constants import UNREACHABLE
from jaxmrta.inputs.roadmap import from_edges, grid
from jaxmrta.kernels import conflicts
from jaxmrta.kernels.tables import goal_rooted_tables, roadmap_tables
from jaxmrta.types import pack_bits

V, T = 12, 11
LINE = from_edges(V, [(v, v + 1) for v in range(V - 1)])
TWO_PARTS = from_edges(V, [(v, v + 1) for v in range(V - 1) if v != 5])  # 0-5 and 6-11
GRID = grid(3, 4)
CASES = {
    "grid": (GRID, [0, 5, 11], [11, 1, 6]),
    "line": (LINE, [0, 11, 5], [11, 0, 6]),
    "parked on a path": (LINE, [0, 3, 11], [1, 0, 10]),
    "unreachable": (TWO_PARTS, [0, 6, 3], [11, 1, 2]),
    "shared goal": (LINE, [0, 11, 6], [4, 4, 8]),  # as bucket padding repeats a goal
}


def oracle(roadmap, starts, goals, semantics):
    """``(D, xi, A)`` by the reference: ``xi[i][j]`` a list or ``None`` (unreachable);
    ``A[i, j, k, h]`` Definition 1 for ``i != k``, ``j != h`` (Section 4.2)."""
    nbrs = reference.adjacency_lists(roadmap.adjacency.tolist())
    xi = reference.trajectories(nbrs, starts, goals)
    N = len(starts)
    D = np.array([[UNREACHABLE if p is None else len(p) - 1 for p in row] for row in xi])
    A = np.zeros((N,) * 4, bool)
    for i, j, k, h in itertools.product(range(N), repeat=4):
        if i != k and j != h and xi[i][j] is not None and xi[k][h] is not None:
            A[i, j, k, h] = reference.collide(xi[i][j], xi[k][h], semantics)
    return D, xi, A


def tables_for(kind, roadmap, goals):
    """The roadmap's tables of ``kind`` with the common horizon ``T``."""
    t = roadmap_tables(roadmap) if kind == "all-pairs" else goal_rooted_tables(roadmap, goals)
    assert t.horizon <= T
    return dataclasses.replace(t, horizon=T)


TRACES = []


@functools.partial(jax.jit, static_argnames="semantics")
def everything(tables, starts, goals, phi, semantics):
    """Every kernel of the module on one deployment, in one compiled program."""
    TRACES.append(semantics)  # runs only while tracing
    paths = conflicts.trajectories(tables, starts, goals)
    bits = conflicts.conflict_bits(tables, paths, goals, semantics)
    return dict(
        D=conflicts.distance_matrix(tables, starts, goals), paths=paths, bits=bits,
        A=conflicts.conflict_graph(tables, paths, goals, semantics),
        rows=conflicts.assigned_trajectories(tables, starts, goals, phi),
        h=conflicts.assignment_collisions(bits, phi),
        h_bool=conflicts.assignment_collisions(conflicts.unpack_conflicts(bits), phi),
    )


def i32(a):
    return jnp.asarray(a, jnp.int32)


#: Each combination is one compilation; "stay" (the harder rows) on the goal-rooted tables
#: the large roadmaps use, "vanish" on the all-pairs ones (:mod:`test_kernels` compares the
#: two table forms on their own).
FORMS = [("vanish", "all-pairs"), ("stay", "goal-rooted")]


@pytest.mark.parametrize("semantics, kind", FORMS)
@pytest.mark.parametrize("case", sorted(CASES))
def test_kernels_equal_the_reference(case, semantics, kind):
    roadmap, starts, goals = CASES[case]
    D, xi, A = oracle(roadmap, starts, goals, semantics)
    tables = tables_for(kind, roadmap, goals)
    N = len(starts)
    for phi in itertools.permutations(range(N)):
        out = everything(tables, i32(starts), i32(goals), i32(phi), semantics)
        chosen = [xi[i][j] for i, j in enumerate(phi)]
        h = sum(reference.collide(chosen[i], chosen[k], semantics)
                for i, k in itertools.combinations(range(N), 2)
                if chosen[i] is not None and chosen[k] is not None)
        assert int(out["h"]) == int(out["h_bool"]) == h, phi
        np.testing.assert_array_equal(out["rows"], np.asarray(out["paths"])[np.arange(N), list(phi)])
    np.testing.assert_array_equal(out["D"], D)
    paths = np.asarray(out["paths"])
    assert paths.shape == (N, N, T + 1) and paths.dtype == np.int32
    for i, j in itertools.product(range(N), repeat=2):
        p = [starts[i]] if xi[i][j] is None else xi[i][j]  # unreachable: the start, then -1
        assert paths[i, j, : len(p)].tolist() == p and (paths[i, j, len(p):] == -1).all()
    bits = np.asarray(out["bits"])
    assert bits.shape == (N, N, conflicts.bit_words(N)) and bits.dtype == np.uint32
    np.testing.assert_array_equal(bits, pack_bits(A))  # the padding bits cleared too
    np.testing.assert_array_equal(out["A"], A)
    np.testing.assert_array_equal(conflicts.unpack_conflicts(bits), A)  # on the host


def test_the_cases_collide_and_differ_by_semantics():
    """The seeded cases are not trivially collision-free, and the robot parked on a path
    collides under "stay" only (Definition 1 with waiting at the goal)."""
    for case, (roadmap, starts, goals) in CASES.items():
        assert oracle(roadmap, starts, goals, "stay")[2].any(), case
    roadmap, starts, goals = CASES["parked on a path"]
    h = {sem: int(everything(tables_for(kind, roadmap, goals), i32(starts), i32(goals),
                             i32([0, 1, 2]), sem)["h"]) for sem, kind in FORMS}
    assert h == {"vanish": 0, "stay": 1}


def test_one_robot():
    """``N = 1``: its distance and path, an empty conflict graph in one word."""
    tables = tables_for("all-pairs", GRID, [11])
    ev = conflicts.evaluate_deployment(tables, i32([0]), i32([11]), "stay")
    assert ev.D.tolist() == [[5]] and ev.bits.shape == (1, 1, 1) and not np.asarray(ev.bits).any()
    path = np.asarray(ev.paths)[0, 0]
    assert path[:6].tolist() == oracle(GRID, [0], [11], "stay")[1][0][0]
    assert (path[6:] == -1).all()
    assert int(conflicts.assignment_collisions(ev.bits, i32([0]))) == 0


def test_evaluate_deployment_is_traced_once_per_shape_and_semantics():
    tables = tables_for("all-pairs", GRID, [11])
    for v in (11, 3):
        conflicts.evaluate_deployment(tables, i32([0]), i32([v]), "stay")
    size = conflicts.evaluate_deployment._cache_size()
    for v in (4, 7, 10):
        conflicts.evaluate_deployment(tables, i32([v - 1]), i32([v]), "stay")
    assert conflicts.evaluate_deployment._cache_size() == size


def test_every_kernel_is_traced_once_per_shape():
    """All five N = 3 cases: one shape per semantics and table form, so at most one trace
    each, and none once traced."""
    def run_all():
        for (semantics, kind), (roadmap, starts, goals) in itertools.product(FORMS, CASES.values()):
            everything(tables_for(kind, roadmap, goals), i32(starts), i32(goals),
                       i32([2, 0, 1]), semantics)

    before = len(TRACES)
    run_all()
    assert len(TRACES) - before <= len(FORMS)
    before = len(TRACES)
    run_all()
    assert len(TRACES) == before


def test_vmap_of_the_kernels_equals_their_single_calls():
    """Deployments of different roadmaps batched (tables on the first axis): vmap of the
    per-deployment kernels, entry b, equals the single call on deployment b."""
    cases = [CASES[c] for c in sorted(CASES)]
    tables = [tables_for("all-pairs", r, g) for r, _, g in cases]
    stacked = jax.tree_util.tree_map(lambda *a: jnp.stack(a), *tables)
    S, G = i32([s for _, s, _ in cases]), i32([g for _, _, g in cases])
    PHI = i32([[1, 2, 0], [0, 1, 2], [2, 1, 0], [1, 0, 2], [0, 2, 1]])
    batched = jax.jit(jax.vmap(everything.__wrapped__, in_axes=(0, 0, 0, 0, None)),
                      static_argnums=4)(stacked, S, G, PHI, "vanish")
    for b in range(len(cases)):
        one = everything(tables[b], S[b], G[b], PHI[b], "vanish")
        for name, value in one.items():
            np.testing.assert_array_equal(batched[name][b], value, err_msg=name)


def test_bit_words_is_the_ceiling_of_n_squared_over_32():
    assert [conflicts.bit_words(n) for n in (1, 2, 5, 6, 8, 12, 32)] == [1, 1, 1, 2, 2, 5, 32]
    for n in range(1, 40):
        w = conflicts.bit_words(n)
        assert 32 * (w - 1) < n * n <= 32 * w
