"""Jitted batch kernels: deployment sampling, batched evaluation, device-side MDTA.

Pure functions of arrays, jitted; the host side that checks deployments, pads one to its
bucketed shapes and schedules a batch's chunks over threads and devices is
:mod:`jaxmrta.evaluation`.

Memory.  One deployment's evaluation holds ``4 N^2 (T+2)`` bytes of ``D`` and paths and
``N^4 / 8`` bytes of bit-packed conflict graph; building it needs, per deployment, the
occupancy table of :func:`~jaxmrta.kernels.conflicts.conflict_bits`, ``4 (T+2)(V+1) W`` bytes
(``W = ceil(N^2 / 32)``; three such tables under ``"stay"``) and about ``16 N^2 (T+2)`` bytes
of indices.  At (10x10, N = 30): 0.3 MB of output and about 0.5 MB of work per deployment; at
(13x13, N = 40) 0.6 MB and 1.5 MB.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import optax

from ..types import Evaluation, RoadmapTables
from .conflicts import (
    assignment_collisions,
    conflict_bits,
    distance_matrix,
    evaluate_deployment,
    trajectories,
)

#: Deployments vmapped together inside :func:`evaluate_batch`'s sequential map.
MAP_GROUP = 1


@functools.partial(jax.jit, static_argnames=("n_robots", "batch", "disjoint"))
def sample_batch(key, candidates: jax.Array, first: jax.Array, *, n_robots: int, batch: int,
                 disjoint: bool) -> tuple[jax.Array, jax.Array]:
    """``(starts, goals)``, each ``int32[B, N]`` (``B = batch``, ``N = n_robots``): deployment
    ``b`` takes ``N`` distinct starts and ``N`` distinct goals of ``candidates: int32[C]`` from
    ``fold_in(key, first + b)``; with ``disjoint`` one permutation gives both, so no goal lies
    on a start (``2 N <= C``).  The host entry point is
    :func:`jaxmrta.evaluation.sample_deployments`."""

    def one(b):
        k = jax.random.fold_in(key, first + b)
        if disjoint:
            perm = jax.random.permutation(k, candidates)
            return perm[:n_robots], perm[n_robots : 2 * n_robots]
        k1, k2 = jax.random.split(k)
        return (jax.random.permutation(k1, candidates)[:n_robots],
                jax.random.permutation(k2, candidates)[:n_robots])

    return jax.vmap(one)(jnp.arange(batch))


@functools.partial(jax.jit, static_argnames=("semantics",))
def evaluate_batch(tables: RoadmapTables, starts: jax.Array, goals: jax.Array,
                   semantics: str = "vanish") -> Evaluation:
    """:func:`evaluate_deployment` over ``starts, goals: int32[B, N]``, jitted.

    Equal to ``jax.vmap(evaluate_deployment)``.  It maps over deployments in groups of
    ``MAP_GROUP`` so that each deployment's loops stop at its own trajectory lengths.
    """

    def one(sg):
        paths = trajectories(tables, sg[0], sg[1])
        return (distance_matrix(tables, sg[0], sg[1]), paths,
                conflict_bits(tables, paths, sg[1], semantics))

    D, paths, bits = jax.lax.map(one, (starts, goals), batch_size=MAP_GROUP)
    return Evaluation(D=D, paths=paths, bits=bits)


@functools.partial(jax.jit, static_argnames=("semantics",))
def conflict_bits_batch(tables: RoadmapTables, starts: jax.Array, goals: jax.Array,
                        semantics: str = "vanish") -> jax.Array:
    """``uint32[B, N, N, ceil(N^2 / 32)]`` the batch's conflict graphs, bit-packed, without
    ``D`` and the trajectories (:func:`evaluate_batch`'s ``bits``)."""

    def one(sg):
        paths = trajectories(tables, sg[0], sg[1])
        return conflict_bits(tables, paths, sg[1], semantics)

    return jax.lax.map(one, (starts, goals), batch_size=MAP_GROUP)


#: :func:`~jaxmrta.kernels.conflicts.evaluate_deployment` jitted: one deployment, compiled
#: once per shape and semantics.
evaluate_one = jax.jit(evaluate_deployment, static_argnames=("semantics",))


@jax.jit
def mdta_batch(D: jax.Array, A: jax.Array):
    """Device-side MDTA (eq. B.1) for a batch with optax's Hungarian algorithm, jitted.

    Args:
      D: ``int32[B, N, N]``.
      A: the batch's conflict graphs, bit-packed ``uint32[B, N, N, W]`` (``Evaluation.bits``:
        each deployment's ``N^2`` words of ``A[r, phi_r, k, phi_k]`` are gathered, nothing is
        unpacked) or boolean ``bool[B, N, N, N, N]`` (``Evaluation.A``).

    Returns:
      ``(phi, total, collisions)``: ``int32[B, N]`` goal of each robot, ``int32[B]`` total
      distance ``f(phi)`` (eq. 4.4), ``int32[B]`` colliding robot pairs ``h_A(phi)`` (4.20).

    Raises:
      SolverError: one line, when ``D`` or ``A`` has another shape.
    """
    from ..errors import SolverError

    shape = getattr(D, "shape", None)
    if shape is None or len(shape) != 3 or shape[1] != shape[2]:
        raise SolverError(f"mdta_batch: D must be int32[B, N, N], got "
                          f"{'shape ' + str(list(shape)) if shape is not None else type(D).__name__}")
    B, N = shape[0], shape[1]
    W = -(-N * N // 32)
    a_shape = getattr(A, "shape", None)
    if a_shape is None or tuple(a_shape) not in ((B, N, N, W), (B, N, N, N, N)):
        raise SolverError(f"mdta_batch: A must be the batch's conflict graphs, uint32[{B}, {N}, "
                          f"{N}, {W}] (packed) or bool[{B}, {N}, {N}, {N}, {N}], got "
                          f"{'shape ' + str(list(a_shape)) if a_shape is not None else type(A).__name__}")

    def one(D, A):
        rows, cols = optax.assignment.hungarian_algorithm(D.astype(jnp.float32))
        phi = jnp.zeros(D.shape[0], jnp.int32).at[rows].set(cols.astype(jnp.int32))
        total = D[jnp.arange(D.shape[0]), phi].sum()
        return phi, total.astype(jnp.int32), assignment_collisions(A, phi)

    return jax.vmap(one)(D, A)
