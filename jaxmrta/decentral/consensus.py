"""Algorithm 11's consensus for every robot at once, as :mod:`.cbaa`'s rounds run it: the
changed entries offered neighbour by neighbour (:func:`offers`, NumPy, with message loss;
:func:`lossy_offers`, the same under loss in C), or the bids followed ring by ring through the
communication graph (:class:`Flood`, lossless, in C where built).  Every one gives the same
lists round by round.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from ..errors import SolverError

try:  # the C consensus (setup.py builds it where a compiler is found)
    from . import _flood
except ImportError:  # pragma: no cover - a build without a C compiler
    _flood = None


def compiled() -> bool:
    """Whether the C consensus (``jaxmrta.decentral._flood``) is built and used."""
    return _flood is not None


def offers(receivers: np.ndarray, ks: tuple[np.ndarray, np.ndarray], k_idx: np.ndarray,
               j_idx: np.ndarray, y: np.ndarray, zkey: np.ndarray,
               lossy: tuple | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Algorithm 11 for the robots marked in ``receivers`` (``bool[N]``), in place, from the
    entries ``(k_idx, j_idx)`` that changed in the lists since the previous round's
    consensus; returns the entries ``(i, j)`` that it changed.

    Robot ``i`` sets, per goal, ``(y_ij, z_ij)`` to the lowest over itself and its neighbours
    of ``(y_kj, z_kj)`` in the lists they hold after this round's auction (``zkey`` holds
    ``z`` with ``N`` for no robot: the lowest bid, ties to the lower bidder).  ``ks`` is the
    communication graph with self-loops in compressed rows (``indptr int[N+1]``, ``indices``:
    row ``k`` lists ``k`` and ``N_k``).  Every list only falls in that order, and ``y_i`` is
    already the lowest of the unchanged entries, so the lowest of ``y_i`` and the changed
    entries is the same result: each changed entry ``(k, j)`` is offered to every robot in
    ``k``'s row, and each ``(i, j)`` takes the lowest of the offers that beat its own.
    The changed values are read before any is written (synchronous).

    Under message loss (:mod:`.loss`) ``lossy`` is ``(arrives, backlog)``: ``arrives``
    ``bool[nnz]`` says which link of ``ks`` (a position in ``indices``) delivers this round,
    and ``backlog`` (``(positions, goals)``, updated in place) holds the offers that a lost
    message did not deliver: they are offered again, at the sender's current entry, while the
    sender is active (every round it sends its whole lists), until they arrive or no longer
    beat the receiver's entry.
    """
    N = y.shape[1]
    if lossy is None and not len(k_idx):
        return k_idx, j_idx
    indptr, indices = ks
    counts = indptr[k_idx + 1] - indptr[k_idx]
    first = np.repeat(indptr[k_idx] - np.cumsum(counts) + counts, counts)
    pos = first + np.arange(int(counts.sum()))
    J = np.repeat(j_idx, counts)
    if lossy is not None:
        arrives, backlog = lossy
        pos, J = np.concatenate([pos, backlog[0]]), np.concatenate([J, backlog[1]])
        if len(pos):
            key = np.unique(pos.astype(np.int64) * N + J)
            pos, J = key // N, key % N
    K = np.searchsorted(indptr, pos, side="right") - 1  # the sender of each offer
    if lossy is not None:
        live = receivers[K]  # a stopped robot sends nothing more
        pos, J, K = pos[live], J[live], K[live]
    I = indices[pos]
    V, Z = y[K, J], zkey[K, J]
    old_y, old_z = y[I, J], zkey[I, J]
    keep = receivers[I] & ((V < old_y) | ((V == old_y) & (Z < old_z)))  # offers that beat
    if lossy is not None:
        missed = keep & ~arrives[pos]
        backlog[0], backlog[1] = pos[missed], J[missed]
        keep &= arrives[pos]
    flat, V, Z = I[keep] * N + J[keep], V[keep], Z[keep]
    order = np.lexsort((Z, V, flat))  # per entry (i, j) its lowest offer first
    flat, V, Z = flat[order], V[order], Z[order]
    lead = np.ones(len(flat), dtype=bool)
    lead[1:] = flat[1:] != flat[:-1]
    flat = flat[lead]
    I, J = flat // N, flat % N
    y[I, J], zkey[I, J] = V[lead], Z[lead]
    return I, J


class Rings:
    """The communication graph's rings for :class:`Flood`: ``order[k*N : (k+1)*N]`` lists
    the robots by hop distance from robot ``k`` (ties by index), and ``start[k*(E+2) + d]``
    (a position in ``order``) is where its ring ``d`` (the robots exactly ``d`` hops away)
    begins, ``E`` the diameter.  Breadth-first searches from every robot, in chunks of rows
    (``scipy.sparse.csgraph.shortest_path``, unweighted), as :func:`~.cbaa.diameter`."""

    def __init__(self, comm_nbrs: Sequence[Iterable[int]]) -> None:
        N = len(comm_nbrs)
        rows = [i for i, ks in enumerate(comm_nbrs) for _ in ks]
        cols = [k for ks in comm_nbrs for k in ks]
        graph = csr_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(N, N))
        hops = np.empty((N, N), dtype=np.int32)
        for a in range(0, N, 256):
            d = shortest_path(graph, unweighted=True, indices=np.arange(a, min(N, a + 256)))
            hops[a:a + len(d)] = np.where(np.isfinite(d), d, N)
        self.width = int(hops.max(initial=0)) + 2
        order = np.argsort(hops, axis=1, kind="stable")
        ring = np.take_along_axis(hops, order, axis=1)
        start = np.stack([np.searchsorted(r, np.arange(self.width)) for r in ring]) \
            if N else np.zeros((0, self.width), dtype=np.int64)
        self.order = order.astype(np.int64).ravel()
        self.start = (start + (np.arange(N) * N)[:, None]).astype(np.int64).ravel()


class Flood:
    """Algorithm 11 on every robot at once, simulated bid by bid (lossless only): the same
    lists as :func:`offers`, round by round, for less work.

    Under synchronous min-consensus a robot's entry ``(y_ij, z_ij)`` after round ``r``'s
    consensus is the lowest of the bids on ``j`` placed in rounds ``s`` by robots ``k`` with
    ``s + hops(k, i) - 1 <= r`` (each relay takes the lowest of what it hears, and a lower
    bid it holds travels as fast).  So a bid placed by ``k`` in round ``s`` is offered, in
    round ``s + d - 1``, to the robots exactly ``d`` hops away (its *wave* at ring ``d``),
    and each takes the lowest offer that beats its entry, read before any is written.  A wave
    whose offer no robot of its ring took is beaten on every robot of the next ring (each has
    a neighbour in this ring holding a lower entry) and is dropped.  :func:`offers` offers
    every changed entry to every neighbour instead, ``|N_k| + 1`` offers for each.

    Robots that stopped take no offer; a stopped robot would also stop relaying, which this
    does not model: by the stopping rule (module docstring) the lists have converged when the
    first robot stops, and an offer that beats a stopped robot's entry raises
    :class:`SolverError` (a bug, never expected)."""

    def __init__(self, comm_nbrs: Sequence[Iterable[int]], N: int, native: bool = True) -> None:
        self.rings = Rings(comm_nbrs)
        self.N = N
        self.native = native  # the C loop where it is built
        self.k = np.zeros(0, dtype=np.int64)  # the bidder of each live wave
        self.j = np.zeros(0, dtype=np.int64)  # its goal
        self.v = np.zeros(0)  # its bid (y)
        self.d = np.zeros(0, dtype=np.int64)  # the ring it reaches this round

    def consensus(self, receivers: np.ndarray, placed: np.ndarray, goals: np.ndarray,
                  y: np.ndarray, zkey: np.ndarray) -> np.ndarray:
        """One round's consensus after the bids ``(placed, goals)`` of its auction (each
        bidder's own entry already written); returns the robots whose lists it changed (a
        robot may repeat).  The C loop (``jaxmrta.decentral._flood``) where it is built, else
        NumPy: the same lists."""
        k, j, v, d = self.k, self.j, self.v, self.d
        if len(placed) and self.rings.width > 2:  # (one robot alone: no ring 1)
            k, j = np.concatenate([k, placed]), np.concatenate([j, goals])
            v = np.concatenate([v, y[placed, goals]])
            d = np.concatenate([d, np.ones(len(placed), dtype=np.int64)])
        if not len(k):
            return k
        if self.native and _flood is not None:
            try:
                rows, *waves = _flood.flood(self.rings.order, self.rings.start,
                                            self.rings.width, k, j, v, d, receivers,
                                            y.reshape(-1), zkey.reshape(-1))
            except RuntimeError as e:
                raise SolverError(f"{e} (the stopping rule failed)") from None
            wk, wj, wv, wd = waves
            self.k, self.j = np.frombuffer(wk, dtype=np.int64), np.frombuffer(wj, dtype=np.int64)
            self.v, self.d = np.frombuffer(wv, dtype=np.float64), np.frombuffer(wd, dtype=np.int64)
            return np.frombuffer(rows, dtype=np.int64)
        flat, live = self._numpy(receivers, k, j, v, d, y, zkey)
        live &= d + 2 < self.rings.width  # ring d + 1 holds robots
        self.k, self.j, self.v, self.d = k[live], j[live], v[live], d[live] + 1
        return flat // self.N

    def _numpy(self, receivers, k, j, v, d, y, zkey) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`consensus`'s offers in NumPy: ``(flat entries i*N + j changed, bool[W]
        the waves that some robot of their ring took)``."""
        N, rings = self.N, self.rings
        at = k * rings.width + d
        lo, counts = rings.start[at], rings.start[at + 1] - rings.start[at]
        total = int(counts.sum())
        W = np.repeat(np.arange(len(k)), counts)
        I = rings.order[np.repeat(lo - np.cumsum(counts) + counts, counts) + np.arange(total)]
        J, V, Z = j[W], v[W], k[W]
        old_y, old_z = y[I, J], zkey[I, J]
        beats = (V < old_y) | ((V == old_y) & (Z < old_z))
        if (beats & ~receivers[I]).any():
            raise SolverError("a bid reached a robot that had stopped (the stopping rule failed)")
        W, I, J, V, Z = W[beats], I[beats], J[beats], V[beats], Z[beats]
        flat = I * N + J
        order = np.lexsort((Z, V, flat))  # per entry (i, j) its lowest offer first
        flat, W, V, Z = flat[order], W[order], V[order], Z[order]
        lead = np.ones(len(flat), dtype=bool)
        lead[1:] = flat[1:] != flat[:-1]
        flat, W = flat[lead], W[lead]
        y.reshape(-1)[flat], zkey.reshape(-1)[flat] = V[lead], Z[lead]
        live = np.zeros(len(k), dtype=bool)
        live[W] = True
        return flat, live


def lossy_offers(ks, k_idx, j_idx, backlog, arrives, receivers, y, zkey, scratch):
    """:func:`offers` under loss in C (``jaxmrta.decentral._flood.lossy``): the same lists
    and backlog (as sets); returns the entries ``(i, j)`` it changed, each once."""
    rows, cols, back_pos, back_j = _flood.lossy(
        ks[0], ks[1], np.ascontiguousarray(k_idx, dtype=np.int64),
        np.ascontiguousarray(j_idx, dtype=np.int64), backlog[0], backlog[1], arrives, receivers,
        y.reshape(-1), zkey.reshape(-1), scratch)
    backlog[0], backlog[1] = (np.frombuffer(back_pos, dtype=np.int64),
                              np.frombuffer(back_j, dtype=np.int64))
    return np.frombuffer(rows, dtype=np.int64), np.frombuffer(cols, dtype=np.int64)
