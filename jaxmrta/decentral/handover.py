"""The TSWAP handover: the decentralized execution's fallback (beyond the thesis).

With ``allow_wait=True`` (both semantics), where the run of :mod:`.execution`
would stop with ``"no_collision_free_plan"`` (a pair resolved neither now nor by deferral, a
livelock, or ``max_steps``) it switches, at that step ``t``, to TSWAP
(:func:`jaxmrta.paths.tswap.tswap`; Okumura and Défago, "Solving simultaneously target
assignment and path planning efficiently with time-independent execution", Artificial
Intelligence 2023, 103946) for the rest of the run: from the positions ``x_i(t)`` and the
current goals ``f_i`` (a permutation: exchanges only permute them) of the robots on the
roadmap (under ``"vanish"`` those that have not arrived; under ``"stay"`` all, parked ones
included), with the unmodified roadmap's distances.  Each robot's TSWAP trajectory is appended
to its realized one, and the final goals are TSWAP's; graph modification does not resume, and
the run may then exceed ``max_steps`` (it bounds graph modification, not the fallback).  The
result is collision-free, and the run complete under ``"stay"`` on a connected roadmap: the
prefix up to ``t`` was executed collision-free (Proposition 3; the plan builder re-checks it),
so the positions at ``t`` are distinct, and TSWAP from distinct positions and a permutation of
targets on a connected graph moves robots only into empty vertices, one at a time, and reaches
all targets (Okumura and Défago's completeness theorem; :mod:`jaxmrta.paths.tswap`).
Should TSWAP's step bound pass, or the fallback not apply (two robots on one vertex, possible
only below the ``R_com`` guarantee, or a goal unreachable on a disconnected roadmap), the run
ends ``"no_collision_free_plan"`` with both reasons.  TSWAP's rules are local (a robot
exchanges targets with the robot on the adjacent vertex it wants; deadlock detection follows a
chain of adjacent robots), so the method stays decentralized; its messages are counted as
their own kinds (``fallback``, ``tswap_swap``, ``tswap_chain``, ``tswap_move``), occupancy of
adjacent vertices is sensed for free, and TSWAP's processing time is charged evenly to the
robots that run it.
"""

from __future__ import annotations

import dataclasses
import time

from ..constants import UNREACHABLE
from ..paths.fields import neighbour_lists
from ..paths.graphs import distances_from_goals
from ..paths.tswap import tswap
from ..status import Outcome, Status
from .comm import MessageCounter


def hand_over_to_tswap(members: list, t: int, instance, counter: MessageCounter,
                       counters: dict) -> Outcome:
    """The handover (module docstring): TSWAP from the state at step ``t``.

    ``members``: the robots on the roadmap (:class:`.execution.Robot`; under ``"vanish"``
    those that have not arrived); they start from
    ``x_i(t)`` with their current goals; each robot's trajectory gets its TSWAP trajectory
    appended and its state is set to its final goal, arrived.  Counts the messages
    (``fallback``, ``tswap_*``) and charges TSWAP's processing time to its robots evenly.

    Returns:
      :class:`~jaxmrta.status.Outcome` ``OK``, else ``NO_COLLISION_FREE_PLAN`` with why it
      could not run or failed; the robots' trajectories and states are then unchanged (a
      TSWAP run that failed still counts its messages and ``fallback_step``).
    """
    t0 = time.perf_counter()
    starts = [r.x for r in members]
    phi = [r.state.goal for r in members]
    goal_vertices = [int(g) for g in instance.goals]
    dist = distances_from_goals(instance.roadmap, goal_vertices)
    if len(set(starts)) < len(starts):
        return Outcome(Status.NO_COLLISION_FREE_PLAN, f"two robots share a vertex at step {t}")
    if any(dist[j][x] >= UNREACHABLE for j, x in zip(phi, starts, strict=True)):
        return Outcome(Status.NO_COLLISION_FREE_PLAN, f"a robot's goal is unreachable from its "
                       f"vertex at step {t} (disconnected roadmap)")
    counters["fallback_step"] = t
    counter.send("fallback", len(members) - 1)
    events: dict = {}
    out = tswap(neighbour_lists(instance.roadmap), starts, goal_vertices, phi, dist, events=events)
    counter.send("tswap_swap", 2 * events["swaps"] + events["rotated"])
    counter.send("tswap_chain", events["chain_hops"])
    counter.send("tswap_move", events["move_notices"])
    for name in ("steps", "swaps", "rotations", "moves"):
        counters[f"tswap_{name}"] += events[name]
    share = (time.perf_counter() - t0) / max(1, len(members))
    for r in members:
        r.busy += share
    if out is None:
        return Outcome(Status.NO_COLLISION_FREE_PLAN,
                       f"TSWAP did not finish within its step bound ({events['steps']} steps)")
    for r, j, p in zip(members, *out, strict=True):
        if len(p) > 1:  # moved: record the steps it stood still, then its TSWAP moves
            r.trajectory.extend([r.x] * (t + 1 - len(r.trajectory)))
            r.trajectory.extend(p[1:])
        r.state = dataclasses.replace(r.state, vertex=p[-1], goal=int(j), path=(p[-1],))
        r.arrived = True
    return Outcome()
