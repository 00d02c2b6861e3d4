"""What robot ``i`` decides for a pair of neighbours it works on (Algorithm 5, line 4):
Algorithm 7 as the thesis runs it, or the resolutions beyond it (``resolution="swap"``,
``"local"``; :class:`.options.DecentralOptions`, described in :mod:`.execution`).

``ri``, ``rk`` are the pair's :class:`.execution.Robot` records; ``limits`` holds what
:func:`.pairwise.modify_pair` takes besides the states (``movable``, ``held``, ``waits``).
"""

from __future__ import annotations

from ..paths.avoidance import RobotState
from . import pairwise
from .pairwise import StepContext, improving_exchange, modify_pair, monitor_key, pair_waits


def resolve(ri, rk, ctx: StepContext, resolution: str, limits: dict, counters: dict):
    """Robot ``i``'s decision for the pair: Algorithm 7 on the pair's states; under
    ``resolution="swap"`` after an improving exchange (kept only if Algorithm 7 then resolves
    the exchanged pair), and where Algorithm 7 gives up, the pair's waits
    (:func:`.pairwise.pair_waits`).  Returns ``(PairOutcome, exchanged)``."""
    if resolution in ("local", "relay"):
        return _resolve_local(ri, rk, ctx, limits, counters)
    if resolution == "swap" and all(limits["movable"]):
        swapped = improving_exchange(ctx, ri.state, rk.state, limits["held"])
        if swapped is not None:
            out = modify_pair(ctx, *swapped, **limits)
            tally(out, counters)
            if out.ok:
                counters["improving_exchanges"] += 1
                return out, True
    out = modify_pair(ctx, ri.state, rk.state, **limits)
    tally(out, counters)
    if not out.ok and resolution == "swap":
        waited = pair_waits(ctx, ri.state, rk.state, **limits)
        if waited is not None:
            counters["pair_waits"] += 1
            counters["waits"] += waited.waits_i + waited.waits_k
            return waited, False
    return out, False


def arrival(robot, state: RobotState, t: int) -> int:
    """The arrival time, counted from ``t = 0``, of ``robot`` at step ``t`` if it follows
    ``state``: the step it parked if it stays parked, else ``t + |xi|``."""
    if robot.arrived and len(state.path) == 1 and state.vertex == robot.x:
        return len(robot.trajectory) - 1  # parked since then (trajectory filled lazily)
    return t + len(state.path) - 1


def _resolve_local(ri, rk, ctx: StepContext, limits: dict, counters: dict):
    """Robot ``i``'s decision under ``resolution="local"`` (module docstring).  Returns
    ``(PairOutcome, exchanged)``; a successful outcome may still collide two or more steps
    ahead (the caller defers the pair)."""
    col = ctx.first_collision(ri.state, rk.state)
    if col is None:  # Algorithm 7: option 1, or 2 (a shorter exchange)
        out = modify_pair(ctx, ri.state, rk.state, **limits)
        tally(out, counters)
        return out, False
    t, held = ctx.t, limits["held"]
    base = arrival(ri, ri.state, t) + arrival(rk, rk.state, t)

    def cost(o: pairwise.PairOutcome) -> int:
        return arrival(ri, o.i, t) + arrival(rk, o.k, t) - base

    found = []  # (added arrival time, order, outcome, exchanged)
    swapped = None
    if all(limits["movable"]):
        swapped = improving_exchange(ctx, ri.state, rk.state, held, allow_equal=True)
    if swapped is not None:
        after = ctx.first_collision(*swapped)
        if after is None or after.time >= 2:
            a, b = swapped
            o = pairwise.PairOutcome(a, b, held[0] | {monitor_key(a)},
                                     held[1] | {monitor_key(b)}, ())
        else:
            o = modify_pair(ctx, *swapped, **limits)
            tally(o, counters)
        if o.ok:
            found.append((cost(o), 0, o, True))
    if col.time >= 2:  # not in the coming move: an exchange now, else defer
        if found:
            counters["improving_exchanges"] += 1
            return found[0][2], True
        counters["ahead_deferrals"] += 1
        return pairwise.PairOutcome(ri.state, rk.state, ri.held, rk.held, ()), False
    waited = pair_waits(ctx, ri.state, rk.state, **limits)
    if waited is not None:
        found.append((cost(waited), 1, waited, False))
    out = modify_pair(ctx, ri.state, rk.state, **limits)
    tally(out, counters)
    if out.ok:
        found.append((cost(out), 2, out, False))
    blocked = (swapped is None and all(limits["movable"]) and improving_exchange(
        ctx, ri.state, rk.state, (frozenset(), frozenset()), allow_equal=True) is not None)
    if not found or blocked:  # blocked by the monitor only: hold, exchange at the next step
        hold = pairwise.hold_pair(ctx, ri.state, rk.state, **limits)
        if hold is None:
            return out, False
        found.append((cost(hold), 3, hold, False))
    _, order, best, exchanged = min(found, key=lambda f: (not (blocked and f[1] == 3), f[:2]))
    counters[("improving_exchanges", "pair_waits", "alg7_resolved", "holds")[order]] += 1
    if order in (1, 3):
        counters["waits"] += best.waits_i + best.waits_k
    return best, exchanged


def tally(out, counters: dict) -> None:
    """Add one run of Algorithm 7 (``out``, a :class:`.pairwise.PairOutcome`) to the counters."""
    counters["alg7_calls"] += 1
    counters["gm_iterations"] += len(out.applied)
    counters["goal_exchanges"] += sum(o.swap for o in out.applied)
    counters["edge_removals"] += sum(o.modify is not None and not o.wait for o in out.applied)
    counters["waits"] += out.waits_i + out.waits_k
