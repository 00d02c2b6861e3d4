"""The trajectory sources of one deployment on the host (NumPy, no JAX): what the methods
that use only the chosen trajectories read, a :class:`~jaxmrta.source.TrajectorySource`
without the conflict graph.

:class:`GoalTables` serves ``D`` (eq. 4.4) and the canonical trajectory ``xi_ij`` on demand
from the distances rooted at the goals (:func:`~jaxmrta.paths.graphs.distances_from_goals`,
one breadth-first search per goal); above :data:`LAZY_ABOVE` robots :class:`LazyGoalTables`
answers the same questions from searches that stop where each answer is complete (the
entries of ``D`` within a radius, one trajectory, one row), without the ``N x V`` table.
:func:`goal_tables` picks between them.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import functools
import time

import numpy as np

from ..errors import JaxmrtaError, TimeLimitError
from . import graphs
from .graphs import PathSearch, _table_dtype, canonical_path, distances_from_goals, fill_depths, large_empty


@dataclasses.dataclass(frozen=True, eq=False)
class GoalTables:
    """The host trajectory source of one deployment from distances rooted at its goals: a
    :class:`~jaxmrta.source.TrajectorySource` without the conflict graph.

    It has what the methods that use only the chosen trajectories need: ``D`` and the
    canonical trajectory of any (robot, goal) pair, computed when first asked for.

    Attributes:
      neighbours: :attr:`Roadmap.neighbours` (sorted neighbour arrays).
      starts: ``int32[N]`` robot start vertices ``x_i(0)``.
      goals: ``int32[N]`` goal vertices ``g_j``.
      dist: ``int16[N, V]`` or ``int32[N, V]``, ``dist[j, v] = d(v, g_j)``
        (:func:`distances_from_goals`; :func:`goal_tables` takes the narrow type where it
        fits).  ``D`` and :meth:`goal_distances` are ``int32`` either way.
    """

    neighbours: tuple
    starts: np.ndarray
    goals: np.ndarray
    dist: np.ndarray
    _paths: dict = dataclasses.field(default_factory=dict, repr=False)

    has_conflict_graph = False

    @functools.cached_property
    def D(self) -> np.ndarray:
        """``int32[N, N]``: ``D_ij = d(x_i, g_j) = dist[j, x_i]`` (eq. 4.4), gathered in
        blocks of 64 goals (a transposed copy of ``dist[:, starts]`` in one piece writes
        ``D`` a column at a time, twice as slow at ``N = 10,000``)."""
        starts = self.starts.astype(np.intp)
        D = large_empty((len(starts), self.dist.shape[0]), np.int32)
        for j in range(0, self.dist.shape[0], 64):
            D[:, j:j + 64] = self.dist[j:j + 64][:, starts].T
        return D

    def path(self, i: int, j: int) -> tuple[int, ...] | None:
        """``xi_ij``, the canonical trajectory of robot ``i`` to goal ``j``; ``None`` if the
        goal is unreachable."""
        key = (int(i), int(j))
        if key not in self._paths:
            p = canonical_path(self.neighbours, self.dist[key[1]], int(self.starts[key[0]]))
            self._paths[key] = None if p is None else tuple(p)
        return self._paths[key]

    def trajectory_table(self, robots) -> np.ndarray:
        """``int32[len(robots), N, T+1]`` (:meth:`TrajectorySource.trajectory_table`), all
        at once (:func:`jaxmrta.paths.trajectories.canonical_table`)."""
        from .trajectories import canonical_table

        return canonical_table(self.neighbours, self.dist,
                               self.starts[np.asarray(list(robots), dtype=np.intp)])

    def goal_distances(self, j: int) -> np.ndarray:
        """``int32[V]`` ``dist[j]``, the distances to goal ``j`` (a view of an ``int32``
        table's row, a copy of a narrow one's)."""
        return self.dist[j].astype(np.int32, copy=False)

    def row(self, j: int) -> np.ndarray:
        """``dist[j]`` as stored (``int16`` or ``int32``, a view): the distances to goal
        ``j`` for readers that only compare them."""
        return self.dist[j]

    def assignment_conflicts(self, phi) -> np.ndarray:
        """Raises :class:`~jaxmrta.errors.JaxmrtaError`: goal tables hold no conflict graph
        (:attr:`has_conflict_graph` is false; :class:`~jaxmrta.source.TrajectorySource`)."""
        raise JaxmrtaError("these goal tables hold no conflict graph")

    @property
    def A(self) -> np.ndarray:
        """Raises :class:`~jaxmrta.errors.JaxmrtaError`: goal tables hold no conflict graph ``A``
        (eq. 4.19)."""
        raise JaxmrtaError("these goal tables hold no conflict graph")


class LazyGoalTables:
    """The trajectory source of a large deployment with no ``N x V`` table computed up front:
    what :class:`GoalTables` answers, each answer computed when first asked for, from
    searches that stop where the question is answered (the C searches of
    ``jaxmrta.paths._bfs``).

    * :meth:`entries_within` ``(r)``: the entries ``D_ij <= r`` of ``D`` (eq. 4.4), from one
      search per goal stopped at depth ``r`` (a ball of the roadmap, not all of it): what the
      bottleneck assignment reads (:func:`jaxmrta.assign.objectives.assign`).
    * :meth:`path` ``(i, j)``: ``xi_ij`` from a search from ``g_j`` stopped once every vertex
      within ``d(x_i, g_j)`` is labelled (all that the canonical walk reads), the same
      trajectory as :class:`GoalTables`' (the lowest-index neighbour one step closer).
    * :meth:`row` ``(j)`` and :meth:`goal_distances`: one whole search, kept.
    * :attr:`dist` and :attr:`D`: the whole table and ``D``, computed once when asked for
      (:func:`distances_from_goals`), equal to :class:`GoalTables`'.

    Memory: the rows and trajectories asked for, and the entries of one radius; the methods of
    ``mdta+gm`` ask for neither :attr:`dist` nor :attr:`D`.  :func:`goal_tables` returns it,
    when asked (``lazy``), above :data:`LAZY_ABOVE` robots where the C searches are built.
    """

    has_conflict_graph = False

    def __init__(self, roadmap, starts, goals, deadline: float | None = None):
        self.neighbours = roadmap.neighbours
        self.starts = np.asarray(starts, dtype=np.int32).reshape(-1)
        self.goals = np.asarray(goals, dtype=np.int32).reshape(-1)
        self._roadmap = roadmap
        self._deadline = deadline
        self._csr = (np.ascontiguousarray(roadmap.indptr, dtype=np.int32),
                     np.ascontiguousarray(roadmap.indices, dtype=np.int32))
        V = len(self._csr[0]) - 1
        self._start_at = np.full(V, -1, dtype=np.int32)
        self._start_at[self.starts] = np.arange(len(self.starts), dtype=np.int32)
        self._search = PathSearch(*self._csr)
        self._paths: dict = {}
        self._rows: dict = {}
        self._near: tuple | None = None  # (radius, rows, cols, values)

    @property
    def n_robots(self) -> int:
        """``N``."""
        return len(self.starts)

    @property
    def perfect(self):
        """:func:`has_perfect_matching`: the assignment's feasibility tests on these tables'
        entries."""
        return has_perfect_matching

    def entries_within(self, radius: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, cols, values)`` (``int32``): every entry ``D_ij <= radius`` of ``D``,
        row-major (robot, then goal), as :func:`np.nonzero` of ``D <= radius`` lists them.
        One search per goal stopped at depth ``radius``, blocks of goals on
        :func:`~jaxmrta.paths.graphs.search_threads` threads; the last radius's entries are kept, and a smaller radius
        filters them."""
        radius = int(radius)
        if self._near is not None and self._near[0] >= radius:
            r0, rows, cols, vals = self._near
            if r0 == radius:
                return rows, cols, vals
            keep = vals <= radius
            return rows[keep], cols[keep], vals[keep]
        stride = graphs._DEADLINE_STRIDE
        blocks = list(range(0, len(self.goals), stride))

        def search(lo: int):
            if self._deadline is not None and lo and time.perf_counter() > self._deadline:
                raise TimeLimitError(f"the time limit passed after the searches of {lo} of "
                                     f"{len(self.goals)} goals: no plan")
            r, c, d = graphs._bfs.near(*self._csr, self.goals[lo:lo + stride],
                                self._start_at, radius)
            return (np.frombuffer(r, dtype=np.int32),
                    np.frombuffer(c, dtype=np.int32) + np.int32(lo),
                    np.frombuffer(d, dtype=np.int32))

        threads = graphs.search_threads() if len(blocks) > 1 else 1
        if threads == 1:
            parts = [search(lo) for lo in blocks]
        else:
            with concurrent.futures.ThreadPoolExecutor(threads) as pool:
                parts = list(pool.map(search, blocks))
        rows, cols, vals = (np.concatenate([p[k] for p in parts]) if parts
                            else np.zeros(0, np.int32) for k in range(3))
        order = np.lexsort((cols, rows))
        rows, cols, vals = rows[order], cols[order], vals[order]
        self._near = (radius, rows, cols, vals)
        return rows, cols, vals

    def path(self, i: int, j: int) -> tuple[int, ...] | None:
        """``xi_ij``, the canonical trajectory of robot ``i`` to goal ``j``; ``None`` if the
        goal is unreachable."""
        key = (int(i), int(j))
        p = self._paths.get(key, False)
        if p is False:
            start, goal = int(self.starts[key[0]]), int(self.goals[key[1]])
            if key[1] in self._rows:
                q = canonical_path(self.neighbours, self._rows[key[1]], start)
                p = None if q is None else tuple(q)
            else:
                p = self._search(goal, start)
            self._paths[key] = p
        return p

    def row(self, j: int) -> np.ndarray:
        """``int16[V]`` or ``int32[V]``: the distances to goal ``j`` (one whole search, kept;
        the narrow type where :func:`distances_from_goals` would take it)."""
        j = int(j)
        r = self._rows.get(j)
        if r is None:
            out = np.empty((1, len(self._csr[0]) - 1), dtype=np.int32)
            fill_depths(*self._csr, self.goals[j:j + 1], out)
            r = out[0].astype(_table_dtype(out[0]), copy=False)
            self._rows[j] = r
        return r

    def goal_distances(self, j: int) -> np.ndarray:
        """``int32[V]``, the distances to goal ``j`` (:meth:`row`, widened)."""
        return self.row(j).astype(np.int32, copy=False)

    @functools.cached_property
    def dist(self) -> np.ndarray:
        """The whole ``int16[N, V]`` or ``int32[N, V]`` table of :class:`GoalTables`
        (:func:`distances_from_goals`, narrow), computed when first asked for (without a
        deadline: the readers that ask for it hold a plan to finish)."""
        return distances_from_goals(self._roadmap, self.goals, narrow=True)

    @functools.cached_property
    def D(self) -> np.ndarray:
        """``int32[N, N]``: ``D_ij = d(x_i, g_j)`` (eq. 4.4), from :attr:`dist`."""
        return GoalTables(self.neighbours, self.starts, self.goals, self.dist).D

    def trajectory_table(self, robots) -> np.ndarray:
        """``int32[len(robots), N, T+1]`` (:meth:`GoalTables.trajectory_table`, from
        :attr:`dist`)."""
        return GoalTables(self.neighbours, self.starts, self.goals,
                          self.dist).trajectory_table(robots)

    def assignment_conflicts(self, phi) -> np.ndarray:
        """Raises :class:`~jaxmrta.errors.JaxmrtaError`: these tables hold no conflict graph."""
        raise JaxmrtaError("these goal tables hold no conflict graph")

    @property
    def A(self) -> np.ndarray:
        """Raises :class:`~jaxmrta.errors.JaxmrtaError`: these tables hold no conflict graph
        ``A`` (eq. 4.19)."""
        raise JaxmrtaError("these goal tables hold no conflict graph")


def has_perfect_matching(n: int, rows: np.ndarray, cols: np.ndarray) -> bool:
    """Whether the entries ``(rows[k], cols[k])`` (robots and goals ``0..n-1``) hold a perfect
    matching: the C Hopcroft-Karp's maximum matching (``jaxmrta.paths._bfs.matching_size``,
    the GIL released) has ``n`` pairs."""
    rows = np.asarray(rows, dtype=np.int64)
    if len(np.unique(rows)) < n or len(np.unique(cols)) < n:
        return False
    order = np.argsort(rows, kind="stable")
    indptr = np.zeros(n + 1, dtype=np.int32)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return graphs._bfs.matching_size(n, indptr, np.ascontiguousarray(
        np.asarray(cols)[order], dtype=np.int32)) == n


#: Above this many robots (the size from which ``"sum"`` assignments come from the flow on the
#: roadmap, :data:`jaxmrta.assign.objectives.DENSE_LIMIT`) :func:`goal_tables` serves
#: :class:`LazyGoalTables` where the C searches are built.
LAZY_ABOVE: int = 2048


def goal_tables(roadmap, starts, goals, deadline: float | None = None, *,
                lazy: bool = False) -> GoalTables | LazyGoalTables:
    """The trajectory source of ``starts`` and ``goals`` on ``roadmap`` (``deadline``: as
    :func:`distances_from_goals`): :class:`GoalTables`; with ``lazy``, :class:`LazyGoalTables`
    above :data:`LAZY_ABOVE` robots where the C searches are built (what :func:`jaxmrta.solve`
    computes for the methods that need the trajectories)."""
    starts = np.asarray(starts, dtype=np.int32).reshape(-1)
    goals = np.asarray(goals, dtype=np.int32).reshape(-1)
    if lazy and PathSearch.built() and len(goals) > LAZY_ABOVE:
        return LazyGoalTables(roadmap, starts, goals, deadline)
    return GoalTables(roadmap.neighbours, starts, goals,
                      distances_from_goals(roadmap, goals, deadline, narrow=True))
