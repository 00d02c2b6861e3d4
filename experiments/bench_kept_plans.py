"""What a kept plan costs in a study store (``keep_plans = true``): bytes and time of
:func:`jaxmrta.study.plans.pack` against the plan JSON, plain and zlib-compressed.

    python experiments/bench_kept_plans.py [--map PATH] [--robots 100 400 1000]

The paths are shortest paths (networkx) between random distinct starts and goals of the map,
the shape of a centralized method's plan; the plan is built directly (no collisions listed),
as a collision-free plan stores them.  Prints one line per N with the ratios of one run.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import zlib

import networkx as nx
import numpy as np

from jaxmrta.inputs.gridmap import read_movingai
from jaxmrta.plan import Plan
from jaxmrta.study.plans import pack, unpack

HERE = os.path.dirname(os.path.abspath(__file__))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map", default=os.path.join(HERE, "maps", "warehouse-10-20-10-2-1.map"))
    ap.add_argument("--robots", type=int, nargs="+", default=[100, 400, 1000])
    args = ap.parse_args(argv)
    rm = read_movingai(args.map).roadmap
    g = nx.Graph()
    g.add_edges_from(rm.edges.tolist())
    print(f"{os.path.basename(args.map)}: {rm.n_vertices} vertices; load {os.getloadavg()[0]:.1f}")
    print("| N | mean path | plan JSON [KB] | JSON+zlib [KB] | packed [KB] | JSON+zlib / packed "
          "| pack [ms] | unpack [ms] |")
    print("|---|---|---|---|---|---|---|---|")
    rng = np.random.default_rng(0)
    pack(Plan(method="mdta", semantics="stay", assignment=(0,), paths=((0,),), total_distance=0,
              collisions=(), lower_bound=0), rm)  # imports outside the timings
    for N in args.robots:
        starts = rng.choice(rm.n_vertices, N, replace=False)
        goals = rng.choice(rm.n_vertices, N, replace=False)
        paths = tuple(tuple(nx.shortest_path(g, int(s), int(t))) for s, t in zip(starts, goals, strict=True))
        total = sum(len(p) - 1 for p in paths)
        plan = Plan(method="mdta+st", semantics="stay", assignment=tuple(range(N)), paths=paths,
                    total_distance=total, collisions=(), lower_bound=total, allow_wait=True,
                    extras={"sum_of_costs": total, "makespan": max(len(p) - 1 for p in paths)},
                    makespan_lower_bound=1)
        data = plan.to_json()
        data.pop("stats")
        text = json.dumps(data).encode()
        packs, unpacks = [], []
        for _ in range(3):  # the median of three
            t0 = time.perf_counter()
            blob = pack(plan, rm)
            t1 = time.perf_counter()
            _, back = unpack(blob)
            packs.append(t1 - t0)
            unpacks.append(time.perf_counter() - t1)
        assert back == data
        z = len(zlib.compress(text, 9))
        print(f"| {N} | {total / N + 1:.1f} | {len(text) / 1e3:.1f} | {z / 1e3:.1f} | "
              f"{len(blob) / 1e3:.1f} | {z / len(blob):.1f}x | {np.median(packs) * 1e3:.1f} | "
              f"{np.median(unpacks) * 1e3:.1f} |")


if __name__ == "__main__":
    main()
