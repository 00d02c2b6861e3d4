"""The decentralized methods at field sizes: dec-mdta+gm as the thesis runs it and with the
options beyond it, beside the centralized mdta+gm and TSWAP, under "stay" with waits.

    .venv/bin/python experiments/bench_decentral.py [--cases MAP:N ...] [--variants V ...]
        [--seed S] [--out rows.jsonl]
    .venv/bin/python experiments/bench_decentral.py --report rows.jsonl   # the markdown table

Instances: on each MovingAI map (``/work/shared/maps`` or ``experiments/maps``), ``N``
distinct random starts and goals in the largest connected component, from ``numpy`` seed 0
or ``--seed`` (``bench_scale.random_agents``: the same draw as ``bench_scale.py``).  ``R_com`` = the longest
edge of the Euclidean minimum spanning tree of the starts, at least 2
(``bench_scale.connecting_rcom``).  ``LB`` = the Hungarian optimum of the distances.

Variants (each one ``jaxmrta.solve`` call under ``semantics="stay"``, ``allow_wait=True``):

* ``thesis``: ``dec-mdta+gm``, CBAA and Algorithms 5-7 (the defaults);
* ``auction``: ``assignment="auction"`` (the distributed auction, ``epsilon = 1``);
* ``swap``: ``resolution="swap"`` (improving goal exchanges between robots that meet);
* ``auction+swap``: both;
* ``local``, ``auction+local``: ``resolution="local"`` (resolve only what collides in the
  coming move, defer the rest; exchanges that keep the summed distance, pair waits,
  Algorithm 7 or a hold, whichever adds least to the arrival times), with CBAA or the auction;
* ``relay``, ``auction+relay-plain``: ``resolution="relay"`` (``"local"``, and each moving
  robot's plan relayed ``jaxmrta.decentral.relay.RELAY_HOPS`` hops, so that a robot parked on
  it is sent on before that robot comes near), with CBAA or the auction (``epsilon = 1``);
* ``auction+relay``: the method ``dec-auction+relay`` (its preset, ``FIELD_PRESET``: the
  auction with ``balance`` at ``epsilon = 0.25``, the balancing exchanges, the relay);
* ``mdta+gm``: the centralized method, for reference;
* ``tswap``: TSWAP (``jaxmrta.paths.tswap``) from the Hungarian assignment, the field's local
  rule, for reference (pymapf's LaCAM and PIBT when ``pymapf`` is installed: ``lacam``,
  ``pibt``).

Columns: wall time of the call (and ``cpu``, the process's CPU time over the call, which the
other processes on a shared machine inflate less), status, SoC/LB (sum over robots of the arrival time, waits
included, over LB), validity by ``jaxmrta.check_plan`` and by ``bench_scale.check`` (the
scripts' own Definition 1 check), CBAA (or auction) rounds and the communication graph's
diameter at ``t = 0``, messages in all and per robot (``relay``: of them the relay's, its
flood and the relayed meetings' forwards), whether the complete fallback ran.
``sha``: a digest of the plan (assignment and paths), to compare source trees run on the same
instance (``PYTHONPATH=TREE`` runs another tree's ``jaxmrta``).  Each solve runs in this
process, one after another; the load average is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from bench_scale import check, connecting_rcom, hungarian, random_agents  # noqa: E402

MAP_DIRS = ("/work/shared/maps", os.path.join(HERE, "maps"))
CASES = ("random-32-32-10:200", "random-32-32-10:400", "room-32-32-4:200", "room-32-32-4:400",
         "warehouse-10-20-10-2-1:200", "warehouse-10-20-10-2-1:400")
VARIANTS = {
    "thesis": {},
    "auction": {"assignment": "auction"},
    "swap": {"resolution": "swap"},
    "auction+swap": {"assignment": "auction", "resolution": "swap"},
    "local": {"resolution": "local"},
    "auction+local": {"assignment": "auction", "resolution": "local"},
    "relay": {"resolution": "relay"},
    "auction+relay": None,  # dec-auction+relay's preset (jaxmrta.methods.planning.FIELD_PRESET)
    "auction+relay-plain": {"assignment": "auction", "resolution": "relay"},
}
REFERENCES = ("mdta+gm", "tswap", "lacam", "pibt")


def map_path(name: str) -> str:
    for d in MAP_DIRS:
        p = os.path.join(d, f"{name}.map")
        if os.path.exists(p):
            return p
    raise SystemExit(f"no map {name}.map in {', '.join(MAP_DIRS)}")


def plan_digest(plan) -> str:
    """A SHA-256 (16 hex digits) of a plan's assignment and paths: two source trees give the
    same plan where the digests agree (as ``same_plans.py``)."""
    import hashlib

    blob = json.dumps([[int(j) for j in plan.assignment],
                       [[int(v) for v in p] for p in plan.paths]]).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def run_variant(instance, roadmap, starts, goals, phi, lower, variant: str, rcom: float) -> dict:
    from jaxmrta import check_plan, solve
    from jaxmrta.decentral.cbaa import diameter
    from jaxmrta.decentral.comm import neighbourhoods

    t0, c0 = time.perf_counter(), time.process_time()
    if variant in VARIANTS:
        if VARIANTS[variant] is None:
            plan = solve(instance, "dec-auction+relay", semantics="stay", rcom=rcom)
        else:
            plan = solve(instance, "dec-mdta+gm", semantics="stay", allow_wait=True, rcom=rcom,
                         **VARIANTS[variant])
    elif variant == "mdta+gm":
        plan = solve(instance, "mdta+gm", semantics="stay", allow_wait=True)
    else:
        return run_peer(instance, roadmap, starts, goals, phi, lower, variant)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    paths = [list(p) for p in plan.paths]
    soc = sum(len(p) - 1 for p in paths)
    ok, problem = check_plan(instance, plan)
    own = check(roadmap, starts, goals, list(plan.assignment), paths, "stay")
    s = plan.stats
    row = {"wall": wall, "cpu": cpu, "status": str(plan.status), "ratio": soc / lower,
           "check_plan": bool(ok),
           "valid": own == "", "problem": own or problem, "sha": plan_digest(plan)}
    if variant in VARIANTS:
        N = len(starts)
        nbrs = neighbourhoods(roadmap.coords, starts, [True] * N, rcom)
        row.update(rounds=s["cbaa_rounds"], converged=s["cbaa_converged"],
                   diameter=diameter(nbrs), messages=s["messages"],
                   per_robot=s["messages"] / N, fallback=s["fallback_step"] >= 0,
                   execution_time=s["execution_time"],
                   initial_ratio=s["initial_total_distance"] / lower,
                   improving_exchanges=s.get("improving_exchanges", 0),
                   relay_messages=s["messages_relay"], relayed_meetings=s["relayed_meetings"],
                   soc=soc, lower=lower)
    return row


def run_peer(instance, roadmap, starts, goals, phi, lower, variant: str) -> dict:
    from jaxmrta import check_plan
    from jaxmrta.paths.fields import neighbour_lists
    from jaxmrta.paths.graphs import distances_from_goals
    from jaxmrta.paths.tswap import tswap

    t0 = time.perf_counter()
    if variant == "tswap":
        out = tswap(neighbour_lists(roadmap), starts, goals, phi,
                    distances_from_goals(roadmap, goals))
        if out is None:
            return {"status": "no plan (step bound)"}
        phi_out, paths = list(out[0]), [list(p) for p in out[1]]
    else:
        try:
            import pymapf  # noqa: F401
            from bench_scale import _pymapf_plan
        except ImportError:
            return {"status": "not run (pymapf not installed)"}
        paths = _pymapf_plan(roadmap, starts, goals, phi, variant, 60.0)
        if paths is None:
            return {"status": "no solution"}
        phi_out = phi
    wall = time.perf_counter() - t0
    own = check(roadmap, starts, goals, phi_out, paths, "stay")
    ok, problem = check_plan(instance, {"assignment": phi_out, "paths": paths}, "stay")
    return {"wall": wall, "status": "ok", "ratio": sum(len(p) - 1 for p in paths) / lower,
            "check_plan": bool(ok), "valid": own == "", "problem": own or problem}


def report(rows: list[dict]) -> str:
    out = ["| map | N | R_com | method | time s | status | SoC/LB | valid (own / check_plan) | "
           "initial/LB | rounds (converged) | diameter | messages | per robot | relay | fallback |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    def cell(r, key, fmt):
        return fmt % r[key] if r.get(key) is not None else "-"

    for r in rows:
        def f(key, fmt, r=r):
            return cell(r, key, fmt)
        valid = f"{r['valid']} / {r['check_plan']}" if "valid" in r else "-"
        rounds = f"{r['rounds']} ({r['converged']})" if "rounds" in r else "-"
        where = r["map"] if not r.get("seed") else f"{r['map']} (seed {r['seed']})"
        out.append(f"| {where} | {r['N']} | {r['rcom']:.2f} | {r['variant']} | "
                   f"{f('wall', '%.1f')} | {r['status']} | {f('ratio', '%.3f')} | {valid} | "
                   f"{f('initial_ratio', '%.3f')} | {rounds} | {f('diameter', '%d')} | "
                   f"{f('messages', '%d')} | {f('per_robot', '%.0f')} | "
                   f"{f('relay_messages', '%d')} | "
                   f"{r['fallback'] if 'fallback' in r else '-'} |")
    return "\n".join(out)


def field_case(case: str, seed: int):
    """``"MAP:N"`` as this benchmark draws it: ``(name, N, roadmap, starts, goals, phi, lower,
    rcom, instance)`` with the Hungarian assignment and bound and the connecting ``R_com``."""
    from jaxmrta import make_instance
    from jaxmrta.inputs.gridmap import from_movingai

    name, N = case.split(":")
    N = int(N)
    roadmap = from_movingai(map_path(name))
    starts, goals = random_agents(roadmap, N, seed)
    phi, lower, _ = hungarian(roadmap, starts, goals)
    rcom = connecting_rcom(roadmap, starts)
    return name, N, roadmap, starts, goals, phi, lower, rcom, make_instance(roadmap, starts, goals)


def emit(r: dict, out: str | None, drop: tuple = ()) -> None:
    """Append the record ``r`` to the JSON-lines file ``out`` and print it, rounded, without
    the keys in ``drop``."""
    if out:
        with open(out, "a") as f:
            f.write(json.dumps(r) + "\n")
    print(json.dumps({k: (round(v, 3) if isinstance(v, float) else v)
                      for k, v in r.items() if k not in drop}), flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--variants", nargs="*", default=[*VARIANTS, *REFERENCES])
    ap.add_argument("--seed", type=int, default=0, help="numpy seed of the starts and goals")
    ap.add_argument("--out")
    ap.add_argument("--report")
    args = ap.parse_args()
    if args.report:
        with open(args.report) as f:
            print(report([json.loads(line) for line in f if line.strip()]))
        return
    print(f"# load average {os.getloadavg()}", flush=True)
    for case in args.cases:
        name, N, roadmap, starts, goals, phi, lower, rcom, instance = field_case(case, args.seed)
        for variant in args.variants:
            r = run_variant(instance, roadmap, starts, goals, phi, lower, variant, rcom)
            r.update(map=name, N=N, rcom=rcom, variant=variant, seed=args.seed)
            emit(r, args.out)
    print(f"# load average {os.getloadavg()}", flush=True)


if __name__ == "__main__":
    main()
