"""The occupancy cliques of ``"lazy-cliques"`` (described in :mod:`jaxmrta.assign.mcta`):
groups of trajectories ``xi_ij`` that are at one vertex at one time step, or cross one edge
at one time step, so that any two of them of different robots and goals collide
(Definition 1); with the robots waiting on their goals under ``"stay"``.  Read from the
trajectory table ``int[N, N, T+1]``; a restricted program takes them among its columns.
NumPy only.
"""

from __future__ import annotations

import time

import numpy as np

from ..errors import TimeLimitError


def parked(paths: np.ndarray) -> np.ndarray:
    """``paths: int[N, N, T+1]`` with each trajectory's last vertex repeated after its arrival
    in place of the ``-1`` padding: where a robot is under ``"stay"`` (it waits on its goal)."""
    P = np.asarray(paths)
    steps = np.arange(P.shape[-1])
    last = np.maximum.accumulate(np.where(P >= 0, steps, 0), axis=-1)
    return np.where(P >= 0, P, np.take_along_axis(P, last, axis=-1))


#: Trajectory steps per block of :func:`occupancy_cliques` (``N^2`` trajectories times as
#: many time steps as fit): its sort and its groups are built one block of time steps at a
#: time, so that its memory is that of one block and of the cliques kept, not that of
#: several ``int64`` copies of the whole table.
CLIQUE_BLOCK_ENTRIES: int = 1 << 22


#: Bound on ``key Q + q`` (``Q = N^2`` trajectories, ``key < V (T+1) (V + 1)``) under which
#: :func:`occupancy_cliques` orders a block's entries by sorting those numbers (several times
#: faster than a stable argsort of the keys, the same order); above it, the argsort.
COMPOSITE_BOUND: int = 2**63


def occupancy_cliques(paths: np.ndarray, parks: bool = False,
                      deadline: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The cliques of ``"lazy-cliques"`` (module docstring) from ``paths: int[N, N, T+1]``
    (``xi_ij^t``, ``-1`` after arrival): ``(members, starts)``, ``int64``; clique ``c`` is
    the trajectories ``q = i N + j`` in ``members[starts[c]:starts[c + 1]]``, in increasing
    ``q``.  With ``parks`` (``"stay"``) a trajectory is also at its goal at every time after
    its arrival (:func:`parked`).  Groups whose trajectories are all of one robot or all to
    one goal (singletons among them) are left out: the assignment rows choose at most one of
    them.  The cliques are ordered by their key: the vertex-time groups ``v (T+1) + t``
    first, then the edge-time groups ``V (T+1) + (min(u, v) V + max(u, v)) (T+1) + t``.
    Every group has one time step, so the groups are found one block of
    :data:`CLIQUE_BLOCK_ENTRIES` entries' time steps at a time, then ordered; past the
    wall-clock ``deadline`` (``time.perf_counter()``), checked before each block, it raises
    :class:`~jaxmrta.errors.TimeLimitError`."""
    paths = parked(paths) if parks else np.asarray(paths)
    N, T1 = paths.shape[0], paths.shape[-1]
    P = paths.reshape(N * N, T1)
    top = int(P.max()) if P.size else -1
    V = top + 1 if top >= 0 else 1
    step = max(1, CLIQUE_BLOCK_ENTRIES // max(N * N, 1))
    Q = N * N
    composite = V * T1 * (V + 1) * Q < COMPOSITE_BOUND  # every key Q + q fits in int64
    keys, members, sizes = [], [], []
    for t0 in range(0, T1, step):
        if deadline is not None and time.perf_counter() > deadline:
            raise TimeLimitError("the time limit passed while the occupancy cliques were read")
        t1 = min(t0 + step, T1)
        block = P[:, t0:min(t1 + 1, T1)].astype(np.int64)  # with the step after, for moves
        q, t = np.nonzero(block[:, :t1 - t0] >= 0)
        here = block[q, t] * T1 + (t + t0)  # vertex-time groups: [0, V T1)
        a, b = block[:, :-1], block[:, 1:]
        qm, tm = np.nonzero((a >= 0) & (b >= 0) & (a != b))
        a, b = a[qm, tm], b[qm, tm]
        along = V * T1 + (np.minimum(a, b) * V + np.maximum(a, b)) * T1 + (tm + t0)
        if composite:  # sorted (key, q) pairs as the numbers key Q + q: a value sort
            key, member = np.divmod(np.sort(np.concatenate([here * Q + q, along * Q + qm])), Q)
        else:
            key = np.concatenate([here, along])
            order = np.argsort(key, kind="stable")  # a group's members stay in increasing q
            key, member = key[order], np.concatenate([q, qm])[order]
        if not len(key):
            continue
        starts = np.concatenate([[0], np.flatnonzero(np.diff(key)) + 1, [len(key)]])
        i, j = np.divmod(member, N)
        head = starts[:-1]
        big = (np.minimum.reduceat(i, head) < np.maximum.reduceat(i, head)) & \
            (np.minimum.reduceat(j, head) < np.maximum.reduceat(j, head))
        keys.append(key[head[big]])
        sizes.append(np.diff(starts)[big])
        members.append(member[np.repeat(big, np.diff(starts))])
    if not keys:
        return np.zeros(0, dtype=np.int64), np.zeros(1, dtype=np.int64)
    keys, sizes, members = np.concatenate(keys), np.concatenate(sizes), np.concatenate(members)
    first = np.concatenate([[0], np.cumsum(sizes)[:-1]])  # each clique's place, block order
    order = np.argsort(keys)
    sizes = sizes[order]
    starts = np.concatenate([[0], np.cumsum(sizes)])
    at = np.repeat(first[order] - starts[:-1], sizes) + np.arange(starts[-1])
    return members[at], starts


class Cliques:
    """The occupancy cliques of one deployment: :meth:`add_violated` adds to the HiGHS model
    the rows of the cliques that an LP solution violates; :meth:`among` gives every clique
    restricted to a set of trajectories."""

    def __init__(self, paths: np.ndarray, parks: bool = False, deadline: float | None = None):
        self.members, self.starts = occupancy_cliques(paths, parks, deadline)
        self.of = np.repeat(np.arange(len(self.starts) - 1, dtype=np.int32),
                            np.diff(self.starts))
        self.added = np.zeros(len(self.starts) - 1, dtype=bool)

    def add_violated(self, h, x: np.ndarray) -> bool:
        """Add the cliques with ``sum x > 1`` not yet in the model; whether any was."""
        load = np.bincount(self.of, weights=x[self.members], minlength=len(self.added))
        new = np.flatnonzero((load > 1 + 1e-6) & ~self.added)
        if not len(new):
            return False
        self.added[new] = True
        lo, hi = self.starts[new], self.starts[new + 1]
        idx = np.concatenate([self.members[a:b] for a, b in zip(lo, hi, strict=True)])
        n = len(new)
        h.addRows(n, np.full(n, -np.inf), np.ones(n), len(idx),
                  np.concatenate([[0], np.cumsum(hi - lo)[:-1]]).astype(np.int32),
                  idx.astype(np.int32), np.ones(len(idx)))
        return True

    def among(self, free: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """``(members, starts, entries)``: the cliques restricted to the trajectories marked in
        ``free`` (``bool[N^2]``) that keep at least two, each set of members once (restricted,
        cliques of different groups often hold the same trajectories), as
        :func:`occupancy_cliques` lays them out; ``entries`` is ``len(members)``."""
        keep = free[self.members]
        of = self.of[keep]
        size = np.bincount(of, minlength=len(self.added))
        big = size[of] >= 2
        members = self.members[keep][big]
        sizes = size[size >= 2]
        starts = np.concatenate([[0], np.cumsum(sizes)])
        first = _first_of_each(members, starts)
        members = members[np.repeat(first, sizes)]
        starts = np.concatenate([[0], np.cumsum(sizes[first])])
        return members, starts, len(members)


def _first_of_each(members: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """``bool[K]``: which of the ``K`` groups ``members[starts[c]:starts[c + 1]]`` (each in
    increasing order) is the first with its members; a later equal one is a repeat.  Groups
    are compared by size and two random 64-bit sums, then member by member."""
    K = len(starts) - 1
    first = np.ones(K, dtype=bool)
    if K < 2:
        return first
    size, head = np.diff(starts), starts[:-1]
    rng = np.random.default_rng(0)
    top = int(members.max()) + 1
    h1 = np.add.reduceat(rng.integers(0, 2**62, top)[members], head)
    h2 = np.add.reduceat(rng.integers(0, 2**62, top)[members], head)
    order = np.lexsort((np.arange(K), h2, h1, size))  # ties: the earlier group first
    a, b = order[:-1], order[1:]
    same = (size[a] == size[b]) & (h1[a] == h1[b]) & (h2[a] == h2[b])
    a, b = a[same], b[same]
    if len(a):
        n = size[a]
        step = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
        equal = members[np.repeat(head[a], n) + step] == members[np.repeat(head[b], n) + step]
        pair = np.repeat(np.arange(len(a)), n)
        differs = np.bincount(pair[~equal], minlength=len(a)) > 0
        first[b[~differs]] = False
    return first
