"""Relaxed MCTA on the device (issue 6): feasibility, rounding, and its objective."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxmrta.evaluation import evaluate, sample_deployments
from jaxmrta.inputs import roadmap as rm
from jaxmrta.kernels import assignment_collisions, mdta_batch
from jaxmrta.kernels.relaxed import (
    conflict_pairs,
    max_conflict_pairs,
    relaxed_mcta,
    relaxed_mcta_batch,
    relaxed_objective,
    sinkhorn,
)


def test_sinkhorn_is_doubly_stochastic():
    P = sinkhorn(jax.random.normal(jax.random.key(0), (7, 7)), 50)
    np.testing.assert_allclose(P.sum(0), 1, atol=1e-4)
    np.testing.assert_allclose(P.sum(1), 1, atol=1e-4)


def test_objective_at_a_permutation_is_the_exact_mcta_objective():
    R = rm.grid(5, 5)
    s, g = sample_deployments(4, R, 6, 1)
    ev = evaluate(R, s[0], g[0])
    pairs = conflict_pairs(ev.A, max_conflict_pairs(ev.A))
    for perm in ([0, 1, 2, 3, 4, 5], [5, 4, 3, 2, 1, 0], [1, 0, 3, 2, 5, 4]):
        phi = jnp.asarray(perm)
        P = jax.nn.one_hot(phi, 6)
        want = float(ev.D[jnp.arange(6), phi].sum()) + 3.0 * int(assignment_collisions(ev.A, phi))
        assert float(relaxed_objective(P, ev.D.astype(jnp.float32), pairs, 1.0, 3.0)) == want


def test_relaxed_mcta_batch_gives_permutations_no_worse_than_mdta():
    R = rm.grid(6, 6)
    s, g = sample_deployments(1, R, 10, 12)
    ev = evaluate(R, s, g)
    phi0, _, col0 = mdta_batch(ev.D, ev.A)
    phi, col, soft = relaxed_mcta_batch(ev.D, ev.A, phi0, steps=60)
    for b in range(12):
        assert sorted(np.asarray(phi[b]).tolist()) == list(range(10))
        assert int(col[b]) == int(assignment_collisions(ev.A[b], phi[b]))
        assert int(col[b]) <= int(col0[b])
    np.testing.assert_allclose(soft.sum(-2), 1, atol=1e-4)  # Sinkhorn ends on columns
    np.testing.assert_allclose(soft.sum(-1), 1, atol=2e-2)
    # The batch equals the single-deployment kernel.
    one = relaxed_mcta(ev.D[3], ev.A[3], phi0[3], max_pairs=max_conflict_pairs(ev.A), steps=60)
    np.testing.assert_array_equal(one[0], phi[3])
    # The packed graph gives the same answer, without unpacking on the host.
    packed = relaxed_mcta_batch(ev.D, ev.bits, phi0, steps=60)
    for got, want in zip(packed, (phi, col, soft), strict=True):
        np.testing.assert_array_equal(got, want)
    assert max_conflict_pairs(ev.bits) == max_conflict_pairs(ev.A)
    # On this batch the relaxation removes collisions overall (a fixed-seed statistical check).
    assert int(col.sum()) < int(col0.sum())
