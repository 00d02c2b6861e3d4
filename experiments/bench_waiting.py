"""Benchmark of planning with waits (issue 6), under "stay" by default: solved rate, sum of
costs against the Hungarian bound, time per instance.

    python experiments/bench_waiting.py [--trials 50] [--size 10] [--robots 30] [--seed 0]
                                        [--semantics stay|vanish] [--map FILE.map]
                                        [--methods 'mdta+gm wait,mdta+st']

Deployments come from ``jaxmrta.sample_deployments(seed, grid, N, trials)`` (distinct starts,
distinct goals, no goal on a start).  For each method, in one run on the same deployments:

* ``solved``: plans that pass ``jaxmrta.check_plan`` (valid, collision-free under the semantics);
* ``SOC/bound``: sum of costs (arrival times, waits included) over the Hungarian bound (the
  MDTA total distance, a lower bound of every plan's sum of costs), median / 90th pct / max,
  over the solved plans;
* ``ms``: the method's wall time per instance (``stats["wall_time"]``), median and 90th pct;
  the ``+gm`` methods also need the conflict-graph evaluation, timed apart (``eval ms``: one
  deployment at a time through ``jaxmrta.evaluate`` after compilation).

Methods: ``mdta+gm`` and ``mcta+gm`` without waits (issue 3, for the solved rate), the same with
``allow_wait=True`` (wait options, space-time repair, complete fallback), ``mdta+st``
(prioritized space-time planning + LNS, TSWAP fallback) and plain TSWAP from the MDTA
assignment (this package's implementation, :func:`jaxmrta.paths.tswap.tswap`).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

os.environ.setdefault("JAX_PLATFORMS", "cpu")


def pct(values, q):
    values = sorted(values)
    if not values:
        return float("nan")
    return values[min(len(values) - 1, int(round(q / 100 * (len(values) - 1))))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--size", type=int, default=10)
    ap.add_argument("--robots", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--semantics", choices=("stay", "vanish"), default="stay")
    ap.add_argument("--map", help="a MovingAI .map file instead of the --size grid")
    ap.add_argument("--methods", default="all",
                    help="comma-separated subset of the table's method names, or 'all'")
    args = ap.parse_args()

    import numpy as np

    import jaxmrta as jm
    from jaxmrta.paths.fields import neighbour_lists
    from jaxmrta.paths.graphs import distances_from_goals
    from jaxmrta.paths.tswap import tswap
    from jaxmrta.plan import make_plan

    rm = jm.from_movingai(args.map) if args.map else jm.grid(args.size, args.size)
    where = os.path.basename(args.map) if args.map else f"grid {args.size}x{args.size}"
    starts, goals = (np.asarray(x) for x in jm.sample_deployments(args.seed, rm, args.robots,
                                                                  args.trials))
    instances = [jm.make_instance(rm, starts[b].tolist(), goals[b].tolist())
                 for b in range(args.trials)]
    jm.evaluate(rm, instances[0].starts, instances[0].goals, args.semantics)  # compile
    evals, eval_ms = [], []
    for inst in instances:
        t0 = time.perf_counter()
        evals.append(jm.evaluate(rm, inst.starts, inst.goals, args.semantics).to_numpy())
        eval_ms.append(1e3 * (time.perf_counter() - t0))

    def run_tswap(inst, ev):
        t0 = time.perf_counter()
        gv, st = inst.goals.tolist(), inst.starts.tolist()
        dist = distances_from_goals(rm, gv)
        D = np.asarray(dist)[:, st].T
        from jaxmrta.assign.hungarian import solve_mdta

        phi = solve_mdta(D).tolist()
        lower = int(D[np.arange(len(phi)), phi].sum())
        phi, paths = tswap(neighbour_lists(rm), st, gv, phi, dist)
        plan = make_plan("tswap", args.semantics, phi, paths, lower_bound=lower, allow_wait=True,
                         require_collision_free=True)
        return plan, time.perf_counter() - t0

    methods = {
        "mdta+gm": dict(method="mdta+gm"),
        "mcta+gm": dict(method="mcta+gm"),
        "mdta+gm wait": dict(method="mdta+gm", allow_wait=True),
        "mcta+gm wait": dict(method="mcta+gm", allow_wait=True),
        "mdta+st": dict(method="mdta+st"),
        "tswap": None,
    }
    if args.methods != "all":
        methods = {k: methods[k] for k in args.methods.split(",")}
    rows = []
    for name, kw in methods.items():
        solved, ratios, ms, fallbacks = 0, [], [], {}
        for inst, ev in zip(instances, evals, strict=True):
            if kw is None:
                plan, wall = run_tswap(inst, ev)
            else:
                opts = dict(kw)
                method = opts.pop("method")
                plan = jm.solve(inst, method, semantics=args.semantics, evaluation=ev, **opts)
                wall = plan.stats["wall_time"]
            ms.append(1e3 * wall)
            ok, _ = jm.check_plan(inst, plan)
            if ok:
                solved += 1
                soc = plan.extras.get("sum_of_costs", plan.total_distance)
                ratios.append(soc / plan.lower_bound)
            how = plan.stats.get("fallback") or plan.stats.get("planner")
            if how:
                fallbacks[how] = fallbacks.get(how, 0) + 1
        rows.append((name, solved, ratios, ms, fallbacks))

    print(f"# ({where}, V = {rm.n_vertices}, N = {args.robots}), semantics {args.semantics!r}, "
          f"{args.trials} deployments, seed {args.seed}")
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}; eval ms median "
          f"{statistics.median(eval_ms):.2f}")
    print("| method | solved | SOC/bound median | p90 | max | ms median | ms p90 | path |")
    print("|---|---|---|---|---|---|---|---|")
    for name, solved, ratios, ms, fb in rows:
        med = f"{statistics.median(ratios):.3f}" if ratios else "-"
        print(f"| {name} | {solved}/{args.trials} | {med} | {pct(ratios, 90):.3f} | "
              f"{max(ratios, default=float('nan')):.3f} | {statistics.median(ms):.1f} | "
              f"{pct(ms, 90):.1f} | {', '.join(f'{k} {v}' for k, v in sorted(fb.items()))} |")


if __name__ == "__main__":
    main()
