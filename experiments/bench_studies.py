"""Study benchmark: whole ``jaxmrta study`` processes against a bare ``import jax`` start.

    python experiments/bench_studies.py [--repeats 2] [--old PATH] [--skip-full] [--keep DIR]
                                        [--formulation F]

Each repeat runs, in this order and each in a fresh process with a fresh store:

* the reference ``python -c "import jax"``;
* ``jaxmrta study experiments/demo.toml --trials 3 --no-figures --no-progress`` (the
  default executor);
* ``jaxmrta study experiments/fig6_3.toml --no-figures --no-progress`` (500 trials, the
  default workers: one per CPU), unless ``--skip-full``;
* with ``--formulation F``, the same study with ``[options."mcta+gm"] formulation = F`` (a
  copy of ``fig6_3.toml`` in the temporary folder; the options change that run's config
  hash), with this version only.

With ``--old PATH`` (a checkout of another version of the package) every study row is run
with that version too, right after this one (``PYTHONPATH=PATH``), so that the two alternate
on a shared machine.  Prints one table: per row the median and the fastest wall time over the
repeats, its ratio to the reference's median measured in the same run, and the load average
before each row; then the per-trial CPU split of the last full study (the main process
and the workers, from ``getrusage`` of the children, against the stored ``solve_time``).
``--keep DIR`` keeps the fig6_3 stores of the last repeat (``new.sqlite``, ``old.sqlite``) for
``experiments/compare_stores.py`` (and ``F.sqlite`` for ``--formulation F``).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import resource
import shutil
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def run(argv, env, cwd) -> tuple[float, float]:
    """``(wall seconds, CPU seconds of the process and its children)`` of one process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(argv, env=env, cwd=cwd, stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        sys.exit(f"{' '.join(map(str, argv))} failed ({done.returncode}): {done.stderr[-800:]}")
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def solve_seconds(db: pathlib.Path) -> float:
    with sqlite3.connect(db) as conn:
        return conn.execute("SELECT SUM(solve_time) FROM rows").fetchone()[0] or 0.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--old", help="a checkout of another version, run beside this one")
    ap.add_argument("--skip-full", action="store_true", help="no full fig6_3 study")
    ap.add_argument("--keep", help="folder for the last repeat's fig6_3 stores")
    ap.add_argument("--formulation", help="also fig6_3 with this MCTA formulation (new only)")
    args = ap.parse_args()
    py = sys.executable
    versions = {"new": str(ROOT)}
    if args.old:
        versions["old"] = os.path.abspath(args.old)
    rows = [("reference: import jax", None, [py, "-c", "import jax"])]
    for name in versions:
        rows.append((f"demo --trials 3 ({name})", name,
                     [py, "-m", "jaxmrta", "study", str(ROOT / "experiments" / "demo.toml"),
                      "--trials", "3", "--no-figures", "--no-progress"]))
    if not args.skip_full:
        for name in versions:
            rows.append((f"fig6_3, 500 trials ({name})", name,
                         [py, "-m", "jaxmrta", "study", str(ROOT / "experiments" / "fig6_3.toml"),
                          "--no-figures", "--no-progress"]))
        if args.formulation:
            rows.append((f"fig6_3, 500 trials, mcta+gm {args.formulation} (new)", "new",
                         [py, "-m", "jaxmrta", "study", "FORMULATION_TOML",
                          "--no-figures", "--no-progress"]))
    walls = {label: [] for label, _, _ in rows}
    loads = {label: [] for label, _, _ in rows}
    split = {}
    print(f"# study benchmark: {platform.processor() or platform.machine()}, {os.cpu_count()} "
          f"cores, start load {os.getloadavg()[0]:.2f}, {args.repeats} repeats", flush=True)
    for _ in range(args.repeats):
        for label, version, argv in rows:
            with tempfile.TemporaryDirectory(prefix="jaxmrta-bench-") as tmp:
                env = dict(os.environ, JAX_PLATFORMS="cpu")
                if version is not None:
                    env["PYTHONPATH"] = versions[version]
                    db = pathlib.Path(tmp) / "s.sqlite"
                    argv = [*argv, "--db", str(db)]
                if "FORMULATION_TOML" in argv:
                    toml = pathlib.Path(tmp) / "fig6_3.toml"
                    toml.write_text((ROOT / "experiments" / "fig6_3.toml").read_text()
                                    + f'\n[options."mcta+gm"]\nformulation = "{args.formulation}"\n')
                    argv = [str(toml) if a == "FORMULATION_TOML" else a for a in argv]
                loads[label].append(os.getloadavg()[0])
                wall, cpu = run(argv, env, tmp)
                walls[label].append(wall)
                if version is not None and "fig6_3" in label:
                    name = args.formulation if "mcta+gm" in label else version
                    split[label] = (wall, cpu, solve_seconds(db))
                    if args.keep:
                        os.makedirs(args.keep, exist_ok=True)
                        shutil.copy(db, os.path.join(args.keep, f"{name}.sqlite"))
                print(f"#   {label}: {wall:.2f} s (load {loads[label][-1]:.1f})", flush=True)
    ref = statistics.median(walls[rows[0][0]])
    print("| process | wall s median | min | / import jax | load at start |")
    print("|---|---:|---:|---:|---|")
    for label, _, _ in rows:
        w = walls[label]
        print(f"| {label} | {statistics.median(w):.2f} | {min(w):.2f} | "
              f"{statistics.median(w) / ref:.2f} | "
              f"{', '.join(f'{x:.1f}' for x in loads[label])} |")
    if split:
        print()
        print("| fig6_3 (last repeat) | wall s | CPU s (all processes) | stored solve_time s |")
        print("|---|---:|---:|---:|")
        for label, (wall, cpu, solve) in split.items():
            print(f"| {label} | {wall:.1f} | {cpu:.1f} | {solve:.1f} |")


if __name__ == "__main__":
    main()
