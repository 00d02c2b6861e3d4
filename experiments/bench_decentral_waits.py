"""Benchmark of the decentralized methods with waits and their complete fallback (issue 6).

    python experiments/bench_decentral_waits.py [--maps 80] [--trials 30] [--robots 30]
                                                [--seed 0]

Two sets, under ``"stay"`` (the semantics of the completeness claim):

* the 80 seeded 7x7 obstacle maps of ``tests/test_decentral_wait.py``
  (``test_obstacle_maps_waits_deferrals_and_fallback``: a quarter of the cells blocked, the
  component of the first free cell kept, N from V/4 to V/2; the generator is
  ``jaxmrta.roadmap.obstacle_grid``), at R_com = 2 (dec-random only: CBAA's network is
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
    from jaxmrta.decentral import DisconnectedError, solve_decentralized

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--maps", type=int, default=80)
    ap.add_argument("--trials", type=int, default=30)
    ap.add_argument("--robots", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    import numpy as np

    import jaxmrta as jm
    from jaxmrta.check import reference_evaluation
    from jaxmrta.roadmap import obstacle_grid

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
