"""Start-up benchmark: wall time of whole ``jaxmrta`` processes, against importing JAX.

    python experiments/bench_startup.py [--repeats 5] [--robots 30] [--size 10]

Each row is the median (and the fastest) of ``--repeats`` fresh processes, all measured in
this run, with its ratio to the reference ``python -c "import jax; jax.numpy.zeros(1)
.block_until_ready()"``:

* ``import jax`` alone;
* ``jaxmrta --help``; a bad-input error (``solve`` of a missing file);
* ``jaxmrta instance --scen`` (a MovingAI scenario, no JAX);
* ``jaxmrta solve`` of a random (size x size, N = robots) instance with ``mdta+gm``: with an
  empty persistent compilation cache (cold), with the cache filled by an earlier process
  (warm), and with the cache off;
* inside one process (warm cache, cache off): importing the kernels (JAX), then the first and
  the second ``jaxmrta.solve`` call: what a process pays once for its kernels (compiling them,
  or reading them from the cache), apart from the interpreter's start and JAX's import.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
MAPS = ROOT / "experiments" / "maps"
REFERENCE = "import jax; jax.numpy.zeros(1).block_until_ready()"

IN_PROCESS = """
import json, sys, time
import jaxmrta
inst = jaxmrta.load_instance(sys.argv[1])
t0 = time.perf_counter()
import jaxmrta.kernels
times = [time.perf_counter() - t0]
for _ in range(2):
    t0 = time.perf_counter()
    jaxmrta.solve(inst, "mdta+gm")
    times.append(time.perf_counter() - t0)
print(json.dumps(times))
"""


def wall(argv, env, repeats, setup=None) -> list[float]:
    """Wall seconds of ``repeats`` runs of ``argv`` (``setup()`` before each)."""
    out = []
    for _ in range(repeats):
        if setup:
            setup()
        t0 = time.perf_counter()
        subprocess.run(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                       check=False)
        out.append(time.perf_counter() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--robots", type=int, default=30)
    ap.add_argument("--size", type=int, default=10)
    args = ap.parse_args()
    py, r = sys.executable, args.repeats
    tmp = pathlib.Path(tempfile.mkdtemp(prefix="jaxmrta-startup-"))
    cache = tmp / "cache"
    base = {k: v for k, v in os.environ.items() if not k.startswith("JAXMRTA_")}
    base.setdefault("JAX_PLATFORMS", "cpu")
    warm_env = {**base, "JAXMRTA_CACHE_DIR": str(cache)}
    off_env = {**base, "JAXMRTA_NO_CACHE": "1"}
    cli = [py, "-m", "jaxmrta"]
    inst = tmp / "inst.json"
    subprocess.run(cli + ["instance", "--roadmap", f"grid:{args.size}x{args.size}", "--robots",
                          str(args.robots), "-o", str(inst)], env=off_env, check=True)
    solve = cli + ["solve", str(inst), "--method", "mdta+gm", "-o", str(tmp / "plan.json")]

    def empty_cache():
        shutil.rmtree(cache, ignore_errors=True)

    rows = [
        ("reference: import jax; zeros(1)", wall([py, "-c", REFERENCE], base, r)),
        ("import jax", wall([py, "-c", "import jax"], base, r)),
        ("jaxmrta --help", wall(cli + ["--help"], base, r)),
        ("bad input (solve missing.json)", wall(cli + ["solve", str(tmp / "missing.json"), "--method",
                                                       "mdta"], base, r)),
        ("instance --scen (100 agents)", wall(cli + [
            "instance", "--roadmap", f"movingai:{MAPS / 'random-32-32-10.map'}", "--scen",
            str(MAPS / "random-32-32-10-random-1.scen"), "--robots", "100", "-o",
            str(tmp / "scen.json")], base, r)),
        ("solve, cold cache", wall(solve, warm_env, r, setup=empty_cache)),
    ]
    wall(solve, warm_env, 1)  # fill the cache
    rows.append(("solve, warm cache", wall(solve, warm_env, r)))
    rows.append(("solve, cache off", wall(solve, off_env, r)))
    in_process = {}
    for name, env in (("warm cache", warm_env), ("cache off", off_env)):
        runs = [json.loads(subprocess.run([py, "-c", IN_PROCESS, str(inst)], env=env, check=True,
                                          capture_output=True, text=True).stdout) for _ in range(r)]
        in_process[name] = [statistics.median(t[k] for t in runs) for k in range(3)]
    shutil.rmtree(tmp, ignore_errors=True)

    ref = statistics.median(rows[0][1])
    print(f"# {platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"Python {platform.python_version()}; {args.size}x{args.size} grid, N = {args.robots}, "
          f"mdta+gm; median (min) of {r} processes")
    print()
    print("| process | wall s median | min | / reference |")
    print("|---|---:|---:|---:|")
    for name, times in rows:
        med = statistics.median(times)
        print(f"| {name} | {med:.2f} | {min(times):.2f} | {med / ref:.2f} |")
    print()
    print("| in one process | import JAX s | first solve() s | second solve() s |")
    print("|---|---:|---:|---:|")
    for name, (load, first, second) in in_process.items():
        print(f"| {name} | {load:.2f} | {first:.2f} | {second:.3f} |")


if __name__ == "__main__":
    main()
