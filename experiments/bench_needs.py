"""What ``solve()`` computes for the methods that need only the chosen trajectories: time and
peak memory of one call, each case in a fresh process (peak RSS from ``ru_maxrss``).

For ``mdta``, ``mdta+gm``, ``mdta+st`` and ``mcta+gm`` (the lazy MCTA) solve() builds
goal-rooted tables (``N x V``) and runs no kernel and no conflict graph; every plan is checked
by jaxmrta.check_plan.

    .venv/bin/python experiments/bench_needs.py [--robots 200] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
import numpy as np
import jaxmrta as jm
from jaxmrta.check import check_plan
where, N, seed, method, semantics, wait = sys.argv[1:7]
N, seed, wait = int(N), int(seed), wait == "1"
rm = jm.grid(32, 32) if where == "grid" else jm.from_movingai(where)
rng = np.random.default_rng(seed)
v = rng.permutation(rm.n_vertices)
inst = jm.make_instance(rm, v[:N].tolist(), v[N:2 * N].tolist())
kw = {"allow_wait": True} if wait else {}
calls = []
real = jm.evaluation.evaluate
jm.evaluation.evaluate = lambda *a, **k: calls.append(1) or real(*a, **k)
t0 = time.perf_counter()
plan = jm.solve(inst, method, semantics=semantics, **kw)
wall = time.perf_counter() - t0
t1 = time.perf_counter()
ok, problem = check_plan(inst, plan)
check = time.perf_counter() - t1
soc = plan.extras["sum_of_costs"]
print(json.dumps(dict(wall=wall, check=check, status=plan.status, valid=ok, ratio=soc / plan.lower_bound,
      rss=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20,
      kernels=len(calls))))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--map", default="/work/shared/maps/random-32-32-10.map")
    args = ap.parse_args()
    print("| roadmap | N | method | semantics | solve s | check s | peak RSS GB | status | "
          "SoC/LB | valid | kernel evaluations |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for where in ("grid", args.map):
        for method, semantics, wait in [("mdta+gm", "stay", "1"), ("mdta+gm", "vanish", "0"),
                                        ("mdta+st", "stay", "0"), ("mdta", "stay", "0"),
                                        ("mcta+gm", "stay", "1")]:
            out = subprocess.run([sys.executable, "-c", CHILD, where, str(args.robots),
                                  str(args.seed), method, semantics, wait],
                                 capture_output=True, text=True, timeout=600)
            name = "grid 32x32" if where == "grid" else where.rsplit("/", 1)[-1]
            label = method + (" (waits)" if wait == "1" else "")
            if out.returncode:
                print(f"| {name} | {args.robots} | {label} | {semantics} | failed: "
                      f"{out.stderr.strip().splitlines()[-1]} |")
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"| {name} | {args.robots} | {label} | {semantics} | {r['wall']:.2f} | "
                  f"{r['check']:.2f} | {r['rss']:.2f} | {r['status']} | {r['ratio']:.3f} | "
                  f"{r['valid']} | {r['kernels']} |", flush=True)


if __name__ == "__main__":
    main()
