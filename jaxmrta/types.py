"""Shape glossary and the core pytrees.

Letters follow the thesis (Toyoda 2020):

=====  =====================================================================
``V``  vertices of the roadmap
``E``  undirected edges of the roadmap
``N``  robots; also goals (the thesis assumes ``M = N``)
``B``  deployments (trials) in a batch
``T``  horizon: the roadmap's diameter, the longest shortest path; a
       trajectory has at most ``T + 1`` vertices ``xi^0 .. xi^T``
``Q``  ``N * N`` candidate trajectories ``xi_ij``, flattened as ``q = i * N + j``
``W``  ``ceil(Q / 32)`` uint32 words of a bit set over the ``Q`` trajectories
=====  =====================================================================

Indices: ``i, k`` robots, ``j, h`` goals, ``u, v, w`` vertices, ``t`` time.

Sentinels:

* ``UNREACHABLE`` in a distance table means no path.
* ``-1`` in a path means the robot has arrived (after ``xi^{D_ij}``) or, in a next-hop
  table, that there is no next vertex.

Distances and paths are int32 everywhere; no float64 is needed.
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np

from .constants import NO_VERTEX as NO_VERTEX
from .constants import SEMANTICS as SEMANTICS
from .constants import UNREACHABLE as UNREACHABLE
from .constants import Semantics as Semantics


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RoadmapTables:
    """Per-roadmap lookup tables that every per-deployment kernel reads.

    Built once per roadmap by :func:`jaxmrta.kernels.roadmap_tables`.

    Attributes:
      dist: ``int32[V, V]`` hop distance ``d(u, v)``; ``UNREACHABLE`` when no path.
      next_hop: ``int32[V, V]`` ``next_hop[u, g]``: the canonical next vertex from ``u``
        toward ``g`` (the lowest-index neighbour ``w`` with ``d(w, g) = d(u, g) - 1``);
        ``-1`` when ``u == g`` or ``g`` is unreachable from ``u``.
      edge_id: ``int32[V, V]`` id of the directed edge ``u -> v`` in ``[0, 2E)``, ``-1`` if
        ``(u, v)`` is not an edge.  Edge ``e`` and its reverse are ``e`` and ``e ^ 1``.
      horizon: static ``T``, the roadmap's diameter over reachable pairs.
      n_directed_edges: static ``2E``.
    """

    dist: jax.Array
    next_hop: jax.Array
    edge_id: jax.Array
    horizon: int = dataclasses.field(metadata=dict(static=True))
    n_directed_edges: int = dataclasses.field(metadata=dict(static=True))

    @property
    def n_vertices(self) -> int:
        return self.dist.shape[-1]


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Evaluation:
    """Kernel output for one deployment, or for a batch with a leading ``B`` axis.

    Attributes:
      D: ``int32[B, N, N]`` ``D_ij = d(x_i, g_j)``, eq. (4.4).
      paths: ``int32[B, N, N, T+1]`` the canonical trajectory ``xi_ij``; ``paths[..., i, j, t]``
        is ``xi_ij^t`` for ``t <= D_ij`` and ``-1`` afterwards.
      A: ``bool[B, N, N, N, N]`` conflict-graph adjacency (Section 4.2, eq. 4.19):
        ``A[i, j, k, h]`` iff ``i != k``, ``j != h`` and ``xi_ij``, ``xi_kh`` collide by
        Definition 1 under the evaluation's semantics.  Symmetric in ``(i, j) <-> (k, h)``.
    """

    D: jax.Array
    paths: jax.Array
    A: jax.Array

    @property
    def lengths(self) -> jax.Array:
        """``int32[B, N, N]``: ``l(xi_ij)``.  Canonical paths are shortest, so this is ``D``."""
        return self.D

    def __getitem__(self, b) -> Evaluation:
        """The evaluation of deployment ``b`` of a batch (or a sub-batch for a slice)."""
        return Evaluation(D=self.D[b], paths=self.paths[b], A=self.A[b])

    def to_numpy(self) -> Evaluation:
        """Host copies (numpy arrays) of every field, for the CPU solvers."""
        return Evaluation(D=np.asarray(self.D), paths=np.asarray(self.paths), A=np.asarray(self.A))
