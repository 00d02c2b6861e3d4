"""The decentralized methods under message loss: each send lost with probability p
(``loss=p``, ``jaxmrta.decentral.loss``), p = 0, 0.05, 0.1, 0.2, on the field cases of
``bench_decentral.py``.

    .venv/bin/python experiments/bench_loss.py [--cases MAP:N ...] [--variants V ...]
        [--losses P ...] [--seed S] [--out rows.jsonl]
    .venv/bin/python experiments/bench_loss.py --report rows.jsonl

Instances, ``R_com`` and ``LB`` as in ``bench_decentral.py`` (numpy seed 0 or ``--seed``).
Variants, under ``"stay"`` with waits: ``thesis`` (``dec-mdta+gm``: CBAA, Algorithms 5-7),
``auction+relay`` (``dec-auction+relay``), and ``auction+relay 2D`` (the same with the
diameter bound doubled, so that CBAA's robots wait ``4 D`` unchanged rounds before they
stop).  The losses are drawn with ``loss_seed`` 0.

Columns: status, and where a run gave up its reason; SoC/LB; CBAA (auction) rounds;
execution sub-rounds (every step's, time-outs included); messages (one per send, lost ones
included) and of them lost; time-outs; the wall time of the call.  Every plan that ends ok
is checked by ``jaxmrta.check_plan`` and the script's own Definition 1 check; a run that
gave up is checked on the moves the robots made before it gave up (its realized prefix).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from bench_decentral import emit, field_case, plan_digest  # noqa: E402
from bench_scale import check  # noqa: E402

CASES = ("random-32-32-10:200", "room-32-32-4:400", "warehouse-10-20-10-2-1:400")
VARIANTS = ("thesis", "auction+relay", "auction+relay 2D")
LOSSES = (0.0, 0.05, 0.1, 0.2)


def run_one(instance, roadmap, starts, goals, lower, variant: str, rcom: float, p: float,
            diameter: int) -> dict:
    from jaxmrta import check_plan, solve
    from jaxmrta.paths.collisions import collisions

    kw = {"loss": p}
    if variant == "thesis":
        method = "dec-mdta+gm"
        kw["allow_wait"] = True
    else:
        method = "dec-auction+relay"
        if variant.endswith("2D"):
            kw["diameter_bound"] = 2 * diameter
    t0 = time.perf_counter()
    plan = solve(instance, method, semantics="stay", rcom=rcom, **kw)
    wall = time.perf_counter() - t0
    paths = [list(q) for q in plan.paths]
    s = plan.stats
    row = {"wall": wall, "status": str(plan.status), "reason": plan.reason,
           "rounds": s["cbaa_rounds"], "subrounds": s["subrounds"], "messages": s["messages"],
           "lost": s["lost_sends"], "timeouts": s["timeouts"], "steps": s["steps"],
           "sha": plan_digest(plan)}
    if plan.status == "ok":
        ok, problem = check_plan(instance, plan)
        own = check(roadmap, starts, goals, list(plan.assignment), paths, "stay")
        row.update(ratio=sum(len(q) - 1 for q in paths) / lower, valid=bool(ok) and own == "",
                   problem=own or problem)
    else:
        prefix = [q[: s["steps"] + 1] for q in paths]
        row.update(valid_prefix=collisions(prefix, "stay") == [])
    return row


def report(rows: list[dict]) -> str:
    out = ["| map | N | R_com | variant | loss | status | SoC/LB | valid | rounds | sub-rounds | "
           "messages | lost | time-outs | time s | gave up: why |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        valid = r.get("valid", None)
        valid = ("yes" if valid else "NO") if valid is not None else (
            "prefix yes" if r.get("valid_prefix") else "prefix NO")
        ratio = f"{r['ratio']:.3f}" if "ratio" in r else "-"
        why = r["reason"].split("; the complete fallback")[0] if r["status"] != "ok" else ""
        out.append(f"| {r['map']} | {r['N']} | {r['rcom']:.2f} | {r['variant']} | {r['loss']:g} | "
                   f"{r['status']} | {ratio} | {valid} | {r['rounds']} | {r['subrounds']} | "
                   f"{r['messages']} | {r['lost']} | {r['timeouts']} | {r['wall']:.1f} | {why} |")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS))
    ap.add_argument("--losses", nargs="*", type=float, default=list(LOSSES))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out")
    ap.add_argument("--report")
    args = ap.parse_args()
    if args.report:
        with open(args.report) as f:
            print(report([json.loads(line) for line in f if line.strip()]))
        return
    from jaxmrta.decentral.cbaa import diameter
    from jaxmrta.decentral.comm import neighbourhoods

    print(f"# load average {os.getloadavg()}", flush=True)
    for case in args.cases:
        name, N, roadmap, starts, goals, _, lower, rcom, instance = field_case(case, args.seed)
        D = diameter(neighbourhoods(roadmap.coords, starts, [True] * N, rcom))
        for variant in args.variants:
            for p in args.losses:
                r = run_one(instance, roadmap, starts, goals, lower, variant, rcom, p, D)
                r.update(map=name, N=N, rcom=rcom, variant=variant, loss=p, seed=args.seed)
                emit(r, args.out, drop=("reason",))
    print(f"# load average {os.getloadavg()}", flush=True)


if __name__ == "__main__":
    main()
