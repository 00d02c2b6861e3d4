"""Decentralized MCTA+GM with the thesis's bid (5.6) against the conditional-expectation bid
(``bid="conditional"``, the thesis's Chapter 7 future work), on the deployments of the
Chapter 6 decentralized studies (Figures 6.4-6.5: ``experiments/fig6_4.toml``; Figures
6.6-6.7: ``experiments/fig6_6.toml``).

    .venv/bin/python experiments/bench_bids.py [--trials T] [--out rows.jsonl]
    .venv/bin/python experiments/bench_bids.py --report rows.jsonl

The deployments are the studies' own (``jaxmrta.study.deployments.sample_group``: the same
seed, the same re-draws for a connected network), trials ``0 .. T-1``; each trial runs
``dec-mcta+gm`` twice, once per bid, under the study's semantics and R_com.  Per group and
bid the medians of: initial potential collisions (colliding pairs of the CBAA assignment's
trajectories, Figure 6.5(c)), initial total distance, loss (total distance over the
Hungarian optimum), goal exchanges and edge removals, messages (one per send), CBAA rounds;
and the trials on which the conditional bid has fewer, as many or more initial collisions.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
BIDS = ("thesis", "conditional")
STUDIES = ("fig6_4.toml", "fig6_6.toml")
MEASURES = ("initial_collisions", "initial_total_distance", "loss", "goal_exchanges",
            "edge_removals", "messages", "cbaa_rounds")


def run(trials: int, out: str | None) -> None:
    from jaxmrta.study.config import load_config
    from jaxmrta.study.deployments import sample_group

    print(f"# load average {os.getloadavg()}", flush=True)
    for study in STUDIES:
        config = load_config(os.path.join(HERE, study))
        for group in config.groups():
            roadmap = config.roadmap(group.roadmap_spec)
            starts, goals, _ = sample_group(config, roadmap, group.n_robots)
            for rcom in sorted({float(r.rcom) for r in group.runs if r.method == "dec-mcta+gm"}):
                run_group(config, group, roadmap, starts, goals, rcom, trials, out)
    print(f"# load average {os.getloadavg()}", flush=True)


def run_group(config, group, roadmap, starts, goals, rcom: float, trials: int,
              out: str | None) -> None:
    from jaxmrta import solve
    from jaxmrta.inputs.instance import make_instance

    for t in range(min(trials, len(starts))):
        inst = make_instance(roadmap, starts[t], goals[t])
        for bid in BIDS:
            t0 = time.perf_counter()
            plan = solve(inst, "dec-mcta+gm", semantics=config.semantics, rcom=rcom,
                         bid=bid)
            s = plan.stats
            row = {"study": config.name, "roadmap": group.roadmap_spec,
                   "N": group.n_robots, "rcom": rcom, "trial": t, "bid": bid,
                   "status": str(plan.status), "wall": time.perf_counter() - t0,
                   "loss": plan.total_distance - plan.lower_bound,
                   **{k: s[k] for k in MEASURES if k != "loss"}}
            if out:
                with open(out, "a") as f:
                    f.write(json.dumps(row) + "\n")
    print(f"{config.name} N={group.n_robots} R_com={rcom:g}: {min(trials, len(starts))} "
          f"trials", flush=True)


def report(rows: list[dict]) -> str:
    groups: dict = {}
    for r in rows:
        groups.setdefault((r["study"], r["N"], r["rcom"]), {}).setdefault(r["bid"], {})[
            r["trial"]] = r
    head = ["| study | N | R_com | trials | " + " | ".join(
        f"{m} (thesis / conditional)" for m in MEASURES) + " | initial collisions fewer / "
        "same / more | ok |",
        "|---|---|---|---|" + "---|" * len(MEASURES) + "---|---|"]
    out = list(head)
    for (study, N, rcom), by in sorted(groups.items()):
        trials = sorted(set(by["thesis"]) & set(by["conditional"]))
        cells = []
        for m in MEASURES:
            a = statistics.median(by["thesis"][t][m] for t in trials)
            b = statistics.median(by["conditional"][t][m] for t in trials)
            cells.append(f"{a:g} / {b:g}")
        d = [by["conditional"][t]["initial_collisions"] - by["thesis"][t]["initial_collisions"]
             for t in trials]
        ok = sum(by[b][t]["status"] == "ok" for b in BIDS for t in trials)
        out.append(f"| {study} | {N} | {rcom:g} | {len(trials)} | " + " | ".join(cells)
                   + f" | {sum(x < 0 for x in d)} / {sum(x == 0 for x in d)} / "
                   f"{sum(x > 0 for x in d)} | {ok} of {2 * len(trials)} |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--out")
    ap.add_argument("--report")
    args = ap.parse_args()
    if args.report:
        with open(args.report) as f:
            print(report([json.loads(line) for line in f if line.strip()]))
        return
    sys.path.insert(0, HERE)
    run(args.trials, args.out)


if __name__ == "__main__":
    main()
