"""MDTA and the MCTA formulations against each other and against enumeration of assignments."""

import itertools

import networkx as nx
import numpy as np
import pytest

from jaxmrta import make_instance, reference
from jaxmrta.assign import FORMULATIONS, conflicting_pairs, solve_mcta, solve_mdta, total_distance
from jaxmrta.assign.programs import penalty_weight
from jaxmrta.inputs.roadmap import from_networkx, grid
from jaxmrta.status import MctaOutcome
from jaxmrta.testing import reference_evaluation


def small_instance(seed, sizes=((3, 3), (3, 4), (2, 4), (4, 4)), robots=(3, 4, 5)):
    """A dense random instance (goals may sit on starts), numpy only: a small grid for even
    seeds, a random tree (where collisions are often unavoidable) for odd ones."""
    rng = np.random.default_rng(seed)
    if seed % 2:
        V = int(rng.integers(5, 9))
        rm = from_networkx(nx.random_labeled_tree(V, seed=seed))
        N = int(rng.integers(2, 5))
    else:
        n, m = sizes[(seed // 2) % len(sizes)]
        N = min(robots[(seed // 8) % len(robots)], n * m - 1)
        rm = grid(n, m)
    V = rm.n_vertices
    return make_instance(rm, rng.permutation(V)[:N].tolist(), rng.permutation(V)[:N].tolist())


def enumerate_optimum(D, A):
    """Lexicographic (collisions, distance) optimum over all N! assignments."""
    N = D.shape[0]
    return min((len(conflicting_pairs(A, np.array(p))), total_distance(D, p))
               for p in itertools.permutations(range(N)))


def test_mdta_is_minimum_distance():
    for seed in range(30):
        ev = reference_evaluation(small_instance(seed))
        phi = solve_mdta(ev.D)
        assert sorted(phi.tolist()) == list(range(len(phi)))
        best = min(total_distance(ev.D, p) for p in itertools.permutations(range(len(phi))))
        assert total_distance(ev.D, phi) == best


def test_colliding_pairs_match_reference():
    for seed in range(20):
        inst = small_instance(seed)
        for semantics in ("vanish", "stay"):
            ev = reference_evaluation(inst, semantics)
            phi = solve_mdta(ev.D)
            paths = [ev.paths[i, j, : ev.D[i, j] + 1].tolist() for i, j in enumerate(phi)]
            assert len(conflicting_pairs(ev.A, phi)) == reference.count_collisions(paths, semantics)


def test_penalty_weight_exceeds_every_total():
    D = np.array([[1, 5], [7, 2]])
    W = penalty_weight(D)
    assert W % 4 == 0 and W > 5 + 7


@pytest.mark.parametrize("semantics, count", [("vanish", 100), ("stay", 40)])
def test_formulations_agree_on_many_instances(semantics, count):
    """All formulations but conflict-free reach the same (collisions, distance) optimum on 100
    seeded instances ("vanish"; 40 under "stay"), equal to enumerating every assignment;
    conflict-free is optimal exactly when 0 collisions is, infeasible otherwise."""
    unavoidable = 0
    for seed in range(count):
        ev = reference_evaluation(small_instance(seed), semantics)
        expected = enumerate_optimum(ev.D, ev.A)
        unavoidable += expected[0] > 0
        for formulation in FORMULATIONS:
            r = solve_mcta(ev.D, ev.A, formulation=formulation, paths=ev.paths)
            assert sorted(r.phi.tolist()) == list(range(len(r.phi)))
            assert r.collisions == len(conflicting_pairs(ev.A, r.phi))
            assert r.total == total_distance(ev.D, r.phi)
            if formulation == "conflict-free":
                if expected[0] == 0:
                    assert r.outcome == MctaOutcome.OPTIMAL and (r.collisions, r.total) == expected
                else:
                    assert r.outcome == MctaOutcome.INFEASIBLE
            else:
                assert r.outcome == MctaOutcome.OPTIMAL, (seed, formulation)
                assert (r.collisions, r.total) == expected, (seed, formulation)
    assert unavoidable >= 1  # the lazy formulation's second phase is exercised
