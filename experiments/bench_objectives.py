"""The assignment objectives at scale: each step of ``jaxmrta.assign.objectives`` timed on
one random instance per (map, N), with the peak resident memory of the step.

    .venv/bin/python experiments/bench_objectives.py [--cases MAP:N ...] [--out rows.jsonl]

Instances as in ``bench_scale.py``: ``N`` distinct random starts and ``N`` distinct random
goals in the largest connected component, numpy seed 0.  ``D`` (``int32[N, N]``) comes from
``distances_from_goals`` in blocks of 500 goals (never an ``N x V`` table of all goals at
once) and is built before any step is timed.  Each step runs in a child process of its own
(``D`` read from a ``.npy`` file, memory-mapped, so the child's peak is the step's own:
``VmHWM`` after ``/proc/self/clear_refs``, less the resident size before the step):

* ``b``: :func:`bottleneck` (the plan's ``makespan_lower_bound``);
* ``makespan s=0``, ``makespan s=2``: :func:`bottleneck_assignment` (``b`` included);
* ``sum``: :func:`jaxmrta.assign.hungarian.solve_mdta`, scipy's dense Hungarian (the plan's
  ``lower_bound`` under either objective);
* ``assign(sum)``, ``assign(makespan)``: all that a plan's assignment costs, both bounds
  included (:func:`assign`).

The table reports each step's seconds, peak GB, and the assignment's total and longest
distance (``sum/LB``: the total over the Hungarian's).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
CASES = ("warehouse-10-20-10-2-1:1000", "den520d:2000", "warehouse-10-20-10-2-1:5000",
         "den520d:5000", "warehouse-20-40-10-2-2:10000")
STEPS = ("sum", "b", "makespan s=0", "makespan s=2", "assign(sum)", "assign(makespan)")


def build_D(name: str, n: int, path: str) -> None:
    from bench_scale import MAPS, random_agents

    from jaxmrta.inputs.gridmap import from_movingai
    from jaxmrta.paths.graphs import distances_from_goals

    R = from_movingai(os.path.join(MAPS, f"{name}.map"))
    starts, goals = random_agents(R, n, 0)
    D = np.lib.format.open_memmap(path, mode="w+", dtype=np.int32, shape=(n, n))
    for a in range(0, n, 500):
        D[:, a:a + 500] = distances_from_goals(R, goals[a:a + 500])[:, starts].T
    D.flush()


def _rss_gb(field: str) -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field):
                return int(line.split()[1]) / 1e6
    return float("nan")


def child(path: str, step: str) -> dict:
    from jaxmrta.assign.hungarian import solve_mdta
    from jaxmrta.assign.objectives import assign, bottleneck, bottleneck_assignment

    D = np.load(path, mmap_mode="r")
    D = np.array(D)  # resident before the step
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
    base = _rss_gb("VmRSS:")
    t0 = time.perf_counter()
    phi, b = None, None
    if step == "b":
        b = bottleneck(D)
    elif step.startswith("makespan"):
        phi = bottleneck_assignment(D, int(step[-1]))
    elif step == "sum":
        phi = solve_mdta(D)
    else:
        a = assign(D, step[7:-1])
        phi, b = a.phi, a.makespan_lower_bound
    seconds = time.perf_counter() - t0
    out = {"step": step, "seconds": seconds, "peak_gb": _rss_gb("VmHWM:") - base, "b": b}
    if phi is not None:
        d = D[np.arange(len(phi)), phi]
        out.update(total=int(d.sum()), longest=int(d.max()))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), metavar="MAP:N")
    ap.add_argument("--steps", nargs="+", default=list(STEPS))
    ap.add_argument("--out", help="also write the rows as JSON lines")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(*args.child)))
        return
    rows = []
    print("| case | step | seconds | peak GB | total (sum/LB) | longest | b |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases:
            name, n = case.split(":")
            path = os.path.join(tmp, "D.npy")
            t0 = time.perf_counter()
            build_D(name, int(n), path)
            print(f"<!-- {case}: D built in {time.perf_counter() - t0:.1f} s -->", flush=True)
            lb = None
            for step in args.steps:
                res = subprocess.run([sys.executable, __file__, "--child", path, step],
                                     capture_output=True, text=True, check=True)
                r = dict(json.loads(res.stdout.splitlines()[-1]), case=case)
                rows.append(r)
                lb = r["total"] if step == "sum" else lb
                ratio = f" ({r['total'] / lb:.3f})" if lb and "total" in r else ""
                print(f"| {case} | {step} | {r['seconds']:.2f} | {r['peak_gb']:.2f} | "
                      f"{r.get('total', '')}{ratio} | {r.get('longest', '')} | "
                      f"{'' if r['b'] is None else r['b']} |", flush=True)
    if args.out:
        with open(args.out, "w") as f:
            f.writelines(json.dumps(r) + "\n" for r in rows)


if __name__ == "__main__":
    main()
