"""One trial of a study: every missing method on one deployment, in a worker process.

A :class:`Task` carries the deployment, its host copy of the kernels' evaluation and the runs;
:func:`run_trial` turns it into one store row per run, a method that raises included (its
row has ``status = 'error'`` and the exception in ``error``).
"""

from __future__ import annotations

import dataclasses
import importlib
import os
import socket
import sys
import time
import traceback

import numpy as np

from ..errors import ConfigError
from ..roadmap import Roadmap
from ..types import Evaluation
from .config import Run
from .plans import fill_bounds, pack
from .store import MEASURES


@dataclasses.dataclass(frozen=True)
class Task:
    """Everything a worker needs for one trial: the deployment, its evaluation, the runs.

    ``evaluation_time``: this trial's share of the kernel evaluation of its batch (the
    batch's wall time over the deployments the batch evaluated).  ``scenario``: the file
    name of the trial's scenario (``None`` for a random deployment).  ``keep_plans``: store
    each run's plan in its row (:func:`jaxmrta.study.plans.pack`).
    """

    study: str
    trial: int
    roadmap_spec: str
    roadmap: Roadmap
    starts: np.ndarray
    goals: np.ndarray
    resamples: int
    evaluation: Evaluation  # host numpy arrays, no batch axis
    runs: tuple[Run, ...]
    semantics: str
    seed: int
    time_limit: float | None
    solver: str
    evaluation_time: float | None = None
    scenario: str | None = None
    keep_plans: bool = False


def mdta_collisions(evaluation: Evaluation) -> int:
    """Colliding robot pairs ``h_A(phi)`` (4.20) of the MDTA assignment (eq. B.1) on D.

    The x axis of Figure 6.3; computed once per trial, whatever methods the study runs.
    """
    from ..assign.hungarian import solve_mdta

    phi = solve_mdta(evaluation.D)
    return int(np.triu(np.asarray(evaluation.assignment_conflicts(phi)), 1).sum())


def _lazy_modules(runs) -> list[str]:
    """The modules the solvers of ``runs`` import on first use (:mod:`jaxmrta.registry`
    imports each method's code when it is first called), by the method's initial assignment."""
    modules = ["jaxmrta.instance", "jaxmrta.registry", "jaxmrta.assign.hungarian"]
    for run in runs:
        first = run.method.split("+")[0]
        if first == "mcta":
            modules += ["jaxmrta.assign.mcta", "highspy"]
        elif first == "rmcta":
            modules.append("jaxmrta.kernels.relaxed")
        elif first == "brute-force":
            modules.append("jaxmrta.assign.brute_force")
        elif first.startswith("dec-"):
            modules.append("jaxmrta.decentral")
        if run.method.endswith("+st") or dict(run.options).get("allow_wait"):
            modules.append("jaxmrta.paths.complete")
    return list(dict.fromkeys(modules))


def warm_up(solver: str, runs=()) -> None:
    """Make a worker ready for the trials of ``runs``: import the solve function and every
    module its methods import on first use, and construct HiGHS once (its banner), so that no
    trial's ``solve_time`` holds an import (run by every executor before its first trial)."""
    resolve_solver(solver)
    for module in _lazy_modules(runs):
        importlib.import_module(module)
    if "highspy" in sys.modules:
        from ..assign.highs import new_highs

        new_highs(None)


#: Solver paths that stored configs name (each is part of a config hash) and the function
#: they resolve to: ``"jaxmrta.solve:solve"`` is :func:`jaxmrta.solve`, whose module is
#: :mod:`jaxmrta.registry`.
SOLVER_ALIASES = {"jaxmrta.solve:solve": "jaxmrta.registry:solve"}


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


def _plan_measures(plan) -> dict:
    stats = dict(getattr(plan, "stats", {}) or {})
    collisions = plan.collisions
    row = {
        "status": plan.status,
        "reason": getattr(plan, "reason", "") or None,
        "total_distance": int(plan.total_distance),
        "collision_free": bool(plan.collision_free),
        "collisions": collisions if isinstance(collisions, int | np.integer) else len(collisions),
        "lower_bound": int(plan.lower_bound),
        "loss": int(plan.loss),
    }
    extras = getattr(plan, "extras", {}) or {}
    for name in ("sum_of_costs", "makespan"):
        if extras.get(name) is not None:
            row[name] = int(extras[name])
    if getattr(plan, "makespan_lower_bound", None) is not None:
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
        "evaluation_time": task.evaluation_time, "scenario": task.scenario,
    }


def run_trial(task: Task) -> list[dict]:
    """Run every method of ``task`` on its deployment; one row per run, errors included."""
    from ..instance import make_instance

    solve = resolve_solver(task.solver)
    base = dict(_base_row(task), host=socket.gethostname(), pid=os.getpid())
    instance = make_instance(task.roadmap, task.starts.tolist(), task.goals.tolist())
    base["mdta_collisions"] = mdta_collisions(task.evaluation)
    rows = []
    for run in task.runs:
        row = dict(base, config_hash=run.config_hash, method=run.method, rcom=run.rcom)
        options = dict(run.options)
        if run.rcom is not None:
            options["rcom"] = run.rcom
        t0 = time.perf_counter()
        try:
            plan = solve(instance, run.method, semantics=task.semantics,
                         time_limit=task.time_limit, evaluation=task.evaluation, **options)
            row["solve_time"] = time.perf_counter() - t0
            row.update(_plan_measures(plan))
            if task.keep_plans:
                row["plan"] = pack(plan, task.roadmap)
            row.setdefault("wall_time", row["solve_time"])
        except Exception as err:  # noqa: BLE001 - recorded, and the study goes on
            row["solve_time"] = time.perf_counter() - t0
            row.update(status="error", error=one_line(err),
                       stats={"traceback": traceback.format_exc(limit=8)})
        row["finished_at"] = time.time()
        rows.append(row)
    return fill_bounds(rows, task.evaluation)


def one_line(err: BaseException) -> str:
    """``"Type: message"`` on one line."""
    text = " ".join(str(err).split())
    return f"{type(err).__name__}: {text}" if text else type(err).__name__


def error_rows(task: Task, message: str) -> list[dict]:
    """Rows recording that a whole trial failed outside the solver (e.g. its worker died)."""
    return [dict(_base_row(task), config_hash=run.config_hash, method=run.method, rcom=run.rcom,
                 status="error", error=message, finished_at=time.time())
            for run in task.runs]
