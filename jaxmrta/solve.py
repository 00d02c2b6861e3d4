"""The method registry: ``jaxmrta.solve(instance, "mdta+gm", ...) -> Plan``.

Methods (Section 4.4, Figure 4.4, Chapter 5):

==================  =========================================================================
``"mdta"``          MDTA (Hungarian, eq. B.1); the trajectories may collide.
``"mcta"``          MCTA (Section 4.2) on HiGHS; may collide when no assignment avoids it.
``"mdta+gm"``       MDTA, then local graph modification (Algorithms 3, 4).
``"mcta+gm"``       MCTA, then local graph modification.
``"brute-force"``   exact Problem 2 for tiny instances (Algorithm 2's goal).
``"mdta+st"``       MDTA, then space-time planning with waits (:mod:`jaxmrta.paths.complete`);
                    complete under ``"stay"``.  ``allow_wait=True`` on the ``+gm`` methods
                    adds wait options and a complete fallback: space-time planning on the
                    centralized ones, TSWAP from the current state on the decentralized
                    ones (issue 6).
``"dec-mdta+gm"``   decentralized methods (Chapter 5), from :mod:`jaxmrta.decentral`;
``"dec-mcta+gm"``   they need ``rcom=``.
``"dec-random+gm"``
==================  =========================================================================

A method is a callable ``(instance, evaluation, options) -> Plan``; ``options`` is a dict
holding ``semantics``, ``time_limit``, ``formulation`` and the keyword options given to
:func:`solve`.  :func:`register_method` adds one; each declares the extra options it accepts
and :func:`solve` rejects any other with :class:`SolverError`.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from .constants import SEMANTICS
from .errors import SolverError
from .instance import Instance
from .plan import Plan, default_stats

if TYPE_CHECKING:
    from .types import Evaluation

MethodFn = Callable[[Instance, "Evaluation", dict], Plan]


@dataclasses.dataclass(frozen=True)
class Method:
    """A registered method: its callable and the keyword options it accepts (beyond
    ``semantics``, ``time_limit``); ``formulation`` says whether it takes ``formulation=``."""

    fn: MethodFn
    options: frozenset = frozenset()
    formulation: bool = False


METHODS: dict[str, Method] = {}


def register_method(name: str, fn: MethodFn, options=(), *, formulation: bool = False) -> None:
    """Add (or replace) a method of the registry."""
    METHODS[name] = Method(fn, frozenset(options), formulation)


# ---------------------------------------------------------------------------------------------
# Centralized methods


def _lower_bound(D: np.ndarray) -> tuple[np.ndarray, int]:
    from .assign.hungarian import solve_mdta, total_distance

    phi = solve_mdta(D)
    return phi, total_distance(D, phi)


def _initial(method: str, instance, evaluation, options) -> tuple[np.ndarray, dict, str, str]:
    """The initial assignment: ``(phi, stats, status, reason)``."""
    from .assign.hungarian import solve_mdta
    from .assign.mcta import solve_mcta

    D, A = np.asarray(evaluation.D), np.asarray(evaluation.A, dtype=bool)
    t0 = time.perf_counter()
    stats = {}
    status, reason = "ok", ""
    if method == "mdta":
        phi = solve_mdta(D)
    elif method == "rmcta":
        from .kernels.relaxed import max_conflict_pairs, relaxed_mcta

        phi0 = solve_mdta(D)
        phi, collisions, _ = relaxed_mcta(D, A, phi0.astype(np.int32),
                                          max_pairs=max_conflict_pairs(A),
                                          steps=int(options.get("relaxed_steps") or 150))
        phi = np.asarray(phi, dtype=np.int64)
        stats.update(relaxed_collisions=int(collisions))
    else:
        r = solve_mcta(D, A, formulation=options.get("formulation"),
                       time_limit=options.get("time_limit"))
        phi = r.phi
        stats.update(ilp_build_time=r.build_time, ilp_solve_time=r.solve_time,
                     mip_gap=r.mip_gap, ilp_rounds=r.rounds, mcta_status=r.status,
                     formulation=r.formulation)
        if r.status == "time_limit":
            status, reason = "time_limit", "MCTA stopped at the time limit (best assignment found)"
        elif r.status == "infeasible":
            status = "no_collision_free_plan"
            reason = "the conflict-free program (B.6) is infeasible: every assignment collides"
    stats["assign_time"] = time.perf_counter() - t0
    return phi, stats, status, reason


def _assignment_plan(name: str):
    def run(instance, evaluation, options) -> Plan:
        from .assign.hungarian import conflicting_pairs, total_distance

        D, A = np.asarray(evaluation.D), np.asarray(evaluation.A, dtype=bool)
        phi, stats, status, reason = _initial(name, instance, evaluation, options)
        pairs = conflicting_pairs(A, phi)
        _, lower = _lower_bound(D)
        total = total_distance(D, phi)
        stats = default_stats(initial_total_distance=total, initial_collisions=len(pairs),
                              **stats)
        paths = tuple(tuple(int(v) for v in evaluation.paths[i, j, : D[i, j] + 1])
                      for i, j in enumerate(phi.tolist()))
        return Plan(method=name, semantics=options["semantics"],
                    assignment=tuple(int(j) for j in phi), paths=paths, total_distance=total,
                    collisions=tuple(pairs), lower_bound=lower, status=status, reason=reason,
                    stats=stats)

    return run


def _gm_plan(name: str, initial: str):
    def run(instance, evaluation, options) -> Plan:
        from .assign.hungarian import conflicting_pairs, total_distance
        from .paths.modify import PathContext, modify_graphs

        D, A = np.asarray(evaluation.D), np.asarray(evaluation.A, dtype=bool)
        t_start = time.perf_counter()
        phi, stats, status, reason = _initial(initial, instance, evaluation, options)
        pairs = conflicting_pairs(A, phi)
        _, lower = _lower_bound(D)
        stats = default_stats(initial_total_distance=total_distance(D, phi),
                              initial_collisions=len(pairs), **stats)
        semantics = options["semantics"]
        ctx = PathContext(instance.roadmap.neighbours, instance.starts, instance.goals,
                          evaluation, semantics)
        states = [ctx.state(i, int(j)) for i, j in enumerate(phi)]
        time_limit = options.get("time_limit")
        deadline = None if time_limit is None else t_start + time_limit
        if options.get("allow_wait"):  # issue 6: wait options, space-time fallback
            from .paths.complete import finish_gm_with_waits

            return finish_gm_with_waits(name, instance, ctx, states, initial_pairs=pairs,
                                        lower_bound=lower, stats=stats, options=options,
                                        deadline=deadline)
        t0 = time.perf_counter()
        res = modify_graphs(ctx, states, initial_pairs=pairs,
                            max_iterations=options.get("max_iterations"), deadline=deadline)
        stats.update(gm_time=time.perf_counter() - t0, gm_iterations=res.iterations,
                     edge_removals=res.edge_removals, goal_exchanges=res.goal_exchanges,
                     removed_edges=sum(len(s.removed) for s in res.states))
        if res.status != "ok":
            status, reason = res.status, res.reason
        elif status == "no_collision_free_plan":  # (B.6) infeasible, but GM succeeded
            status, reason = "ok", ""
        paths = tuple(s.path for s in res.states)
        return Plan(method=name, semantics=semantics,
                    assignment=tuple(int(s.goal) for s in res.states), paths=paths,
                    total_distance=int(sum(len(p) - 1 for p in paths)),
                    collisions=res.collisions, lower_bound=lower, status=status, reason=reason,
                    stats=stats)

    return run


def _brute_force(instance, evaluation, options) -> Plan:
    from .assign.brute_force import solve_brute_force
    from .assign.hungarian import conflicting_pairs, total_distance
    from .paths.graphs import first_collision

    semantics = options["semantics"]
    D, A = np.asarray(evaluation.D), np.asarray(evaluation.A, dtype=bool)
    phi0, lower = _lower_bound(D)
    t0 = time.perf_counter()
    r = solve_brute_force(instance.roadmap, instance.starts.tolist(), instance.goals.tolist(),
                          lambda p, q: first_collision(p, q, semantics) is not None)
    pairs0 = conflicting_pairs(A, phi0)
    stats = default_stats(assign_time=time.perf_counter() - t0, initial_total_distance=lower,
                          initial_collisions=len(pairs0), search_nodes=r.nodes,
                          simple_paths=r.n_paths)
    if r.phi is None:
        paths = tuple(tuple(int(v) for v in evaluation.paths[i, j, : D[i, j] + 1])
                      for i, j in enumerate(phi0.tolist()))
        return Plan(method="brute-force", semantics=semantics,
                    assignment=tuple(int(j) for j in phi0), paths=paths,
                    total_distance=total_distance(D, phi0), collisions=tuple(pairs0),
                    lower_bound=lower, status="no_collision_free_plan",
                    reason="exhaustive search: no assignment and simple paths (no waiting) are "
                           "pairwise collision-free", stats=stats)
    return Plan(method="brute-force", semantics=semantics, assignment=r.phi, paths=r.paths,
                total_distance=r.total, collisions=(), lower_bound=lower, stats=stats)


register_method("mdta", _assignment_plan("mdta"))
register_method("mcta", _assignment_plan("mcta"), formulation=True)
register_method("mdta+gm", _gm_plan("mdta+gm", "mdta"), ("max_iterations", "allow_wait"))
register_method("mcta+gm", _gm_plan("mcta+gm", "mcta"), ("max_iterations", "allow_wait"),
                formulation=True)
register_method("rmcta", _assignment_plan("rmcta"), ("relaxed_steps",))
register_method("rmcta+gm", _gm_plan("rmcta+gm", "rmcta"), ("max_iterations", "relaxed_steps", "allow_wait"))


def _spacetime(instance, evaluation, options) -> Plan:
    from .paths.complete import solve_spacetime

    return solve_spacetime(instance, evaluation, options)


#: MDTA, then prioritized space-time planning with waits, LNS, TSWAP (jaxmrta.paths.complete).
register_method("mdta+st", _spacetime, ("allow_wait", "restarts", "lns_iterations"))
register_method("brute-force", _brute_force)


# ---------------------------------------------------------------------------------------------
# Decentralized methods (jaxmrta.decentral, imported when called)

#: Options of the decentralized methods (see ``jaxmrta.decentral.DecentralOptions``).
DECENTRAL_OPTIONS = ("rcom", "allow_wait", "unsafe_rcom", "w1", "w2", "max_steps")


def _decentralized(initial: str) -> MethodFn:
    def run(instance, evaluation, options) -> Plan:
        try:
            from .decentral import solve_decentralized
        except ImportError as err:
            raise SolverError(f"decentralized methods are not available: {err}") from None
        return solve_decentralized(instance, evaluation, options, initial)

    return run


for _initial_name in ("mdta", "mcta", "random"):
    register_method(f"dec-{_initial_name}+gm", _decentralized(_initial_name), DECENTRAL_OPTIONS)


# ---------------------------------------------------------------------------------------------


def _check_evaluation(instance: Instance, evaluation: Evaluation) -> Evaluation:
    N = instance.n_robots
    D = np.asarray(evaluation.D)
    paths = np.asarray(evaluation.paths)
    A = np.asarray(evaluation.A)
    if D.shape != (N, N) or paths.shape[:2] != (N, N) or A.shape != (N, N, N, N):
        raise SolverError(
            f"evaluation shapes D {list(D.shape)}, paths {list(paths.shape)}, A {list(A.shape)} "
            f"do not fit an instance of {N} robots (pass one deployment, not a batch)"
        )
    if not np.array_equal(paths[:, 0, 0], instance.starts):
        raise SolverError("evaluation does not belong to this instance: its paths start elsewhere")
    from .types import Evaluation

    return Evaluation(D=D, paths=paths, A=A)


def solve(instance: Instance, method: str, *, semantics: str = "vanish",
          time_limit: float | None = None, evaluation: Evaluation | None = None,
          formulation: str | None = None, **options) -> Plan:
    """Plan with ``method`` (see the module docstring) under ``semantics``.

    Args:
      instance: the :class:`~jaxmrta.instance.Instance`.
      method: a name in :data:`METHODS`.
      semantics: ``"vanish"`` (Algorithm 1 as written) or ``"stay"``.
      time_limit: seconds (MCTA's integer program and graph modification); ``None``: none.
      evaluation: host :class:`~jaxmrta.types.Evaluation` of this instance under this
        semantics (``D``, ``paths``, ``A``); computed with the kernels when ``None``.
      formulation: MCTA formulation (``"lazy"`` default, ``"adjacency"``, ``"incidence"``,
        ``"product"``, ``"conflict-free"``), for the MCTA methods only.
      **options: method options, e.g. ``max_iterations=`` (graph modification), ``rcom=``
        (decentralized methods).

    Returns:
      A :class:`~jaxmrta.plan.Plan`; ``stats["wall_time"]`` covers the whole call except
      computing ``evaluation``.

    Raises:
      SolverError: unknown method (the message lists them), unknown option, bad evaluation.
    """
    if method not in METHODS:
        raise SolverError(f"unknown method {method!r}: use one of {', '.join(METHODS)}")
    if semantics not in SEMANTICS:
        raise SolverError(f"unknown semantics {semantics!r}: use 'vanish' or 'stay'")
    entry = METHODS[method]
    if formulation is not None and not entry.formulation:
        raise SolverError(f"method {method!r} takes no formulation (only the MCTA methods do)")
    unknown = sorted(k for k in options if k not in entry.options)
    if options.get("allow_wait") and method in ("mdta", "mcta", "rmcta", "brute-force"):
        raise SolverError(f"allow_wait is not implemented for {method!r} (use mdta+gm, "
                          "mcta+gm or mdta+st)")
    unknown = [k for k in unknown if not (k == "allow_wait" and not options[k])]
    if unknown:
        accepted = ", ".join(sorted(entry.options)) or "none"
        raise SolverError(f"method {method!r} does not take option(s) {', '.join(unknown)} "
                          f"(accepted: {accepted})")
    if time_limit is not None and not time_limit > 0:
        raise SolverError(f"time_limit must be positive, got {time_limit!r}")
    if evaluation is None and method.startswith("dec-"):
        pass  # the decentralized methods compute D and their trajectories on the host
    elif evaluation is None:
        from .kernels import evaluate

        evaluation = evaluate(instance.roadmap, instance.starts, instance.goals,
                              semantics).to_numpy()
    else:
        evaluation = _check_evaluation(instance, evaluation)
    opts = dict(options, semantics=semantics, time_limit=time_limit, formulation=formulation)
    t0 = time.perf_counter()
    plan = entry.fn(instance, evaluation, opts)
    stats = dict(plan.stats)
    stats["wall_time"] = time.perf_counter() - t0
    return dataclasses.replace(plan, stats=stats)
