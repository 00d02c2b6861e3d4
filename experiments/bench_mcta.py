"""Benchmark: MCTA formulations on HiGHS, build and solve times, in one run.

    python experiments/bench_mcta.py [--instances 20] [--incidence-instances 2]

For each size, (10x10, N = 30) and (13x13, N = 40), the same random deployments (seed 0,
trials 0..B-1, goals disjoint from starts as in Figure 6.3(a), "vanish" semantics) are solved
by every formulation.  The table gives median and quartiles of the build time (arrays and
passModel), the HiGHS solve time and the whole call, and the ratio of the thesis's (4.25)
("adjacency") median to each formulation's, measured in this run.  Every exact formulation's
(collisions, distance) is compared with the adjacency formulation's on each instance.

The incidence form (4.12) takes tens of seconds per instance at N = 30, so by default it runs on
the first two instances only, with a time limit; the product form (4.31) is refused above
``PRODUCT_MAX_N`` robots and is listed as such.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

import jaxmrta
from jaxmrta.assign import solve_mcta, solve_mdta
from jaxmrta.assign.hungarian import count_conflicts
from jaxmrta.assign.mcta import PRODUCT_MAX_N
from jaxmrta.study import stats

SIZES = ((10, 30), (13, 40))
ORDER = ("lazy", "lazy-cliques", "adjacency", "incidence", "product", "conflict-free")


def quartiles(x) -> str:
    q = stats.quartiles(x)
    if q is None:
        return "-"
    q1, q2, q3 = q
    return f"{q2:.4f} [{q1:.4f}, {q3:.4f}]"


def run(instances: int, incidence_instances: int, incidence_limit: float, seed: int):
    import os

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}, highspy via HiGHS")
    for side, N in SIZES:
        rm = jaxmrta.grid(side, side)
        S, G = jaxmrta.sample_deployments(seed, rm, N, instances)
        ev = jaxmrta.evaluate(rm, S, G).to_numpy()
        rows = {f: {"build": [], "solve": [], "total": [], "status": [], "opt": []}
                for f in ORDER}
        mdta_h = []
        for b in range(instances):
            D, A = ev.D[b], ev.A[b]
            mdta_h.append(count_conflicts(A, solve_mdta(D)))
            for f in ORDER:
                if f == "product" and N > PRODUCT_MAX_N:
                    continue
                limit = None
                if f == "incidence":
                    if b >= incidence_instances:
                        continue
                    limit = incidence_limit
                t0 = time.perf_counter()
                r = solve_mcta(D, A, formulation=f, time_limit=limit, paths=ev.paths[b])
                total = time.perf_counter() - t0
                row = rows[f]
                row["build"].append(r.build_time)
                row["solve"].append(r.solve_time)
                row["total"].append(total)
                row["status"].append(r.outcome)
                row["opt"].append((r.collisions, r.total))
        ref = np.median(rows["adjacency"]["total"])
        adj_opt = rows["adjacency"]["opt"]
        print(f"\n### {side}x{side} grid, N = {N}: {instances} instances "
              f"(MDTA collision-free in {sum(h == 0 for h in mdta_h)}, "
              f"median MDTA collisions {np.median(mdta_h):.0f})\n")
        print("| formulation | n | build s, median [q1, q3] | solve s, median [q1, q3] | "
              "total s, median [q1, q3] | adjacency / this (median) | statuses | "
              "same optimum as (4.25) |")
        print("|---|---|---|---|---|---|---|---|")
        for f in ORDER:
            row = rows[f]
            n = len(row["total"])
            if n == 0:
                print(f"| {f} | 0 | refused: N = {N} > {PRODUCT_MAX_N} (N^4 binaries) "
                      "| | | | | |")
                continue
            med = np.median(row["total"])
            statuses = ", ".join(f"{s} {row['status'].count(s)}"
                                 for s in sorted(set(row["status"])))
            if f == "conflict-free":
                same = "n/a (no collision allowed)"
            else:
                ok = [row["opt"][b] == adj_opt[b] for b in range(n)
                      if row["status"][b] == "optimal"]
                same = f"{sum(ok)}/{len(ok)} optimal solves"
            print(f"| {f} | {n} | {quartiles(row['build'])} | {quartiles(row['solve'])} | "
                  f"{quartiles(row['total'])} | {ref / med:.1f}x | {statuses} | {same} |")
        lazy = np.asarray(rows["lazy"]["total"])
        adj = np.asarray(rows["adjacency"]["total"])
        print(f"\nper-instance ratio adjacency/lazy: median {np.median(adj / lazy):.1f}x, "
              f"min {np.min(adj / lazy):.1f}x")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--instances", type=int, default=20)
    p.add_argument("--incidence-instances", type=int, default=2)
    p.add_argument("--incidence-time-limit", type=float, default=10.0)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    run(args.instances, args.incidence_instances, args.incidence_time_limit, args.seed)


if __name__ == "__main__":
    main()
