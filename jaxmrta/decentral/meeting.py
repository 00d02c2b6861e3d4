"""One meeting of Algorithm 5 (lines 4-9) and Algorithm 6: robot ``i`` asks robot ``k`` for
its state, decides the pair's outcome (:func:`.resolution.resolve`) and sends ``k`` its part.

Messages (the rule at :data:`.comm.MESSAGE_KINDS`): a ``state_request``, a ``state_reply`` and,
when the pair is resolved, a ``graph_send`` (with its ``wait_send`` part when ``k`` cannot
derive its waits); a relayed meeting over ``h`` hops forwards each ``h - 1`` times
(``relay``).

Under message loss (:mod:`.loss`) a lost request or reply times out: robot ``i`` waits
``loss_timeout`` sub-rounds (``Robot.blocked``) and asks again (``k`` back on its update
list; a relayed meeting, which only sends a parked robot on early, is dropped instead).  An
outcome that changes ``k`` is a transaction: ``k`` applies the ``graph_send`` it receives,
records its token and acknowledges it (``graph_ack``); ``i`` applies its own part only on the
ack.  When the ``graph_send`` or the ack is lost, ``i`` holds the outcome as *pending*,
changes nothing, and asks ``k`` again first: the reply carries the token ``k`` applied last
from ``i``, so ``i`` then applies its part (``k`` had it) or drops it (``k``
never had it) and decides anew.  A robot with a pending outcome applies none from others
(it sends no ack, and they time out), so its state is the one the pending outcome was
decided on; its reply says that it waits, and a robot that learns so decides nothing with it
until it asks again (``busy_replies``), so two robots never wait on each other.  Goals stay
a permutation, and no pair is left unchecked when the robots move.  An outcome that changes
only ``i`` needs no ack: ``k`` only learns that the pair was checked.
"""

from __future__ import annotations

import dataclasses
import time

from ..status import Outcome, Status
from .loss import MAX_ATTEMPTS, Channel
from .resolution import resolve


def movable(robot, opts) -> bool:
    """Whether a robot's goal, graph and waits may still change: not once it has arrived,
    unless it is parked (``"stay"``) and may wait (it can then leave and come back)."""
    return not robot.arrived or (opts.allow_wait and opts.semantics.parks)


@dataclasses.dataclass(frozen=True)
class Unchecked(Outcome):
    """A failure that ends the run: a pair that no meeting checked (message loss)."""

    status: Status = Status.NO_COLLISION_FREE_PLAN


def meet(ri, rk, ctx, opts, counter, counters: dict, hops: int = 1,
         channel: Channel | None = None) -> Outcome:
    """Robot ``i`` works on ``k`` from its update list, ``hops`` away over the communication
    graph (1: a neighbour; more: a relayed meeting); returns the meeting's
    :class:`~jaxmrta.status.Outcome`: ``OK``, or ``NO_COLLISION_FREE_PLAN`` and why the pair
    was not resolved (the module docstring; under loss a time-out is ``OK`` with ``k`` back on
    ``i``'s update list, and after :data:`.loss.MAX_ATTEMPTS` an :class:`Unchecked`)."""
    channel = Channel() if channel is None else channel

    def deliver(kind: str) -> bool:
        arrived, sends = channel.relayed(hops) if channel.lossy else (True, hops)
        counter.send(kind)
        counter.send("relay", sends - 1)
        return arrived

    t0 = time.perf_counter()
    ctx.actor = ri.index
    if not (deliver("state_request") and deliver("state_reply")):
        # a relayed meeting is a chance, not a duty: dropped unless an outcome is pending
        duty = rk.index in ri.comm_nbrs or ri.pending is not None
        return _time_out(ri, rk, hops, channel, t0, retry=duty)
    if ri.pending is not None:  # the reply says whether k applied the pending outcome
        _, token, out, exchanged = ri.pending
        ri.pending = None
        if rk.applied.get(ri.index) == token:
            _apply_at_i(ri, rk, out, exchanged, ctx, opts, recheck=True)
            ri.busy += time.perf_counter() - t0
            ctx.actor = None
            return Outcome()
    if rk.pending is not None:  # the reply says k awaits an ack itself: ask again later
        counters["busy_replies"] += 1
        return _time_out(ri, rk, hops, channel, t0, timed_out=False)
    limits = dict(movable=(movable(ri, opts), movable(rk, opts)), held=(ri.held, rk.held),
              waits=(ri.waits_left, rk.waits_left))
    out, exchanged = resolve(ri, rk, ctx, opts.resolution, limits, counters)
    if not out.ok:
        ri.busy += time.perf_counter() - t0
        ctx.actor = None
        return out.outcome
    arrived = deliver("graph_send")
    if arrived and out.waits_k:  # k cannot derive its waits from f_k, gamma_k: tell it
        same_graph = (out.k.goal, out.k.removed) == (rk.state.goal, rk.state.removed)
        derived = rk.state if same_graph else ctx.replan(rk.state, goal=out.k.goal,
                                                         removed=out.k.removed)
        if out.k.path != derived.path:
            counter.send("wait_send")
    ri.busy += time.perf_counter() - t0
    transaction = channel.lossy and out.k != rk.state
    if transaction:
        token = channel.token()
        acked = False
        if arrived and rk.pending is None:
            _apply_at_k(ri, rk, out, ctx, opts)
            rk.applied[ri.index] = token
            acked = deliver("graph_ack")
        if not acked:
            ri.pending = (rk.index, token, out, exchanged)
            return _time_out(ri, rk, hops, channel, time.perf_counter())
    elif arrived:
        _apply_at_k(ri, rk, out, ctx, opts)
    _apply_at_i(ri, rk, out, exchanged, ctx, opts)
    return Outcome()


def _apply_at_i(ri, rk, out, exchanged: bool, ctx, opts, recheck: bool = False) -> None:
    """Robot ``i`` applies its part of the outcome (Algorithm 5, line 7: when the pair's
    goals or graphs changed it refills its update list; ``recheck``: with ``k`` in it, when
    ``k`` may have changed since the outcome was decided)."""
    t0 = time.perf_counter()
    ctx.actor = ri.index
    if opts.local and ctx.first_collision(out.i, out.k) is not None:
        ri.deferred.add(rk.index)  # resolved up to the coming move: again at the next step
    ri.state, ri.held = out.i, out.held_i
    ri.waits_left -= out.waits_i
    if out.changed or exchanged:  # p* != 1 (Algorithm 5, line 7), or a new goal
        ri.update = set(ri.comm_nbrs) - {rk.index}
    if recheck and rk.state != out.k and rk.index in ri.comm_nbrs:
        ri.update.add(rk.index)
    ri.busy += time.perf_counter() - t0
    ctx.actor = None


def _apply_at_k(ri, rk, out, ctx, opts) -> None:
    """Algorithm 6 at robot ``k`` (a change of its waits is a change of its plan): ``k``
    derives its plan from ``f_k, gamma_k`` (and the schedule), so it pays for that distance
    field."""
    t1 = time.perf_counter()
    ctx.actor = rk.index
    if out.k != rk.state:
        ctx.state(rk.index, out.k.goal, out.k.removed, rk.x)
        rk.state = out.k
        if movable(rk, opts):
            rk.update = set(rk.comm_nbrs) - {ri.index}
    else:
        rk.update.discard(ri.index)
    rk.held = out.held_k
    rk.waits_left -= out.waits_k
    rk.busy += time.perf_counter() - t1
    ctx.actor = None


def _time_out(ri, rk, hops: int, channel: Channel, t0: float, timed_out: bool = True,
              retry: bool = True) -> Outcome:
    """Robot ``i``'s send to ``k`` went unanswered (or ``k`` replied that it awaits an ack
    itself: not ``timed_out``): it waits ``loss_timeout`` sub-rounds and, with ``retry``,
    asks again (``k`` back on its update list, first when an outcome is pending), or gives
    up after :data:`.loss.MAX_ATTEMPTS` time-outs (busy replies do not count: a pending robot
    settles its outcome at its next exchange with its partner, so none waits for ever)."""
    channel.timeouts += int(timed_out)
    ri.blocked = channel.timeout
    if not retry:
        ri.busy += time.perf_counter() - t0
        return Outcome()
    # a busy reply is no failed attempt: k settles its pending outcome at its next reply
    n = ri.attempts[rk.index] = ri.attempts.get(rk.index, 0) + int(timed_out)
    ri.busy += time.perf_counter() - t0
    if n >= MAX_ATTEMPTS:
        return Unchecked(reason=f"no meeting completed in {n} attempts (messages lost)")
    ri.update.add(rk.index)
    if hops > 1:
        ri.remote[rk.index] = hops
    return Outcome()
