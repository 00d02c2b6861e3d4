"""Benchmark: how far the exact MCTA reaches on the MovingAI benchmark maps.

    python experiments/bench_mcta_reach.py [--maps random-32-32-10 ...] [--robots 100 200]
        [--seeds 0 1 2 3 4] [--semantics vanish stay] [--method mcta+gm] [--time-limit 60]
        [--formulation F] [--maps-dir /work/shared/maps] [--escalate 60] [--trace]
        [--allowances-1 0,2,6,14,30] [--allowances-2 0,2,4,6,14]

Each case is `jaxmrta instance --roadmap movingai:MAP --robots N --seed S` (random distinct
starts and goals, no goal on a start) solved by `solve(inst, METHOD, semantics=...,
time_limit=...)` in a fresh process (so that its peak resident set is its own and nothing
abandoned by a time limit runs on into the next case).  One line per case: the plan's
status, MCTA's own status (`mcta_status`: "optimal" means MCTA proved its assignment optimal,
which is also `mcta` alone's answer), the formulation that ran, the program's rounds, the
times (the distance tables, the bounds and MDTA, building and solving the programs, graph
modification, the whole call), the gap at a time limit, the peak RSS, and the largest program
passed whole to HiGHS (`lazy-cliques`' restricted program after reduced-cost fixing, or phase
2's programs: columns x rows; the LP rounds grow one model and are not counted).  With
`--escalate S` a case whose MCTA did not prove its optimum is run again with the limit `S`;
with `--trace` each program follows its case's line (size, how it ended, seconds).
`--allowances-1` and `--allowances-2` replace the allowances of phase 1
(`jaxmrta.assign.lazy.ALLOWANCES`) and phase 2 (`jaxmrta.assign.unavoidable.ALLOWANCES`)
in the children, to compare them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

CHILD = r"""
import json, resource, sys, time
t0 = time.perf_counter()
import jaxmrta
from jaxmrta.errors import JaxmrtaError
args = json.loads(sys.argv[1])
inst = jaxmrta.load_instance(args["instance"])
import jaxmrta.assign.lazy as lazy
sizes = []  # (columns, rows, outcome, seconds) of each program passed whole to HiGHS
solve_program = lazy.run_program
def sized(prog, *rest, **options):
    t = time.perf_counter()
    out = solve_program(prog, *rest, **options)
    sizes.append((len(prog.c), len(prog.row_lo), str(out[1]), time.perf_counter() - t))
    return out
lazy.run_program = sized
if args["allowances_1"]:
    lazy.ALLOWANCES = tuple(args["allowances_1"])
try:
    import jaxmrta.assign.unavoidable as unavoidable
    unavoidable.run_program = sized
    if args["allowances_2"]:
        unavoidable.ALLOWANCES = tuple(args["allowances_2"])
except ImportError:  # a baseline tree without it
    pass
opts = {} if args["formulation"] is None else {"formulation": args["formulation"]}
out = {}
try:
    plan = jaxmrta.solve(inst, args["method"], semantics=args["semantics"],
                         time_limit=args["time_limit"], **opts)
    out.update(status=str(plan.status), stats={k: v for k, v in plan.stats.items()
                                               if isinstance(v, (int, float, str))})
except JaxmrtaError as err:
    out.update(status="error", error=str(err))
out["programs"] = sizes
out["call"] = time.perf_counter() - t0
out["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
sys.stdout.flush()
import os
os._exit(0)
"""


def make_instance_file(path: str, map_path: str, N: int, seed: int) -> None:
    from jaxmrta import make_instance, parse_spec, sample_deployments, save_instance

    rm = parse_spec(f"movingai:{map_path}")
    S, G = sample_deployments(seed, rm, N, 1)
    save_instance(make_instance(rm, S[0].tolist(), G[0].tolist()), path)


def allowances(text: str) -> list[int]:
    """``"0,2,6"`` -> ``[0, 2, 6]``."""
    return [int(a) for a in text.split(",")]


def main() -> None:
    from jaxmrta.errors import JaxmrtaError

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--maps", nargs="+",
                    default=["random-32-32-10", "room-32-32-4", "warehouse-10-20-10-2-1"])
    ap.add_argument("--maps-dir", default="/work/shared/maps")
    ap.add_argument("--robots", nargs="+", type=int, default=[100, 200])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    ap.add_argument("--semantics", nargs="+", default=["vanish", "stay"])
    ap.add_argument("--method", default="mcta+gm")
    ap.add_argument("--formulation", default=None)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--escalate", type=float, default=None)
    ap.add_argument("--trace", action="store_true",
                    help="after each case's line, one line per program passed whole to HiGHS "
                         "(columns x rows, how it ended, seconds), in the order solved")
    ap.add_argument("--allowances-1", type=allowances, default=None,
                    help="phase 1's allowances, comma-separated (default: the package's)")
    ap.add_argument("--allowances-2", type=allowances, default=None,
                    help="phase 2's allowances, comma-separated (default: the package's)")
    ap.add_argument("--baseline", default=None,
                    help="a source tree (e.g. `git archive main | tar -x -C DIR`): each case is "
                         "run first with it on PYTHONPATH, its line marked (base)")
    args = ap.parse_args()
    print(f"# {args.method}, time limit {args.time_limit:g} s, formulation "
          f"{args.formulation or 'default'}, allowances {args.allowances_1 or 'default'} and "
          f"{args.allowances_2 or 'default'}; load {os.getloadavg()[0]:.1f} at start")
    print("| map | N | seed | semantics | limit s | status | MCTA | formulation | rounds | "
          "tables s | assign s | ILP build s | ILP solve s | GM s | call s | gap | largest "
          "program | RSS MB | load |")
    print("|---|---:|---:|---|---:|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---:|"
          "---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.maps:
            for N in args.robots:
                for seed in args.seeds:
                    path = os.path.join(tmp, f"{name}-{N}-{seed}.json")
                    try:
                        make_instance_file(path, os.path.join(args.maps_dir, f"{name}.map"), N,
                                           seed)
                    except JaxmrtaError as err:  # more robots than the map holds apart
                        print(f"| {name} | {N} | {seed} | | | {err} |", flush=True)
                        continue
                    for semantics in args.semantics:
                        limits = [args.time_limit] + ([args.escalate] if args.escalate else [])
                        for limit in limits:
                            if args.baseline:
                                run_case(args, name, N, seed, semantics, path, limit,
                                         args.baseline)
                            if run_case(args, name, N, seed, semantics, path, limit):
                                break


def run_case(args, name, N, seed, semantics, path, limit, tree=None) -> bool:
    """Run one case in a fresh process (with the source ``tree`` first on its path when
    given) and print its line; whether MCTA proved its optimum."""
    spec = dict(instance=path, method=args.method, semantics=semantics, time_limit=limit,
                formulation=args.formulation, allowances_1=args.allowances_1,
                allowances_2=args.allowances_2)
    load = os.getloadavg()[0]
    env = dict(os.environ, PYTHONPATH=tree) if tree else None
    # Not from this checkout's directory: ``python -c`` puts the working directory first on
    # the path, before PYTHONPATH, so the baseline tree would not be the one imported.
    done = subprocess.run([sys.executable, "-c", CHILD, json.dumps(spec)],
                          capture_output=True, text=True, env=env, cwd=os.path.dirname(path))
    head = f"| {name} | {N} | {seed} | {semantics} | {limit:g}{' (base)' if tree else ''} |"
    try:
        r = json.loads(done.stdout.strip().splitlines()[-1])
    except (IndexError, json.JSONDecodeError):
        print(f"{head} crashed ({done.returncode}): {done.stderr.strip()[-200:]} |", flush=True)
        return True
    if r["status"] == "error":
        print(f"{head} {r['error']} | | | | | | | | | {r['call']:.1f} | | | {r['rss_mb']:.0f} | "
              f"{load:.1f} |", flush=True)
        return True
    s = r["stats"]

    def f(key):
        v = s.get(key)
        return "-" if v is None else f"{v:.2f}"

    gap = s.get("mip_gap")
    total = s.get("wall_time", 0.0) + s.get("evaluation_time", 0.0)
    big = max(r["programs"], default=None, key=lambda p: p[0] * p[1])
    print(f"{head} {r['status']} | {s.get('mcta_status', '-')} | {s.get('formulation', '-')} | "
          f"{s.get('ilp_rounds', '-')} | {f('evaluation_time')} | {f('assign_time')} | "
          f"{f('ilp_build_time')} | {f('ilp_solve_time')} | {f('gm_time')} | {total:.2f} | "
          f"{'-' if gap is None else f'{gap:.3g}'} | "
          f"{'-' if big is None else f'{big[0]:,} x {big[1]:,}'} | {r['rss_mb']:.0f} | "
          f"{load:.1f} |", flush=True)
    if args.trace:
        for cols, rows, outcome, seconds in r["programs"]:
            print(f"|   program {cols:,} x {rows:,}: {outcome} in {seconds:.2f} s |", flush=True)
    return s.get("mcta_status") == "optimal"


if __name__ == "__main__":
    main()
