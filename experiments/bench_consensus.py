"""CBAA's and the distributed auction's simulated rounds against an earlier revision of
``jaxmrta/decentral/cbaa.py``: the same rounds, stops and assignments, and the time of each.

    .venv/bin/python experiments/bench_consensus.py [--rev REV] [--cases MAP:N ...]

Loads ``cbaa.py`` as of git revision ``REV`` (default: the one before the flooded
consensus; ``3c1d84d~1`` is the one before the consensus over compressed rows) beside the
working tree's, and runs ``run_auction`` (``epsilon = 1``) and ``run_cbaa`` of both on the
instances of ``bench_decentral.py`` (``N`` random starts and goals, numpy seed 0, ``R_com``
the longest spanning-tree edge of the starts, bids the hop distances), one after the other
in this process; prints the wall time of each, their ratio, and whether rounds, converged
round, every robot's stopping round, the assignment and the messages are identical.  The
load average is printed.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from bench_decentral import map_path  # noqa: E402
from bench_scale import connecting_rcom, random_agents  # noqa: E402

CASES = ("room-32-32-4:400", "warehouse-10-20-10-2-1:400", "random-32-32-10:400")


def old_module(rev: str):
    src = subprocess.run(["git", "show", f"{rev}:jaxmrta/decentral/cbaa.py"], cwd=HERE,
                         check=True, capture_output=True, text=True).stdout
    with tempfile.NamedTemporaryFile("w", suffix=".py", delete=False) as f:
        f.write(src)
    spec = importlib.util.spec_from_file_location("jaxmrta.decentral._cbaa_before", f.name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    os.unlink(f.name)
    return module


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rev", default="44c3de1")
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    args = ap.parse_args()
    import jaxmrta.decentral.cbaa as new
    from jaxmrta.decentral import MessageCounter, neighbourhoods
    from jaxmrta.inputs.gridmap import from_movingai
    from jaxmrta.paths.graphs import distances_from_goals

    old = old_module(args.rev)
    print(f"# load average {os.getloadavg()}")
    print("| map | N | protocol | rounds | before s | now s | ratio | identical |")
    print("|---|---|---|---|---|---|---|---|")
    for case in args.cases:
        name, N = case.split(":")
        N = int(N)
        roadmap = from_movingai(map_path(name))
        starts, goals = random_agents(roadmap, N)
        nbrs = neighbourhoods(roadmap.coords, starts, [True] * N, connecting_rcom(roadmap, starts))
        F = distances_from_goals(roadmap, goals)[:, starts].T.astype(float)
        for fn, kw in (("run_auction", {"epsilon": 1.0}), ("run_cbaa", {})):
            runs = []
            for module in (old, new):
                counter = MessageCounter()
                t0 = time.perf_counter()
                res = getattr(module, fn)(F, nbrs, counter, **kw)
                runs.append((time.perf_counter() - t0, res, counter.as_dict()))
            (ta, a, ma), (tb, b, mb) = runs
            same = (a.rounds == b.rounds and a.converged == b.converged and ma == mb
                    and (a.stopped == b.stopped).all() and (a.assignment == b.assignment).all())
            print(f"| {name} | {N} | {fn[4:]} | {b.rounds} | {ta:.2f} | {tb:.2f} | "
                  f"{ta / tb:.2f} | {same} |", flush=True)
    print(f"# load average {os.getloadavg()}")


if __name__ == "__main__":
    main()
