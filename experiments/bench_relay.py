"""The relay's hops: dec-mdta+gm with the auction, ``resolution="local"`` against
``resolution="relay"`` at several ``relay_hops``, on one map and size over several seeds,
under "stay" with waits.

    .venv/bin/python experiments/bench_relay.py [--case room-32-32-4:400] [--seeds 0 1 ...]
        [--hops 3 6 12 24]

Instances and ``R_com`` as ``bench_decentral.py`` (``bench_scale.random_agents``, the longest
edge of the starts' Euclidean spanning tree, at least 2).  Per seed the auction runs once
(``jaxmrta.methods.decentralized.initial_assignment``) and every variant simulates the execution
from that assignment (``jaxmrta.decentral.simulate``), so the rows differ only in the
resolution.  Columns: SoC/LB, waits (the sum of costs less the final assignment's distance),
the execution's messages and of them the relay's, the wall time of the execution, and
validity by ``jaxmrta.check_plan`` and the script's own Definition 1 check; then the mean
and the largest SoC/LB of each variant over the seeds.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from bench_decentral import map_path  # noqa: E402
from bench_scale import check, connecting_rcom, hungarian, random_agents  # noqa: E402


def run_seed(roadmap, N: int, seed: int, hops: list[int]) -> list[dict]:
    from jaxmrta import check_plan, make_instance
    from jaxmrta.decentral import DecentralOptions, MessageCounter, OwnPlanning, simulate
    from jaxmrta.methods.decentralized import initial_assignment

    starts, goals = random_agents(roadmap, N, seed)
    _, lower, _ = hungarian(roadmap, starts, goals)
    rcom = connecting_rcom(roadmap, starts)
    instance = make_instance(roadmap, starts, goals)
    base = dict(rcom=rcom, semantics="stay", allow_wait=True, assignment="auction")
    host = OwnPlanning(roadmap, instance.starts, instance.goals)
    res, _ = initial_assignment("mdta", instance, host, DecentralOptions(**base),
                                MessageCounter())
    rows = []
    for variant, extra in [("local", {"resolution": "local"})] + [
            (f"relay {h}", {"resolution": "relay", "relay_hops": h}) for h in hops]:
        counter = MessageCounter()
        host = OwnPlanning(roadmap, instance.starts, instance.goals)
        t0 = time.perf_counter()
        ex = simulate(instance, res.assignment, DecentralOptions(**base, **extra), host, counter)
        wall = time.perf_counter() - t0
        paths = [list(p) for p in ex.paths]
        soc = sum(len(p) - 1 for p in paths)
        dist = int(sum(host.D[i, j] for i, j in enumerate(ex.assignment)))
        own = check(roadmap, starts, goals, list(ex.assignment), paths, "stay")
        ok, _ = check_plan(instance, {"assignment": ex.assignment.tolist(), "paths": paths},
                           "stay")
        rows.append(dict(seed=seed, rcom=rcom, variant=variant, ratio=soc / lower,
                         waits=soc - dist, messages=counter.total,
                         relay=counter.counts["relay"], wall=wall, valid=own == "",
                         check_plan=bool(ok), fallback=ex.counters["fallback_step"] >= 0,
                         status=str(ex.status)))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", default="room-32-32-4:400")
    ap.add_argument("--seeds", nargs="*", type=int, default=list(range(10)))
    ap.add_argument("--hops", nargs="*", type=int, default=[3, 6, 12, 24])
    args = ap.parse_args()
    from jaxmrta.inputs.gridmap import from_movingai

    name, N = args.case.split(":")
    roadmap = from_movingai(map_path(name))
    print(f"# {args.case}, load average {os.getloadavg()}", flush=True)
    print("| seed | R_com | variant | SoC/LB | waits | messages | relay | time s | valid "
          "(own / check_plan) | fallback |\n|---|---|---|---|---|---|---|---|---|---|",
          flush=True)
    rows = []
    for seed in args.seeds:
        for r in run_seed(roadmap, int(N), seed, args.hops):
            rows.append(r)
            print(f"| {r['seed']} | {r['rcom']:.2f} | {r['variant']} | {r['ratio']:.3f} | "
                  f"{r['waits']} | {r['messages']} | {r['relay']} | {r['wall']:.1f} | "
                  f"{r['valid']} / {r['check_plan']} | {r['fallback']} |", flush=True)
    print("\n| variant | mean SoC/LB | largest | seeds above 1.10 |\n|---|---|---|---|")
    for variant in dict.fromkeys(r["variant"] for r in rows):
        ratios = [r["ratio"] for r in rows if r["variant"] == variant]
        print(f"| {variant} | {sum(ratios) / len(ratios):.4f} | {max(ratios):.3f} | "
              f"{sum(x > 1.10 for x in ratios)} of {len(ratios)} |")
    print(f"# load average {os.getloadavg()}", flush=True)


if __name__ == "__main__":
    main()
