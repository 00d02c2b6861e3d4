"""Relaxed MCTA on the device: a soft assignment optimised with optax, batched with ``vmap``.

MCTA (Section 4.2) minimises ``w1 f(phi) + w2 h_A(phi)`` over permutation matrices, with
``f(phi) = sum_ij D_ij phi_ij`` (eq. 4.4) and ``h_A(phi) = phi^T A phi / 2`` (eqs. 4.19,
4.20).  Here ``phi`` is relaxed to a doubly stochastic matrix ``P = sinkhorn(theta / tau)``
(Sinkhorn iterations in the log domain, so every ``P`` is feasible for the relaxed
constraints 4.28, 4.29), the same objective is minimised over the logits ``theta`` with an
optax optimiser, and the result is rounded to the permutation that maximises
``sum_ij P_ij phi_ij`` (the Hungarian algorithm on ``-P``, optax's implementation).

Choices (none is fixed by the thesis, which solves the integer program exactly):

* ``w1 = 1`` per unit of distance and ``w2`` (default 8) per expected colliding pair: large
  enough that collisions dominate, small enough that the distance gradient still shapes
  ``P``.  A lexicographic ``w2`` (as the exact MCTA uses) flattens the distance term and
  rounds badly.
* ``theta`` starts at ``-D / scale`` (so the soft assignment starts near MDTA) and the
  temperature is annealed geometrically from ``tau0`` to ``tau1`` over the steps, so ``P``
  hardens toward a permutation as it converges.
* The rounded assignment is kept only when it is lexicographically better than MDTA's in
  (collisions, total distance); otherwise the kernel returns the MDTA assignment.  So the
  method never collides more than MDTA and, when MDTA is collision-free (then MCTA-optimal),
  returns it.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import optax

from ..types import unpack_bits
from .conflicts import assignment_collisions


def sinkhorn(log_alpha: jax.Array, iterations: int) -> jax.Array:
    """``float32[N, N]`` doubly stochastic matrix from logits by log-domain Sinkhorn."""

    def body(_, la):
        la = la - jax.nn.logsumexp(la, axis=1, keepdims=True)
        return la - jax.nn.logsumexp(la, axis=0, keepdims=True)

    return jnp.exp(jax.lax.fori_loop(0, iterations, body, log_alpha))


def conflict_pairs(A: jax.Array, max_pairs: int) -> jax.Array:
    """``int32[max_pairs, 2]`` the ordered adjacent pairs ``(q, r)`` of the conflict graph
    ``A`` (bit-packed ``uint32[N, N, W]``, unpacked here on the device, or ``bool[N, N, N,
    N]``), ``q = i N + j``; padded with ``(Q, Q)``, an index one past the end."""
    if A.dtype == jnp.uint32:
        A = unpack_bits(A)
    Q = A.shape[0] * A.shape[1]
    q, r = jnp.nonzero(A.reshape(Q, Q), size=max_pairs, fill_value=Q)
    return jnp.stack([q, r], axis=1).astype(jnp.int32)


def relaxed_objective(P: jax.Array, D: jax.Array, pairs: jax.Array, w1: float, w2: float) -> jax.Array:
    """``w1 f(P) + w2 P^T A P / 2``: eqs. (4.4) and (4.20) at a soft assignment ``P [N, N]``,
    with ``A`` given as its ordered adjacent pairs (:func:`conflict_pairs`)."""
    p = jnp.concatenate([P.reshape(-1), jnp.zeros(1, P.dtype)])  # slot Q is the padding
    h = 0.5 * jnp.sum(p[pairs[:, 0]] * p[pairs[:, 1]])
    return w1 * jnp.sum(D * P) + w2 * h


def _hungarian(cost: jax.Array) -> jax.Array:
    rows, cols = optax.assignment.hungarian_algorithm(cost)
    return jnp.zeros(cost.shape[0], jnp.int32).at[rows].set(cols.astype(jnp.int32))


def max_conflict_pairs(A) -> int:
    """A static bound on the ordered conflict pairs of every deployment in ``A`` (bit-packed
    ``uint32[..., N, N, W]``: its set bits, the padding bits being clear; or ``bool[..., N, N,
    N, N]``):
    the largest count, rounded up to a power of two (so few distinct bounds get compiled)."""
    import numpy as np

    A = np.asarray(A)
    if A.dtype == np.uint32:
        words = np.ascontiguousarray(A, dtype="<u4").reshape(-1, A.shape[-3] * A.shape[-2] * A.shape[-1])
        per = np.unpackbits(words.view(np.uint8), axis=1)
    else:
        per = A.reshape(-1, A.shape[-4] ** 2 * A.shape[-2] ** 2)
    count = int(per.sum(axis=1, dtype=np.int64).max(initial=1))
    return 1 << max(count - 1, 1).bit_length()


@functools.partial(jax.jit, static_argnames=("max_pairs", "steps", "sinkhorn_iterations"))
def relaxed_mcta(D: jax.Array, A: jax.Array, mdta_phi: jax.Array, *, max_pairs: int,
                 w1: float = 1.0, w2: float = 8.0, steps: int = 150,
                 learning_rate: float = 0.1, tau0: float = 1.0, tau1: float = 0.05,
                 sinkhorn_iterations: int = 20):
    """Relaxed MCTA for one deployment; ``jax.vmap`` it (or use :func:`relaxed_mcta_batch`).

    Args:
      D: ``int32[N, N]`` distances (eq. 4.4).
      A: conflict graph (eq. 4.19), bit-packed ``uint32[N, N, W]`` or ``bool[N, N, N, N]``.
      mdta_phi: ``int32[N]`` the MDTA assignment, kept unless the rounding beats it.
      max_pairs: static bound on the ordered conflict pairs (:func:`max_conflict_pairs`).

    Returns:
      ``(phi, collisions, soft)``: ``int32[N]`` rounded assignment (goal of each robot),
      ``int32`` its colliding pairs ``h_A(phi)``, and ``float32[N, N]`` the final soft ``P``.
    """
    Df = D.astype(jnp.float32)
    scale = jnp.maximum(Df.max(), 1.0)
    pairs = conflict_pairs(A, max_pairs)
    optimizer = optax.adam(learning_rate)
    theta = -Df / scale
    decay = (tau1 / tau0) ** (1.0 / max(steps - 1, 1))

    def loss(theta, tau):
        P = sinkhorn(theta / tau, sinkhorn_iterations)
        return relaxed_objective(P, Df / scale, pairs, w1, w2 / scale)

    def step(carry, k):
        theta, state = carry
        grads = jax.grad(loss)(theta, tau0 * decay**k)
        updates, state = optimizer.update(grads, state, theta)
        return (optax.apply_updates(theta, updates), state), None

    (theta, _), _ = jax.lax.scan(step, (theta, optimizer.init(theta)), jnp.arange(steps))
    soft = sinkhorn(theta / tau1, 10 * sinkhorn_iterations)  # converge at the low temperature
    phi = _hungarian(-soft)
    c_phi, c_mdta = assignment_collisions(A, phi), assignment_collisions(A, mdta_phi)
    r = jnp.arange(D.shape[0])
    f_phi, f_mdta = D[r, phi].sum(), D[r, mdta_phi].sum()
    better = (c_phi < c_mdta) | ((c_phi == c_mdta) & (f_phi < f_mdta))  # lexicographic
    return jnp.where(better, phi, mdta_phi), jnp.where(better, c_phi, c_mdta), soft


def relaxed_mcta_batch(D, A, mdta_phi, *, w2: float = 8.0, steps: int = 150):
    """:func:`relaxed_mcta` vmapped over ``D [B, N, N]``, ``A`` (``uint32[B, N, N, W]`` bits
    or ``bool[B, N, N, N, N]``) and ``mdta_phi [B, N]``."""
    return _relaxed_batch(D, A, mdta_phi, max_pairs=max_conflict_pairs(A), w2=w2, steps=steps)


@functools.partial(jax.jit, static_argnames=("max_pairs", "steps"))
def _relaxed_batch(D, A, mdta_phi, *, max_pairs: int, w2: float, steps: int):
    return jax.vmap(lambda d, a, m: relaxed_mcta(d, a, m, max_pairs=max_pairs, w2=w2, steps=steps))(
        D, A, mdta_phi)
