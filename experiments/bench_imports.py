"""The start-up share of small ``jaxmrta solve`` processes: the whole process against the
solve it runs (the plan's ``total_time``: tables and method), per source tree, interleaved.

    .venv/bin/python experiments/bench_imports.py [--rounds 3] [--tree NAME=PYTHONPATH ...]

Instances: the small cases of the Peers section (room-32-32-4 N = 100 and 200, maze-32-32-2
N = 100 and 200, empty-32-32 N = 100 and 400, random-32-32-10 N = 400; distinct random starts
and goals, seed 0, ``bench_scale.random_agents``), each written once as instance JSON.  Every
round runs ``jaxmrta solve --method mdta+gm --semantics stay --allow-wait`` on each with each
tree (``--tree`` puts a checkout first on ``PYTHONPATH``; the children run outside this
checkout).  Printed: per tree and case the median whole process (wall), the median solve
(``total_time``), and the share of the process outside the solve (start-up: interpreter,
imports, reading the instance, writing the plan), with the load average before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from bench_10k import load, timed  # noqa: E402

CASES = (("room-32-32-4", 100), ("room-32-32-4", 200), ("maze-32-32-2", 100),
         ("maze-32-32-2", 200), ("empty-32-32", 100), ("empty-32-32", 400),
         ("random-32-32-10", 400))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--tree", action="append", default=[], metavar="NAME=PYTHONPATH")
    a = ap.parse_args(argv)
    from bench_peers import find_map
    from bench_scale import random_agents

    from jaxmrta import make_instance
    from jaxmrta.inputs.gridmap import from_movingai

    out = tempfile.mkdtemp(prefix="bench_imports-")
    files = {}
    for name, n in CASES:
        rm = from_movingai(find_map(name))
        path = os.path.join(out, f"{name}-{n}.json")
        with open(path, "w") as f:
            json.dump(make_instance(rm, *random_agents(rm, n, 0)).to_json(), f)
        files[(name, n)] = path
    trees = [("this", None)] + [tuple(t.split("=", 1)) for t in a.tree]
    runs: dict = {}
    first = load()
    for _ in range(a.rounds):
        for key, path in files.items():
            for tree, pp in trees:
                env = dict(os.environ)
                if pp:
                    env["PYTHONPATH"] = pp + os.pathsep + env.get("PYTHONPATH", "")
                plan = os.path.join(out, "plan.json")
                r = timed([sys.executable, "-m", "jaxmrta", "solve", path, "--method", "mdta+gm",
                           "--semantics", "stay", "--allow-wait", "-o", plan], env, cwd=out)
                with open(plan) as f:
                    st = json.load(f)["stats"]
                runs.setdefault((tree, key), []).append((r["wall"], st["total_time"]))
    print(f"load {first} -> {load()}, {a.rounds} rounds\n")
    print("| case | tree | process s (median) | solve s (median) | start-up share |")
    print("|---|---|---|---|---|")
    for (tree, (name, n)), rs in sorted(runs.items(), key=lambda x: (x[0][1], x[0][0])):
        w = statistics.median(r[0] for r in rs)
        s = statistics.median(r[1] for r in rs)
        print(f"| {name} N = {n} | {tree} | {w:.2f} | {s:.3f} | {1 - s / w:.0%} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
