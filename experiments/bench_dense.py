"""The makespan objective on the fifteen cases of ``bench_peers.TARGET_CASES`` and the
10,000-robot warehouse from its second scenario: before / after, one case per process.

    .venv/bin/python experiments/bench_dense.py [--before TREE] [--cases TAG ...] [--out FILE]

Each case is ``bench_peers``'s own instance (its random draw with seed 0, or the first ``N``
agents of the scenario), written once as instance JSON under ``experiments/peers/build/dense/``.
Each run is the process ``jaxmrta solve INSTANCE --method mdta+gm --semantics stay
--allow-wait --objective makespan`` (the default slack) with the package of a tree
(``--before``: a source tree put first on ``PYTHONPATH``, such as a ``git archive`` of an
older commit with its ``_bfs`` extension built, run just before this checkout on the same
case).  Printed per run: SoC/LB (``LB`` the plan's ``lower_bound``), the makespan, ``b`` (the
plan's ``makespan_lower_bound``), the limit ``max(b + 2, ceil(1.1 b))``, whether both
targets hold (SoC/LB <= 1.05 and the makespan within the limit) for a plan that passes
``jaxmrta.check_plan``, the solve (the plan's ``total_time``: tables and method), the whole
process, and the load average (1 min) before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
ROOT = os.path.dirname(HERE)
BUILD = os.path.join(HERE, "peers", "build", "dense")
SCEN_2 = ("warehouse-20-40-10-2-2", 10000, "warehouse-20-40-10-2-2-10000agents-2.scen", 10)

def tag(case) -> str:
    name, n, scen, _ = case
    return f"{name}-{n}" + ("-scen2" if scen and scen.endswith("-2.scen") else "")


def instance(case) -> str:
    """The case's instance JSON, drawn as ``bench_peers.make_case`` draws it."""
    import bench_peers as bp

    path = os.path.join(BUILD, f"{tag(case)}.json")
    if os.path.exists(path):
        return path
    os.makedirs(BUILD, exist_ok=True)
    name, n, scen, _ = case
    map_path = bp.find_map(name)
    if scen:
        scen_path = os.path.join(HERE, "maps", scen)
    else:
        free = bp.read_map(map_path)
        graph, cells, _ = bp.grid_graph(free)
        starts, goals = bp.random_cells(graph, n, 0)
        scen_path = os.path.join(BUILD, f"{tag(case)}.scen")
        bp.write_scen(scen_path, map_path, free, cells, starts, goals, [0] * n)
    subprocess.run([sys.executable, "-m", "jaxmrta", "instance", "--roadmap",
                    f"movingai:{map_path}", "--scen", scen_path, "--robots", str(n), "-o", path],
                   check=True, env=dict(os.environ, PYTHONPATH=ROOT))
    return path


def run(path: str, tree: str) -> dict:
    """``jaxmrta solve`` of the instance at ``path`` with the package of ``tree``, a whole
    process (started outside any checkout: ``-m`` reads the working directory first), and
    its plan's figures, checked by this checkout's ``jaxmrta.check_plan``."""
    import jaxmrta
    from jaxmrta.inputs.instance import load_instance

    with tempfile.TemporaryDirectory(prefix="bench_dense-") as tmp:
        plan_path = os.path.join(tmp, "plan.json")
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "jaxmrta", "solve", path, "--method",
                              "mdta+gm", "--semantics", "stay", "--allow-wait", "--objective",
                              "makespan", "-o", plan_path], capture_output=True, text=True,
                             cwd=tmp, env=dict(os.environ, PYTHONPATH=tree))
        wall = time.perf_counter() - t0
        load1 = os.getloadavg()[0]
        if out.returncode:
            return {"status": f"exit {out.returncode}: {out.stderr.strip()[-200:]}"}
        with open(plan_path) as f:
            plan = json.load(f)
    ok, _ = jaxmrta.check_plan(load_instance(path), plan)
    st, b = plan["stats"], plan["makespan_lower_bound"]
    return dict(status=plan["status"], valid=ok, soc_lb=plan["sum_of_costs"] / plan["lower_bound"],
                makespan=plan["makespan"], b=b, limit=max(b + 2, -(-11 * b // 10)),
                solve_s=st["total_time"], process_s=wall,
                shorten=[st.get("shorten_iterations"), st.get("shorten_accepted")],
                replans=st.get("space_time_replans"), fallback=st.get("fallback"),
                load=[load0, load1])


def row(name: str, r: dict) -> str:
    if "soc_lb" not in r:
        return f"| {name} | {r['status']} | | | | | | | | |"
    met = r["valid"] and r["soc_lb"] <= 1.05 and r["makespan"] <= r["limit"]
    return (f"| {name} | {r['soc_lb']:.3f} | {r['makespan']} | {r['b']} | {r['limit']} | "
            f"{'yes' if met else 'no'} | {'yes' if r['valid'] else 'NO'} | {r['solve_s']:.2f} | "
            f"{r['process_s']:.2f} | {r['load'][0]:.1f}-{r['load'][1]:.1f} |")


def main() -> None:
    import bench_peers as bp

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--before", help="a source tree to run before this one on every case")
    ap.add_argument("--cases", nargs="*", help="only these tags (e.g. den520d-1000)")
    ap.add_argument("--out", help="append every record as a JSON line")
    a = ap.parse_args()
    cases = [c for c in (*bp.TARGET_CASES, SCEN_2) if not a.cases or tag(c) in a.cases]
    trees = ([("before", a.before)] if a.before else []) + [("after", ROOT)]
    print("| case | tree | SoC/LB | makespan | b | limit | both met | valid | solve s | "
          "process s | load |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for case in cases:
        path = instance(case)
        for label, tree in trees:
            r = run(path, tree)
            if a.out:
                with open(a.out, "a") as f:
                    f.write(json.dumps(dict(case=tag(case), tree=label, **r)) + "\n")
            print(row(f"{tag(case)} | {label}", r), flush=True)


if __name__ == "__main__":
    main()
