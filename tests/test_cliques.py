"""assign/cliques.py: the occupancy cliques are the conflict graph (two trajectories of
different robots and goals collide exactly when they share a clique), the same in blocks of
any size, each restricted clique once, and read no further than their deadline."""

import itertools
import time

import numpy as np
import pytest
from test_lazy import grid_instance

from jaxmrta import make_instance
from jaxmrta.assign import cliques
from jaxmrta.errors import TimeLimitError
from jaxmrta.inputs.roadmap import from_edges
from jaxmrta.testing import reference_evaluation


def test_occupancy_cliques_stop_at_their_deadline(monkeypatch):
    """Past its deadline, checked before each block of time steps, the clique reader raises
    (one step a block: it stops at the first); with a far deadline it reads them all."""
    ev = reference_evaluation(grid_instance(4, 4, 6, 0), "stay")
    monkeypatch.setattr(cliques, "CLIQUE_BLOCK_ENTRIES", 1)
    with pytest.raises(TimeLimitError, match="occupancy cliques"):
        cliques.occupancy_cliques(ev.paths, True, time.perf_counter() - 1.0)
    far = cliques.occupancy_cliques(ev.paths, True, time.perf_counter() + 1e6)
    assert all(np.array_equal(a, b) for a, b in zip(far, cliques.occupancy_cliques(ev.paths, True),
                                                     strict=True))


def test_occupancy_cliques_cover_every_swap_and_drop_singletons():
    """Under "vanish" two trajectories that swap along an edge share a clique (the edge-time
    group), and no clique has fewer than two members."""
    ev = reference_evaluation(make_instance(from_edges(5, [(v, v + 1) for v in range(4)]),
                                            [0, 3, 4], [3, 0, 1]))
    members, starts = cliques.occupancy_cliques(ev.paths)
    P = np.asarray(ev.paths)
    N = P.shape[0]
    groups = [set(members[a:b].tolist()) for a, b in itertools.pairwise(starts)]
    assert groups and all(len(g) >= 2 for g in groups)
    swaps = 0
    for q, r in itertools.combinations(range(N * N), 2):
        p1, p2 = P.reshape(N * N, -1)[q], P.reshape(N * N, -1)[r]
        for t in range(P.shape[-1] - 1):
            if min(p1[t], p1[t + 1], p2[t], p2[t + 1]) >= 0 and p1[t] != p1[t + 1] \
                    and (p1[t], p1[t + 1]) == (p2[t + 1], p2[t]):
                swaps += 1
                assert any({q, r} <= g for g in groups), (q, r, t)
    assert swaps > 0


def test_occupancy_cliques_of_lone_trajectories_are_empty():
    paths = np.full((2, 2, 3), -1, np.int32)
    paths[0, 0] = [0, 1, 2]
    paths[1, 1] = [5, 4, 3]
    members, starts = cliques.occupancy_cliques(paths)
    assert len(members) == 0 and starts.tolist() == [0]


def sharing(members, starts, N: int):
    """``(together, apart)``, ``bool[N^2, N^2]``: trajectories ``q = i N + j`` that share a
    clique, and pairs of different robots and different goals."""
    together = np.zeros((N * N, N * N), dtype=bool)
    for a, b in itertools.pairwise(starts):
        q = members[a:b]
        together[q[:, None], q[None, :]] = True
    i, j = np.divmod(np.arange(N * N), N)
    return together, (i[:, None] != i[None, :]) & (j[:, None] != j[None, :])


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_the_cliques_are_the_conflict_graph(semantics):
    """With ``parks`` under "stay", two trajectories of different robots and goals collide
    exactly when they share a clique (so the restricted program needs no other row); under
    "stay" without it the cliques miss the robots waiting on their goals."""
    missed = 0
    for seed in range(20):
        ev = reference_evaluation(grid_instance(4, 4, 6, seed), semantics)
        N = ev.D.shape[0]
        A = np.asarray(ev.A).reshape(N * N, N * N)
        for parks in {semantics == "stay", False}:
            together, apart = sharing(*cliques.occupancy_cliques(ev.paths, parks), N)
            if parks == (semantics == "stay"):
                assert (A == (together & apart)).all(), seed
            else:
                assert not (together & apart & ~A).any()
                missed += int((A & ~together).any())
    assert semantics == "vanish" or missed > 0


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_sorting_the_composite_numbers_orders_the_cliques_as_the_stable_argsort(semantics,
                                                                              monkeypatch):
    """Below :data:`cliques.COMPOSITE_BOUND` a block is ordered by sorting the numbers
    ``key Q + q``; above it (the bound set to 0) by a stable argsort of the keys: the same
    cliques, in the same order, on seeded grids in blocks of several sizes."""
    parks = semantics == "stay"
    real_sort, sorts = np.sort, []
    for seed, block in itertools.product(range(10), (7, 1 << 30)):
        ev = reference_evaluation(grid_instance(5, 5, 9, seed), semantics)
        monkeypatch.setattr(cliques, "CLIQUE_BLOCK_ENTRIES", block)
        monkeypatch.setattr(np, "sort", lambda a, *k, **kw: sorts.append(1) or real_sort(a, *k, **kw))
        fast = cliques.occupancy_cliques(ev.paths, parks)
        assert sorts  # the numbers were sorted
        sorts.clear()
        monkeypatch.setattr(cliques, "COMPOSITE_BOUND", 0)
        stable = cliques.occupancy_cliques(ev.paths, parks)
        assert not sorts
        monkeypatch.undo()
        assert len(fast[1]) > 1
        assert all(np.array_equal(a, b) for a, b in zip(fast, stable, strict=True)), seed


def test_parked_repeats_the_last_vertex():
    paths = np.array([[[3, 4, -1, -1], [5, -1, -1, -1]]], np.int32)
    assert cliques.parked(paths).tolist() == [[[3, 4, 4, 4], [5, 5, 5, 5]]]


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_occupancy_cliques_are_the_same_in_blocks_of_any_size(semantics, monkeypatch):
    """:func:`cliques.occupancy_cliques` built one time step per block, or a few, gives the
    cliques of one block for the whole table, in the same order, each in increasing ``q``;
    and they are still the conflict graph (one step per block)."""
    parks = semantics == "stay"
    for seed in range(12):
        ev = reference_evaluation(grid_instance(4, 4, 6, seed), semantics)
        monkeypatch.setattr(cliques, "CLIQUE_BLOCK_ENTRIES", 1 << 30)
        whole = cliques.occupancy_cliques(ev.paths, parks)
        N = ev.D.shape[0]
        for block in (1, 2 * N * N + 1, 7):
            monkeypatch.setattr(cliques, "CLIQUE_BLOCK_ENTRIES", block)
            members, starts = cliques.occupancy_cliques(ev.paths, parks)
            assert members.dtype == starts.dtype == np.int64
            assert np.array_equal(members, whole[0]) and np.array_equal(starts, whole[1])
        assert all((np.diff(members[a:b]) > 0).all() for a, b in itertools.pairwise(starts))
        A = np.asarray(ev.A).reshape(N * N, N * N)
        together, apart = sharing(members, starts, N)
        assert (A == (together & apart)).all(), seed


def test_first_of_each_marks_the_first_of_every_set_of_equal_groups():
    """:func:`cliques._first_of_each` against a dictionary of tuples, on random groups with
    repeats (also of equal size and equal sums of members)."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        pool = [np.sort(rng.choice(12, size=rng.integers(1, 5), replace=False))
                for _ in range(rng.integers(1, 6))]
        pool += [np.array([0, 5]), np.array([1, 4]), np.array([2, 3])]  # equal sums
        groups = [pool[k] for k in rng.integers(0, len(pool), rng.integers(1, 30))]
        members = np.concatenate(groups).astype(np.int64)
        starts = np.concatenate([[0], np.cumsum([len(g) for g in groups])])
        seen, want = set(), []
        for g in groups:
            want.append(tuple(g) not in seen)
            seen.add(tuple(g))
        assert cliques._first_of_each(members, starts).tolist() == want


@pytest.mark.parametrize("semantics", ["vanish", "stay"])
def test_among_gives_each_restricted_clique_once(semantics):
    """``Cliques.among(free)``: every occupancy clique restricted to ``free`` with two
    members or more, each set of members once, in the order of its first clique."""
    rng = np.random.default_rng(5)
    parks = semantics == "stay"
    repeats = 0
    for seed in range(10):
        ev = reference_evaluation(grid_instance(4, 4, 6, seed), semantics)
        found = cliques.Cliques(ev.paths, parks)
        free = rng.random(36) < 0.6
        members, starts, entries = found.among(free)
        got = [tuple(members[a:b]) for a, b in itertools.pairwise(starts)]
        every = [tuple(q for q in found.members[a:b] if free[q])
                 for a, b in itertools.pairwise(found.starts)]
        every = [g for g in every if len(g) >= 2]
        assert got == list(dict.fromkeys(every)) and entries == len(members)
        repeats += len(every) - len(got)
    assert repeats > 0
