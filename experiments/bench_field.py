"""The field study's targets: a study at the multi-agent path-finding papers' sizes on one
machine and on a Dask cluster, its rows, its kept plans, its memory and its overhead.

    python experiments/bench_field.py [--robots 100 400 1000] [--trials 5] [--workers 2]
                                      [--out DIR] [--no-dask]

Writes the study config (warehouse-10-20-10-2-1, random deployments, "stay", ``mdta+gm`` with
waits under the makespan objective and ``mdta+st``, ``keep_plans = true``) into ``DIR``, then:

1. runs ``jaxmrta study`` on a local process pool of ``--workers`` workers, sampling every
   0.1 s the resident memory of the study's processes (the command and all its descendants,
   summed), and its wall time;
2. counts the rows by status and computes the study's overhead: its wall time minus the sum
   of its runs' solve times over the workers, as a share of the wall time, both for the
   whole command (interpreter start, report and figure included) and for the study proper
   (``run_study``, whose elapsed time the command prints);
3. writes every kept plan with ``jaxmrta report DB --plans DIR`` and runs ``jaxmrta check``
   on each (instance and plan JSON, as any other checker would read them);
4. runs the same study on a Dask ``LocalCluster`` of ``--workers`` workers (the same
   sampling) and compares its rows with the local ones (``experiments/compare_stores.py``).

Prints one table per step and the verdict on each target: every row ``ok``, every plan
passes ``check``, peak memory of all processes under 3 GB, overhead under 20 %, Dask rows
equal.  Exit 1 when a target fails.
"""

from __future__ import annotations

import argparse
import collections
import glob
import json
import os
import re
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time

import psutil

HERE = os.path.dirname(os.path.abspath(__file__))
MAP = os.path.join(HERE, "maps", "warehouse-10-20-10-2-1.map")
EXE = os.path.join(os.path.dirname(sys.executable), "jaxmrta")
GB = 1e9

CONFIG = """name = "field_bench"
trials = {trials}
seed = 0
semantics = "stay"
roadmaps = ["movingai:{map}"]
robots = {robots}
methods = ["mdta+gm", "mdta+st"]
time_limit = {time_limit}
keep_plans = true
figures = ["scaling"]

[options."mdta+gm"]
allow_wait = true
objective = "makespan"
"""


def _tree_rss(proc: psutil.Process) -> int:
    """Resident bytes of ``proc`` and all its descendants."""
    total = 0
    try:
        procs = [proc, *proc.children(recursive=True)]
    except psutil.NoSuchProcess:
        return 0
    for p in procs:
        try:
            total += p.memory_info().rss
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            pass
    return total


def run_measured(args: list[str], cwd: str) -> dict:
    """Run ``args``; its wall time, exit code, output tail, and the peak of the summed
    resident memory of the process and its descendants (sampled every 0.1 s)."""
    peak = [0, 0]  # bytes, processes at the peak
    t0 = time.perf_counter()
    proc = subprocess.Popen(args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    ps = psutil.Process(proc.pid)
    done = threading.Event()

    def sample():
        while not done.is_set():
            rss = _tree_rss(ps)
            if rss > peak[0]:
                try:
                    n = 1 + len(ps.children(recursive=True))
                except psutil.NoSuchProcess:
                    n = 0
                peak[:] = [rss, n]
            done.wait(0.1)

    watcher = threading.Thread(target=sample, daemon=True)
    watcher.start()
    out, _ = proc.communicate()
    wall = time.perf_counter() - t0
    done.set()
    watcher.join()
    study = re.search(r"^study .*?, ([0-9.]+) s; store", out, re.M)
    return {"rc": proc.returncode, "wall": wall, "peak": peak[0], "procs": peak[1],
            "study": float(study.group(1)) if study else float("nan"),
            "tail": out.strip().splitlines()[-1:] if out.strip() else []}


def rows_of(db: str) -> list[dict]:
    conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    conn.row_factory = sqlite3.Row
    rows = [dict(r) for r in conn.execute("SELECT * FROM rows")]
    conn.close()
    return rows


def _median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2] if xs else float("nan")


def table(rows: list[dict]) -> None:
    """Runs, successes, the two ratios and the solve time by N and method."""
    by = collections.defaultdict(list)
    for r in rows:
        by[(r["n_robots"], r["method"])].append(r)
    print("| N | method | runs | ok | SoC/LB (median) | makespan/b (median) | solve s (median) | "
          "solve s (max) |")
    print("|---|---|---|---|---|---|---|---|")
    for (n, m), rs in sorted(by.items()):
        soc = [r["sum_of_costs"] / r["lower_bound"] for r in rs if r.get("sum_of_costs")]
        mk = [r["makespan"] / r["makespan_lower_bound"] for r in rs
              if r.get("makespan") and r.get("makespan_lower_bound")]
        st = [r["solve_time"] for r in rs if r.get("solve_time") is not None]
        print(f"| {n} | {m} | {len(rs)} | {sum(r['status'] == 'ok' for r in rs)} | "
              f"{_median(soc):.3f} | {_median(mk):.3f} | {_median(st):.2f} | {max(st):.2f} |")


def summarize(rows: list[dict], wall: float, workers: int) -> dict:
    solve = sum(r["solve_time"] or 0 for r in rows)
    overhead = wall - solve / workers
    return {"solve": solve, "overhead": overhead, "share": overhead / wall,
            "ok": all(r["status"] == "ok" for r in rows),
            "statuses": collections.Counter(r["status"] for r in rows)}


def overheads(rows: list[dict], res: dict, workers: int) -> tuple[str, float]:
    """A line on the overhead of the command and of the study proper; the latter's share."""
    s = summarize(rows, res["wall"], workers)
    study = summarize(rows, res["study"], workers)
    return (f"solve time summed {s['solve']:.1f} s over {workers} workers; overhead of the "
            f"command {s['overhead']:.1f} s = {100 * s['share']:.1f} % of its {res['wall']:.1f} s, "
            f"of the study proper {study['overhead']:.1f} s = {100 * study['share']:.1f} % of "
            f"its {res['study']:.1f} s; statuses {dict(s['statuses'])}"), study["share"]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, nargs="+", default=[100, 400, 1000])
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--time-limit", type=float, default=600,
                    help="seconds per run (default 600: no run reaches it, so the local and "
                         "Dask rows can be compared)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--no-dask", action="store_true")
    a = ap.parse_args()
    out = a.out or tempfile.mkdtemp(prefix="bench-field-")
    os.makedirs(out, exist_ok=True)
    cfg = os.path.join(out, "field_bench.toml")
    with open(cfg, "w", encoding="utf-8") as f:
        f.write(CONFIG.format(trials=a.trials, map=MAP, robots=json.dumps(a.robots),
                              time_limit=a.time_limit))
    print(f"# field benchmark: warehouse-10-20-10-2-1, N = {a.robots}, {a.trials} trials, "
          f"{a.workers} workers, load {os.getloadavg()[0]:.1f}; folder {out}\n")
    verdicts = []

    # 1-2. the local pool
    local_db = os.path.join(out, "local", "field_bench.sqlite")
    res = run_measured([EXE, "study", cfg, "--db", local_db, "--workers", str(a.workers),
                        "--executor", "local", "--no-progress"], out)
    if res["rc"]:
        print(f"the local study exits {res['rc']}: {res['tail']}")
        return 1
    print(f"## local pool ({a.workers} workers): wall {res['wall']:.1f} s (the study "
          f"{res['study']:.1f} s), peak memory "
          f"{res['peak'] / GB:.2f} GB over {res['procs']} processes, load "
          f"{os.getloadavg()[0]:.1f}\n")
    rows = rows_of(local_db)
    table(rows)
    line, share = overheads(rows, res, a.workers)
    print(f"\n{line}\n")
    verdicts += [("every row ok", all(r["status"] == "ok" for r in rows)),
                 ("peak memory < 3 GB (local)", res["peak"] < 3 * GB),
                 ("overhead of the study < 20 % of its wall time (local)", share < 0.2)]

    # 3. the kept plans, checked
    plans = os.path.join(out, "plans")
    r = subprocess.run([EXE, "report", local_db, "--plans", plans, "-o",
                        os.path.join(out, "report.md")], capture_output=True, text=True)
    files = sorted(glob.glob(os.path.join(plans, "*.plan.json")))
    t0 = time.perf_counter()
    bad = [p for p in files
           if subprocess.run([EXE, "check", p.replace(".plan.json", ".instance.json"), p],
                             capture_output=True).returncode != 0]
    n_rows = len(rows_of(local_db))
    print(f"## kept plans: report --plans exits {r.returncode}, {len(files)} plans for {n_rows} "
          f"rows, {len(files) - len(bad)} pass `jaxmrta check` ({time.perf_counter() - t0:.0f} s)\n")
    verdicts.append(("every plan written and passing check",
                     r.returncode == 0 and len(files) == n_rows and not bad))

    # 4. the same study on a Dask LocalCluster
    if not a.no_dask:
        dask_db = os.path.join(out, "dask", "field_bench.sqlite")
        res = run_measured([EXE, "study", cfg, "--db", dask_db, "--workers", str(a.workers),
                            "--executor", "dask", "--no-progress", "--no-figures"], out)
        if res["rc"]:
            print(f"the Dask study exits {res['rc']}: {res['tail']}")
            return 1
        print(f"## Dask LocalCluster ({a.workers} workers): wall {res['wall']:.1f} s (the study "
              f"{res['study']:.1f} s), peak memory "
              f"{res['peak'] / GB:.2f} GB over {res['procs']} processes, load "
              f"{os.getloadavg()[0]:.1f}\n")
        rows = rows_of(dask_db)
        table(rows)
        line, share = overheads(rows, res, a.workers)
        print(f"\n{line}\n")
        cmp = subprocess.run([sys.executable, os.path.join(HERE, "compare_stores.py"), local_db,
                              dask_db], capture_output=True, text=True)
        print("compare_stores.py local dask: " + " / ".join(cmp.stdout.strip().splitlines()[:3])
              + "\n")
        verdicts += [("peak memory < 3 GB (Dask)", res["peak"] < 3 * GB),
                     ("Dask rows equal the local ones", cmp.returncode == 0)]

    print("| target | held |\n|---|---|")
    for what, held in verdicts:
        print(f"| {what} | {'yes' if held else 'NO'} |")
    return 0 if all(h for _, h in verdicts) else 1


if __name__ == "__main__":
    sys.exit(main())
