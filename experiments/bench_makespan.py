"""mdta+gm under "stay" with waits, by objective: sum of costs over its bound, makespan over
its bound, solve time and peak memory, every plan checked.

    .venv/bin/python experiments/bench_makespan.py --map den520d --robots 2000 \
        [--objective makespan] [--seed 0] [--scen FILE]
    .venv/bin/python experiments/bench_makespan.py --sample [--objectives sum makespan] [--slack S]

One case per process: ``--map`` (a MovingAI map name in ../shared/maps or experiments/maps, or
a path) and ``--robots N``: ``N`` distinct random starts and ``N`` distinct random goals in the
largest connected component from ``numpy`` seed ``--seed`` (``bench_scale.random_agents``), or
the first ``N`` agents of ``--scen``.  The call timed is ``jaxmrta.solve(instance, "mdta+gm",
semantics="stay", allow_wait=True, objective=...)``, goal-distance tables included (the
instance is built before the clock starts).  Peak memory is the process's ``VmHWM`` after a
reset via ``/proc/self/clear_refs`` just before the call (so the roadmap and the imports held
in memory count).  Printed: the status, ``SoC/LB`` (``LB`` the plan's ``lower_bound``, the
Hungarian total), the makespan, ``b`` (the plan's ``makespan_lower_bound``: no plan can
finish earlier), makespan/b, whether the makespan meets ``max(b + 2, 1.10 b)``, the solve
time, graph modification's share, the peak resident set, and the two checks: the plan through
``jaxmrta.check_plan`` and ``bench_scale.check`` (an independent validator: a permutation,
moves along edges or waits, no vertex or edge collision under "stay").

``--sample`` runs the sample cases (:data:`SAMPLE`) for each objective, each in a child
process, and prints one markdown table with the time ratio makespan / sum measured in the
same run.

``--before TREE --cases MAP:N ...`` runs each case and objective twice, alternately: with the
package of the source tree ``TREE`` (a ``git archive`` of an older commit, put first on
``PYTHONPATH``) and with this one, each in a child process, and prints both rows and the
ratios after / before of the solve's wall and CPU time (``time.process_time``: on a loaded
machine the steadier figure).  A case ``MAP:N:SCEN`` takes the first ``N`` agents of the
scenario file ``SCEN``; ``--scen`` applies to the cases without one.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
SHARED_MAPS = os.path.join(HERE, "..", "..", "..", "shared", "maps")
#: The sample of the target cases: (map, N).
SAMPLE = (("room-32-32-4", 100), ("random-32-32-10", 400), ("warehouse-10-20-10-2-1", 1000),
          ("den520d", 2000))


def map_path(name: str) -> str:
    """A map name in ``/work/shared/maps`` or ``experiments/maps``, or a path."""
    if os.path.exists(name):
        return name
    for d in ("/work/shared/maps", SHARED_MAPS, os.path.join(HERE, "maps")):
        p = os.path.join(d, f"{name}.map")
        if os.path.exists(p):
            return p
    raise SystemExit(f"map {name!r} not found")


def run_case(args) -> dict:
    """One case in this process (module docstring)."""
    import numpy as np
    from bench_scale import _peak_gb, _reset_peak, check, random_agents

    from jaxmrta import check_plan, make_instance, read_scenario, solve
    from jaxmrta.inputs.gridmap import from_movingai, read_movingai

    path = map_path(args.map)
    roadmap = from_movingai(path)
    if args.scen:
        starts, goals = read_scenario(args.scen, read_movingai(path), args.robots)
        starts, goals = starts.tolist(), goals.tolist()
    else:
        starts, goals = random_agents(roadmap, args.robots, args.seed)
    instance = make_instance(roadmap, starts, goals)
    _reset_peak()
    t0 = time.perf_counter()
    c0 = time.process_time()
    slack = {} if args.slack is None else {"slack": args.slack}
    plan = solve(instance, "mdta+gm", semantics="stay", allow_wait=True,
                 objective=args.objective, **slack)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    peak = _peak_gb()
    paths = [list(p) for p in plan.paths]
    lengths = np.array([len(p) - 1 for p in paths])
    b = getattr(plan, "makespan_lower_bound", None)
    own = check(roadmap, starts, goals, list(plan.assignment), paths, "stay")
    ok, first = check_plan(instance, plan, "stay")
    makespan = int(lengths.max())
    return {"map": os.path.basename(path).removesuffix(".map"), "N": args.robots,
            "objective": args.objective + ("" if args.slack is None else f" slack {args.slack}"),
            "seed": args.seed, "status": str(plan.status),
            "soc_lb": float(lengths.sum() / plan.lower_bound), "makespan": makespan,
            "b": b, "makespan_b": makespan / b if b else None,
            "meets_makespan": bool(b) and makespan <= max(b + 2, 1.10 * b),
            "wall": wall, "cpu": cpu, "gm_time": plan.stats.get("gm_time"),
            "fallback": plan.stats.get("fallback"), "rss_gb": peak,
            "valid": own == "" and bool(ok), "problem": own or first}


def row_text(r: dict) -> str:
    def f(key, fmt):
        return fmt % r[key] if r.get(key) is not None else "-"

    return (f"| {r['map']} | {r['N']} | {r['objective']} | {r['status']} | {f('soc_lb', '%.3f')} "
            f"| {r['makespan']} | {f('b', '%d')} | {f('makespan_b', '%.3f')} "
            f"| {'yes' if r['meets_makespan'] else 'no'} | {f('wall', '%.2f')} | {f('cpu', '%.2f')} "
            f"| {f('gm_time', '%.2f')} | {f('rss_gb', '%.2f')} "
            f"| {'yes' if r['valid'] else 'NO: ' + r['problem']} |")


HEADER = ("| map | N | objective | status | SoC/LB | makespan | b | makespan/b | <= max(b+2, 1.1b) "
          "| solve s | CPU s | gm s | peak GB | valid (check_plan + own) |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")


def sample(objectives, seed: int, timeout: float, slack: int | None = None) -> None:
    """The sample cases, each objective in a child process; one table and the time ratios."""
    print(f"# load average {os.getloadavg()}", flush=True)
    print(HEADER, flush=True)
    rows = []
    for name, N in SAMPLE:
        for objective in objectives:
            cmd = [sys.executable, __file__, "--map", name, "--robots", str(N), "--objective",
                   objective, "--seed", str(seed), "--json"]
            if slack is not None and objective == "makespan":
                cmd += ["--slack", str(slack)]
            try:
                out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
            except subprocess.TimeoutExpired:
                print(f"| {name} | {N} | {objective} | killed at {timeout:.0f} s |", flush=True)
                continue
            if out.returncode != 0:
                last = (out.stderr.strip().splitlines() or ["?"])[-1]
                print(f"| {name} | {N} | {objective} | died: {last[:100]} |", flush=True)
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            rows.append(r)
            print(row_text(r), flush=True)
    print("\n| map | N | solve time makespan / sum |\n|---|---|---|")
    for name, N in SAMPLE:
        t = {r["objective"].split()[0]: r["wall"] for r in rows
             if r["map"] == name and r["N"] == N}
        if "sum" in t and "makespan" in t:
            print(f"| {name} | {N} | {t['makespan'] / t['sum']:.2f} |")


def compare(before: str, cases, objectives, slack, scen, timeout: float) -> None:
    """Each case and objective with the package of ``before``, then with this tree, each in
    a child process (module docstring); both rows and the ratios after / before."""
    print(f"# load average {os.getloadavg()}", flush=True)
    print(HEADER.replace("| map |", "| tree | map |", 1).replace("|---|", "|---|---|", 1),
          flush=True)
    ratios = []
    for case in cases:
        name, N, *own = case.split(":", 2)
        case_scen = own[0] if own else scen
        for objective in objectives:
            rows = {}
            for label, tree in (("before", before), ("after", os.path.dirname(HERE))):
                cmd = [sys.executable, __file__, "--map", name, "--robots", N, "--objective",
                       objective, "--json"] + (["--scen", case_scen] if case_scen else [])
                if slack is not None and objective == "makespan":
                    cmd += ["--slack", str(slack)]
                env = dict(os.environ, PYTHONPATH=os.path.abspath(tree))
                try:
                    out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                                         env=env)
                except subprocess.TimeoutExpired:
                    print(f"| {label} | {name} | {N} | {objective} | killed at {timeout:.0f} s |")
                    continue
                if out.returncode != 0:
                    last = (out.stderr.strip().splitlines() or ["?"])[-1]
                    print(f"| {label} | {name} | {N} | {objective} | died: {last[:100]} |")
                    continue
                rows[label] = json.loads(out.stdout.strip().splitlines()[-1])
                print(f"| {label} " + row_text(rows[label]), flush=True)
            if len(rows) == 2:
                b, a = rows["before"], rows["after"]
                ratios.append(f"| {name} | {N} | {a['objective']} | {a['wall'] / b['wall']:.2f} "
                              f"| {a['cpu'] / b['cpu']:.2f} | {b['rss_gb']:.2f} -> "
                              f"{a['rss_gb']:.2f} |")
    print(f"# load average {os.getloadavg()}")
    print("\n| map | N | objective | wall after / before | CPU after / before | peak GB |\n"
          "|---|---|---|---|---|---|")
    print("\n".join(ratios))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map")
    ap.add_argument("--robots", type=int)
    ap.add_argument("--objective", default="makespan")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--slack", type=int, help="slack= of the makespan objective (default: its own)")
    ap.add_argument("--scen", help="the first N agents of this MovingAI scenario")
    ap.add_argument("--json", action="store_true", help="print the row as JSON")
    ap.add_argument("--sample", action="store_true", help="the sample cases, both objectives")
    ap.add_argument("--objectives", nargs="*", default=["sum", "makespan"])
    ap.add_argument("--timeout", type=float, default=600.0, help="per case, with --sample")
    ap.add_argument("--before", help="a source tree to compare with (module docstring)")
    ap.add_argument("--cases", nargs="*", default=[], help="MAP:N[:SCEN] cases, with --before")
    args = ap.parse_args()
    if args.before:
        compare(args.before, args.cases, args.objectives, args.slack, args.scen, args.timeout)
        return
    if args.sample:
        sample(args.objectives, args.seed, args.timeout, args.slack)
        return
    if not args.map or not args.robots:
        ap.error("--map and --robots (or --sample)")
    r = run_case(args)
    print(json.dumps(r) if args.json else HEADER + "\n" + row_text(r))


if __name__ == "__main__":
    main()
