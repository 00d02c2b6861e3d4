"""Where the relay execution loses against LB: the excess of its plan split into the
assignment's distance and the waits, the waits by step and by cause, and how many of them a
different choice of which robot yields at a merge could have saved (in hindsight).

    .venv/bin/python experiments/bench_room_waits.py [--case room-32-32-4:400] [--seeds 0 1 ...]
        [--assignment auction|optimal|balanced]

Instances and ``R_com`` as ``bench_decentral.py``. Per seed the auction runs once
(``jaxmrta.methods.decentralized.initial_assignment``: the distance bids, ``epsilon = 1``)
and the execution is simulated from its assignment under ``resolution="relay"``
(``jaxmrta.decentral.simulate``): the stages of ``dec-auction+relay`` before its balanced
auction (``experiments/DECENTRAL.md``, "room-32-32-4 at N = 400, every seed").
``--assignment optimal`` simulates it from the Hungarian assignment instead
(``scipy.optimize.linear_sum_assignment`` on the distances: what an exact auction would hand
over), ``balanced`` from the Hungarian assignment of ``D + 1e-4 D^1.5``: an optimal one (on
these instances) whose ties go to the assignment with the shorter moves (the convex term's
sum is below 1 here, so it only breaks ties).

Columns: SoC/LB; ``LB``; ``assign``: the final assignment's distance less LB; ``waits``: the
sum of costs less that distance (every realized step that is not a move; no run here makes a
detour); waits at ``t = 0``, ``1`` and later; by cause, from the realized trajectories, for a
robot that stays on ``u`` at ``t`` with ``v`` its next vertex: ``entered`` (another robot
enters ``v`` at ``t + 1``: a merge), ``queued`` (the robot on ``v`` stays there: it waits
itself), ``free`` (nobody is on ``v`` at ``t + 1``); ``pushed``: of all, the waits before
their first move of robots that start on their initial goal and are sent on by an exchange;
``swap``: the hindsight bound of the yield choice, summed over the merges (``i`` waits, ``k``
enters ``v``): the robots that waited behind ``i`` that step (recursively) less the robots
that followed ``k`` into the vertex it left, where that is positive (first order: it leaves
out that the robots behind ``i`` may need ``v`` too).  Every plan is checked by
``jaxmrta.check_plan`` and the script's own Definition 1 check (``valid``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
from scipy.optimize import linear_sum_assignment

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from bench_decentral import map_path  # noqa: E402
from bench_scale import check, connecting_rcom, hungarian, random_agents  # noqa: E402


def waits_of(paths: list[list[int]]) -> list[tuple[int, int, str, int | None]]:
    """Every realized wait ``(t, i, cause, k)``: robot ``i`` stays from ``t`` to ``t + 1``;
    ``k`` the robot on its next vertex at ``t + 1`` (``None``: free)."""
    T = max(len(p) for p in paths)
    pos = np.array([[p[min(t, len(p) - 1)] for t in range(T)] for p in paths])
    out = []
    for i, p in enumerate(paths):
        for t in range(len(p) - 1):
            if p[t] != p[t + 1]:
                continue
            v = next(w for w in p[t + 1:] if w != p[t])  # trimmed: a later move exists
            there = [k for k in np.flatnonzero(pos[:, t + 1] == v) if k != i]
            k = int(there[0]) if there else None
            cause = "free" if k is None else "queued" if pos[k, t] == v else "entered"
            out.append((t, i, cause, k))
    return out


def yield_bound(paths: list[list[int]], waits) -> int:
    """The hindsight bound of the column ``swap`` (module docstring)."""
    T = max(len(p) for p in paths)
    pos = np.array([[p[min(t, len(p) - 1)] for t in range(T)] for p in paths])
    behind: dict[tuple[int, int], list[int]] = {}
    for t, i, cause, k in waits:
        if cause == "queued":
            behind.setdefault((t, k), []).append(i)

    def waited(t: int, i: int) -> int:
        return sum(1 + waited(t, j) for j in behind.get((t, i), ()))

    def followed(t: int, k: int) -> int:
        w = pos[k, t]
        movers = [j for j in np.flatnonzero(pos[:, t + 1] == w) if j != k and pos[j, t] != w]
        return sum(1 + followed(t, int(j)) for j in movers)

    return sum(max(0, waited(t, i) - followed(t, k)) for t, i, cause, k in waits
               if cause == "entered")


def run_seed(roadmap, N: int, seed: int, assignment: str = "auction") -> dict:
    from jaxmrta import check_plan, make_instance
    from jaxmrta.decentral import DecentralOptions, MessageCounter, OwnPlanning, simulate
    from jaxmrta.methods.decentralized import initial_assignment

    starts, goals = random_agents(roadmap, N, seed)
    _, lower, _ = hungarian(roadmap, starts, goals)
    rcom = connecting_rcom(roadmap, starts)
    instance = make_instance(roadmap, starts, goals)
    opts = DecentralOptions(rcom=rcom, semantics="stay", allow_wait=True, assignment="auction",
                            resolution="relay")
    host = OwnPlanning(roadmap, instance.starts, instance.goals)
    if assignment == "optimal":
        a0 = linear_sum_assignment(np.asarray(host.D, dtype=np.float64))[1]
    elif assignment == "balanced":
        D = np.asarray(host.D, dtype=np.float64)
        a0 = linear_sum_assignment(D + 1e-4 * D**1.5)[1]
    else:
        a0 = initial_assignment("mdta", instance, host, opts, MessageCounter())[0].assignment
    t0 = time.perf_counter()
    ex = simulate(instance, a0, opts, host, MessageCounter())
    wall = time.perf_counter() - t0
    paths = [list(p) for p in ex.paths]
    soc = sum(len(p) - 1 for p in paths)
    dist = int(sum(host.D[i, j] for i, j in enumerate(ex.assignment)))
    own = check(roadmap, starts, goals, list(ex.assignment), paths, "stay")
    ok, _ = check_plan(instance, {"assignment": ex.assignment.tolist(), "paths": paths}, "stay")
    waits = waits_of(paths)
    by = {c: sum(w[2] == c for w in waits) for c in ("entered", "queued", "free")}
    first = [next((t for t in range(len(p) - 1) if p[t] != p[t + 1]), len(p)) for p in paths]
    late = sum(host.D[i, a0[i]] == 0 and t < first[i] for t, i, _, _ in waits)
    return dict(seed=seed, ratio=soc / lower, lower=lower, assign=dist - lower,
                waits=soc - dist, t0=sum(w[0] == 0 for w in waits),
                t1=sum(w[0] == 1 for w in waits), later=sum(w[0] >= 2 for w in waits),
                pushed=int(late), swap=yield_bound(paths, waits), wall=wall,
                valid=own == "" and bool(ok), **by)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="room-32-32-4:400")
    ap.add_argument("--seeds", nargs="*", type=int, default=list(range(10)))
    ap.add_argument("--assignment", choices=("auction", "optimal", "balanced"),
                    default="auction", help="the assignment the execution starts from")
    args = ap.parse_args()
    from jaxmrta.inputs.gridmap import from_movingai

    name, N = args.case.split(":")
    roadmap = from_movingai(map_path(name))
    print(f"# {args.case}{'' if args.assignment == 'auction' else f' ({args.assignment} assignment)'}, load average "
          f"{os.getloadavg()}", flush=True)
    print("| seed | SoC/LB | LB | assign | waits | t = 0 | t = 1 | t >= 2 | entered | queued | "
          "free | pushed | swap | valid |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
          flush=True)
    for seed in args.seeds:
        r = run_seed(roadmap, int(N), seed, args.assignment)
        print(f"| {r['seed']} | {r['ratio']:.3f} | {r['lower']} | {r['assign']} | {r['waits']} | "
              f"{r['t0']} | {r['t1']} | {r['later']} | {r['entered']} | {r['queued']} | "
              f"{r['free']} | {r['pushed']} | {r['swap']} | {r['valid']} |", flush=True)
    print(f"# load average {os.getloadavg()}", flush=True)


if __name__ == "__main__":
    main()
