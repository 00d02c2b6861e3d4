"""The decentralized methods of Figure 5.1: an initial assignment, then the execution.

``"dec-mdta+gm"``, ``"dec-mcta+gm"`` and ``"dec-random+gm"`` are :func:`solve_decentralized`
with ``initial`` ``"mdta"``, ``"mcta"`` and ``"random"``: the planning phase (Section 5.2:
CBAA with the bids 5.7 or 5.6, or Random TA, :mod:`.cbaa`), then Algorithms 5-7 with the
TSWAP handover (:mod:`jaxmrta.decentral.execution`, :mod:`jaxmrta.decentral.pairwise`,
:mod:`jaxmrta.decentral.handover`), then the one plan builder
(:func:`jaxmrta.plan.make_plan`).

What each method reads: ``D`` and the chosen canonical trajectories (:mod:`.planning`);
decentralized MCTA also each robot's and its neighbours' trajectories to every goal, from
which each robot builds its own rows of the conflict graph.  None needs the full ``A``.

Robots pay for their own planning.  The robots compute their distances and trajectories on
the host (:class:`.planning.OwnPlanning`, one breadth-first search per goal, each timed),
never from the kernels' batch evaluation; the simulator computes each piece once and bills
every robot that uses it at the piece's measured cost (:class:`.planning.PlanningCharges`):
under ``"mdta"`` its row ``D_i`` (one search from its start) and the field of every goal it
plans to, under ``"mcta"`` the ``N`` goal fields and the trajectories of itself and its
neighbours to every goal, in execution the field behind every path it derives or evaluates
in Algorithm 7 (on the roadmap or a modified graph; a robot keeps the fields it has).  The
execution time (``execution_time``, Section 6.2) is the sum of these charges and each robot's
timed work.
"""

from __future__ import annotations

import time

import numpy as np

from ..assign.objectives import bounds
from ..assign.transshipment import Network
from ..decentral.comm import MessageCounter, check_connected_at, check_rcom
from ..decentral.execution import COUNTERS, Execution, simulate
from ..decentral.loss import Channel
from ..decentral.options import DecentralOptions
from ..decentral.planning import OwnPlanning
from ..errors import SolverError
from ..paths.collisions import chosen_conflicts, conflict_pairs
from ..plan import Plan, default_stats, make_plan
from ..source import TrajectorySource
from ..status import Status
from .assignment import DecentralAssignment, DecentralMCTA, DecentralMDTA, RandomTA

#: The decentralized initial assignments (Figure 5.1) by the names that
#: :func:`solve_decentralized` and :func:`initial_assignment` take for them.
INITIALS: dict[str, DecentralAssignment] = {"mdta": DecentralMDTA(), "mcta": DecentralMCTA(),
                                            "random": RandomTA()}


def _stage(initial: str | DecentralAssignment) -> DecentralAssignment:
    """The stage of ``initial`` (a stage, or one of :data:`INITIALS`)."""
    if isinstance(initial, DecentralAssignment):
        return initial
    if isinstance(initial, str) and initial in INITIALS:
        return INITIALS[initial]
    raise SolverError(f"unknown initial assignment {initial!r}: use one of {', '.join(INITIALS)}")


def initial_assignment(initial: str | DecentralAssignment, instance, own: OwnPlanning,
                       opts: DecentralOptions, counter: MessageCounter,
                       channel: Channel | None = None):
    """The planning phase (Section 5.2) of ``initial`` (a
    :class:`~jaxmrta.methods.assignment.DecentralAssignment`, or its name in
    :data:`INITIALS`): ``(CBAAResult, busy[N])`` (Random TA: no rounds).

    ``"mdta"`` and ``"mcta"`` run CBAA on the neighbourhoods at ``t = 0`` (which must be
    connected: :class:`~jaxmrta.errors.DisconnectedError` otherwise), each on its bids
    (:class:`~jaxmrta.methods.assignment.DecentralMDTA`,
    :class:`~jaxmrta.methods.assignment.DecentralMCTA`); ``"random"`` needs no message and no
    row.  Under loss the result's assignment may repeat a goal
    (:meth:`.cbaa.CBAAResult.agreement`).
    """
    channel = Channel() if channel is None else channel
    return _stage(initial).initial(instance, own, opts, counter, channel)


def _initial_collisions(evaluation: TrajectorySource | None, own: OwnPlanning, phi,
                        semantics: str) -> int:
    """Colliding pairs among the initially assigned trajectories (a measurement, billed to no
    robot): ``A[i, phi_i, k, phi_k]`` when ``evaluation`` holds the conflict graph, else the
    host check."""
    graph = evaluation is not None and evaluation.has_conflict_graph
    return len(conflict_pairs(chosen_conflicts(evaluation if graph else own, phi, semantics)))


def _completed(phi: np.ndarray) -> np.ndarray:
    """A permutation from an assignment whose goals repeat (or are ``-1``): the first holder
    of a goal, in index order, keeps it; the others take the lowest goals left."""
    phi = np.asarray(phi, dtype=np.int32).copy()
    seen = np.zeros(len(phi), dtype=bool)
    keep = np.zeros(len(phi), dtype=bool)
    for i, j in enumerate(phi.tolist()):
        if j >= 0 and not seen[j]:
            seen[j] = keep[i] = True
    phi[~keep] = np.flatnonzero(~seen)
    return phi


def _gave_up(instance, own: OwnPlanning, phi: np.ndarray, channel: Channel,
             reason: str) -> Execution:
    """The execution of a method that gives up before it: the canonical trajectories of
    ``phi``, status ``"no_collision_free_plan"``."""
    counters = dict.fromkeys(COUNTERS, 0)
    counters.update(fallback_step=-1, **channel.stats())
    paths = [own.path(i, int(j)) or (int(s),)
             for i, (j, s) in enumerate(zip(phi, instance.starts, strict=True))]
    return Execution(assignment=phi, paths=[list(p) for p in paths], steps=0,
                     status=Status.NO_COLLISION_FREE_PLAN, reason=reason, counters=counters,
                     busy=np.zeros(len(phi)))


def solve_decentralized(instance, evaluation=None, options=None,
                        initial: str | DecentralAssignment = "mdta",
                        name: str | None = None) -> Plan:
    """A decentralized method of Figure 5.1: CBAA (or Random TA), then Algorithms 5-7.

    Checks come first and cheap: the options, then (for CBAA) the connectivity of the
    communication graph at ``t = 0`` from the start coordinates (a KD-tree, within a second
    at any size), then ``R_com`` against the guarantee of Proposition 3; only then are
    trajectories computed.

    Args:
      instance: the :class:`jaxmrta.Instance`.
      evaluation: its :class:`~jaxmrta.source.TrajectorySource` under
        ``options.semantics``, or ``None``: only its conflict graph, when it holds one, is
        read, for the measurement ``initial_collisions``; the robots plan for themselves
        (the module docstring).
      options: :class:`DecentralOptions`, or a mapping / object with ``rcom``, ``semantics``
        and optionally ``allow_wait``, ``unsafe_rcom``, ``w1``, ``w2``, ``max_steps``.
      initial: the initial assignment, a
        :class:`~jaxmrta.methods.assignment.DecentralAssignment` or its name in
        :data:`INITIALS`: ``"mdta"`` (bids 5.7), ``"mcta"`` (bids 5.6) or ``"random"``
        (robot ``i`` takes goal ``i``).
      name: the plan's method name; ``None``: the name the registry gives this initial
        assignment with the decentralized execution (``"dec-mdta+gm"`` for ``"mdta"``).

    Returns:
      A :class:`jaxmrta.plan.Plan` named ``name`` whose paths are the realized
      trajectories, with the measures of Figures 6.4 to 6.7 in ``stats`` (``messages``, one
      per send, and ``messages_<kind>`` per part kind, :mod:`.comm`; :class:`Execution`'s
      counters; ``stuck`` when the fallback ran; ``lost_sends`` and ``timeouts`` under
      message loss, :mod:`.loss`).  When the robots stopped CBAA on goals that are not
      distinct (possible only under loss) the method gives up: the plan is the canonical
      trajectories of the assignment completed in index order (a robot holding a goal
      another holds too, or none, takes the lowest goal left), status
      ``"no_collision_free_plan"``, and the reason names the robots.

    Raises:
      RcomError: ``rcom`` below the guarantee of Proposition 3 without ``unsafe_rcom``.
      DisconnectedError: CBAA (``"mdta"``, ``"mcta"``) on a disconnected network at ``t = 0``.
      SolverError: unknown ``initial``; a ``bid`` other than the thesis's without
        ``initial="mcta"``; ``balance`` without ``initial="mdta"``; SemanticsError: unknown
        semantics.
    """
    wall0 = time.perf_counter()
    opts = DecentralOptions.from_any(options if options is not None else {})
    stage = _stage(initial)
    if opts.bid != "thesis" and not stage.takes_bid:
        raise SolverError(f"bid={opts.bid!r} is a bid of decentralized MCTA: only dec-mcta+gm "
                          f"takes it (this run's initial assignment is {stage.name!r})")
    if opts.balance and not stage.takes_balance:
        raise SolverError(f"balance needs the distance bids (5.7) of decentralized MDTA: only "
                          f"dec-mdta+gm and dec-auction+relay take it (this run's initial "
                          f"assignment is {stage.name!r})")
    need = check_rcom(instance.roadmap, opts.rcom, opts.unsafe_rcom)
    if stage.communicates:
        check_connected_at(instance.roadmap.coords, instance.starts, opts.rcom)
    own = OwnPlanning(instance.roadmap, instance.starts, instance.goals)
    D = own.D
    counter = MessageCounter()
    channel = Channel(opts.loss, opts.loss_seed, opts.loss_timeout)

    cbaa, busy_assign = stage.initial(instance, own, opts, counter, channel)
    agreement = cbaa.agreement()
    phi0 = cbaa.assignment if agreement.ok else _completed(cbaa.assignment)
    initial_total = int(D[np.arange(len(phi0)), phi0].sum())
    initial_collisions = _initial_collisions(evaluation, own, phi0, opts.semantics)

    if not agreement.ok:
        ex = _gave_up(instance, own, phi0, channel,
                      f"CBAA under message loss: {agreement.reason}")
    else:
        ex = simulate(instance, phi0, opts, own, counter, channel)
    assign_time, gm_time = float(busy_assign.sum()), float(ex.busy.sum())
    stats = default_stats(
        assign_time=assign_time, gm_time=gm_time, execution_time=assign_time + gm_time,
        initial_total_distance=initial_total, initial_collisions=initial_collisions,
        steps=ex.steps, cbaa_rounds=cbaa.rounds, cbaa_converged=cbaa.converged,
        cbaa_diameter_bound=cbaa.diameter_bound, messages=counter.total,
        **{f"messages_{kind}": n for kind, n in counter.as_dict().items()},
        rcom=float(opts.rcom), rcom_required=need, **ex.counters,
    )
    if ex.stuck:
        stats["stuck"] = ex.stuck
    stats["wall_time"] = time.perf_counter() - wall0

    def unsafe(pairs) -> str:
        return (f"realized trajectories collide ({len(pairs)} pairs): R_com {opts.rcom:g} is "
                f"below the guarantee {need:g}")

    lower, b = bounds(D, Network.of(instance))
    if name is None:
        from .catalog import first_alias

        name = first_alias(stage, "decentralized")
    return make_plan(name, opts.semantics, ex.assignment, ex.paths,
                     lower_bound=lower, makespan_lower_bound=b, status=ex.status, reason=ex.reason,
                     stats=stats, allow_wait=opts.allow_wait, require_collision_free=True,
                     collision_reason=unsafe)
