"""Per-deployment kernels: distances D, canonical trajectories xi_ij, the conflict graph A.

Every function here is pure and written for one deployment; batch with ``jax.vmap`` (see
:mod:`jaxmrta.kernels.batch` for the jitted batch kernels and :mod:`jaxmrta.evaluation` for
the chunked host entry points).

The conflict graph is built from bit sets, not all-pairs comparisons.  The ``Q = N^2``
trajectories are numbered ``b = k N + h`` (``xi_kh``), and a set of trajectories is a row of
``W = ceil(Q / 32)`` words: bit ``b % 32`` of word ``b // 32``.  The occupancy table
``occ: uint32[T+2, V+1, W]`` holds in ``occ[t, v]`` the trajectories at vertex ``v`` at time
``t`` (vertex ``V`` is an empty dummy that padded steps point at).  Row ``(i, j)`` of the
conflict graph is then

* Definition 1(a), the same vertex at the same time: ``OR_t occ[t, xi_ij^t]``;
* Definition 1(b), a swap along one edge during ``t -> t+1``:
  ``OR_t occ[t+1, xi_ij^t] & occ[t, xi_ij^{t+1}]`` (the other robot is at ``xi_ij^{t+1}`` at
  ``t`` and at ``xi_ij^t`` at ``t + 1``);
* under ``"stay"``, the first term also holds the robots parked at ``v`` before ``t``
  (``park[t, h]``: an exclusive prefix OR over time of the arrivals at goal ``g_h``, kept
  per goal, ``[T+2, N+1, W]``, and read at ``v``'s goal slot), and ``xi_ij`` parked at
  ``g_j`` meets every trajectory through ``g_j`` after its arrival ``D_ij``:
  ``late[D_ij + 1, j]``, a suffix OR over time of ``occ`` at the goals, ``[T+2, N, W]``;

then the bits of robot ``i`` (``k = i``) and of goal ``j`` (``h = j``) are cleared (Section 4.2).
Time is explicit, so these rows are exact for any trajectories padded with ``-1``, not only
shortest paths.  The table is ``(T+2)(V+1)W`` words (0.9 MB at (13x13, N = 40)) and stays in
cache; a row costs ``3 W`` gathered words per step: rows are sorted by trajectory length and
processed in blocks whose time loop ends at the block's longest trajectory.  The loops have
data-dependent trip counts, so the batch entry points map over deployments (``lax.map``)
rather than ``vmap`` them; ``vmap`` stays correct.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from ..semantics import Semantics
from ..types import (
    NO_VERTEX,
    UNREACHABLE,
    Evaluation,
    GoalRootedTables,
    RoadmapTables,
    assignment_pairs,
    unpack_bits,
)

#: Either form of the roadmap tables (:mod:`jaxmrta.kernels.tables`).
Tables = RoadmapTables | GoalRootedTables

#: Rows of the conflict graph processed together by :func:`conflict_bits`.
ROW_BLOCK = 32


def bit_words(n_robots: int) -> int:
    """``W = ceil(N^2 / 32)``: words of one bit-packed row of the conflict graph."""
    return -(-n_robots * n_robots // 32)


def distance_matrix(tables: Tables, starts: jax.Array, goals: jax.Array) -> jax.Array:
    """``int32[N, N]`` ``D_ij = d(x_i, g_j)`` (eq. 4.4) from ``starts, goals: int32[N]``.

    With :class:`GoalRootedTables` the goals are the tables' roots, in order."""
    if isinstance(tables, GoalRootedTables):
        return tables.dist[jnp.arange(goals.shape[0])[None, :], starts[:, None]]
    return tables.dist[starts[:, None], goals[None, :]]


def _next_vertex(tables: Tables, u: jax.Array, j: jax.Array, goals: jax.Array) -> jax.Array:
    """The canonical next vertex from ``u`` toward goal ``j`` (index arrays of one shape),
    ``-1`` from ``-1``."""
    uc = jnp.maximum(u, 0)
    if isinstance(tables, GoalRootedTables):
        nxt = tables.next_hop[j, uc]
    else:
        nxt = tables.next_hop[uc, goals[j]]
    return jnp.where(u >= 0, nxt, NO_VERTEX)


def _walk(tables: Tables, u0: jax.Array, j: jax.Array, goals: jax.Array) -> jax.Array:
    """``int32[..., T+1]`` the canonical walks from ``u0`` toward goals ``j``."""

    def step(u, _):
        return _next_vertex(tables, u, j, goals), u

    _, steps = jax.lax.scan(step, u0.astype(jnp.int32), None, length=tables.horizon + 1)
    return jnp.moveaxis(steps, 0, -1)


def trajectories(tables: Tables, starts: jax.Array, goals: jax.Array) -> jax.Array:
    """``int32[N, N, T+1]`` canonical trajectories, ``-1`` after arrival (Algorithms 8, 9).

    ``xi_ij^0 = x_i`` and ``xi_ij^{t+1}`` is the canonical next hop from ``xi_ij^t`` toward
    ``g_j`` until ``g_j``.
    """
    N = starts.shape[0]
    j = jnp.broadcast_to(jnp.arange(goals.shape[0])[None, :], (N, goals.shape[0]))
    return _walk(tables, jnp.broadcast_to(starts[:, None], j.shape), j, goals)


def assigned_trajectories(tables: Tables, starts: jax.Array, goals: jax.Array,
                          phi: jax.Array) -> jax.Array:
    """``int32[N, T+1]`` the chosen trajectories ``xi_{i, phi_i}`` only, ``-1`` after arrival:
    row ``i`` of :func:`trajectories`'s ``[i, phi_i]``, without the other ``N^2 - N``."""
    return _walk(tables, starts, phi.astype(jnp.int32), goals)


@functools.cache
def _row_masks(n_robots: int) -> tuple[np.ndarray, np.ndarray]:
    """The bits of row ``(i, j)`` that Section 4.2 excludes, ``k = i`` or ``h = j``, as two
    host constants per ``N``: ``uint32[N, W]`` words with the bits ``b = k N + h`` of
    ``k = i`` (row ``i``), and those with the bits of ``h = j`` (row ``j``); row ``(i, j)``'s
    mask is their OR.  ``N W`` words each, built from ``N^3`` booleans (an ``[N, N, W]`` mask,
    or one built from ``N^4`` booleans, would be as large as the graph)."""
    N, W = n_robots, bit_words(n_robots)
    b = np.arange(W * 32)
    r = np.arange(N)[:, None]
    inside = b < N * N
    same_k = (b // N == r) & inside  # [N, 32 W]
    same_h = (b % N == r) & inside
    return tuple(np.packbits(m, axis=-1, bitorder="little").view("<u4").astype(np.uint32)
                 for m in (same_k, same_h))


def _length_order(length: jax.Array, horizon: int) -> jax.Array:
    """``int32[Q]`` row indices by descending ``length`` (ties by index): one sort of int keys
    (about 5x faster on the CPU than ``argsort``'s key-index pairs)."""
    Q = length.shape[0]
    key = (horizon + 1 - length) * Q + jnp.arange(Q, dtype=jnp.int32)
    return jnp.sort(key) % Q


def conflict_bits(
    tables: Tables, paths: jax.Array, goals: jax.Array, semantics: Semantics | str = "vanish"
) -> jax.Array:
    """``uint32[N, N, W]`` bit-packed conflict graph, ``W = ceil(N^2 / 32)``: bit
    ``(k N + h) % 32`` of word ``[i, j, (k N + h) // 32]`` is ``A[i, j, k, h]`` (module
    docstring).

    Args:
      tables: the roadmap's tables.
      paths: ``int32[N, N, T+1]`` trajectories padded with ``-1`` after arrival (from
        :func:`trajectories`).
      goals: ``int32[N]`` goal vertices (where robots park under ``"stay"``).
      semantics: :class:`~jaxmrta.semantics.Semantics` or its name (static: the program
        branches on :attr:`~jaxmrta.semantics.Semantics.parks` when traced).

    Bits with ``i == k`` or ``j == h`` are cleared (Section 4.2: no edge between two
    assignments of one robot or of one goal), as are the ``32 W - N^2`` padding bits.
    """
    semantics = Semantics.parse(semantics)
    N, _, S = paths.shape
    Q, W, V = N * N, bit_words(N), tables.n_vertices
    # A trajectory toward an unreachable goal (only its start, then -1) conflicts with
    # nothing and never parks: it is left out whole.
    reachable = distance_matrix(tables, paths[:, 0, 0], goals) < UNREACHABLE  # [N, N]
    valid = (paths >= 0) & reachable[..., None]
    at = jnp.where(valid, paths, V).reshape(Q, S)  # padded steps at the dummy vertex V
    b = jnp.arange(Q, dtype=jnp.int32)
    word = b // 32
    bit = jnp.left_shift(jnp.uint32(1), (b % 32).astype(jnp.uint32))  # [Q]
    # occ[t, v]: trajectories at v at time t.  One trajectory is at one vertex at a time, so
    # each (t, v, word) gets each bit at most once and the scatter's add is an OR; the
    # dummy row V only receives zeros.  A flat index scatters faster than a 3-d one, and
    # time-major updates ([S, Q]: one time step's (V+1) W words at a time, which stay in
    # cache) 1.6-2.5x faster than trajectory-major ones.
    cell = (jnp.arange(S, dtype=jnp.int32)[:, None] * (V + 1) + at.T) * W + word[None, :]
    occ = jnp.zeros(((S + 1) * (V + 1) * W,), jnp.uint32).at[cell.reshape(-1)].add(
        jnp.where(valid.reshape(Q, S).T, bit[None, :], jnp.uint32(0)).reshape(-1)
    ).reshape(S + 1, V + 1, W)
    length = valid.reshape(Q, S).sum(axis=-1).astype(jnp.int32)  # D_ij + 1
    here = occ
    if semantics.parks:
        # Robots park at the N goal vertices only, so arrivals and parked sets are kept per
        # goal slot, [S+1, N+1, W] (slot N empty), not per vertex: slot[v] names the goal at
        # v (one slot for goals sharing a vertex, as bucket padding's do).
        slot = jnp.full(V + 1, N, jnp.int32).at[goals].set(jnp.arange(N, dtype=jnp.int32))
        slot_of = jnp.broadcast_to(slot[goals][None, :], (N, N)).reshape(Q)
        # Arrivals: trajectory b reaches goal g_h at time length_b - 1 and parks there.
        arrived = jnp.where(length > 0, length - 1, S + 1)  # an unreachable goal: none
        arrive = jnp.zeros((S + 1, N + 1, W), jnp.uint32).at[arrived, slot_of, word].add(
            bit, mode="drop")
        park = jax.lax.associative_scan(jnp.bitwise_or, arrive, axis=0)
        parked = jnp.concatenate([jnp.zeros_like(park[:1]), park[:-1]])  # parked before t
        here = occ | parked[:, slot]
        # late[t, h]: trajectories through g_h at t or later (a suffix OR over time).
        late = jax.lax.associative_scan(jnp.bitwise_or, occ[:, goals], axis=0, reverse=True)

    # Rows are processed in blocks of ROW_BLOCK, longest trajectories first, and each block's
    # time loop stops at its longest trajectory: no work is spent after arrival.
    order = _length_order(length, S)
    n_blocks = -(-Q // ROW_BLOCK)
    Qp = n_blocks * ROW_BLOCK
    at_q = jnp.full((Qp, S + 1), V, jnp.int32).at[:Q, :S].set(at[order])
    length_q = jnp.zeros(Qp, jnp.int32).at[:Q].set(length[order])

    def block(i, out):
        a = jax.lax.dynamic_slice(at_q, (i * ROW_BLOCK, 0), (ROW_BLOCK, S + 1))

        def step(t, row):  # row: [ROW_BLOCK, W]
            u, v = a[:, t], a[:, t + 1]
            return row | here[t][u] | (occ[t + 1][u] & occ[t][v])

        rows = jax.lax.fori_loop(0, length_q[i * ROW_BLOCK], step,
                                 jnp.zeros((ROW_BLOCK, W), jnp.uint32))
        return jax.lax.dynamic_update_slice(out, rows, (i * ROW_BLOCK, 0))

    sorted_rows = jax.lax.fori_loop(0, n_blocks, block, jnp.zeros((Qp, W), jnp.uint32))
    rank = jnp.zeros(Q, jnp.int32).at[order].set(b)  # row q is sorted row rank[q]
    rows = sorted_rows[rank]
    if semantics.parks:  # xi_ij parked at g_j from D_ij on
        rows = rows | jnp.where((length > 0)[:, None], late[length, b % N], jnp.uint32(0))
    same_k, same_h = (jnp.asarray(m) for m in _row_masks(N))
    return rows.reshape(N, N, W) & ~(same_k[:, None, :] | same_h[None, :, :])


def unpack_conflicts(bits: jax.Array) -> jax.Array:
    """``bool[..., N, N, N, N]`` conflict-graph adjacency ``A`` from :func:`conflict_bits`'s
    ``uint32[..., N, N, W]`` (any leading batch axes): one jitted elementwise kernel, no
    gather (:func:`jaxmrta.types.unpack_bits`).  Writes ``N^4`` bytes per deployment: the
    batched consumers (:func:`assignment_collisions`, ``mdta_batch``, ``relaxed_mcta``) take
    the bits themselves."""
    return unpack_bits(bits)


def conflict_graph(
    tables: Tables, paths: jax.Array, goals: jax.Array, semantics: Semantics | str = "vanish"
) -> jax.Array:
    """``bool[N, N, N, N]`` conflict-graph adjacency ``A[i, j, k, h]`` (Section 4.2, eq. 4.19)."""
    return unpack_conflicts(conflict_bits(tables, paths, goals, semantics))


@functools.partial(jax.jit, static_argnames=("semantics",))
def evaluate_deployment(
    tables: Tables, starts: jax.Array, goals: jax.Array, semantics: Semantics | str = "vanish"
) -> Evaluation:
    """``D``, trajectories and conflict graph of one deployment; ``jax.vmap`` it over a batch.

    Args:
      tables: :func:`jaxmrta.kernels.roadmap_tables` of the roadmap, or
        :func:`jaxmrta.kernels.goal_rooted_tables` of these goals.
      starts: ``int32[N]`` robot vertices.
      goals: ``int32[N]`` goal vertices.
      semantics: :class:`~jaxmrta.semantics.Semantics` or its name (static).

    Returns:
      :class:`Evaluation` with ``D [N, N]``, ``paths [N, N, T+1]`` and the conflict graph
      bit-packed, ``bits [N, N, W]``.

    Jitted, so ``jax.vmap`` of it is one compiled program whose buffers XLA reuses.  What it
    holds besides its output (``4 N^2 (T+2) + 4 N^2 W`` bytes): the occupancy table ``occ``,
    ``4 (T+2)(V+1) W`` bytes, and under ``"stay"`` a second one (``occ`` with the parked
    robots) and the per-goal tables, ``8 (T+2)(N+1) W`` bytes; indices of ``16 N^2 (T+2)``
    bytes.  Measured by XLA's memory analysis of the vmapped program at (10x10, N = 30): its
    temporary buffers are 3.2x the output under ``"vanish"``, 4.7x under ``"stay"``
    (``experiments/bench_kernels.py --memory``).
    """
    paths = trajectories(tables, starts, goals)
    return Evaluation(
        D=distance_matrix(tables, starts, goals),
        paths=paths,
        bits=conflict_bits(tables, paths, goals, semantics),
    )


def assignment_collisions(A: jax.Array, phi: jax.Array) -> jax.Array:
    """``int32`` number of colliding robot pairs under assignment ``phi: int32[N]`` (goal of
    robot i): ``h_A(phi) = 1/2 sum_ij b_ij(phi) phi_ij`` (eqs. 4.19, 4.20).

    ``A`` is the deployment's conflict graph bit-packed, ``uint32[N, N, W]`` (as
    :func:`conflict_bits` and :attr:`Evaluation.bits` hold it: ``N^2`` words are gathered,
    nothing is unpacked), or boolean, ``bool[N, N, N, N]``
    (:func:`jaxmrta.types.assignment_pairs`).
    """
    return (jnp.asarray(assignment_pairs(A, phi)).sum() // 2).astype(jnp.int32)
