"""Roadmap tables: hop distances by breadth-first search (Algorithm 8 for unit weights) and
canonical next hops, all-pairs for small roadmaps or rooted at a deployment's goals.

Which form :func:`jaxmrta.evaluation.evaluate` uses is decided by size
(:func:`dense_tables_fit`): the all-pairs :class:`~jaxmrta.types.RoadmapTables` hold ``8 V^2``
bytes and serve every deployment on the roadmap; the goal-rooted
:class:`~jaxmrta.types.GoalRootedTables` hold ``8 N V`` bytes for one deployment.  Both come
from the same search and the same next-hop rule, so they give identical trajectories.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from ..inputs.roadmap import Roadmap
from ..types import NO_VERTEX, UNREACHABLE, GoalRootedTables, RoadmapTables

#: The most bytes of one ``int32[V, V]`` table for the all-pairs form (64 MiB: ``V <= 4096``).
DENSE_TABLE_BYTES = 64 << 20


def dense_tables_fit(n_vertices: int) -> bool:
    """Whether a roadmap of ``V`` vertices gets all-pairs tables: ``4 V^2`` bytes at most
    :data:`DENSE_TABLE_BYTES`; larger roadmaps get goal-rooted tables per deployment."""
    return 4 * n_vertices * n_vertices <= DENSE_TABLE_BYTES


@jax.jit
def rooted_distances(neighbours: jax.Array, goals: jax.Array) -> jax.Array:
    """``int32[N, V]`` ``dist[j, u] = d(u, g_j)`` by breadth-first search from each goal.

    One first-in-first-out queue per goal, all advanced together: each step pops one vertex
    of every unfinished queue and appends its unvisited neighbours, so the work is
    ``O(N (V + E))`` and the steps number the largest component searched.  With unit
    weights this equals Dijkstra's algorithm (Algorithm 8).

    Args:
      neighbours: ``int32[V, K]`` each vertex's neighbours, padded with ``-1``
        (:attr:`jaxmrta.inputs.roadmap.Roadmap.neighbour_table`).
      goals: ``int32[N]`` the roots.
    """
    V, K = neighbours.shape
    N = goals.shape[0]
    row = jnp.arange(N, dtype=jnp.int32)
    dist = jnp.full((N * V,), UNREACHABLE, jnp.int32).at[row * V + goals].set(0)
    queue = jnp.zeros((N * V,), jnp.int32).at[row * V].set(goals)
    head, tail = jnp.zeros(N, jnp.int32), jnp.ones(N, jnp.int32)

    def cond(state):
        head, tail, _, _ = state
        return (head < tail).any()

    def body(state):
        head, tail, dist, queue = state
        active = head < tail
        u = queue[row * V + jnp.minimum(head, V - 1)]  # [N]
        w = neighbours[u]  # [N, K]
        at = row[:, None] * V + jnp.maximum(w, 0)
        new = active[:, None] & (w >= 0) & (dist[at] == UNREACHABLE)
        slot = tail[:, None] + jnp.cumsum(new, axis=1, dtype=jnp.int32) - 1
        drop = N * V  # out of bounds: the scatter drops it
        queue = queue.at[jnp.where(new, row[:, None] * V + slot, drop)].set(w, mode="drop")
        d_u = jnp.broadcast_to(dist[row * V + u][:, None] + 1, w.shape)
        dist = dist.at[jnp.where(new, at, drop)].set(d_u, mode="drop")
        return head + active, tail + new.sum(axis=1, dtype=jnp.int32), dist, queue

    _, _, dist, _ = jax.lax.while_loop(cond, body, (head, tail, dist, queue))
    return dist.reshape(N, V)


@jax.jit
def next_hops(neighbours: jax.Array, dist: jax.Array) -> jax.Array:
    """``int32[N, V]`` canonical next hops ``hop[j, u]`` toward the roots of ``dist``.

    From ``u`` toward ``g_j``, the next vertex is the lowest-index neighbour ``w`` of ``u``
    with ``d(w, g_j) = d(u, g_j) - 1``; ``-1`` when ``u == g_j`` or ``g_j`` is unreachable.

    Args:
      neighbours: ``int32[V, K]`` each vertex's neighbours in increasing order, padded with -1.
      dist: ``int32[N, V]`` from :func:`rooted_distances`.
    """
    hop = jnp.full(dist.shape, NO_VERTEX, jnp.int32)
    target = jnp.where(dist < UNREACHABLE, dist - 1, -2)  # -2: matches no distance
    for k in reversed(range(neighbours.shape[1])):  # the lowest k (lowest index w) wins
        w = neighbours[:, k]
        ok = (w >= 0)[None, :] & (dist[:, jnp.maximum(w, 0)] == target)
        hop = jnp.where(ok, w[None, :], hop)
    return hop


def _horizon(dist: jax.Array) -> int:
    """The largest finite entry of a distance table (at least 1)."""
    return max(1, int(jnp.max(jnp.where(dist < UNREACHABLE, dist, 0))))


@functools.lru_cache(maxsize=32)
def roadmap_tables(roadmap: Roadmap) -> RoadmapTables:
    """The all-pairs :class:`RoadmapTables` of a roadmap (cached per roadmap).

    A search from every vertex (:func:`rooted_distances`); ``d`` is symmetric, so the rooted
    table is ``d`` itself, and its next hops transposed are ``next_hop[u, g]``.
    """
    neighbours = jnp.asarray(roadmap.neighbour_table)
    dist = rooted_distances(neighbours, jnp.arange(roadmap.n_vertices, dtype=jnp.int32))
    hop = next_hops(neighbours, dist)
    return RoadmapTables(dist=dist, next_hop=hop.T, horizon=_horizon(dist))


def rooted_tables(neighbours: jax.Array, goals) -> GoalRootedTables:
    """The :class:`GoalRootedTables` of ``goals: int[N]`` on the graph of a neighbour table
    ``int32[V, K]``; the horizon is the largest finite distance found."""
    dist = rooted_distances(neighbours, jnp.asarray(goals, jnp.int32))
    return GoalRootedTables(dist=dist, next_hop=next_hops(neighbours, dist),
                            horizon=_horizon(dist))


def goal_rooted_tables(roadmap: Roadmap, goals) -> GoalRootedTables:
    """The :class:`GoalRootedTables` of the goals ``int[N]`` of one deployment."""
    return rooted_tables(jnp.asarray(roadmap.neighbour_table), goals)
