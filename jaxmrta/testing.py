"""A conformance kit for methods (as pgx ships ``api_test(env)``): :func:`check_method` runs a
registered method on seeded small instances and checks the contracts every method keeps, and
:func:`reference_evaluation` is the tests' oracle evaluation.

What :func:`check_method` checks, for each instance, under ``"vanish"`` and ``"stay"``, with
and without waits where the method takes them (:attr:`jaxmrta.methods.registry.Method.waits`), with
the evaluation computed by :func:`jaxmrta.solve` and given by the caller:

1. the result is a :class:`~jaxmrta.plan.Plan` of this method and semantics;
2. :func:`~jaxmrta.check.check_plan` agrees with its status: an ``"ok"`` plan passes, a
   ``"no_collision_free_plan"`` or ``"collisions"`` plan fails, a ``"time_limit"`` plan
   passes exactly when it is collision-free; the plan JSON gets the same verdict;
3. the plan JSON round-trips (:meth:`Plan.to_json`, :meth:`Plan.from_json`) through text;
4. an unknown option is refused with :class:`~jaxmrta.errors.SolverError`, and so is
   ``allow_wait=True`` for a method that takes no waits;
5. the time limit is honoured: a non-positive one is refused, and under a tiny one the method
   still ends with a plan that keeps 1-3 (its status may then be ``"time_limit"`` or
   ``"no_collision_free_plan"``).

A failed check raises :class:`AssertionError` naming the method, the instance and what failed.
"""

from __future__ import annotations

import json

import numpy as np

from . import reference
from .check import check_plan
from .errors import SolverError
from .inputs.instance import Instance, make_instance
from .inputs.roadmap import from_edges, grid
from .plan import Plan
from .status import Status

#: The seeds of the instances :func:`check_method` draws by default.
DEFAULT_SEEDS: tuple[int, ...] = (0, 1, 2, 3)

#: The tiny time limit of check 5 (seconds).
TINY_TIME_LIMIT = 1e-6


def reference_evaluation(instance: Instance, semantics: str = "vanish"):
    """A host :class:`~jaxmrta.types.Evaluation` computed by the plain-Python oracle
    (:mod:`jaxmrta.reference`), without the kernels: ``O(N^4 T)``, for small instances and
    tests.

    ``paths`` is padded with ``-1`` to the longest trajectory (not the roadmap's diameter).
    """
    from .types import UNREACHABLE, Evaluation

    neighbours = reference.adjacency_lists(instance.roadmap.adjacency)
    starts, goals = instance.starts.tolist(), instance.goals.tolist()
    xi = reference.trajectories(neighbours, starts, goals)
    N = len(starts)
    T = max((len(p) - 1 for row in xi for p in row if p is not None), default=0)
    D = np.full((N, N), UNREACHABLE, dtype=np.int32)
    paths = np.full((N, N, T + 1), -1, dtype=np.int32)
    for i in range(N):
        for j in range(N):
            if xi[i][j] is not None:
                D[i, j] = len(xi[i][j]) - 1
                paths[i, j, : len(xi[i][j])] = xi[i][j]
    A = np.zeros((N, N, N, N), dtype=bool)
    for i in range(N):
        for j in range(N):
            for k in range(N):
                for h in range(N):
                    if (i != k and j != h and xi[i][j] is not None and xi[k][h] is not None
                            and reference.collide(xi[i][j], xi[k][h], semantics)):
                        A[i, j, k, h] = True
    return Evaluation(D=D, paths=paths, A=A)


def small_instance(seed: int) -> Instance:
    """A seeded instance small enough for every method (brute force included): 2 or 3
    robots on a 3 x 3 or 2 x 4 grid, distinct starts and distinct goals."""
    rng = np.random.default_rng(seed)
    rm = grid(*[(3, 3), (2, 4)][seed % 2])
    V = rm.n_vertices
    N = int(rng.integers(2, 4))
    return make_instance(rm, rng.permutation(V)[:N].tolist(), rng.permutation(V)[:N].tolist())


def star_instance() -> Instance:
    """Two robots that must pass through one hub (Figure B.1's kind): no collision-free plan
    without waits."""
    rm = from_edges(4, [(0, 1), (0, 2), (0, 3)], [[0, 0], [-1, 0], [1, 0], [0, 1]])
    return make_instance(rm, [1, 2], [0, 3])


def _base_options(entry, instance: Instance) -> dict:
    """The options a method needs to run at all: a decentralized one a communication radius
    that connects every robot (the coordinates' diagonal) and meets Proposition 3's guarantee."""
    if not entry.decentralized:
        return {}
    from .decentral import required_rcom

    coords = np.asarray(instance.roadmap.coords, dtype=float)
    diagonal = float(np.linalg.norm(coords.max(axis=0) - coords.min(axis=0)))
    return {"rcom": max(diagonal + 1.0, float(required_rcom(instance.roadmap)))}


def _check_plan_agrees(name: str, instance: Instance, plan, semantics: str, what: str) -> None:
    """Checks 1-3 on one plan."""
    where = f"{name} ({what}, {semantics})"
    assert isinstance(plan, Plan), f"{where}: returned {type(plan).__name__}, not a Plan"
    assert plan.method == name, f"{where}: the plan is named {plan.method!r}"
    assert plan.semantics == semantics, f"{where}: the plan's semantics is {plan.semantics!r}"
    assert isinstance(plan.status, Status), f"{where}: status {plan.status!r} is not a Status"
    ok, problem = check_plan(instance, plan)
    if plan.status == Status.OK:
        assert ok, f"{where}: status ok but check_plan says {problem!r}"
    elif plan.status in (Status.NO_COLLISION_FREE_PLAN, Status.COLLISIONS):
        assert not ok, f"{where}: status {plan.status} but check_plan passes the plan"
        assert plan.reason, f"{where}: status {plan.status} without a reason"
    else:
        assert ok == plan.collision_free, (
            f"{where}: status {plan.status}, collision_free {plan.collision_free}, but "
            f"check_plan says {problem!r}")
    text = json.dumps(plan.to_json())
    again = Plan.from_json(json.loads(text))
    assert again.to_json() == plan.to_json(), f"{where}: the plan JSON does not round-trip"
    assert check_plan(instance, json.loads(text)) == (ok, problem), (
        f"{where}: check_plan gives the plan JSON another verdict")


def _check_refusals(name: str, entry, instance: Instance, base: dict) -> None:
    """Checks 4 and the refusal half of 5."""
    from .methods.registry import solve

    for bad in ({"no_such_option": 1}, {"time_limit": 0}, {"time_limit": -1.0}):
        try:
            solve(instance, name, **base, **bad)
        except SolverError:
            continue
        raise AssertionError(f"{name}: {bad} was not refused")
    if not entry.waits:
        try:
            solve(instance, name, **base, allow_wait=True)
        except SolverError:
            return
        raise AssertionError(f"{name}: allow_wait=True was not refused (it takes no waits)")


def check_method(name: str, *, seeds=DEFAULT_SEEDS, semantics=("vanish", "stay")) -> int:
    """Run the conformance checks (module docstring) on method ``name`` of the registry.

    Args:
      seeds: seeds of the small instances (:func:`small_instance`); the star instance
        (:func:`star_instance`) is always checked too.
      semantics: the semantics to check under.

    Returns:
      the number of plans checked.

    Raises:
      SolverError: ``name`` is not registered.
      AssertionError: a check failed (the message names it).
    """
    from .methods.registry import METHODS, solve

    if name not in METHODS:
        raise SolverError(f"unknown method {name!r}: use one of {', '.join(METHODS)}")
    entry = METHODS[name]
    checked = 0
    for n, instance in enumerate([star_instance()] + [small_instance(s) for s in seeds]):
        base = _base_options(entry, instance)
        if n == 0:
            _check_refusals(name, entry, instance, base)
        for sem in semantics:
            oracle = reference_evaluation(instance, sem)
            for waits in (False, True) if entry.waits else (False,):
                opts = dict(base, semantics=sem, **({"allow_wait": True} if waits else {}))
                runs = (("computed", {}), ("given evaluation", {"evaluation": oracle}),
                        ("tiny time limit", {"time_limit": TINY_TIME_LIMIT}))
                for what, extra in runs:
                    label = f"instance {n}{', waits' if waits else ''}, {what}"
                    plan = solve(instance, name, **opts, **extra)
                    _check_plan_agrees(name, instance, plan, sem, label)
                    checked += 1
    return checked
