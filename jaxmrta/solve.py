"""The method registry: ``jaxmrta.solve(instance, "mdta+gm", ...) -> Plan``.

Methods (Section 4.4, Figure 4.4, Chapter 5):

==================  =========================================================================
``"mdta"``          MDTA (Hungarian, eq. B.1); the trajectories may collide.
``"mcta"``          MCTA (Section 4.2) on HiGHS; may collide when no assignment avoids it.
``"mdta+gm"``       MDTA, then local graph modification (Algorithms 3, 4).
``"mcta+gm"``       MCTA, then local graph modification.
``"brute-force"``   exact Problem 2 for tiny instances (Algorithm 2's goal).
``"rmcta"``         relaxed MCTA (:mod:`jaxmrta.kernels.relaxed`); ``"rmcta+gm"`` then
                    graph modification.
``"mdta+st"``       MDTA, then space-time planning with waits (:mod:`jaxmrta.paths.complete`);
                    complete under ``"stay"``.  ``allow_wait=True`` on the ``+gm`` methods
                    adds wait options and a complete fallback: space-time planning on the
                    centralized ones, TSWAP from the current state on the decentralized
                    ones.
``"dec-mdta+gm"``   decentralized methods (Chapter 5), from :mod:`jaxmrta.decentral`;
``"dec-mcta+gm"``   they need ``rcom=``.
``"dec-random+gm"``
==================  =========================================================================

A method is a callable ``(instance, evaluation, options) -> Plan``; ``options`` is a dict
holding ``semantics``, ``time_limit``, ``formulation`` and the keyword options given to
:func:`solve`.  :func:`register_method` adds one; each declares the extra options it accepts
(:func:`solve` rejects any other with :class:`SolverError`) and what it needs (:data:`NEEDS`):

``"conflicts"``
    (``rmcta``, ``brute-force``, MCTA with a full-graph formulation) the full conflict graph:
    a host :class:`~jaxmrta.types.Evaluation` with ``D``, ``paths`` and the packed ``A`` from
    the kernels.  Refused when ``A`` (``N^4`` bytes) would exceed
    :data:`CONFLICT_GRAPH_BUDGET`.
``"trajectories"``
    (``mdta``, ``mdta+gm``, ``mdta+st``, MCTA with the lazy formulation) only ``D`` and the
    chosen canonical trajectories: a
    :class:`~jaxmrta.paths.graphs.GoalTables` from one breadth-first search per goal
    (``N x V`` distances, trajectories on demand); no kernel runs, no ``A`` and no ``V x V``
    table is built; the lazy MCTA finds the conflicts among the trajectories each of its
    programs uses by the occupancy check.  A caller's full Evaluation serves as well (its
    ``D`` and ``paths``).
``"nothing"``
    (the decentralized methods) ``evaluation`` stays ``None`` unless the caller passes one:
    each robot computes its own distances, trajectories and conflict rows (Chapter 5).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from . import centralized, limits
from .errors import SolverError, check_semantics
from .instance import Instance
from .paths.graphs import EvaluationTables, GoalTables, goal_tables
from .plan import Plan

if TYPE_CHECKING:
    from .types import Evaluation

MethodFn = Callable[[Instance, object, dict], Plan]

#: What a method may need: the full conflict graph, only distances and trajectories, or
#: nothing (the method computes what it needs itself: the decentralized methods, whose robots
#: each build their own rows).
NEEDS: tuple[str, ...] = ("conflicts", "trajectories", "nothing")

#: Bytes of the dense conflict graph ``A`` (``N^4`` booleans) above which a method that needs
#: it is refused instead of computed (:func:`jaxmrta.limits.check_conflict_graph`).
CONFLICT_GRAPH_BUDGET: int = limits.CONFLICT_GRAPH_BUDGET


@dataclasses.dataclass(frozen=True)
class Method:
    """A registered method: its callable, the keyword options it accepts (beyond
    ``semantics``, ``time_limit``), whether it takes ``formulation=``, and what it needs
    (one of :data:`NEEDS`)."""

    fn: MethodFn
    options: frozenset = frozenset()
    formulation: bool = False
    needs: str | Callable[[dict], str] = "conflicts"

    def needs_for(self, options: dict) -> str:
        """What the method needs with these options (a callable ``needs`` decides)."""
        return self.needs if isinstance(self.needs, str) else self.needs(options)


METHODS: dict[str, Method] = {}


def register_method(name: str, fn: MethodFn, options=(), *, formulation: bool = False,
                    needs: str | Callable[[dict], str] = "conflicts") -> None:
    """Add (or replace) a method of the registry; ``needs`` is one of :data:`NEEDS`, or a
    function of the options dict that returns one."""
    if isinstance(needs, str) and needs not in NEEDS:
        raise SolverError(f"unknown need {needs!r}: use one of {', '.join(NEEDS)}")
    METHODS[name] = Method(fn, frozenset(options), formulation, needs)


# ---------------------------------------------------------------------------------------------
# Centralized methods (jaxmrta.centralized)

_GM_OPTIONS = ("max_iterations", "allow_wait")


def _mcta_needs(options: dict) -> str:
    """The lazy formulation (the default) builds its conflict rows from the trajectories it
    uses; the full-graph formulations need ``A``."""
    return "trajectories" if options.get("formulation") in (None, "lazy") else "conflicts"


register_method("mdta", centralized.assignment_method("mdta"), needs="trajectories")
register_method("mcta", centralized.assignment_method("mcta"), formulation=True,
                needs=_mcta_needs)
register_method("mdta+gm", centralized.gm_method("mdta+gm", "mdta"), _GM_OPTIONS,
                needs="trajectories")
register_method("mcta+gm", centralized.gm_method("mcta+gm", "mcta"), _GM_OPTIONS,
                formulation=True, needs=_mcta_needs)
register_method("rmcta", centralized.assignment_method("rmcta"), ("relaxed_steps",))
register_method("rmcta+gm", centralized.gm_method("rmcta+gm", "rmcta"),
                (*_GM_OPTIONS, "relaxed_steps"))
#: MDTA, then prioritized space-time planning with waits, LNS, TSWAP (jaxmrta.paths.complete).
register_method("mdta+st", centralized.spacetime_method, ("allow_wait", "restarts",
                                                           "lns_iterations"),
                needs="trajectories")
register_method("brute-force", centralized.brute_force_method)


# ---------------------------------------------------------------------------------------------
# Decentralized methods (jaxmrta.decentral, imported when called)

#: Options of the decentralized methods (see ``jaxmrta.decentral.DecentralOptions``).
DECENTRAL_OPTIONS = ("rcom", "allow_wait", "unsafe_rcom", "w1", "w2", "max_steps")


def _decentralized(initial: str) -> MethodFn:
    def run(instance, evaluation, options) -> Plan:
        from .decentral import solve_decentralized

        return solve_decentralized(instance, evaluation, options, initial)

    return run


for _initial_name in ("mdta", "mcta", "random"):
    register_method(f"dec-{_initial_name}+gm", _decentralized(_initial_name), DECENTRAL_OPTIONS,
                    needs="nothing")


# ---------------------------------------------------------------------------------------------


def _check_evaluation(instance: Instance, evaluation, needs: str):
    """A caller's evaluation, checked against the instance: a host Evaluation (kept whole, its
    packed ``A`` unpacked only by the methods that read it; required for ``"conflicts"``), or
    for the other needs also a :class:`GoalTables` or an object with ``D`` and ``paths``."""
    N = instance.n_robots
    if not isinstance(evaluation, GoalTables) and not all(
            hasattr(evaluation, k) for k in ("D", "paths")):
        raise SolverError(f"evaluation must be an Evaluation of this instance (D, paths and the "
                          f"conflict graph) or GoalTables, got {type(evaluation).__name__}")
    if isinstance(evaluation, GoalTables):
        if needs == "conflicts":
            raise SolverError("this method needs the conflict graph: pass an Evaluation, not "
                              "GoalTables")
        if evaluation.dist.shape[0] != N or not np.array_equal(evaluation.starts,
                                                               instance.starts):
            raise SolverError("evaluation does not belong to this instance")
        return evaluation
    D = np.asarray(evaluation.D)
    paths = np.asarray(evaluation.paths)
    bits = getattr(evaluation, "bits", None)
    if bits is None and needs == "conflicts":
        raise SolverError("this method needs the conflict graph: the evaluation has no A")
    words = -(-N * N // 32)
    if (D.shape != (N, N) or paths.shape[:2] != (N, N)
            or (bits is not None and tuple(np.shape(bits)) != (N, N, words))):
        b = "" if bits is None else f", bits {list(np.shape(bits))}"
        raise SolverError(
            f"evaluation shapes D {list(D.shape)}, paths {list(paths.shape)}{b} "
            f"do not fit an instance of {N} robots (pass one deployment, not a batch)"
        )
    if not np.array_equal(paths[:, 0, 0], instance.starts):
        raise SolverError("evaluation does not belong to this instance: its paths start elsewhere")
    if bits is None:
        return EvaluationTables(D, paths)
    return evaluation


def _compute(instance: Instance, method: str, needs: str, semantics: str):
    """What a method needs, computed: :class:`GoalTables` on the host, or the kernels'
    Evaluation (refused above :data:`CONFLICT_GRAPH_BUDGET`)."""
    if needs == "nothing":
        return None
    if needs == "trajectories":
        return goal_tables(instance.roadmap, instance.starts, instance.goals)
    limits.check_conflict_graph(instance.n_robots, needed_by=f"method {method!r}")
    from .kernels import evaluate

    return evaluate(instance.roadmap, instance.starts, instance.goals, semantics).to_numpy()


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
        semantics (``D``, ``paths``, ``A``); when ``None`` only what the method needs is
        computed (module docstring).
      formulation: MCTA formulation (``"lazy"`` default, ``"adjacency"``, ``"incidence"``,
        ``"product"``, ``"conflict-free"``), for the MCTA methods only.
      **options: method options, e.g. ``max_iterations=`` (graph modification), ``rcom=``
        (decentralized methods).

    Returns:
      A :class:`~jaxmrta.plan.Plan`; ``stats["wall_time"]`` covers the whole call except
      computing ``evaluation``; when :func:`solve` computed it, ``stats["evaluation_time"]``
      gives that time (the decentralized methods, which compute their own, count it in
      ``wall_time``: each robot's share is part of the thesis's execution time).

    Raises:
      SolverError: unknown method (the message lists them), unknown option, bad evaluation,
        a conflict graph above :data:`CONFLICT_GRAPH_BUDGET`.
      SemanticsError: unknown semantics.
    """
    if method not in METHODS:
        raise SolverError(f"unknown method {method!r}: use one of {', '.join(METHODS)}")
    check_semantics(semantics)
    entry = METHODS[method]
    if formulation is not None and not entry.formulation:
        raise SolverError(f"method {method!r} takes no formulation (only the MCTA methods do)")
    unknown = sorted(k for k in options if k not in entry.options)
    if options.get("allow_wait") and method in ("mdta", "mcta", "rmcta", "brute-force"):
        raise SolverError(f"allow_wait is not implemented for {method!r} (use mdta+gm, "
                          "mcta+gm or mdta+st)")
    unknown = [k for k in unknown if not (k == "allow_wait" and not options[k])]
    if unknown:
        accepted = entry.options | ({"formulation"} if entry.formulation else set())
        accepted = ", ".join(sorted(accepted)) or "none"
        raise SolverError(f"method {method!r} does not take option(s) {', '.join(unknown)} "
                          f"(accepted: {accepted})")
    if time_limit is not None and (isinstance(time_limit, bool)
                                   or not isinstance(time_limit, int | float | np.number)
                                   or not 0 < time_limit < float("inf")):
        raise SolverError(f"time_limit must be a positive number of seconds, got {time_limit!r}")
    opts = dict(options, semantics=semantics, time_limit=time_limit, formulation=formulation)
    needs = entry.needs_for(opts)
    extra = {}
    if evaluation is None:
        t0 = time.perf_counter()
        evaluation = _compute(instance, method, needs, semantics)
        extra["evaluation_time"] = time.perf_counter() - t0
    else:
        evaluation = _check_evaluation(instance, evaluation, needs)
    t0 = time.perf_counter()
    plan = entry.fn(instance, evaluation, opts)
    stats = dict(plan.stats, **extra)
    stats["wall_time"] = time.perf_counter() - t0
    return dataclasses.replace(plan, stats=stats)
