"""Benchmark of the decentralized methods with waits and their complete fallback.

    python experiments/bench_decentral_waits.py [--maps 80] [--trials 30] [--robots 30]
                                                [--seed 0]
    python experiments/bench_decentral_waits.py --scale [--map PATH] [--sizes 100,200,400]

``--scale``: dec-mdta+gm and dec-random+gm on a MovingAI map (default
``/work/shared/maps/random-32-32-10.map``), distinct random starts and goals from a fixed seed
(``numpy.random.default_rng(seed)``: the first ``N`` of a permutation of the cells as starts,
the next ``N`` as goals), ``evaluation=None`` (host distances and trajectories, no conflict
graph), under both semantics with and without waits.  ``R_com`` is the smallest radius at which
the start positions' communication network is connected (the longest edge of their Euclidean
minimum spanning tree, at least ``required_rcom``).  Each case runs in a fresh process: wall
time of ``solve_decentralized``, peak resident set (``ru_maxrss``, the whole process: Python,
NumPy, SciPy and the instance), status, messages, sum of costs over the Hungarian bound, and
``jaxmrta.check_plan``'s verdict; also the time to refuse ``R_com = 0.99`` of that radius.

Two sets, under ``"stay"`` (the semantics of the completeness claim):

* the 80 seeded 7x7 obstacle maps of ``tests/test_decentral_wait.py``
  (``test_obstacle_maps_waits_deferrals_and_fallback``: a quarter of the cells blocked, the
  component of the first free cell kept, N from V/4 to V/2; the generator is
  ``jaxmrta.inputs.roadmap.obstacle_grid``), at R_com = 2 (dec-random only: CBAA's network is
  mostly disconnected there) and at R_com = 12 (every initial);
* ``--trials`` deployments of N = ``--robots`` on the 10x10 grid from
  ``jaxmrta.sample_deployments(seed, grid, N, trials)`` (distinct starts, distinct goals, no
  goal on a start), at R_com = 2 and 4; CBAA refuses the deployments whose network at t = 0
  is disconnected (counted in ``runs``).

Per method and R_com, in one run on the same deployments: ``solved`` without waits and with
(plans that pass ``jaxmrta.check_plan``), ``fallback`` (runs with waits in which TSWAP took
over), ``SOC/bound`` (sum of costs, waits included, over the Hungarian bound ``lower_bound``;
median over the solved runs with waits, and over those with the fallback alone), and the
median wall time per solve with waits (``stats["wall_time"]``; the evaluation is the
plain-Python ``reference_evaluation``, computed once per deployment and not timed).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

os.environ.setdefault("JAX_PLATFORMS", "cpu")


def median(values) -> str:
    return f"{statistics.median(values):.3f}" if values else "-"


def measure(instances, method: str, rcom: float):
    """One table row: ``(runs, solved without, solved with, fallback, ratios, fb ratios, ms)``."""
    from jaxmrta.check import check_plan
    from jaxmrta.decentral import DisconnectedError
    from jaxmrta.methods.decentralized import solve_decentralized

    runs = solved0 = solved = fallback = 0
    ratios, fb_ratios, ms = [], [], []
    for inst, ev in instances:
        base = {"rcom": rcom, "semantics": "stay"}
        try:
            plan0 = solve_decentralized(inst, ev, base, method)
        except DisconnectedError:
            continue
        plan = solve_decentralized(inst, ev, dict(base, allow_wait=True), method)
        runs += 1
        solved0 += check_plan(inst, plan0)[0]
        ms.append(1e3 * plan.stats["wall_time"])
        if not check_plan(inst, plan)[0]:
            continue
        solved += 1
        ratio = plan.extras["sum_of_costs"] / max(1, plan.lower_bound)
        ratios.append(ratio)
        if plan.stats["fallback_step"] >= 0:
            fallback += 1
            fb_ratios.append(ratio)
    return runs, solved0, solved, fallback, ratios, fb_ratios, ms


def scale_case(map_path: str, N: int, semantics: str, wait: bool, method: str, seed: int):
    """One ``--scale`` case, in this process: prints one JSON line."""
    import json
    import resource

    import numpy as np
    from scipy.sparse.csgraph import minimum_spanning_tree
    from scipy.spatial import distance_matrix

    import jaxmrta as jm
    from jaxmrta.check import check_plan
    from jaxmrta.decentral import DisconnectedError, required_rcom
    from jaxmrta.inputs.gridmap import from_movingai
    from jaxmrta.methods.decentralized import solve_decentralized

    r = from_movingai(map_path)
    v = np.random.default_rng(seed).permutation(r.n_vertices)
    inst = jm.make_instance(r, v[:N].tolist(), v[N : 2 * N].tolist())
    xy = np.asarray(r.coords, dtype=np.float64)[inst.starts]
    rcom = max(float(minimum_spanning_tree(distance_matrix(xy, xy)).max()), required_rcom(r))
    t0 = time.perf_counter()
    try:
        solve_decentralized(inst, None, {"rcom": 0.99 * rcom, "semantics": semantics}, "mdta")
        refuse = None
    except DisconnectedError:
        refuse = time.perf_counter() - t0
    t0 = time.perf_counter()
    plan = solve_decentralized(inst, None, {"rcom": rcom, "semantics": semantics,
                                            "allow_wait": wait}, method)
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    ok = check_plan(inst, plan)[0]
    print(json.dumps(dict(
        V=r.n_vertices, N=N, semantics=semantics, wait=wait, method=method, rcom=rcom,
        refuse_s=refuse, wall_s=wall, rss_mb=rss, status=plan.status, checked=ok,
        messages=plan.stats["messages"], parts=sum(v for k, v in plan.stats.items()
                                                   if k.startswith("messages_")),
        steps=plan.stats["steps"], rounds=plan.stats["cbaa_rounds"],
        fallback=plan.stats["fallback_step"] >= 0,
        soc_lb=plan.extras["sum_of_costs"] / max(1, plan.lower_bound))))


def scale(args) -> None:
    import json
    import subprocess
    import sys

    print(f"# {args.map}; {platform.processor() or platform.machine()}, {os.cpu_count()} "
          f"CPUs, Python {platform.python_version()}; seed {args.seed}")
    print("| N | method | semantics | waits | R_com | refusal at 0.99 R_com, s | wall s | "
          "peak RSS MB | status | checked | messages (parts) | steps | CBAA rounds | "
          "fallback | SOC/bound |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for N in (int(n) for n in args.sizes.split(",")):
        for method in ("mdta", "random"):
            for semantics in ("vanish", "stay"):
                for wait in (False, True):
                    out = subprocess.run(
                        [sys.executable, __file__, "--scale-case", args.map, str(N), semantics,
                         str(int(wait)), method, str(args.seed)],
                        capture_output=True, text=True, check=False)
                    if out.returncode:
                        print(f"| {N} | dec-{method}+gm | {semantics} | {wait} | failed: "
                              f"{out.stderr.strip().splitlines()[-1]} |")
                        continue
                    d = json.loads(out.stdout.strip().splitlines()[-1])
                    refuse = "-" if d["refuse_s"] is None else f"{d['refuse_s']:.3f}"
                    print(f"| {N} | dec-{method}+gm | {semantics} | {'yes' if wait else 'no'} "
                          f"| {d['rcom']:.3f} | {refuse} | {d['wall_s']:.2f} | "
                          f"{d['rss_mb']:.0f} | {d['status']} | {d['checked']} | "
                          f"{d['messages']} ({d['parts']}) | {d['steps']} | {d['rounds']} | "
                          f"{'yes' if d['fallback'] else 'no'} | {d['soc_lb']:.3f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", type=int, default=80)
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--robots", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scale", action="store_true")
    ap.add_argument("--map", default="/work/shared/maps/random-32-32-10.map")
    ap.add_argument("--sizes", default="100,200,400")
    ap.add_argument("--scale-case", nargs=6, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.scale_case:
        m, n, sem, wait, method, seed = args.scale_case
        return scale_case(m, int(n), sem, wait == "1", method, int(seed))
    if args.scale:
        return scale(args)

    import numpy as np

    import jaxmrta as jm
    from jaxmrta.inputs.roadmap import obstacle_grid
    from jaxmrta.testing import reference_evaluation

    rng = np.random.default_rng(5)  # the test's seed and drawing order
    maps = []
    for _ in range(args.maps):
        r = obstacle_grid(7, 7, 0.25, rng)
        V = r.n_vertices
        N = int(rng.integers(max(1, V // 4), max(1, V // 2) + 1))
        inst = jm.make_instance(r, rng.permutation(V)[:N].tolist(),
                                rng.permutation(V)[:N].tolist())
        maps.append((inst, reference_evaluation(inst, "stay")))
    rm = jm.grid(10, 10)
    starts, goals = (np.asarray(x) for x in jm.sample_deployments(args.seed, rm, args.robots,
                                                                  args.trials))
    grids = []
    for b in range(args.trials):
        inst = jm.make_instance(rm, starts[b].tolist(), goals[b].tolist())
        grids.append((inst, reference_evaluation(inst, "stay")))

    t0 = time.perf_counter()
    print(f"# semantics 'stay'; {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, Python {platform.python_version()}")
    print("| set | method | R_com | runs | solved without waits | solved with waits | "
          "fallback ran | SOC/bound median | SOC/bound median, fallback runs | ms median |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    cases = [(f"{args.maps} obstacle maps 7x7", maps, "random", 2.0)]
    cases += [(f"{args.maps} obstacle maps 7x7", maps, m, 12.0) for m in ("mdta", "mcta", "random")]
    cases += [(f"10x10, N = {args.robots}, {args.trials} deployments", grids, m, rcom)
              for rcom in (2.0, 4.0) for m in ("mdta", "mcta", "random")]
    for name, instances, method, rcom in cases:
        runs, s0, s, fb, ratios, fb_ratios, ms = measure(instances, method, rcom)
        print(f"| {name} | dec-{method}+gm | {rcom:g} | {runs} | {s0} | {s} | {fb} | "
              f"{median(ratios)} | {median(fb_ratios)} | "
              f"{statistics.median(ms) if ms else float('nan'):.1f} |")
    print(f"# {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
