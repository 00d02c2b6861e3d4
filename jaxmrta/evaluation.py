"""The evaluation pipeline: the host side of the kernels (:mod:`jaxmrta.kernels`).

It checks deployments, samples them, evaluates one deployment at bucketed shapes and walks a
batch in chunks over a thread pool and the local devices; the arithmetic is the kernels'
(:func:`~jaxmrta.kernels.batch.evaluate_batch`, :func:`~jaxmrta.kernels.batch.sample_batch`,
:data:`~jaxmrta.kernels.batch.evaluate_one`).  :func:`jaxmrta.methods.registry.trajectory_source`
(the code :func:`jaxmrta.solve` and the study's trials run), the study's deployments and the
CLI's random instances call it.

Size decides the tables (:func:`~jaxmrta.kernels.tables.dense_tables_fit`): roadmaps of up to
4,096 vertices get all-pairs tables shared by every deployment; larger ones get goal-rooted
tables per deployment.  Both give identical evaluations.  Memory per deployment: the
:mod:`jaxmrta.kernels.batch` docstring; :func:`iter_evaluate` walks any batch size in chunks,
a few at a time.

Buckets.  A single deployment is evaluated at bucketed shapes (:mod:`jaxmrta.kernels.buckets`):
``N`` robots are padded with robots parked at an isolated padding vertex whose trajectories
reach nothing, the roadmap with isolated vertices, the horizon with ``-1``; the result is
sliced back, so padding changes no entry.  Batches run at their exact shapes: their one
compile is shared by all their deployments, while padding ``N`` would cost up to ``1.25^4``
in work.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from collections import deque
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import jax
import jax.numpy as jnp
import numpy as np

from .errors import InstanceError, JaxmrtaError
from .inputs.roadmap import Roadmap, placement_candidates
from .kernels.batch import evaluate_batch, evaluate_one, sample_batch
from .kernels.buckets import bucket
from .kernels.tables import dense_tables_fit, roadmap_tables, rooted_tables
from .limits import check_conflict_graph, check_seed
from .semantics import Semantics
from .types import UNREACHABLE, Evaluation, GoalRootedTables, RoadmapTables, pack_bits, unpack_bits

#: The most deployments per chunk of :func:`iter_evaluate` (see :func:`default_chunk`).
DEFAULT_CHUNK = 32
#: Bytes of bit-packed conflict graphs (``uint32[chunk, N, N, W]``) per chunk that
#: :func:`default_chunk` stays within.
CHUNK_BYTES = 16 << 20


def sample_deployments(key, roadmap: Roadmap, n_robots: int, batch: int, *,
                       disjoint: bool = True, first: int = 0):
    """Random deployments: ``(starts, goals)``, each ``int32[B, N]``.

    Starts are distinct, goals are distinct and, with ``disjoint=True`` (the default), no goal
    lies on a start vertex; this default reproduces the thesis's Figure 6.3(a) statistics.
    Vertices are drawn from the roadmap's largest connected component, so every deployment
    has a finite assignment.  Deployment ``b`` uses ``fold_in(key, first + b)``: trial ``t``
    is the same whatever the batch or chunk it is drawn in.
    """
    candidates = placement_candidates(roadmap, n_robots, disjoint)
    if isinstance(key, int):
        key = jax.random.key(check_seed(key))
    starts, goals = sample_batch(key, jnp.asarray(candidates), jnp.int32(first),
                                 n_robots=n_robots, batch=batch, disjoint=disjoint)
    return starts.astype(jnp.int32), goals.astype(jnp.int32)


@functools.lru_cache(maxsize=32)
def _bucketed_tables(roadmap: Roadmap) -> tuple[RoadmapTables, int]:
    """The roadmap's all-pairs tables padded to ``bucket(V + 1)`` vertices (the padding
    vertices isolated) with a bucketed horizon; and the true horizon."""
    tables = roadmap_tables(roadmap)
    pad = bucket(roadmap.n_vertices + 1) - roadmap.n_vertices
    dist = jnp.pad(tables.dist, ((0, pad), (0, pad)), constant_values=UNREACHABLE)
    hop = jnp.pad(tables.next_hop, ((0, pad), (0, pad)), constant_values=-1)
    return RoadmapTables(dist=dist, next_hop=hop, horizon=bucket(tables.horizon)), tables.horizon


def _bucketed_goal_tables(roadmap: Roadmap, goals: np.ndarray) -> tuple[GoalRootedTables, int]:
    """Goal-rooted tables of ``goals: int32[N']`` on the roadmap padded to ``bucket(V + 1)``
    isolated vertices, with a bucketed horizon; and the true horizon."""
    table = roadmap.neighbour_table
    pad = np.full((bucket(roadmap.n_vertices + 1) - roadmap.n_vertices, table.shape[1]), -1,
                  np.int32)
    tables = rooted_tables(jnp.asarray(np.concatenate([table, pad])), goals)
    return dataclasses.replace(tables, horizon=bucket(tables.horizon)), tables.horizon


def _deployments(roadmap: Roadmap, starts, goals) -> tuple[np.ndarray, np.ndarray]:
    """``starts, goals`` as ``int32[N]`` or ``int32[B, N]`` after checking them: integer
    vertex ids (booleans are not) of the roadmap, equal shapes, at least one robot, no two
    robots (goals) of one deployment on one vertex.

    Raises:
      InstanceError: one line naming the first offending deployment and robot or goal.
    """
    V = roadmap.n_vertices
    out = []
    for what, values in (("robot", starts), ("goal", goals)):
        arr = np.asarray(values)
        if isinstance(values, list | tuple) and any(
                isinstance(x, bool) for x in np.asarray(values, dtype=object).ravel()):
            raise InstanceError(f"{what}s hold a boolean, which is not a vertex id")
        if arr.dtype.kind not in "iu" or arr.ndim not in (1, 2) or arr.shape[-1] < 1:
            raise InstanceError(f"{what}s must be a non-empty int[N] or int[B, N] array of vertex "
                                f"ids, got {arr.dtype} {list(arr.shape)}")
        bad = np.argwhere((arr < 0) | (arr >= V))
        if len(bad):
            at = tuple(int(x) for x in bad[0])
            raise InstanceError(f"{what} {at[-1]}{f' of deployment {at[0]}' if arr.ndim == 2 else ''}"
                                f" is at vertex {int(arr[at])}, out of range 0..{V - 1}")
        rows = np.sort(arr.reshape(-1, arr.shape[-1]), axis=-1)
        dup = np.argwhere(rows[:, 1:] == rows[:, :-1])
        if len(dup):
            b, n = (int(x) for x in dup[0])
            raise InstanceError(f"two {what}s{f' of deployment {b}' if arr.ndim == 2 else ''} are "
                                f"at vertex {int(rows[b, n])}")
        out.append(arr.astype(np.int32))
    if out[0].shape != out[1].shape:
        raise InstanceError(f"starts {list(out[0].shape)} and goals {list(out[1].shape)} differ "
                            "in shape")
    return out[0], out[1]


#: Entries of the boolean graph unpacked at a time by :func:`unpad_bits`.
UNPAD_BLOCK_ENTRIES: int = 1 << 26


def unpad_bits(bits: np.ndarray, N: int) -> np.ndarray:
    """``uint32[N, N, W]``: the conflict graph of the first ``N`` robots and goals of a
    bucket's ``bits: uint32[M, M, W_M]`` (``M >= N``; bit ``k M + h`` of row ``(i, j)``
    becomes bit ``k N + h``), repacked a block of robot rows at a time so that no more than
    :data:`UNPAD_BLOCK_ENTRIES` booleans are unpacked at once."""
    M = bits.shape[0]
    rows = max(1, UNPAD_BLOCK_ENTRIES // max(M ** 3, 1))
    return np.concatenate([pack_bits(unpack_bits(bits[lo:min(lo + rows, N)])[:, :N, :N, :N])
                           for lo in range(0, N, rows)])


def _evaluate_single(roadmap: Roadmap, starts: np.ndarray, goals: np.ndarray,
                     semantics: Semantics) -> Evaluation:
    """One deployment at bucketed shapes (module docstring), sliced back; host arrays."""
    N, V = starts.shape[0], roadmap.n_vertices
    pad = np.full(bucket(N) - N, V, np.int32)  # robots and goals at an isolated vertex
    s, g = np.concatenate([starts, pad]), np.concatenate([goals, pad])
    if dense_tables_fit(V):
        tables, horizon = _bucketed_tables(roadmap)
    else:
        tables, horizon = _bucketed_goal_tables(roadmap, g)
    check_conflict_graph(len(s), tables.n_vertices, tables.horizon + 1, semantics, dense=False,
                         needed_by="evaluate")
    ev = evaluate_one(tables, jnp.asarray(s), jnp.asarray(g), semantics=semantics.value).to_numpy()
    bits = ev.bits if len(pad) == 0 else unpad_bits(ev.bits, N)
    return Evaluation(D=ev.D[:N, :N], paths=ev.paths[:N, :N, : horizon + 1], bits=bits)


def evaluate(roadmap: Roadmap, starts, goals, semantics: str = "vanish") -> Evaluation:
    """Evaluate one deployment (``starts, goals: int[N]``) or a batch (``int[B, N]``).

    Returns a host (NumPy) :class:`Evaluation`; shapes as in its docstring, without the
    ``B`` axis for a single deployment.  A batch runs through :func:`iter_evaluate` (chunks
    from a thread pool) and is gathered; for large batches iterate over it instead.

    Raises:
      InstanceError: starts or goals that are not distinct vertex ids of the roadmap.
      SolverError: a conflict graph above :data:`jaxmrta.limits.CONFLICT_GRAPH_BUDGET`.
    """
    semantics = Semantics.parse(semantics)
    starts, goals = _deployments(roadmap, starts, goals)
    if starts.ndim == 1:
        return _evaluate_single(roadmap, starts, goals, semantics)
    parts = [ev.to_numpy() for _, ev in iter_evaluate(roadmap, starts, goals, semantics)]
    return Evaluation(D=np.concatenate([p.D for p in parts]),
                      paths=np.concatenate([p.paths for p in parts]),
                      bits=np.concatenate([p.bits for p in parts]))


def _batch_sharding():
    """Shard the batch axis over every local device when there are several, else ``None``.

    On a CPU, ``XLA_FLAGS=--xla_force_host_platform_device_count=C`` (set before JAX starts)
    exposes ``C`` host devices, so chunks run on ``C`` cores in parallel.
    """
    devices = jax.local_devices()
    if len(devices) < 2:
        return None
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    return NamedSharding(Mesh(np.asarray(devices), ("b",)), PartitionSpec("b"))


def default_chunk(n_robots: int) -> int:
    """Deployments per chunk of :func:`iter_evaluate`: :data:`DEFAULT_CHUNK`, fewer where the
    chunk's bit-packed conflict graphs (``4 N^2 W`` bytes a deployment, ``W = ceil(N^2 / 32)``)
    would exceed :data:`CHUNK_BYTES`; at least 1.

    Each call of the batch kernel costs a fixed few hundred microseconds of host and runtime
    work besides its deployments, which small chunks pay often; much larger chunks page-fault
    on their fresh output buffers (experiments/BENCHMARKS.md, "Kernels").
    """
    n = max(n_robots, 1)
    words = -(-n * n // 32)
    return int(np.clip(CHUNK_BYTES // (4 * n * n * words), 1, DEFAULT_CHUNK))


def default_workers() -> int:
    """Chunks :func:`iter_evaluate` keeps in flight: the machine's CPU count (at least 1)."""
    return max(os.cpu_count() or 1, 1)


def iter_evaluate(roadmap: Roadmap, starts, goals, semantics: str = "vanish",
                  chunk: int | None = None, *, workers: int | None = None,
                  ) -> Iterator[tuple[slice, Evaluation]]:
    """Evaluate ``B`` deployments in chunks, yielding ``(slice, Evaluation)`` in order.

    On a roadmap too large for all-pairs tables (:func:`dense_tables_fit`) each deployment
    is one chunk, evaluated with its goal-rooted tables in the caller's thread.

    Args:
      roadmap: the roadmap.
      starts, goals: ``int[B, N]``.
      semantics: ``"vanish"`` or ``"stay"`` (or the :class:`~jaxmrta.semantics.Semantics`).
      chunk: deployments per chunk (default :func:`default_chunk`).  The last chunk is padded
        to the chunk size so that every call reuses one compiled kernel.
      workers: chunks evaluated at once from a thread pool (default :func:`default_workers`).
        One XLA CPU device runs each kernel on one core, but runs calls from several threads
        side by side: this is how a batch uses every core.  ``1`` evaluates in the caller's
        thread.

    Memory is bounded by ``workers + 1`` chunks (see the module docstring): a chunk is only
    started when the one ``workers`` places ahead has been handed out.  With several local
    devices each chunk is split across them (the chunk is rounded up to a multiple of their
    number).

    Raises:
      InstanceError: starts or goals that are not distinct vertex ids of the roadmap.
      SolverError: a deployment's conflict graph above
        :data:`jaxmrta.limits.CONFLICT_GRAPH_BUDGET`.
    """
    semantics = Semantics.parse(semantics)
    starts, goals = _deployments(roadmap, starts, goals)
    if starts.ndim != 2:
        raise InstanceError(f"iter_evaluate takes a batch int[B, N], got shape {list(starts.shape)}")
    chunk = default_chunk(starts.shape[-1]) if chunk is None else int(chunk)
    workers = default_workers() if workers is None else int(workers)
    if chunk < 1 or workers < 1:
        raise JaxmrtaError(f"chunk and workers must be positive, got {chunk} and {workers}")
    return _iter_chunks(roadmap, starts, goals, semantics, chunk, workers)


def _iter_chunks(roadmap: Roadmap, starts: np.ndarray, goals: np.ndarray, semantics: Semantics,
                 chunk: int, workers: int) -> Iterator[tuple[slice, Evaluation]]:
    """:func:`iter_evaluate`'s chunks, its arguments checked."""
    B = starts.shape[0]
    if not dense_tables_fit(roadmap.n_vertices):
        for b in range(B):
            ev = _evaluate_single(roadmap, starts[b], goals[b], semantics)
            yield slice(b, b + 1), jax.tree.map(lambda a: a[None], ev)
        return
    tables = roadmap_tables(roadmap)
    check_conflict_graph(starts.shape[1], roadmap.n_vertices, tables.horizon + 1, semantics,
                         dense=False, needed_by="iter_evaluate")
    sharding = _batch_sharding()
    if sharding is not None:
        n = len(jax.local_devices())
        chunk = -(-chunk // n) * n

    def run(lo: int) -> tuple[slice, Evaluation]:
        hi = min(lo + chunk, B)
        s, g = starts[lo:hi], goals[lo:hi]
        if hi - lo < chunk and (B > chunk or sharding is not None):
            pad = chunk - (hi - lo)
            s = np.concatenate([s, np.repeat(s[:1], pad, axis=0)])
            g = np.concatenate([g, np.repeat(g[:1], pad, axis=0)])
        if sharding is None:
            s, g = jnp.asarray(s), jnp.asarray(g)
        else:
            s, g = jax.device_put(s, sharding), jax.device_put(g, sharding)
        ev = evaluate_batch(tables, s, g, semantics.value)  # the jitted kernels key on the name
        return slice(lo, hi), jax.block_until_ready(ev[: hi - lo] if hi - lo < chunk else ev)

    starts_at = range(0, B, chunk)
    if workers == 1:
        yield from map(run, starts_at)
        return
    with ThreadPoolExecutor(workers) as pool:
        pending: deque = deque()
        for lo in starts_at:
            pending.append(pool.submit(run, lo))
            if len(pending) >= workers:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
