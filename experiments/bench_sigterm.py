"""How long a study takes to end after SIGTERM: to its "interrupted" line, and to the exit
of its process (the README's promise: within POLL = 0.2 s while it waits on its workers).

Runs ``jaxmrta study`` (the local pool, 2 workers, real methods on grid:10x10, N = 30) in a
subprocess, waits until ``--rows`` rows are stored, sends SIGTERM, and times the line on
stderr and the process's exit; repeated ``--runs`` times on one store (each run resumes),
alternating the command line as installed (``python -m jaxmrta``: it ends with ``os._exit``
after the line) with the same command ended by the interpreter's own finalization
(``sys.exit(_main())``: the baseline).

    python experiments/bench_sigterm.py [--runs 5] [--rows 3]
"""

from __future__ import annotations

import argparse
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time

CONFIG = """name = "term"
trials = 100000
seed = 0
roadmaps = ["grid:10x10"]
robots = [30]
methods = ["mdta", "mdta+gm", "mcta+gm"]
"""


def stored(db: str) -> int:
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as conn:
            return conn.execute("SELECT COUNT(*) FROM rows").fetchone()[0]
    except sqlite3.Error:
        return 0


def one_run(cmd, db: str, rows: int) -> tuple[float, float]:
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    start = stored(db)
    while stored(db) < start + rows:
        time.sleep(0.05)
    line_at = []

    def read():
        for line in proc.stderr:
            if "interrupted" in line and not line_at:
                line_at.append(time.perf_counter())

    reader = threading.Thread(target=read)
    reader.start()
    t0 = time.perf_counter()
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=120)
    t_exit = time.perf_counter()
    reader.join()
    assert proc.returncode == 130, proc.returncode
    return line_at[0] - t0, t_exit - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--rows", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        config = os.path.join(tmp, "term.toml")
        with open(config, "w") as f:
            f.write(CONFIG)
        db = os.path.join(tmp, "term.sqlite")
        study = ["study", config, "--db", db, "--workers", "2", "--executor", "local",
                 "--no-progress", "--no-figures"]
        commands = {
            "finalize": [sys.executable, "-c",
                         "import sys; from jaxmrta.cli import _main; sys.exit(_main(None))", *study],
            "os._exit": [sys.executable, "-m", "jaxmrta", *study],
        }
        print(f"load average {os.getloadavg()[0]:.1f}")
        print("run  command   line [s]  exit [s]")
        times = {k: ([], []) for k in commands}
        for n in range(args.runs):
            for name, cmd in commands.items():
                line, done = one_run(cmd, db, args.rows)
                times[name][0].append(line)
                times[name][1].append(done)
                print(f"{n:3d}  {name:8s}  {line:8.3f}  {done:8.3f}")
        for name, (lines, exits) in times.items():
            lines.sort()
            exits.sort()
            print(f"{name:8s} median: line {lines[len(lines) // 2]:.3f} s, exit "
                  f"{exits[len(exits) // 2]:.3f} s")
        print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
