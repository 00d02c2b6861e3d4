"""The 10,000-robot case side by side: ``tswap -m 5`` and ``jaxmrta solve`` (``mdta+gm
--allow-wait``, both objectives), interleaved, each its whole process timed (wall clock, user
and system CPU of the child, peak resident set), the load average beside every run.

    .venv/bin/python experiments/bench_10k.py [--rounds 2] [--robots 10000]
        [--map warehouse-20-40-10-2-2] [--scen experiments/maps/...-10000agents-1.scen]
        [--tree NAME=PYTHONPATH ...] [--check] [--out DIR]

Every round runs ``tswap -m 5`` (``experiments/peers/build/tswap-app``, built by
``experiments/peers/build_tswap.sh``), then each jaxmrta tree under each objective.  A
``--tree`` puts another checkout first on ``PYTHONPATH`` (``git archive`` of a commit,
with its ``_bfs`` extension built in place) for an A/B in the same run; the default tree is
this checkout's ``jaxmrta``.  ``--check`` runs ``jaxmrta check`` (of this tree) on every plan
and times it.  The table gives each run's figures and its whole process over the nearest
``tswap -m 5`` run's (the one of its round); SoC and makespan are the plan's, ``LB`` and ``b``
its stated bounds (which ``jaxmrta check`` verifies).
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

import bench_peers  # noqa: E402


def load() -> str:
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def timed(cmd: list[str], env: dict | None = None, cwd: str | None = None) -> dict:
    """Run ``cmd``; wall, user + system CPU and peak RSS of the child (``wait4``)."""
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=cwd)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    out, err = p.stdout.read().decode(), p.stderr.read().decode()
    p.stdout.close()
    p.stderr.close()
    return {"wall": wall, "user": ru.ru_utime, "sys": ru.ru_stime, "peak_gb": ru.ru_maxrss / 2**20,
            "rc": os.waitstatus_to_exitcode(status), "out": out, "err": err}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--map", default="warehouse-20-40-10-2-2")
    ap.add_argument("--scen", default=os.path.join(
        HERE, "maps", "warehouse-20-40-10-2-2-10000agents-1.scen"))
    ap.add_argument("--robots", type=int, default=10000)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--tree", action="append", default=[], metavar="NAME=PYTHONPATH")
    ap.add_argument("--objectives", nargs="*", default=["sum", "makespan"])
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--out", help="keep the instance and plans here")
    a = ap.parse_args(argv)
    out = os.path.abspath(a.out or tempfile.mkdtemp(prefix="bench10k-"))
    os.makedirs(out, exist_ok=True)
    jaxmrta = os.path.join(os.path.dirname(sys.executable), "jaxmrta")
    map_path = bench_peers.find_map(a.map)
    free = bench_peers.read_map(map_path)
    _, cells, index = bench_peers.grid_graph(free)
    starts, goals = bench_peers.read_scen(a.scen, index, a.robots)
    tsw = os.path.join(out, "instance-tswap.txt")
    bench_peers.write_tswap_instance(tsw, map_path, cells, starts, goals, 600)
    inst = os.path.join(out, "instance.json")
    subprocess.run([jaxmrta, "instance", "--roadmap", f"movingai:{map_path}", "--scen", a.scen,
                    "--robots", str(a.robots), "-o", inst], check=True)
    trees = [("this", None)] + [tuple(t.split("=", 1)) for t in a.tree]
    rows = []
    for rnd in range(a.rounds):
        before = load()
        r = timed([bench_peers.TSWAP_APP, "-i", tsw, "-o", os.path.join(out, "tswap-m5.txt"),
                   "-s", "TSWAP", "-m", "5"])
        with open(os.path.join(out, "tswap-m5.txt")) as f:
            solved, ms, paths = bench_peers.read_tswap_log(f.read())
        arr = bench_peers.arrivals(paths) if solved else []
        m5 = r["wall"]
        rows.append(dict(run="tswap -m 5", round=rnd, load=f"{before} -> {load()}", **r,
                         soc=sum(arr), makespan=max(arr) if arr else None, ratio=1.0))
        for name, path in trees:
            env = dict(os.environ)
            if path:
                env["PYTHONPATH"] = path + os.pathsep + env.get("PYTHONPATH", "")
            for obj in a.objectives:
                plan = os.path.join(out, f"{name}-{obj}-{rnd}.json")
                before = load()
                cmd = [sys.executable, "-m", "jaxmrta", "solve", inst, "--method", "mdta+gm",
                       "--semantics", "stay", "--allow-wait", "-o", plan]
                if obj == "makespan":
                    cmd += ["--objective", "makespan"]
                r = timed(cmd, env, cwd=out)  # not this checkout: `-m` reads the cwd first
                with open(plan) as f:
                    p = json.load(f)
                row = dict(run=f"{name} {obj}", round=rnd, load=f"{before} -> {load()}", **r,
                           soc=p["sum_of_costs"], makespan=p["makespan"], LB=p["lower_bound"],
                           b=p["makespan_lower_bound"], ratio=r["wall"] / m5,
                           cpu_time=p["stats"].get("cpu_time"), plan=plan)
                rows.append(row)
                if a.check:
                    before = load()
                    c = timed([sys.executable, "-m", "jaxmrta", "check", inst, plan,
                               "--semantics", "stay"], cwd=out)
                    rows.append(dict(run=f"check {name} {obj}", round=rnd,
                                     load=f"{before} -> {load()}", **c, ratio=None))
    print("| run | round | load (1, 5, 15 min) before -> after | wall s | user s | sys s | "
          "peak GB | SoC | SoC/LB | makespan | b | wall / tswap -m 5 |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        lb, soc = r.get("LB"), r.get("soc")
        socl = f"{soc / lb:.3f}" if lb and soc else "-"
        ratio = "-" if r.get("ratio") is None else f"{r['ratio']:.2f}"
        print(f"| {r['run']} | {r['round']} | {r['load']} | {r['wall']:.2f} | {r['user']:.2f} | "
              f"{r['sys']:.2f} | {r['peak_gb']:.2f} | {soc or '-'} | {socl} | "
              f"{r.get('makespan') or '-'} | {r.get('b', '-')} | {ratio} |"
              + ("" if r["rc"] == 0 else f" exit {r['rc']}"))
    same = {}
    for r in rows:
        if r.get("plan"):
            with open(r["plan"]) as f:
                p = json.load(f)
            same.setdefault(r["run"].split()[-1], set()).add(
                json.dumps([p["assignment"], p["paths"]]))
    print("\nplans per objective across trees and rounds:",
          {k: f"{len(v)} distinct" for k, v in same.items()}, "| dir:", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
