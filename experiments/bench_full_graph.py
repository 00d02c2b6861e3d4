"""The full conflict graph and the full-graph MCTA programs: peak memory (each case in a fresh
process, peak RSS from ``ru_maxrss``) and how a call holds its time limit.

``evaluate``: one deployment's kernels (distances, trajectories, packed conflict graph) on a
MovingAI map, the RSS after importing and loading against the peak after ``evaluate``.
``--tree DIR`` runs the same against another checkout (a baseline), in the same run.

``formulations``: ``solve(inst, "mcta", formulation=F, time_limit=S)`` for the full-graph
formulations with :data:`jaxmrta.assign.mcta.FULL_PROGRAM_NONZEROS` raised so that every
program is built; prints each program's nonzeros (counted before it is built), the peak RSS,
the bytes a nonzero above the ``"lazy-cliques"`` run's peak, and whether the default budget
refuses it.

``limits``: in one process per tree, ``solve(inst, "mcta+gm", formulation=F, time_limit=S)``
for each limit and formulation, one after another: the seconds until the call returned, and
until the work it abandoned at its deadline had ended too (the next call starts then).
``--tree DIR`` runs another checkout first.

    .venv/bin/python experiments/bench_full_graph.py evaluate --robots 100 150 200 [--tree DIR]
    .venv/bin/python experiments/bench_full_graph.py formulations --robots 100 150 [--formulations F ...]
    .venv/bin/python experiments/bench_full_graph.py limits --robots 100 --limits 1 2 3 5 [--tree DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

#: What every child starts with: the map, the deployment of ``seed`` (``argv[1:4]``).
DEPLOYMENT = r"""
import json, resource, sys, time
import numpy as np
import jaxmrta as jm
where, N, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
rm = jm.from_movingai(where)
v = np.random.default_rng(seed).permutation(rm.n_vertices)
inst = jm.make_instance(rm, v[:N].tolist(), v[N:2 * N].tolist())
"""

EVALUATE = DEPLOYMENT + r"""
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
t0 = time.perf_counter()
ev = jm.evaluation.evaluate(rm, inst.starts, inst.goals)
wall = time.perf_counter() - t0
print(json.dumps(dict(before=before, wall=wall, edges=int(np.bitwise_count(np.asarray(ev.bits)).sum()) // 2,
                      rss=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20)))
"""

SOLVE = DEPLOYMENT + r"""
import jaxmrta.assign.mcta as mcta
formulation, limit = sys.argv[4], float(sys.argv[5])
budget = mcta.FULL_PROGRAM_NONZEROS
mcta.FULL_PROGRAM_NONZEROS = 10**15
counted = []
real = mcta.program_nonzeros
mcta.program_nonzeros = lambda *a: counted.append(real(*a)) or counted[-1]
t0 = time.perf_counter()
plan = jm.solve(inst, "mcta", formulation=formulation, time_limit=limit)
wall = time.perf_counter() - t0
print(json.dumps(dict(wall=wall, status=plan.status, nonzeros=counted[-1] if counted else 0,
                      refused=bool(counted) and counted[-1] > budget,
                      rss=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20)))
"""

LIMITS = DEPLOYMENT + r"""
from jaxmrta import deadline
limits, formulations = json.loads(sys.argv[4]), json.loads(sys.argv[5])
jm.solve(inst, "mdta", time_limit=60)
rows = []
for limit in limits:
    for formulation in formulations:
        t0 = time.perf_counter()
        plan = jm.solve(inst, "mcta+gm", formulation=formulation, time_limit=limit)
        call = time.perf_counter() - t0
        while deadline.pending():
            time.sleep(0.02)
        rows.append(dict(limit=limit, formulation=formulation, call=call,
                         idle=time.perf_counter() - t0, status=plan.status))
print(json.dumps(rows))
"""


def _run(child: str, args: list, tree: str | None = None) -> dict | str:
    env = dict(os.environ)
    if tree:
        env["PYTHONPATH"] = os.path.abspath(tree)
    out = subprocess.run([sys.executable, "-c", child, *map(str, args)], capture_output=True,
                         text=True, timeout=1800, env=env, cwd=tree or None)
    if out.returncode:
        lines = out.stderr.strip().splitlines()
        return f"failed (exit {out.returncode}): {lines[-1] if lines else 'killed'}"
    return json.loads(out.stdout.strip().splitlines()[-1])


def evaluate(args) -> None:
    print("| tree | N | conflict edges | RSS before GB | peak RSS GB | evaluate s |")
    print("|---|---|---|---|---|---|")
    for tree in ([args.tree] if args.tree else []) + [None]:
        name = tree or "this checkout"
        for N in args.robots:
            r = _run(EVALUATE, [args.map, N, args.seed], tree)
            if isinstance(r, str):
                print(f"| {name} | {N} | {r} |", flush=True)
                continue
            print(f"| {name} | {N} | {r['edges']:,} | {r['before']:.2f} | {r['rss']:.2f} | "
                  f"{r['wall']:.1f} |", flush=True)


def formulations(args) -> None:
    print("| N | formulation | nonzeros | refused by default | status | solve s | peak RSS GB | "
          "bytes a nonzero above lazy-cliques |")
    print("|---|---|---|---|---|---|---|---|")
    for N in args.robots:
        base = _run(SOLVE, [args.map, N, args.seed, "lazy-cliques", args.time_limit])
        for formulation in ["lazy-cliques", *args.formulations]:
            r = base if formulation == "lazy-cliques" else _run(
                SOLVE, [args.map, N, args.seed, formulation, args.time_limit])
            if isinstance(r, str):
                print(f"| {N} | {formulation} | {r} |", flush=True)
                continue
            per = ("" if not r["nonzeros"] or isinstance(base, str)
                   else f"{(r['rss'] - base['rss']) * 2**30 / r['nonzeros']:.0f}")
            print(f"| {N} | {formulation} | {r['nonzeros']:,} | {r['refused']} | {r['status']} | "
                  f"{r['wall']:.1f} | {r['rss']:.2f} | {per} |", flush=True)


def limits(args) -> None:
    print("| tree | limit s | formulation | call s | over the limit s | until its work ended s | status |")
    print("|---|---|---|---|---|---|---|")
    for tree in ([args.tree] if args.tree else []) + [None]:
        name = tree or "this checkout"
        rows = _run(LIMITS, [args.map, args.robots[0], args.seed, json.dumps(args.limits),
                             json.dumps(args.formulations)], tree)
        if isinstance(rows, str):
            print(f"| {name} | {rows} |", flush=True)
            continue
        for r in rows:
            print(f"| {name} | {r['limit']:g} | {r['formulation']} | {r['call']:.2f} | "
                  f"{r['call'] - r['limit']:+.2f} | {r['idle']:.2f} | {r['status']} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("part", choices=["evaluate", "formulations", "limits"])
    ap.add_argument("--robots", type=int, nargs="+", default=[100, 150])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--map", default="/work/shared/maps/room-32-32-4.map")
    ap.add_argument("--time-limit", type=float, default=20.0)
    ap.add_argument("--limits", type=float, nargs="+", default=[1, 2, 3, 5], help="for limits")
    ap.add_argument("--formulations", nargs="+", default=["adjacency", "incidence", "conflict-free"],
                    help="full-graph formulations to build (incidence at N = 150 holds about 22 GB)")
    ap.add_argument("--tree", help="another checkout to measure first (evaluate, limits)")
    args = ap.parse_args()
    {"evaluate": evaluate, "formulations": formulations, "limits": limits}[args.part](args)


if __name__ == "__main__":
    main()
