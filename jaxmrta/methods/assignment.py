"""Assignment stages: the first half of a method (Section 4.4, Figure 4.4; Section 5.2).

A stage is a frozen dataclass that says what it needs and does its work; a
:class:`~jaxmrta.methods.registry.Method` pairs one with a planning stage
(:mod:`jaxmrta.methods.planning`) and derives everything else from the two.  Each stage has

* ``name``: the initial assignment's name (``Method.initial``: ``"mdta"``, ``"mcta"``, ...);
* ``options``: the keyword options of :func:`jaxmrta.solve` it reads;
* ``takes_formulation``: whether it takes ``formulation=`` (MCTA);
* ``modules``: the modules it imports on first use (a study's workers import them before
  their first trial, :func:`jaxmrta.study.trial.warm_up`);
* ``needs(options)``: what it reads, one of :data:`NEEDS`;
* ``check(instance)``: refuses an instance it cannot take, before any work.

The centralized stages (:class:`MDTA`, :class:`MCTA`, :class:`RelaxedMCTA`,
:class:`BruteForce`) compute ``assign(source, options, network, name) ->`` :class:`Assigned`
on a :class:`~jaxmrta.source.TrajectorySource`, and ``plan(...)``, the plan of the assignment
alone.  The decentralized ones (:class:`DecentralMDTA`, :class:`DecentralMCTA`,
:class:`RandomTA`) run the planning phase of Figure 5.1 among the robots,
``initial(instance, own, opts, counter, channel)``.

``objective=`` (``"sum"`` or ``"makespan"``, ``slack=`` with the latter,
:mod:`jaxmrta.assign.objectives`) overrides the ``objective`` and ``slack`` of :class:`MDTA`
and :class:`MCTA`.  A new assignment is one class here (or in the caller's own module) and one
:func:`~jaxmrta.methods.registry.register` call.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import ClassVar

import numpy as np

from ..assign.formulations import check_formulation, is_lazy
from ..assign.hungarian import solve_mdta, total_distance
from ..assign.objectives import assign, bounds, restrict
from ..assign.transshipment import Network
from ..deadline import stage
from ..paths.collisions import chosen_conflicts, conflict_pairs
from ..plan import Plan, default_stats, make_plan
from ..source import TrajectorySource
from ..status import MctaOutcome, Status
from .centralized import (
    _canonical_paths,
    assignment_outcome,
    offer_trajectories,
)

#: What a stage may need: the full conflict graph, only distances and trajectories, or
#: nothing (the method computes what it needs itself: the decentralized methods, whose robots
#: each build their own rows).
NEEDS: tuple[str, ...] = ("conflicts", "trajectories", "nothing")

#: The assignment-objective options (:mod:`jaxmrta.assign.objectives`).
OBJECTIVE_OPTIONS: tuple[str, ...] = ("objective", "slack")

@dataclasses.dataclass(frozen=True)
class Assigned:
    """A centralized assignment: ``phi`` (``int[N]``), the plan's bounds
    ``(lower_bound, makespan_lower_bound)``, its ``stats`` and, for MCTA, the program's
    outcome ``mcta``."""

    phi: np.ndarray
    bounds: tuple[int, int]
    stats: dict
    mcta: MctaOutcome | None = None


class Assignment:
    """The base of the assignment stages (module docstring)."""

    name: ClassVar[str] = ""
    options: ClassVar[tuple[str, ...]] = ()
    takes_formulation: ClassVar[bool] = False
    modules: ClassVar[tuple[str, ...]] = ()
    #: Whether the assignment minimizes the colliding pairs h(phi) exactly (eq. 4.20), so that
    #: a study's claims may say how often it is collision-free (Figure 6.3).
    minimizes_collisions: ClassVar[bool] = False

    def needs(self, options: dict) -> str:
        """What the stage reads with these options, one of :data:`NEEDS`."""
        return "conflicts"

    def check(self, instance) -> None:
        """Refuse (:class:`~jaxmrta.errors.SolverError`) an instance the stage cannot take."""

    def objective_of(self, options: dict) -> tuple[str, int | None]:
        """``(objective, slack)`` that the stage assigns under: those of the options
        (validated by :func:`jaxmrta.solve`), ``"sum"`` when they name none."""
        return options.get("objective") or "sum", options.get("slack")

    def assign(self, source: TrajectorySource, options: dict, network,
               name: str) -> Assigned:
        """The initial assignment on ``source`` (``network`` the instance's
        :class:`~jaxmrta.assign.transshipment.Network`, for the size rule of
        :func:`jaxmrta.assign.objectives.mdta`); ``name`` the method whose best plan so far
        it offers (:func:`~jaxmrta.methods.centralized.offer_trajectories`)."""
        raise NotImplementedError(f"{type(self).__name__} is not a centralized assignment")

    def plan(self, name: str, instance, source: TrajectorySource, options: dict) -> Plan:
        """The plan of the assignment alone, method ``name``: its canonical trajectories,
        which may collide."""
        D = np.asarray(source.D)
        a = self.assign(source, options, Network.of(instance), name)
        paths = _canonical_paths(source, a.phi)
        pairs = conflict_pairs(chosen_conflicts(source, a.phi, options["semantics"], paths))
        stats = default_stats(initial_total_distance=total_distance(D, a.phi),
                              initial_collisions=len(pairs), **a.stats)
        outcome = assignment_outcome(a.mcta, planned=False)
        return make_plan(name, options["semantics"], a.phi, paths, lower_bound=a.bounds[0],
                         makespan_lower_bound=a.bounds[1], status=outcome.status,
                         reason=outcome.reason, stats=stats)


@dataclasses.dataclass(frozen=True)
class _Objective:
    """The ``objective`` and ``slack`` fields of :class:`MDTA` and :class:`MCTA`, which the
    options of a call override."""

    objective: str = "sum"
    slack: int | None = None

    def objective_of(self, options: dict) -> tuple[str, int | None]:
        slack = options.get("slack")
        return options.get("objective") or self.objective, self.slack if slack is None else slack


@dataclasses.dataclass(frozen=True)
class MDTA(_Objective, Assignment):
    """MDTA: the Hungarian assignment (eq. B.1) for ``"sum"``, the lexicographic bottleneck
    assignment for ``"makespan"`` (:func:`jaxmrta.assign.objectives.assign`)."""

    name: ClassVar[str] = "mdta"
    options: ClassVar[tuple[str, ...]] = OBJECTIVE_OPTIONS

    def needs(self, options: dict) -> str:
        """``"trajectories"``: MDTA reads only ``D`` and the canonical trajectories."""
        return "trajectories"

    def assign(self, source, options, network, name) -> Assigned:
        """The objective's assignment on ``D`` (:func:`jaxmrta.assign.objectives.assign`: Hungarian
        for ``"sum"``, eq. B.1; the lexicographic bottleneck assignment within ``b + slack`` for
        ``"makespan"``), with its lower bounds and ``assign_time``."""
        t0 = time.perf_counter()
        # distances served near the goals (LazyGoalTables) go as they are: no dense D
        a = assign(source if hasattr(source, "entries_within") else np.asarray(source.D),
                   *self.objective_of(options), network)
        return Assigned(a.phi, (a.lower_bound, a.makespan_lower_bound),
                        {"assign_time": time.perf_counter() - t0})


@dataclasses.dataclass(frozen=True)
class MCTA(_Objective, Assignment):
    """MCTA (Section 4.2) on HiGHS (:func:`jaxmrta.assign.mcta.solve_mcta`), from the
    objective's assignment (MDTA for ``"sum"``); ``"makespan"`` restricts the program to the
    assignments within ``b + slack``.  ``formulation`` (``None``: the default,
    :data:`jaxmrta.assign.mcta.DEFAULT_FORMULATION`) is overridden by ``formulation=``; a
    lazy one (:mod:`jaxmrta.assign.formulations`) needs only the trajectories."""

    formulation: str | None = None
    name: ClassVar[str] = "mcta"
    options: ClassVar[tuple[str, ...]] = OBJECTIVE_OPTIONS
    takes_formulation: ClassVar[bool] = True
    minimizes_collisions: ClassVar[bool] = True
    modules: ClassVar[tuple[str, ...]] = ("jaxmrta.assign.mcta", "highspy")

    def formulation_of(self, options: dict) -> str | None:
        """The formulation asked for (``None``: the default); an unknown one is refused here,
        before what it would need is computed
        (:func:`~jaxmrta.assign.formulations.check_formulation`)."""
        asked = options.get("formulation")
        return check_formulation(self.formulation if asked is None else asked)

    def lazy(self, options: dict) -> bool:
        """Whether the formulation asked for builds its rows from the trajectories it uses."""
        return is_lazy(self.formulation_of(options))

    def needs(self, options: dict) -> str:
        """``"trajectories"`` for a lazy formulation (its rows come from the trajectories it uses),
        else ``"conflicts"`` (the full conflict graph ``A``, eq. 4.19)."""
        return "trajectories" if self.lazy(options) else "conflicts"

    def check(self, instance) -> None:
        """Refuse (:class:`~jaxmrta.errors.SolverError`) more robots than MCTA's programs take
        (:func:`jaxmrta.assign.mcta.check_size`)."""
        from ..assign.mcta import check_size

        check_size(instance.n_robots)

    def program_inputs(self, source: TrajectorySource, options: dict) -> dict:
        """What MCTA reads, with the ``formulation`` that runs
        (:func:`jaxmrta.assign.mcta.default_formulation`): the lazy formulations'
        ``conflicts(phi)`` (from the conflict graph when held, else from the chosen
        trajectories; ``"lazy-cliques"`` also every trajectory, ``paths``), or ``A`` for the
        full-graph ones, once their program's size is counted from the packed graph
        (:func:`jaxmrta.assign.mcta.check_program`: a program too large is refused before
        ``A`` is unpacked)."""
        from ..assign.mcta import check_program, default_formulation
        from ..types import count_bits

        formulation = default_formulation(source.D, self.formulation_of(options))
        if not is_lazy(formulation):
            bits = getattr(source, "bits", None)
            if bits is not None:
                check_program(formulation, np.asarray(source.D).shape[0], count_bits(bits))
            return dict(A=np.asarray(source.A, dtype=bool), formulation=formulation)
        inputs = {"formulation": formulation}
        if formulation == "lazy-cliques":
            inputs["paths"] = source.trajectory_table(range(np.asarray(source.D).shape[0]))
            inputs["semantics"] = options["semantics"]
        return dict(inputs,
                    conflicts=lambda phi: chosen_conflicts(source, phi, options["semantics"]))

    def assign(self, source, options, network, name) -> Assigned:
        """Before the program, the trajectories of the objective's assignment (MDTA for
        ``"sum"``; for ``"makespan"`` one within ``b + slack``) are offered as the plan of
        ``name``, then those of each better assignment the program finds before its end.  The
        time limit is the stage's: MCTA's programs get what the bounds, MDTA and the program's
        inputs left of it."""
        from ..assign.mcta import solve_mcta

        D = np.asarray(source.D)
        t0 = time.perf_counter()
        objective, slack = self.objective_of(options)
        first = assign(D, objective, slack, network)  # where MCTA's programs start
        plan_bounds = (first.lower_bound, first.makespan_lower_bound)
        offer_trajectories(name, source, first.phi, plan_bounds, options,
                           "the time limit passed while MCTA's program was solved: the "
                           f"trajectories of the {objective} assignment")
        stage("while MCTA's program was solved")

        def offer_better(phi) -> None:
            offer_trajectories(name, source, phi, plan_bounds, options,
                               "the time limit passed while MCTA's program was solved: the "
                               "trajectories of the best assignment it had found")

        inputs = self.program_inputs(source, options)  # the trajectory table, for the cliques
        limit = options.get("time_limit")  # the stage's: what it spent so far counts
        r = solve_mcta(restrict(D, objective, slack, plan_bounds[1]),
                       time_limit=None if limit is None else
                       max(limit - (time.perf_counter() - t0), 1e-3),
                       on_better=offer_better, **inputs)
        stats = dict(ilp_build_time=r.build_time, ilp_solve_time=r.solve_time,
                     mip_gap=r.mip_gap, ilp_rounds=r.rounds, mcta_status=str(r.outcome),
                     formulation=r.formulation, assign_time=time.perf_counter() - t0)
        return Assigned(r.phi, plan_bounds, stats, r.outcome)


@dataclasses.dataclass(frozen=True)
class RelaxedMCTA(Assignment):
    """Relaxed MCTA (:mod:`jaxmrta.kernels.relaxed`) from MDTA, ``relaxed_steps=`` steps
    (``steps`` when not given); needs the conflict graph."""

    steps: int = 150
    name: ClassVar[str] = "rmcta"
    options: ClassVar[tuple[str, ...]] = ("relaxed_steps",)
    modules: ClassVar[tuple[str, ...]] = ("jaxmrta.kernels.relaxed",)

    def assign(self, source, options, network, name) -> Assigned:
        """Relaxed MCTA from MDTA (:func:`jaxmrta.kernels.relaxed.relaxed_mcta`, ``relaxed_steps``
        steps, on ``D`` and the conflict graph ``A``), with the MDTA bounds, its remaining
        collisions ``relaxed_collisions`` and ``assign_time``."""
        from ..kernels.relaxed import max_conflict_pairs, relaxed_mcta

        D = np.asarray(source.D)
        t0 = time.perf_counter()
        A = np.asarray(source.A, dtype=bool)
        phi0 = solve_mdta(D)
        phi, n_collisions, _ = relaxed_mcta(D, A, phi0.astype(np.int32),
                                            max_pairs=max_conflict_pairs(A),
                                            steps=int(options.get("relaxed_steps") or self.steps))
        phi = np.asarray(phi, dtype=np.int64)
        plan_bounds = bounds(D, network)
        return Assigned(phi, plan_bounds, {"relaxed_collisions": int(n_collisions),
                                           "assign_time": time.perf_counter() - t0})


@dataclasses.dataclass(frozen=True)
class BruteForce(Assignment):
    """Exact Problem 2 by exhaustive search over the assignments and the simple paths
    (Algorithm 2's goal, :mod:`jaxmrta.assign.brute_force`): tiny instances only.  Its plan
    is the search's; as the first stage of a method, the search's assignment (MDTA's when
    none is collision-free)."""

    name: ClassVar[str] = "brute-force"
    modules: ClassVar[tuple[str, ...]] = ("jaxmrta.assign.brute_force",)

    def _search(self, instance, semantics: str):
        from ..assign.brute_force import solve_brute_force
        from ..paths.collisions import first_collision

        return solve_brute_force(instance.roadmap, instance.starts.tolist(),
                                 instance.goals.tolist(),
                                 lambda p, q: first_collision(p, q, semantics) is not None)

    def assign(self, source, options, network, name) -> Assigned:
        """Raises ``NotImplementedError``: the exhaustive search plans its own paths (pair it with
        :class:`~jaxmrta.methods.planning.NoPlanning`)."""
        raise NotImplementedError("the exhaustive search plans its own paths: pair BruteForce "
                                  "with NoPlanning")

    def plan(self, name: str, instance, source: TrajectorySource, options: dict) -> Plan:
        """The exhaustive search's plan (:func:`jaxmrta.assign.brute_force.solve_brute_force`): a
        collision-free assignment with simple paths, or MDTA's canonical trajectories with status
        ``NO_COLLISION_FREE_PLAN`` when none exists; bounds from MDTA."""
        semantics = options["semantics"]
        a = assign(np.asarray(source.D))
        phi0, lower, b = a.phi, a.lower_bound, a.makespan_lower_bound
        t0 = time.perf_counter()
        r = self._search(instance, semantics)
        paths0 = _canonical_paths(source, phi0)
        pairs0 = conflict_pairs(chosen_conflicts(source, phi0, semantics, paths0))
        stats = default_stats(assign_time=time.perf_counter() - t0,
                              initial_total_distance=lower, initial_collisions=len(pairs0),
                              search_nodes=r.nodes, simple_paths=r.n_paths)
        if r.phi is None:
            return make_plan(name, semantics, phi0, paths0, lower_bound=lower,
                             makespan_lower_bound=b, status=Status.NO_COLLISION_FREE_PLAN,
                             reason="exhaustive search: no assignment and simple paths (no "
                                    "waiting) are pairwise collision-free", stats=stats)
        return make_plan(name, semantics, r.phi, r.paths, lower_bound=lower,
                         makespan_lower_bound=b, stats=stats, require_collision_free=True)


@dataclasses.dataclass(frozen=True)
class Declared(Assignment):
    """The assignment of a method registered as one function
    (:func:`~jaxmrta.methods.registry.register_method`): only what it declares, its
    ``initial`` name, its ``needs`` (one of :data:`NEEDS`, or a function of the options) and
    whether it takes ``formulation=`` (then refused above MCTA's size)."""

    initial: str
    declared_needs: str | Callable[[dict], str] = "conflicts"
    formulation: bool = False

    @property
    def name(self) -> str:
        """The declared ``initial`` name."""
        return self.initial

    @property
    def takes_formulation(self) -> bool:
        """Whether the method was declared with ``formulation=True``."""
        return self.formulation

    def needs(self, options: dict) -> str:
        """The declared needs: the string, or the declared function of the options."""
        needs = self.declared_needs
        return needs if isinstance(needs, str) else needs(options)

    def check(self, instance) -> None:
        """With ``formulation``, MCTA's size check (:meth:`MCTA.check`); else nothing to refuse."""
        if self.formulation:
            MCTA().check(instance)


# ---------------------------------------------------------------------------------------------
# The decentralized planning phase (Section 5.2), run among the robots


class DecentralAssignment(Assignment):
    """The base of the decentralized initial assignments: ``initial(instance, own, opts,
    counter, channel) -> (CBAAResult, busy[N])`` (``own`` a
    :class:`~jaxmrta.decentral.planning.OwnPlanning`, ``opts`` a
    :class:`~jaxmrta.decentral.options.DecentralOptions`); ``communicates``: whether it runs
    CBAA on the communication graph at ``t = 0`` (which must then be connected);
    ``takes_bid``: whether it takes ``bid=`` (decentralized MCTA's bid variants);
    ``takes_balance``: whether it takes ``balance=`` (the distance bids' convex term)."""

    communicates: ClassVar[bool] = True
    takes_bid: ClassVar[bool] = False
    takes_balance: ClassVar[bool] = False

    def needs(self, options: dict) -> str:
        """``"nothing"``: the robots compute their own distances and trajectories."""
        return "nothing"

    def bids(self, instance, own, opts, counter, channel, comm_nbrs, busy) -> tuple:
        """``(F, rebid)``: every robot's bid on every goal (``float[N, N]``) and, for the
        conditional bids, what CBAA rebids with (else ``None``); each robot's work is added to
        ``busy`` (``float[N]``), ``comm_nbrs`` are the neighbourhoods at ``t = 0``."""
        raise NotImplementedError

    def initial(self, instance, own, opts, counter, channel):
        """CBAA (Algorithms 10, 11) on the neighbourhoods at ``t = 0``, or the distributed
        auction with ``assignment="auction"``, on the stage's bids."""
        from ..decentral.cbaa import run_auction, run_cbaa
        from ..decentral.comm import neighbourhoods

        N = instance.n_robots
        comm_nbrs = neighbourhoods(instance.roadmap.coords, instance.starts, [True] * N,
                                   opts.rcom)
        busy = np.zeros(N)
        F, rebid = self.bids(instance, own, opts, counter, channel, comm_nbrs, busy)
        if opts.assignment == "auction":
            res = run_auction(F, comm_nbrs, counter, epsilon=opts.auction_epsilon,
                              diameter_bound=opts.diameter_bound, channel=channel)
        else:
            res = run_cbaa(F, comm_nbrs, counter, diameter_bound=opts.diameter_bound,
                           channel=channel, rebid=rebid)
        return res, busy + res.busy


@dataclasses.dataclass(frozen=True)
class DecentralMDTA(DecentralAssignment):
    """Decentralized MDTA: CBAA with the distance bids (5.7); each robot pays for its row
    ``D_i`` of the distances, one breadth-first search from its start (``own.field_cost``)."""

    name: ClassVar[str] = "mdta"
    takes_balance: ClassVar[bool] = True

    def bids(self, instance, own, opts, counter, channel, comm_nbrs, busy) -> tuple:
        """The distance bids (5.7) on every goal (:func:`jaxmrta.decentral.bids.mdta_bids`;
        with ``balance``, :func:`jaxmrta.decentral.bids.balanced_bids`), each robot charged one
        breadth-first search for its row ``D_i``; no rebid."""
        from ..decentral.bids import balanced_bids

        busy += own.field_cost  # each robot's own row D_i: one search from its start
        return balanced_bids(np.asarray(own.D), opts.balance), None


@dataclasses.dataclass(frozen=True)
class DecentralMCTA(DecentralAssignment):
    """Decentralized MCTA: CBAA with the expected-collision bids (5.6).  Each robot receives
    its neighbours' positions (``position`` messages), computes the trajectories of itself
    and its neighbours to every goal (it pays for the ``N`` goal fields, which hold ``D_i``
    too, and for each trajectory's extraction, :class:`~jaxmrta.decentral.planning.
    PlanningCharges`) and builds its local conflict rows ``A[i, :, N_i, :]``
    (:func:`jaxmrta.decentral.bids.local_conflict_rows`, timed in its busy time), over the
    neighbours whose positions arrived (``channel``, :mod:`jaxmrta.decentral.loss`).  With
    ``bid="conditional"`` it keeps the rows and computes its bids when it bids
    (:func:`jaxmrta.decentral.bids.conditional_bids`)."""

    name: ClassVar[str] = "mcta"
    takes_bid: ClassVar[bool] = True

    def bids(self, instance, own, opts, counter, channel, comm_nbrs, busy) -> tuple:
        """The expected-collision bids (5.6) from each robot's local conflict rows (class
        docstring): ``(F, rebid)``, ``rebid`` the conditional bids with ``bid="conditional"``,
        else ``None``."""
        from ..decentral.bids import conditional_bids, local_conflict_rows, mcta_bids

        N = instance.n_robots
        D = np.asarray(own.D)
        told = []  # the neighbours whose position reached robot i
        for i in range(N):
            counter.send("position", len(comm_nbrs[i]))
        for i in range(N):
            ks = sorted(comm_nbrs[i])
            told.append([k for k, ok in zip(ks, channel.arrive(len(ks)), strict=True) if ok])
        for i in range(N):  # the shared computation; each robot pays for what it reads
            for j in range(N):
                own.path(i, j)
        before = own.charges.charges.copy()
        kept: list[np.ndarray] = []

        def build_rows(i: int) -> np.ndarray:
            robots = [i, *told[i]]
            for r in robots:
                for j in range(N):
                    own.bill_path(i, r, j)
            table = own.trajectory_table(robots)
            rows = local_conflict_rows(table[0], table[1:], opts.semantics)
            if opts.bid == "conditional":
                kept.append(rows)
            return rows

        F = mcta_bids(D, build_rows, opts.w1, opts.w2, busy)
        busy += own.charges.charges - before
        rebid = conditional_bids(D, kept, told, opts.w1, opts.w2) \
            if opts.bid == "conditional" else None
        return F, rebid


@dataclasses.dataclass(frozen=True)
class RandomTA(DecentralAssignment):
    """Random TA (Figure 5.1's baseline): robot ``i`` takes goal ``i``, no message, no
    row."""

    name: ClassVar[str] = "random"
    communicates: ClassVar[bool] = False

    def initial(self, instance, own, opts, counter, channel):
        """Robot ``i`` takes goal ``i`` (:func:`jaxmrta.decentral.cbaa.random_assignment`): no
        round, no message, no work."""
        from ..decentral.cbaa import CBAAResult, random_assignment

        N = instance.n_robots
        return CBAAResult(random_assignment(N), 0, np.zeros(N)), np.zeros(N)
