"""Digests of many plans, to compare two source trees plan by plan (assignment and paths).

    PYTHONPATH=TREE .venv/bin/python experiments/same_plans.py --out before.json
    .venv/bin/python experiments/same_plans.py --out after.json
    .venv/bin/python experiments/same_plans.py --compare before.json after.json

The plans: mdta+gm under "stay" with waits on the seven shared MovingAI cases of the Peers
section (random distinct starts and goals, seed 0, ``bench_scale.random_agents``) with the
objectives sum, makespan (default slack) and makespan with slack 0; and 40 seeded grids
(``tests/cases.py``'s ``random_instance`` on 6x6 and 7x7 grids) with mdta, mdta+gm under
both semantics (with waits under "stay"), mdta+gm with the makespan objective, and mdta+st.
With ``--more``, also the eight further cases of ``bench_peers.TARGET_CASES`` (the fifteen
cases of the Peers section), objectives sum and makespan: the 10,000-robot warehouse and
random-32-32-10 N = 100 from their scenarios, the others from random draws as above
(warehouse-10-20-10-2-1 N = 2,000 under the makespan objective only: under sum its graph
modification runs for minutes).  Each plan becomes a SHA-256 of its assignment and paths,
with its status, sum of costs and makespan; ``--compare`` lists the plans that differ.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(1, os.path.join(HERE, "..", "tests"))
SHARED = "/work/shared/maps"
CASES = (("room-32-32-4", 100), ("random-32-32-10", 400), ("maze-32-32-2", 100),
         ("empty-32-32", 400), ("random-64-64-10", 1000), ("warehouse-10-20-10-2-1", 1000),
         ("den520d", 2000))
MAPS = os.path.join(HERE, "maps")
MORE = (("warehouse-20-40-10-2-2", 10000, "warehouse-20-40-10-2-2-10000agents-1.scen"),
        ("empty-32-32", 100, None), ("random-32-32-10", 100, "random-32-32-10-random-1.scen"),
        ("room-32-32-4", 200, None), ("maze-32-32-2", 200, None),
        ("random-64-64-10", 2000, None), ("warehouse-10-20-10-2-1", 2000, None),
        ("den520d", 1000, None))


def digest(plan) -> dict:
    blob = json.dumps([list(plan.assignment), [list(p) for p in plan.paths]]).encode()
    return {"sha": hashlib.sha256(blob).hexdigest()[:16], "status": str(plan.status),
            "soc": plan.extras["sum_of_costs"], "makespan": plan.extras["makespan"]}


def map_path(name: str) -> str:
    for d in (MAPS, SHARED):
        if os.path.exists(os.path.join(d, f"{name}.map")):
            return os.path.join(d, f"{name}.map")
    raise SystemExit(f"same_plans: no map {name}")


def plans(more: bool = False):
    """``(name, plan)`` for every plan of the module docstring."""
    from bench_scale import random_agents
    from cases import random_instance

    from jaxmrta import make_instance, solve
    from jaxmrta.inputs.roadmap import grid

    try:
        from jaxmrta.inputs.gridmap import from_movingai
    except ImportError:  # a tree from before the MovingAI reader left roadmap.py
        from jaxmrta.inputs.roadmap import from_movingai

    for name, N in CASES:
        rm = from_movingai(map_path(name))
        inst = make_instance(rm, *random_agents(rm, N, 0))
        for label, opts in (("sum", {}), ("makespan", {"objective": "makespan"}),
                            ("makespan0", {"objective": "makespan", "slack": 0})):
            yield (f"{name}:{N}:{label}",
                   solve(inst, "mdta+gm", semantics="stay", allow_wait=True, **opts))
    for name, N, scen in MORE if more else ():
        from jaxmrta import read_scenario
        from jaxmrta.inputs.gridmap import read_movingai

        rm = from_movingai(map_path(name))
        agents = (read_scenario(os.path.join(MAPS, scen), read_movingai(map_path(name)), N) if scen
                  else random_agents(rm, N, 0))
        inst = make_instance(rm, *agents)
        for label, opts in (("sum", {}), ("makespan", {"objective": "makespan"})):
            if label == "sum" and (name, N) == ("warehouse-10-20-10-2-1", 2000):
                continue
            yield (f"{name}:{N}:{label}",
                   solve(inst, "mdta+gm", semantics="stay", allow_wait=True, **opts))
    for seed in range(40):
        rm = grid(6, 6) if seed % 2 else grid(7, 7)
        inst = random_instance(rm, 6 + seed % 10, seed, disjoint=True)
        runs = (("mdta", "vanish", {}), ("mdta+gm", "vanish", {}),
                ("mdta+gm", "stay", {"allow_wait": True}),
                ("mdta+gm", "stay", {"allow_wait": True, "objective": "makespan"}),
                ("mdta+st", "stay", {}))
        for method, semantics, opts in runs:
            tag = "/".join(f"{k}={v}" for k, v in opts.items())
            yield (f"grid{seed}:{method}:{semantics}:{tag}",
                   solve(inst, method, semantics=semantics, **opts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out")
    ap.add_argument("--compare", nargs=2)
    ap.add_argument("--more", action="store_true", help="the eight further peers cases too")
    a = ap.parse_args()
    if a.compare:
        old, new = (json.load(open(p)) for p in a.compare)
        differ = [k for k in old if old[k] != new.get(k)]
        for k in differ:
            print(f"{k}: {old[k]} -> {new.get(k)}")
        print(f"{len(old) - len(differ)} of {len(old)} plans identical")
        return
    out = {name: digest(plan) for name, plan in plans(a.more)}
    with open(a.out, "w") as f:
        json.dump(out, f, indent=1)
    print(f"{len(out)} plans -> {a.out}")


if __name__ == "__main__":
    main()
