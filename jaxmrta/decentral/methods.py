"""The decentralized methods of Figure 5.1: an initial assignment, then the execution.

``"dec-mdta+gm"``, ``"dec-mcta+gm"`` and ``"dec-random+gm"`` are :func:`solve_decentralized`
with ``initial`` ``"mdta"``, ``"mcta"`` and ``"random"``: the planning phase (Section 5.2:
CBAA with the bids 5.7 or 5.6, or Random TA, :mod:`.cbaa`), then Algorithms 5-7 with the
complete fallback (:mod:`.execution`, :mod:`.pairwise`), then the one plan builder
(:func:`jaxmrta.plan.make_plan`).

What each method reads of its :class:`~jaxmrta.source.TrajectorySource`: ``D`` and the chosen
canonical trajectories; decentralized MCTA also each robot's and its neighbours' trajectories
to every goal, from which each robot builds its own rows of the conflict graph.  None needs
the full ``A``.
"""

from __future__ import annotations

import time

import numpy as np

from ..assign.objectives import bounds
from ..errors import SolverError, check_semantics
from ..paths.graphs import collisions, goal_tables
from ..plan import Plan, default_stats, make_plan
from ..source import TrajectorySource
from .cbaa import local_conflict_rows, mcta_bids, mdta_bids, random_assignment, run_cbaa
from .comm import MessageCounter, check_connected_at, check_rcom, neighbourhoods
from .execution import DecentralOptions, simulate

#: Initial assignments of the decentralized methods (Figure 5.1).
INITIALS: tuple[str, ...] = ("mdta", "mcta", "random")


def initial_assignment(initial: str, instance, evaluation, opts: DecentralOptions,
                       counter: MessageCounter):
    """The planning phase (Section 5.2): ``(assignment, rounds, busy[N])``.

    ``"mdta"`` and ``"mcta"`` run CBAA on the neighbourhoods at ``t = 0`` (which must be
    connected: :class:`~jaxmrta.errors.DisconnectedError` otherwise); ``"random"`` needs no
    message.  For ``"mcta"`` each robot receives its neighbours' positions (``position``
    messages) and builds its local conflict rows ``A[i, :, N_i, :]`` from its own and its
    neighbours' trajectories (:func:`.cbaa.local_conflict_rows`), timed in its busy time.
    """
    N = instance.n_robots
    if initial == "random":
        return random_assignment(N), 0, np.zeros(N)
    comm_nbrs = neighbourhoods(instance.roadmap.coords, instance.starts, [True] * N, opts.rcom)
    D = np.asarray(evaluation.D)
    busy = np.zeros(N)
    if initial == "mdta":
        F = mdta_bids(D)
    elif initial == "mcta":
        for i in range(N):
            counter.send("position", len(comm_nbrs[i]))

        def build_rows(i: int) -> np.ndarray:
            table = evaluation.trajectory_table([i, *sorted(comm_nbrs[i])])
            return local_conflict_rows(table[0], table[1:], opts.semantics)

        F = mcta_bids(D, build_rows, opts.w1, opts.w2, busy)
    else:
        raise SolverError(f"unknown initial assignment {initial!r}: use one of {', '.join(INITIALS)}")
    res = run_cbaa(F, comm_nbrs, counter)
    return res.assignment, res.rounds, busy + res.busy


def _initial_collisions(evaluation: TrajectorySource, phi, semantics: str) -> int:
    """Colliding pairs among the initially assigned trajectories: ``A[i, phi_i, k, phi_k]``
    when the evaluation holds the conflict graph, else the host check."""
    if evaluation.has_conflict_graph:
        return int(np.triu(np.asarray(evaluation.assignment_conflicts(phi)), 1).sum())
    paths = [evaluation.path(i, int(j)) or () for i, j in enumerate(phi)]
    return len(collisions([p for p in paths if p], semantics))


def solve_decentralized(instance, evaluation=None, options=None, initial: str = "mdta") -> Plan:
    """A decentralized method of Figure 5.1: CBAA (or Random TA), then Algorithms 5-7.

    Checks come first and cheap: the options, then (for CBAA) the connectivity of the
    communication graph at ``t = 0`` from the start coordinates (a KD-tree, within a second
    at any size), then ``R_com`` against the guarantee of Proposition 3; only then are
    trajectories computed.

    Args:
      instance: the :class:`jaxmrta.Instance`.
      evaluation: its :class:`~jaxmrta.source.TrajectorySource` under ``options.semantics``:
        a :class:`jaxmrta.Evaluation` (its conflict graph, when held, is read only for
        ``initial_collisions``) or :class:`~jaxmrta.paths.graphs.GoalTables`; ``None``
        computes distances and trajectories on the host from the ``N`` goals
        (:func:`~jaxmrta.paths.graphs.goal_tables`).
      options: :class:`DecentralOptions`, or a mapping / object with ``rcom``, ``semantics``
        and optionally ``allow_wait``, ``unsafe_rcom``, ``w1``, ``w2``, ``max_steps``.
      initial: ``"mdta"`` (bids 5.7), ``"mcta"`` (bids 5.6) or ``"random"`` (robot ``i`` takes
        goal ``i``).

    Returns:
      A :class:`jaxmrta.plan.Plan` named ``"dec-<initial>+gm"`` whose paths are the realized
      trajectories, with the measures of Figures 6.4 to 6.7 in ``stats`` (``messages``, one
      per send, and ``messages_<kind>`` per part kind, :mod:`.comm`; :class:`Execution`'s
      counters; ``stuck`` when the fallback ran).

    Raises:
      RcomError: ``rcom`` below the guarantee of Proposition 3 without ``unsafe_rcom``.
      DisconnectedError: CBAA (``"mdta"``, ``"mcta"``) on a disconnected network at ``t = 0``.
      SolverError: unknown ``initial``; SemanticsError: unknown semantics.
    """
    wall0 = time.perf_counter()
    opts = DecentralOptions.from_any(options if options is not None else {})
    check_semantics(opts.semantics)
    if initial not in INITIALS:
        raise SolverError(f"unknown initial assignment {initial!r}: use one of {', '.join(INITIALS)}")
    need = check_rcom(instance.roadmap, opts.rcom, opts.unsafe_rcom)
    if initial != "random":
        check_connected_at(instance.roadmap.coords, instance.starts, opts.rcom)
    if evaluation is None:
        evaluation = goal_tables(instance.roadmap, instance.starts, instance.goals)
    D = np.asarray(evaluation.D)
    counter = MessageCounter()

    phi0, rounds, busy_assign = initial_assignment(initial, instance, evaluation, opts, counter)
    initial_total = int(D[np.arange(len(phi0)), phi0].sum())
    initial_collisions = _initial_collisions(evaluation, phi0, opts.semantics)

    ex = simulate(instance, phi0, opts, evaluation, counter)
    assign_time, gm_time = float(busy_assign.sum()), float(ex.busy.sum())
    stats = default_stats(
        assign_time=assign_time, gm_time=gm_time, execution_time=assign_time + gm_time,
        initial_total_distance=initial_total, initial_collisions=initial_collisions,
        steps=ex.steps, cbaa_rounds=rounds, messages=counter.total,
        **{f"messages_{kind}": n for kind, n in counter.as_dict().items()},
        rcom=float(opts.rcom), rcom_required=need, **ex.counters,
    )
    if ex.stuck:
        stats["stuck"] = ex.stuck
    stats["wall_time"] = time.perf_counter() - wall0

    def unsafe(pairs) -> str:
        return (f"realized trajectories collide ({len(pairs)} pairs): R_com {opts.rcom:g} is "
                f"below the guarantee {need:g}")

    lower, b = bounds(D)
    return make_plan(f"dec-{initial}+gm", opts.semantics, ex.assignment, ex.paths,
                     lower_bound=lower, makespan_lower_bound=b, status=ex.status, reason=ex.reason,
                     stats=stats, allow_wait=opts.allow_wait, require_collision_free=True,
                     collision_reason=unsafe)
