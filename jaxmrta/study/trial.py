"""One trial of a study: every missing method on one deployment, in a worker process.

A :class:`Task` carries the deployment and the runs, nothing computed from them; the worker
computes what the runs' methods need (:class:`TrialSources`, through
:func:`jaxmrta.methods.registry.trajectory_source`, the code :func:`jaxmrta.solve` runs) and
:func:`run_trial` turns the trial into one store row per run, a method that raises included
(its row has ``status = 'error'`` and the exception in ``error``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import os
import socket
import sys
import time
import traceback

import numpy as np

from ..errors import ConfigError, SolverError, TimeLimitError
from ..inputs.roadmap import Roadmap
from ..plan import Plan
from ..status import Status
from .config import Run
from .plans import fill_bounds, pack
from .store import MEASURES


@dataclasses.dataclass(frozen=True)
class Task:
    """Everything a worker needs for one trial: the deployment and the runs.

    The distance tables, trajectories and conflict graph are computed by the worker
    (:class:`TrialSources`), never sent: a task is a few ``N``-vectors and the roadmap.
    ``scenario``: the file name of the trial's scenario (``None`` for a random deployment).
    ``keep_plans``: store each run's plan in its row (:func:`jaxmrta.study.plans.pack`).
    """

    study: str
    trial: int
    roadmap_spec: str
    roadmap: Roadmap
    starts: np.ndarray
    goals: np.ndarray
    resamples: int
    runs: tuple[Run, ...]
    semantics: str
    seed: int
    time_limit: float | None
    solver: str
    scenario: str | None = None
    keep_plans: bool = False


#: This process's roadmaps by geometry (:func:`local_roadmap`).
_ROADMAPS: dict[tuple, Roadmap] = {}
#: ``(roadmap geometry, bucketed N, semantics)`` whose kernels this process has compiled.
_COMPILED: set[tuple] = set()


def local_roadmap(roadmap: Roadmap) -> Roadmap:
    """The roadmap of this process equal to ``roadmap`` (the first one seen with its
    geometry), so that the tables cached per roadmap object (the kernels' all-pairs tables,
    the neighbour lists) are built once per worker, not once per trial."""
    key = (roadmap.n_vertices, hashlib.sha256(roadmap.edges.tobytes()).hexdigest())
    return _ROADMAPS.setdefault(key, roadmap)


class TrialSources:
    """What the methods of one trial need, each computed once, when first asked for.

    ``needs`` are the needs of the trial's methods (:func:`jaxmrta.methods.registry.method_needs`).
    When one of them needs the conflict graph and it fits
    :data:`jaxmrta.limits.CONFLICT_GRAPH_BUDGET`, the kernels' Evaluation serves the methods
    that need only trajectories too (it holds ``D`` and the canonical trajectories: one
    evaluation per trial, as :func:`jaxmrta.solve` would compute for the most demanding
    method); otherwise those get :class:`~jaxmrta.paths.tables.GoalTables`.  The methods that
    need nothing get ``None``.  A conflict graph above the budget (``A`` itself, or the
    kernels' tables behind it on a large roadmap) is refused for each method that needs it
    (:class:`~jaxmrta.errors.SolverError` naming the method); the others run.

    The kernels compile on a process's first evaluation of a shape: that first evaluation is
    run once before it is timed, so no trial's ``evaluation_time`` holds a compile.
    """

    def __init__(self, instance, semantics: str, needs=()):
        from .. import limits

        self.instance, self.semantics = instance, semantics
        self._full = "conflicts" in needs and limits.conflict_graph_bytes(
            instance.n_robots) <= limits.CONFLICT_GRAPH_BUDGET
        self._computed: dict[str, tuple] = {}

    def get(self, needs: str, method: str = "") -> tuple:
        """``(source, seconds)``: what a method needing ``needs`` reads and the seconds it
        took to compute (``(None, 0.0)`` for ``"nothing"``)."""
        if needs == "nothing":
            return None, 0.0
        if needs == "trajectories" and self._full:
            try:
                return self.get("conflicts", method)
            except SolverError:  # the kernels' tables above the budget: goal tables serve
                self._full = False
        if needs not in self._computed:
            self._computed[needs] = self._compute(needs, method)
        return self._computed[needs]

    def _compute(self, needs: str, method: str) -> tuple:
        from ..kernels.buckets import bucket
        from ..methods.registry import trajectory_source

        inst = self.instance
        if needs == "conflicts":
            key = (id(inst.roadmap), bucket(inst.n_robots), self.semantics)
            if key not in _COMPILED:
                trajectory_source(inst, needs, self.semantics, needed_by=f"method {method!r}")
                _COMPILED.add(key)
        t0 = time.perf_counter()
        source = trajectory_source(inst, needs, self.semantics, needed_by=f"method {method!r}")
        return source, time.perf_counter() - t0

    def any(self) -> tuple:
        """The source the trial computes for its methods, or
        :class:`~jaxmrta.paths.tables.GoalTables` when it computes none (a trial of
        decentralized methods only)."""
        for needs in ("conflicts", "trajectories"):
            if needs in self._computed:
                return self._computed[needs]
        return self.get("trajectories")


def mdta_collisions(source, semantics: str, network=None) -> int:
    """Colliding robot pairs ``h_A(phi)`` (4.20) of the MDTA assignment (eq. B.1) that the
    methods start from (:func:`jaxmrta.assign.objectives.assign`: the Hungarian on ``D`` up
    to :data:`~jaxmrta.assign.objectives.DENSE_LIMIT` robots, the minimum-cost flow on
    ``network`` above; distances served near the goals stay as they are): from the conflict
    graph when ``source`` holds it, else by the host collision check of the canonical
    trajectories (the same pairs, Definition 1).

    The x axis of Figure 6.3; computed once per trial, whatever methods the study runs (up to
    ``DENSE_LIMIT`` robots the methods' own assignment, from the memo of ``assign``).
    """
    from ..assign.objectives import assign
    from ..paths.collisions import chosen_conflicts, conflict_pairs

    D = source if hasattr(source, "entries_within") else np.asarray(source.D)
    phi = assign(D, "sum", None, network).phi
    return len(conflict_pairs(chosen_conflicts(source, phi, semantics)))


def _lazy_modules(runs) -> list[str]:
    """The modules the solvers of ``runs`` import on first use: each run's method says which
    (:meth:`jaxmrta.methods.registry.Method.modules`; the registry imports a method's code
    when it is first called)."""
    from ..methods.registry import METHODS

    modules = ["jaxmrta.inputs.instance", "jaxmrta.methods.registry", "jaxmrta.assign.hungarian"]
    for run in runs:
        if run.base in METHODS:
            modules += METHODS[run.base].modules(dict(run.options))
    return list(dict.fromkeys(modules))


def warm_up(solver: str, runs=()) -> None:
    """Make a worker ready for the trials of ``runs``: import the solve function and every
    module its methods import on first use, and construct HiGHS once (its banner), so that no
    trial's ``solve_time`` holds an import (run by every executor before its first trial)."""
    from ..methods.registry import method_needs

    resolve_solver(solver)
    for module in _lazy_modules(runs):
        importlib.import_module(module)
    from ..assign.hungarian import lsap

    lsap()  # scipy's compiled assignment, loaded on its first call
    if any(method_needs(run.base, _options(run)) == "conflicts" for run in runs):
        importlib.import_module("jaxmrta.evaluation")  # the kernels' host side (its threads)
    if "highspy" in sys.modules:
        from ..assign.highs import new_highs

        new_highs(None)


#: Solver paths that stored configs name (each is part of a config hash) and the function
#: they resolve to: ``"jaxmrta.solve:solve"`` is :func:`jaxmrta.solve`, whose module is
#: :mod:`jaxmrta.methods.registry`.
SOLVER_ALIASES = {"jaxmrta.solve:solve": "jaxmrta.methods.registry:solve"}


def resolve_solver(path: str):
    """The solve function named ``"module:attribute"`` (imported here, in the caller), or one
    of :data:`SOLVER_ALIASES`."""
    module, _, attr = SOLVER_ALIASES.get(path, path).partition(":")
    try:
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as err:
        raise ConfigError(f"cannot load solver {path!r}: {err}") from None
    return obj


def _plan_measures(plan: Plan) -> dict:
    """The row's figures of a :class:`~jaxmrta.plan.Plan`: its status, reason and totals, the
    extras ``sum_of_costs`` and ``makespan`` when it states them, the stats the store has a
    column for (:data:`~jaxmrta.study.store.MEASURES`) and the other scalar stats."""
    stats = dict(plan.stats)
    row = {
        "status": plan.status,
        "reason": plan.reason or None,
        "total_distance": int(plan.total_distance),
        "collision_free": bool(plan.collision_free),
        "collisions": len(plan.collisions),
        "lower_bound": int(plan.lower_bound),
        "loss": int(plan.loss),
    }
    for name in ("sum_of_costs", "makespan"):
        if plan.extras.get(name) is not None:
            row[name] = int(plan.extras[name])
    if plan.makespan_lower_bound is not None:
        row["makespan_lower_bound"] = int(plan.makespan_lower_bound)
    for name, _ in MEASURES:
        if name not in row and name in stats:
            row[name] = stats.pop(name)
    row["stats"] = {k: v for k, v in stats.items() if isinstance(v, int | float | str | bool)} or None
    return row


def _base_row(task: Task) -> dict:
    return {
        "study": task.study, "trial": task.trial, "roadmap": task.roadmap_spec,
        "n_robots": int(len(task.starts)), "semantics": task.semantics, "seed": task.seed,
        "resamples": task.resamples, "starts": task.starts.tolist(), "goals": task.goals.tolist(),
        "scenario": task.scenario,
    }


def _options(run: Run) -> dict:
    options = dict(run.options)
    if run.rcom is not None:
        options["rcom"] = run.rcom
    return options


def run_trial(task: Task) -> list[dict]:
    """Run every method of ``task`` on its deployment; one row per run, errors included.

    Each method gets what it needs (:class:`TrialSources`) and ``time_limit`` for its own
    work; the task's solve function (:func:`resolve_solver`) returns a
    :class:`~jaxmrta.plan.Plan`, and the row holds its figures.  A plan stopped at its limit
    is stored with status ``"time_limit"`` and its figures; a
    :class:`~jaxmrta.errors.TimeLimitError` (the limit passed before there was
    any plan) with status ``"time_limit"``, its message as the reason and no figures, never
    as an error.  The row's ``evaluation_time`` is the time of computing the source it read (the
    same for every method that shares it; ``0`` for a method that needs nothing), its
    ``solve_time`` the solve call's.
    """
    from ..inputs.instance import make_instance
    from ..methods.registry import method_needs

    solve = resolve_solver(task.solver)
    base = dict(_base_row(task), host=socket.gethostname(), pid=os.getpid())
    instance = make_instance(local_roadmap(task.roadmap), task.starts.tolist(),
                             task.goals.tolist())
    needs = {run: method_needs(run.base, _options(run)) for run in task.runs}
    sources = TrialSources(instance, task.semantics, set(needs.values()))
    rows = []
    for run in task.runs:
        row = dict(base, config_hash=run.config_hash, method=run.method, rcom=run.rcom)
        t0 = time.perf_counter()
        try:
            source, row["evaluation_time"] = sources.get(needs[run], run.method)
            t0 = time.perf_counter()
            plan = solve(instance, run.base, semantics=task.semantics,
                         time_limit=task.time_limit, evaluation=source, **_options(run))
            row["solve_time"] = time.perf_counter() - t0
            row.update(_plan_measures(plan))
            if task.keep_plans:
                row["plan"] = pack(plan, instance.roadmap)
            row.setdefault("wall_time", row["solve_time"])
        except TimeLimitError as err:  # the limit passed before there was a plan
            row["solve_time"] = time.perf_counter() - t0
            row.update(status=Status.TIME_LIMIT, reason=" ".join(str(err).split()))
        except Exception as err:  # noqa: BLE001 - recorded, and the study goes on
            row["solve_time"] = time.perf_counter() - t0
            row.update(status=Status.ERROR, error=one_line(err),
                       stats={"traceback": traceback.format_exc(limit=8)})
        row["finished_at"] = time.time()
        rows.append(row)
    from ..assign.transshipment import Network

    source = sources.any()[0]
    collided = mdta_collisions(source, task.semantics, Network.of(instance))
    for row in rows:
        row["mdta_collisions"] = collided
    return fill_bounds(rows, source)


def one_line(err: BaseException) -> str:
    """``"Type: message"`` on one line."""
    text = " ".join(str(err).split())
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def error_rows(task: Task, message: str) -> list[dict]:
    """Rows recording that a whole trial failed outside the solver (e.g. its worker died)."""
    return [dict(_base_row(task), config_hash=run.config_hash, method=run.method, rcom=run.rcom,
                 status=Status.ERROR, error=message, finished_at=time.time())
            for run in task.runs]
