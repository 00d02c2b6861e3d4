"""TSWAP: target swapping for unlabeled path finding with waits (Okumura and Défago, "Solving
simultaneously target assignment and path planning efficiently with time-independent
execution", ICAPS 2022 / Artificial Intelligence 2023, 103946), the complete layer of
:func:`jaxmrta.paths.waiting.plan_with_waits`.

TSWAP keeps one target per robot (a permutation, changed only by exchanges) and repeats, per
time step: (a) for each robot ``i`` not on its target, let ``u`` be the next vertex of its
canonical shortest path; if ``u`` holds a robot ``j`` on its own target, exchange their
targets; else if the robots ``i = a_0 -> a_1 -> ... -> a_{m-1} -> a_0``, each wanting the next
one's vertex, form a cycle (a deadlock), rotate the targets backward along it:
``a_{l+1}`` takes ``a_l``'s target; (b) each robot in turn moves to its next vertex if that
vertex is empty at that moment.  Moves into empty vertices, one robot at a time, never put two
robots on one vertex and never swap two (so Definition 1 holds under ``"stay"``, hence under
``"vanish"``).  With ``Phi = sum_i d(v_i, g_i)``: a move lowers ``Phi`` by one, an exchange with
a parked robot keeps it, a rotation of ``m`` robots lowers it by ``m``.  Okumura and Défago
prove TSWAP complete for any initial target assignment on connected graphs (every robot
reaches a target in finitely many steps); this implementation keeps their target-swap and
deadlock-rotation rules and moves only into empty vertices, and still bounds the steps
(``max_steps``), reporting failure instead of looping.

Host code only: no JAX.
"""

from __future__ import annotations

from collections.abc import Sequence

from .fields import next_vertex
from .spacetime import trim


def tswap(neighbours, starts: Sequence[int], goal_vertices: Sequence[int], phi: Sequence[int],
          dist: Sequence[Sequence[int]], *, max_steps: int | None = None,
          events: dict | None = None):
    """TSWAP (module docstring): target swapping for unlabeled path finding with waits.

    Args:
      events: if given, a dict in which the run tallies (adding to counts already there):
        ``steps`` (time steps run), ``swaps`` (target exchanges with a robot on its target),
        ``rotations`` and ``rotated`` (deadlock rotations, and their members in all),
        ``chain_hops`` (robots reached while following a chain of who-wants-whose-vertex),
        ``moves``, and ``move_notices`` (per move, the robots then on vertices adjacent to the
        vertex moved to).  The decentralized handover counts its messages from these.

    Returns:
      ``(phi, paths)`` with trailing waits trimmed, or ``None`` if the robots are not all on
      their targets after ``max_steps`` steps (default ``10 V N + V``; ``0`` checks the
      starts only).
    """
    N, V = len(starts), len(neighbours)
    pos = [int(s) for s in starts]
    tgt = [int(j) for j in phi]
    where = {v: i for i, v in enumerate(pos)}
    traj = [[v] for v in pos]
    goal_vertex = [int(g) for g in goal_vertices]
    max_steps = 10 * V * N + V if max_steps is None else max_steps

    def wanted(i: int) -> int:
        return next_vertex(neighbours, dist[tgt[i]], pos[i])

    n = dict.fromkeys(("steps", "swaps", "rotations", "rotated", "chain_hops", "moves",
                       "move_notices"), 0)
    out = None
    for step in range(max_steps + 1):  # arrival is checked after the last step too
        if all(pos[i] == goal_vertex[tgt[i]] for i in range(N)):
            out = tgt, [trim(p) for p in traj]
            break
        if step == max_steps:
            break
        n["steps"] += 1
        _exchange_targets(pos, tgt, goal_vertex, where, wanted, n)
        _move(neighbours, pos, tgt, goal_vertex, where, wanted, n, events is not None)
        for i in range(N):
            traj[i].append(pos[i])
    if events is not None:
        for k, c in n.items():
            events[k] = events.get(k, 0) + c
    return out


def _exchange_targets(pos, tgt, goal_vertex, where, wanted, n: dict) -> None:
    """The first half of a TSWAP step: each robot not on its target whose next vertex holds
    a robot on its own target swaps targets with it; robots in a deadlock cycle (each wanting
    the next one's vertex) rotate their targets."""
    for i in range(len(pos)):
        if pos[i] == goal_vertex[tgt[i]]:
            continue
        j = where.get(wanted(i))
        if j is None:
            continue
        if pos[j] == goal_vertex[tgt[j]]:
            tgt[i], tgt[j] = tgt[j], tgt[i]
            n["swaps"] += 1
            continue
        cycle = _deadlock_cycle(i, pos, tgt, goal_vertex, where, wanted, n)
        if cycle is not None:  # a_{l+1} takes a_l's target
            old = [tgt[a] for a in cycle]
            for m in range(len(cycle)):
                tgt[cycle[(m + 1) % len(cycle)]] = old[m]
            n["rotations"] += 1
            n["rotated"] += len(cycle)


def _deadlock_cycle(i: int, pos, tgt, goal_vertex, where, wanted, n: dict) -> list[int] | None:
    """Follow who-wants-whose-vertex from robot ``i``: the robots of the cycle back to ``i``,
    or ``None`` when the chain ends, reaches a robot on its target, or loops elsewhere."""
    cycle, seen = [i], {i}
    while True:
        nxt = where.get(wanted(cycle[-1]))
        if nxt is not None:
            n["chain_hops"] += 1
        if nxt is None or pos[nxt] == goal_vertex[tgt[nxt]] or (nxt in seen and nxt != i):
            return None
        if nxt == i:
            return cycle
        cycle.append(nxt)
        seen.add(nxt)


def _move(neighbours, pos, tgt, goal_vertex, where, wanted, n: dict, notices: bool) -> None:
    """The second half of a TSWAP step: each robot not on its target moves to its next
    vertex when that is free (in robot order); with ``notices``, count the robots adjacent to
    each vertex moved to."""
    for i in range(len(pos)):
        if pos[i] == goal_vertex[tgt[i]]:
            continue
        u = wanted(i)
        if u not in where:
            del where[pos[i]]
            where[u] = i
            pos[i] = u
            n["moves"] += 1
            if notices:
                n["move_notices"] += sum(w in where for w in neighbours[u])
