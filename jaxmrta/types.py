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

Bit sets: a conflict-graph row over the ``Q`` trajectories is ``W`` uint32 words, trajectory
``q = k N + h`` at bit ``q % 32`` of word ``q // 32``; the ``32 W - Q`` padding bits are clear.

Distances and paths are int32 everywhere; no float64 is needed.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from .constants import NO_VERTEX as NO_VERTEX
from .constants import UNREACHABLE as UNREACHABLE
from .semantics import SEMANTICS as SEMANTICS
from .semantics import Semantics as Semantics


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RoadmapTables:
    """All-pairs lookup tables of a roadmap, read by every per-deployment kernel.

    Built once per roadmap by :func:`jaxmrta.kernels.roadmap_tables` (``8 V^2`` bytes: for
    small roadmaps, where many deployments share them).

    Attributes:
      dist: ``int32[V, V]`` hop distance ``d(u, v)``; ``UNREACHABLE`` when no path.
      next_hop: ``int32[V, V]`` ``next_hop[u, g]``: the canonical next vertex from ``u``
        toward ``g`` (the lowest-index neighbour ``w`` with ``d(w, g) = d(u, g) - 1``);
        ``-1`` when ``u == g`` or ``g`` is unreachable from ``u``.
      horizon: static ``T``, at least the roadmap's diameter over reachable pairs.
    """

    dist: jax.Array
    next_hop: jax.Array
    horizon: int = dataclasses.field(metadata=dict(static=True))

    @property
    def n_vertices(self) -> int:
        """``V``, the number of vertices (the last axis of :attr:`dist`)."""
        return self.dist.shape[-1]


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class GoalRootedTables(RoadmapTables):
    """Goal-rooted lookup tables of one deployment: distances and next hops toward its ``N``
    goals only (``8 N V`` bytes), for roadmaps too large for :class:`RoadmapTables`; the same
    fields with the goals as the first axis.

    Built by :func:`jaxmrta.kernels.goal_rooted_tables` (breadth-first search from each goal).

    Attributes:
      dist: ``int32[N, V]`` ``dist[j, u] = d(u, g_j)``; ``UNREACHABLE`` when no path.
      next_hop: ``int32[N, V]`` ``next_hop[j, u]``: the canonical next vertex from ``u``
        toward ``g_j``, the same rule as :attr:`RoadmapTables.next_hop`; ``-1`` when
        ``u == g_j`` or ``g_j`` is unreachable from ``u``.
      horizon: static ``T``, at least the largest finite ``d(u, g_j)``.
    """


def _xp(a):
    """``numpy`` for host arrays, ``jax.numpy`` otherwise."""
    return np if isinstance(a, np.ndarray) else jnp


def _flags(words, count: int):
    """``bool[..., count]`` the first ``count`` bits of ``uint32[..., W]`` words (bit ``q`` at
    bit ``q % 32`` of word ``q // 32``); NumPy on the host, else JAX."""
    if isinstance(words, np.ndarray):
        flags = np.unpackbits(np.ascontiguousarray(words, dtype="<u4").view(np.uint8), axis=-1,
                              bitorder="little")
        return flags[..., :count].view(bool)
    shift = jnp.arange(32, dtype=jnp.uint32).reshape((1,) * words.ndim + (32,))
    flags = (words[..., None] >> shift) & 1  # [..., W, 32]
    return flags.reshape(*words.shape[:-1], -1)[..., :count].astype(bool)


@jax.jit
def _unpack_device(bits: jax.Array) -> jax.Array:
    """:func:`unpack_bits` for JAX arrays: one fused elementwise kernel (shift, mask,
    compare) that writes ``bool[..., N, N, N, N]`` straight from the words."""
    N = bits.shape[-2]
    return _flags(bits, N * N).reshape(*bits.shape[:-1], N, N)


def unpack_bits(bits):
    """``bool[..., N, N, N, N]`` from bit-packed rows ``uint32[..., N, N, W]`` (module
    docstring: bit ``k N + h`` of row ``(i, j)`` is ``A[i, j, k, h]``).

    NumPy arrays are unpacked on the host (``numpy.unpackbits``), JAX arrays on their device
    by one jitted kernel (inlined when called under another trace); the result is of the
    same kind.
    """
    if isinstance(bits, np.ndarray):
        N = bits.shape[-2]
        return _flags(bits, N * N).reshape(*bits.shape[:-1], N, N)
    return _unpack_device(bits)


def assignment_pairs(A, phi):
    """``bool[N, N]`` ``A[r, phi_r, k, phi_k]``: which robot pairs' trajectories collide
    under the assignment ``phi: int[N]`` (goal of each robot; eq. 4.20), from one
    deployment's conflict graph given either way: bit-packed ``uint32[N, N, W]`` (a
    ``uint32`` array; ``N^2`` words gathered, bit ``k N + phi_k`` of word ``(k N + phi_k) //
    32`` in row ``(r, phi_r)``) or boolean ``A: bool[N, N, N, N]``.  NumPy for host arrays,
    JAX otherwise (jit- and vmap-safe)."""
    xp = _xp(A)
    N = A.shape[-2]
    r = xp.arange(N)
    phi = xp.asarray(phi).astype(r.dtype)
    if A.dtype != xp.uint32:
        return A[r[:, None], phi[:, None], r[None, :], phi[None, :]].astype(bool)
    q = r * N + phi  # bit of xi_{k, phi_k}
    words = A[r[:, None], phi[:, None], (q // 32)[None, :]]  # [N, N]
    return ((words >> (q % 32).astype(xp.uint32)[None, :]) & 1).astype(bool)


def pack_bits(A) -> np.ndarray:
    """``uint32[..., N, N, W]`` host bit-packed rows of a boolean ``A[..., N, N, N, N]``
    (the inverse of :func:`unpack_bits`)."""
    A = np.asarray(A, dtype=bool)
    N = A.shape[-1]
    W = -(-N * N // 32)
    flat = np.zeros((*A.shape[:-2], W * 32), bool)
    flat[..., : N * N] = A.reshape(*A.shape[:-2], N * N)
    return np.packbits(flat, axis=-1, bitorder="little").view("<u4").astype(np.uint32)


_BITS_IN_BYTE = np.array([bin(b).count("1") for b in range(256)], dtype=np.uint8)


def count_bits(bits) -> int:
    """The number of set bits of bit-packed rows ``uint32[..., W]`` (host), a leading row at
    a time: for one deployment's conflict graph ``uint32[N, N, W]``, the nonzeros of ``A``
    (each edge twice) without unpacking it."""
    bits = np.asarray(bits)
    rows = bits.reshape(-1, *bits.shape[-2:]) if bits.ndim > 1 else bits[None]
    return sum(int(_BITS_IN_BYTE[np.ascontiguousarray(row, dtype="<u4").view(np.uint8)].sum(
        dtype=np.int64)) for row in rows)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True, init=False)
class Evaluation:
    """Kernel output for one deployment, or for a batch with a leading ``B`` axis.

    Attributes:
      D: ``int32[B, N, N]`` ``D_ij = d(x_i, g_j)``, eq. (4.4).
      paths: ``int32[B, N, N, T+1]`` the canonical trajectory ``xi_ij``; ``paths[..., i, j, t]``
        is ``xi_ij^t`` for ``t <= D_ij`` and ``-1`` afterwards (``T`` is the horizon of the
        tables the kernels read; columns past every arrival are all ``-1``).
      bits: ``uint32[B, N, N, W]``, ``W = ceil(N^2 / 32)``, the conflict graph bit-packed
        (Section 4.2, eq. 4.19): bit ``k N + h`` of row ``(i, j)`` is ``A[i, j, k, h]``, true iff
        ``i != k``, ``j != h`` and ``xi_ij``, ``xi_kh`` collide by Definition 1 under the
        evaluation's semantics; symmetric in ``(i, j) <-> (k, h)``.  ``None`` when the
        evaluation holds no conflict graph.

    The arrays are JAX or NumPy arrays (:meth:`to_numpy`); the accessors answer in kind.  One
    deployment's host evaluation is a :class:`~jaxmrta.source.TrajectorySource`.
    ``Evaluation(D=..., paths=..., A=...)`` takes a boolean graph instead of ``bits`` and
    packs it on the host.
    """

    D: jax.Array
    paths: jax.Array
    bits: jax.Array | None

    def __init__(self, D, paths, bits=None, *, A=None):
        if A is not None:
            if bits is not None:
                from .errors import JaxmrtaError

                raise JaxmrtaError("Evaluation takes bits or A, not both")
            bits = pack_bits(A)
        object.__setattr__(self, "D", D)
        object.__setattr__(self, "paths", paths)
        object.__setattr__(self, "bits", bits)

    @property
    def starts(self):
        """``int32[B, N]`` the robots' start vertices ``x_i(0) = xi_ij^0``."""
        return self.paths[..., :, 0, 0]

    @property
    def has_conflict_graph(self) -> bool:
        """Whether the evaluation holds the conflict graph (``bits``)."""
        return self.bits is not None

    def path(self, i: int, j: int) -> tuple[int, ...] | None:
        """``xi_ij`` of one deployment, the first ``D_ij + 1`` entries of ``paths[i, j]``;
        ``None`` when goal ``j`` is unreachable from robot ``i``
        (:class:`~jaxmrta.source.TrajectorySource`)."""
        d = int(self.D[i, j])
        row = self.paths[i, j]
        if d >= UNREACHABLE or d >= len(row):
            return None
        return tuple(int(v) for v in np.asarray(row[: d + 1]))

    def trajectory_table(self, robots) -> np.ndarray:
        """``int32[len(robots), N, T+1]``: rows ``paths[robots]`` of one deployment, host."""
        return np.asarray(self.paths[np.asarray(robots, dtype=np.int64)], dtype=np.int32)

    def goal_distances(self, j: int) -> None:
        """``None``: an evaluation holds no distances rooted at the goals."""
        return None

    def _require_bits(self):
        if self.bits is None:
            from .errors import JaxmrtaError

            raise JaxmrtaError("this evaluation holds no conflict graph")
        return self.bits

    @property
    def A(self):
        """``bool[B, N, N, N, N]`` the whole conflict graph unpacked (:func:`unpack_bits`: on
        the device by a jitted kernel for JAX arrays, on the host for NumPy ones): ``N^4``
        bytes per deployment, the expensive path.  Solvers read :meth:`conflict_row` and
        :meth:`assignment_conflicts`, and the batched kernels (``mdta_batch``, collision
        counts) take :attr:`bits`, instead."""
        return unpack_bits(self._require_bits())

    def conflict_row(self, i: int, j: int):
        """``bool[N, N]`` row ``(i, j)`` of one deployment's conflict graph: ``[k, h]`` is
        ``A[i, j, k, h]``."""
        bits = self._require_bits()
        N = bits.shape[-2]
        return _flags(bits[i, j], N * N).reshape(N, N)

    def assignment_conflicts(self, phi):
        """``bool[N, N]`` ``A[r, phi_r, k, phi_k]`` for one deployment under the assignment
        ``phi: int[N]`` (goal of each robot): which robot pairs collide (eq. 4.20), read
        straight from the bits (:func:`assignment_pairs`)."""
        return assignment_pairs(self._require_bits(), phi)

    def __getitem__(self, b) -> Evaluation:
        """The evaluation of deployment ``b`` of a batch (or a sub-batch for a slice)."""
        return Evaluation(D=self.D[b], paths=self.paths[b],
                          bits=None if self.bits is None else self.bits[b])

    def to_numpy(self) -> Evaluation:
        """Host copies (numpy arrays) of every field, for the CPU solvers."""
        return Evaluation(D=np.asarray(self.D), paths=np.asarray(self.paths),
                          bits=None if self.bits is None else np.asarray(self.bits))
