"""jaxmrta's mdta+gm beside the field's solvers of the same problem on one MovingAI instance:
Kei18/tswap's TSWAP (default and ``-m 5``) and makespan-optimal FlowNetwork, and pymapf's
LaCAM, every plan checked by ``jaxmrta check``.

    .venv/bin/python experiments/bench_peers.py --map warehouse-10-20-10-2-1 --robots 1000
        [--seed 0 | --scen FILE] [--timeout 120] [--lacam-timeout 60] [--cap-gb 4]
        [--methods M ...] [--tswap BIN] [--out case.json]
    .venv/bin/python experiments/bench_peers.py --report case1.json case2.json ...
    .venv/bin/python experiments/bench_peers.py --targets DIR [--timeout 300]  # TARGET_CASES

``--map``: a name in ``experiments/maps`` or ``../shared/maps`` (or a path to a ``.map``).
The instance: ``--robots`` distinct random starts and distinct random goals in the largest
connected component of the map's 4-connected grid, from ``numpy.random.default_rng(seed)``
(the same draw as ``bench_scale.py``), written as a MovingAI ``.scen``; or with ``--scen``
the first ``--robots`` agents of that scenario.  Each tool gets it in its own format: jaxmrta
through ``jaxmrta instance --roadmap movingai:MAP --scen SCEN``, tswap as its instance text
(``map_file=``, ``agents=``, ``max_comp_time=`` ms, one ``x_s,y_s,x_g,y_g`` line an agent).

Methods (``--methods``, default all), each a child process under the timeout and a resident
memory cap (killed past either):

* ``tswap`` (TSWAP, its default assignment mode 0, bottleneck-linear), ``tswap-m5`` (``-m 5``,
  greedy-swap), ``flownetwork`` (FlowNetwork ``-l``: makespan optimal, its search started at
  the bottleneck bound): ``experiments/peers/build/tswap-app``, built by
  ``experiments/peers/build_tswap.sh`` (README there); rows say "not built" without it.
* ``mdta+gm`` and ``mdta+gm/makespan``: ``jaxmrta solve --method mdta+gm --semantics stay
  --allow-wait`` with the default objective (sum, eq. B.1) and with ``--objective makespan``
  (rows say "no --objective" on a CLI without it).
* ``lacam``: pymapf's LaCAM (``pip install -e .[bench]``) given the Hungarian assignment below,
  with ``--lacam-timeout`` as its time limit.

Columns: ``status``; ``valid`` (``jaxmrta check`` under "stay": the plan's own figures, every
robot at its assigned goal, collision-free; for tswap's unlabelled output the assignment is
read from the final cells); ``SoC/LB`` (sum over robots of the arrival time, the last step off
the final cell plus one, over ``LB`` the least total distance of any assignment,
``scipy.optimize.linear_sum_assignment``); ``mk/b`` (makespan over ``b``, the least possible
longest distance of any assignment, :func:`bounds`; no plan can finish earlier); ``solver s``
(the tool's own figure: tswap's ``comp_time``, jaxmrta's ``wall_time`` plus
``evaluation_time``, LaCAM's call; map reading and process start excluded); ``process s``
(the whole command); ``peak GB`` (the child's peak resident set, :func:`watched`); ``/TSWAP``
(solver time over TSWAP default's); ``process /m5`` (the whole command over ``tswap -m 5``'s).
Distances and bounds come from this script's own reading
of the ``.map`` and breadth-first search (``scipy.sparse.csgraph.shortest_path``), not from
jaxmrta, and are kept in ``experiments/peers/build/bounds/`` (minutes at 10,000 robots).

``--report`` prints the markdown table of saved cases and, for ``mdta+gm/makespan``, the
targets: ``SoC/LB <= 1.05``, ``makespan <= max(b + 2, ceil(1.10 b))``, solver time (tables
included) ``<=`` TSWAP default's wherever that is at least 0.1 s (when TSWAP default was killed
past the timeout, the time it ran), peak ``<= 3 GB``.  ``--targets DIR`` runs the cases of
``TARGET_CASES`` one at a time into ``DIR`` (a case already there is kept) and prints that
report.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
MAP_DIRS = (os.path.join(HERE, "maps"), os.path.join(HERE, "..", "..", "shared", "maps"),
            os.path.join(HERE, "..", "shared", "maps"), "/work/shared/maps")
TSWAP_APP = os.path.join(HERE, "peers", "build", "tswap-app")
BOUNDS_CACHE = os.path.join(HERE, "peers", "build", "bounds")
TSWAP_RUNS = {"tswap": ["-s", "TSWAP"], "tswap-m5": ["-s", "TSWAP", "-m", "5"],
              "flownetwork": ["-s", "FlowNetwork", "-l"]}
OURS = {"mdta+gm": [], "mdta+gm/makespan": ["--objective", "makespan"]}
METHODS = ("tswap", "tswap-m5", "flownetwork", "mdta+gm", "mdta+gm/makespan", "lacam")
#: The targets of ``mdta+gm/makespan`` (module docstring).
SOC_TARGET, MK_SLACK, MK_FACTOR, TIME_FLOOR, GB_TARGET = 1.05, 2, 1.10, 0.1, 3.0
_BFS_BATCH = 256
_CELL = re.compile(r"\((\d+),(\d+)\)")
_FREE = frozenset(".GS")


# ---------------------------------------------------------------------------------------------
# The instance, read and written without jaxmrta


def find_map(name: str) -> str:
    if os.path.isfile(name):
        return os.path.abspath(name)
    for d in MAP_DIRS:
        path = os.path.join(d, name if name.endswith(".map") else f"{name}.map")
        if os.path.isfile(path):
            return os.path.abspath(path)
    sys.exit(f"bench_peers: no map {name!r} in {', '.join(MAP_DIRS[:2])}")


def read_map(path: str) -> np.ndarray:
    """``bool[H, W]``: the free cells of a MovingAI ``.map`` (``.``, ``G``, ``S``)."""
    with open(path) as f:
        lines = f.read().splitlines()
    head = {k: v for k, v in (ln.split(maxsplit=1) for ln in lines[:4] if " " in ln)}
    H, W = int(head["height"]), int(head["width"])
    body = lines[lines.index("map") + 1:][:H]
    return np.array([[c in _FREE for c in row[:W]] for row in body], dtype=bool)


def grid_graph(free: np.ndarray):
    """``(graph, cells, index)``: the 4-connected grid of the free cells (row-major vertex
    order), their ``(x, y)``, and ``index[y, x]`` the vertex (``-1`` blocked)."""
    from scipy.sparse import coo_matrix

    index = np.full(free.shape, -1, np.int64)
    ys, xs = np.nonzero(free)
    index[ys, xs] = np.arange(len(ys))
    u, v = [], []
    for a, b in ((index[:, :-1], index[:, 1:]), (index[:-1, :], index[1:, :])):
        both = (a >= 0) & (b >= 0)
        u.append(a[both])
        v.append(b[both])
    u, v = np.concatenate(u), np.concatenate(v)
    n = len(ys)
    graph = coo_matrix((np.ones(2 * len(u), np.int8), (np.r_[u, v], np.r_[v, u])), shape=(n, n))
    return graph.tocsr(), np.stack([xs, ys], axis=1), index


def random_cells(graph, n: int, seed: int):
    """Vertex ids of ``n`` distinct starts and ``n`` distinct goals in the largest component,
    drawn as ``bench_scale.random_agents`` draws them."""
    from scipy.sparse.csgraph import connected_components

    _, label = connected_components(graph, directed=False)
    cells = np.flatnonzero(label == np.bincount(label).argmax())
    rng = np.random.default_rng(seed)
    return rng.choice(cells, n, replace=False), rng.choice(cells, n, replace=False)


def read_scen(path: str, index: np.ndarray, n: int):
    """Vertex ids of the first ``n`` agents' starts and goals of a MovingAI scenario."""
    with open(path) as f:
        rows = [ln.split("\t") for ln in f.read().splitlines()[1:] if ln.strip()]
    if len(rows) < n:
        sys.exit(f"bench_peers: {path} has {len(rows)} agents, not {n}")
    xy = np.array([[int(c) for c in r[4:8]] for r in rows[:n]])
    return index[xy[:, 1], xy[:, 0]], index[xy[:, 3], xy[:, 2]]


def write_scen(path: str, map_path: str, free: np.ndarray, cells, starts, goals, lengths):
    """A MovingAI ``.scen`` (``version 1``, one tab-separated agent a line)."""
    H, W = free.shape
    name = os.path.basename(map_path)
    with open(path, "w") as f:
        f.write("version 1\n")
        for s, g, d in zip(starts, goals, lengths, strict=True):
            (sx, sy), (gx, gy) = cells[s], cells[g]
            f.write(f"0\t{name}\t{W}\t{H}\t{sx}\t{sy}\t{gx}\t{gy}\t{d}\n")


def write_tswap_instance(path: str, map_path: str, cells, starts, goals, timeout: float):
    """tswap's instance text (its ``Problem`` reads it): header lines, then ``x_s,y_s,x_g,y_g``."""
    with open(path, "w") as f:
        f.write(f"map_file={map_path}\nagents={len(starts)}\nseed=0\nrandom_problem=0\n"
                f"max_timestep=100000\nmax_comp_time={int(timeout * 1000)}\n")
        for s, g in zip(starts, goals, strict=True):
            f.write("{},{},{},{}\n".format(*cells[s], *cells[g]))


def distances(graph, starts, goals) -> np.ndarray:
    """``int32[N, M]``: ``D[i, j]`` the grid distance from start ``i`` to goal ``j``
    (breadth-first search from the goals in batches; unreachable: a large number)."""
    from scipy.sparse.csgraph import shortest_path

    D = np.empty((len(starts), len(goals)), np.int32)
    for lo in range(0, len(goals), _BFS_BATCH):
        d = shortest_path(graph, directed=False, unweighted=True,
                          indices=np.asarray(goals[lo:lo + _BFS_BATCH]))[:, starts]
        D[:, lo:lo + _BFS_BATCH] = np.where(np.isfinite(d), d, 10**6).T
    return D


def bounds(D: np.ndarray):
    """``(LB, b, phi)``: the least total distance of an assignment (and that assignment) and
    the least possible longest distance ``b``: the least distance value ``t`` at which the
    bipartite graph ``D <= t`` has a perfect matching (a maximum flow of ``N``, Dinic's
    ``scipy.sparse.csgraph.maximum_flow``: scipy's Hopcroft-Karp takes seconds on these
    structured graphs where this takes milliseconds), searched upwards from the largest of the
    row and column minima (a bound below ``b``) with doubling steps, then by bisection, so that
    most matchings run on sparse graphs."""
    from scipy.optimize import linear_sum_assignment
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import maximum_flow

    rows, phi = linear_sum_assignment(D)
    lb = int(D[rows, phi].sum())
    values = np.unique(D)
    N = len(D)
    source, sink = 2 * N, 2 * N + 1

    def perfect(k: int) -> bool:
        i, j = np.nonzero(D <= values[k])
        u = np.r_[np.full(N, source), i, N + np.arange(N)]
        v = np.r_[np.arange(N), N + j, np.full(N, sink)]
        net = csr_matrix((np.ones(len(u), np.int32), (u, v)), shape=(2 * N + 2, 2 * N + 2))
        return maximum_flow(net, source, sink, method="dinic").flow_value == N

    lo = int(np.searchsorted(values, max(D.min(axis=1).max(), D.min(axis=0).max())))
    hi = int(np.searchsorted(values, D[rows, phi].max()))  # perfect: the sum's assignment
    step = 1
    while lo < hi and not perfect(lo):
        lo, top = lo + 1, min(lo + step, hi)
        if perfect(top):
            hi = top
            break
        lo, step = top + 1, 2 * step
    while lo < hi:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if perfect(mid) else (mid + 1, hi)
    return lb, int(values[lo]), phi.tolist()


def cached_bounds(map_path: str, graph, starts, goals):
    """:func:`bounds` of :func:`distances`, kept in ``experiments/peers/build/bounds/`` under
    a hash of the map file and the agents' cells (minutes at 10,000 robots)."""
    import hashlib

    with open(map_path, "rb") as f:
        key = hashlib.sha256(f.read() + np.asarray(starts, np.int64).tobytes()
                             + np.asarray(goals, np.int64).tobytes()).hexdigest()[:20]
    path = os.path.join(BOUNDS_CACHE, f"{key}.json")
    if os.path.exists(path):
        with open(path) as f:
            got = json.load(f)
        return got["LB"], got["b"], got["phi"], got["lengths"], got["seconds"], True
    t0 = time.perf_counter()
    D = distances(graph, starts, goals)
    lb, b, phi = bounds(D)
    lengths = np.diag(D).tolist()
    seconds = time.perf_counter() - t0
    os.makedirs(BOUNDS_CACHE, exist_ok=True)
    with open(path, "w") as f:
        json.dump({"LB": lb, "b": b, "phi": phi, "lengths": lengths, "seconds": seconds}, f)
    return lb, b, phi, lengths, seconds, False


# ---------------------------------------------------------------------------------------------
# Running a child: wall time, peak resident set, kills


def _hwm_gb(pid: int | str) -> float:
    """The peak resident set (``VmHWM``) of a live process, 0 when it is gone."""
    try:
        with open(f"/proc/{pid}/status") as f:
            return int(next(ln for ln in f if ln.startswith("VmHWM")).split()[1]) / 1e6
    except (OSError, StopIteration, ValueError):
        return 0.0


def watched(cmd: list[str], timeout: float, cap_gb: float, cwd: str | None = None):
    """``(exit code, stdout, stderr, wall s, peak GB, why killed or "")``; the child is
    killed past ``timeout`` seconds or ``cap_gb`` peak resident.

    The peak: the kernel's ``ru_maxrss`` from ``wait4`` when it is above this process's own
    peak (a child started by ``vfork`` inherits that figure, so then it is the child's), else
    the largest ``VmHWM`` of the child seen polling every 0.02 s."""
    out, err = tempfile.TemporaryFile("w+"), tempfile.TemporaryFile("w+")
    own = _hwm_gb("self")
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=out, stderr=err, text=True, cwd=cwd, start_new_session=True)
    why, seen = "", 0.0
    while True:
        pid, status, usage = os.wait4(p.pid, os.WNOHANG)
        if pid:
            break
        seen = max(seen, _hwm_gb(p.pid))
        if seen > cap_gb:
            why = f"killed at {cap_gb:g} GB"
        elif time.perf_counter() - t0 > timeout:
            why = f"killed after {timeout:g} s"
        if why:
            os.killpg(p.pid, signal.SIGKILL)
            _, status, usage = os.wait4(p.pid, 0)
            break
        time.sleep(0.02)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    peak = usage.ru_maxrss / 1e6 if usage.ru_maxrss / 1e6 > own else seen
    out.seek(0)
    err.seek(0)
    return p.returncode, out.read(), err.read(), wall, peak, why


def arrivals(paths) -> list[int]:
    """Per robot the arrival time: the last step off its final cell, plus one."""
    return [max((t for t in range(len(p)) if p[t] != p[-1]), default=-1) + 1 for p in paths]


def read_tswap_log(text: str):
    """``(solved, comp_time ms, paths as cell lists)`` of tswap's result file."""
    head = dict(ln.split("=", 1) for ln in text.splitlines() if "=" in ln and ":" not in ln[:3])
    steps = [_CELL.findall(ln.split(":", 1)[1]) for ln in text.splitlines()
             if re.match(r"^\d+:", ln)]
    paths = [list(p) for p in zip(*steps, strict=True)] if steps else []
    return head.get("solved") == "1", int(head.get("comp_time", -1)), paths


# ---------------------------------------------------------------------------------------------
# The methods


def run_tswap(method: str, case: dict, a) -> dict:
    if not os.access(a.tswap, os.X_OK):
        return {"status": "not built (experiments/peers/build_tswap.sh)"}
    out = os.path.join(case["dir"], f"{method}.txt")
    rc, _, err, wall, peak, why = watched([a.tswap, "-i", case["tswap"], "-o", out]
                                          + TSWAP_RUNS[method], a.timeout + 30, a.cap_gb)
    row = {"process_s": wall, "peak_gb": peak, "plan": out}
    if why or rc != 0 or not os.path.exists(out):
        return {**row, "status": why or f"exit {rc}: {err.strip()[-80:]}"}
    with open(out) as f:
        solved, ms, paths = read_tswap_log(f.read())
    return {**row, "status": "ok" if solved else f"not solved in {ms} ms", "solver_s": ms / 1e3,
            "arrivals": arrivals(paths) if solved else None}


def run_ours(method: str, case: dict, a) -> dict:
    flags = OURS[method]
    if flags and "--objective" not in case["solve_help"]:
        return {"status": "no --objective in this jaxmrta"}
    out = os.path.join(case["dir"], f"{method.replace('/', '-')}.json")
    cmd = [a.jaxmrta, "solve", case["instance"], "--method", "mdta+gm", "--semantics", "stay",
           "--allow-wait", "--time-limit", str(a.timeout), "-o", out, *flags]
    rc, _, err, wall, peak, why = watched(cmd, a.timeout + 60, a.cap_gb)
    row = {"process_s": wall, "peak_gb": peak, "plan": out}
    if why or not os.path.exists(out):
        return {**row, "status": why or f"exit {rc}: {err.strip()[-80:]}"}
    with open(out) as f:
        plan = json.load(f)
    st = plan.get("stats", {})
    return {**row, "status": str(plan.get("status")), "arrivals": arrivals(plan["paths"]),
            "solver_s": st.get("wall_time", 0.0) + st.get("evaluation_time", 0.0),
            "stated_b": plan.get("makespan_lower_bound")}


def run_lacam(case: dict, a) -> dict:
    try:
        import pymapf  # noqa: F401
    except ImportError:
        return {"status": "pymapf not installed (pip install -e .[bench])"}
    out = os.path.join(case["dir"], "lacam.json")
    spec = os.path.join(case["dir"], "lacam-spec.json")
    with open(spec, "w") as f:
        json.dump({"map": case["map"], "scen": case["scen"], "N": case["N"], "phi": case["phi"],
                   "time_limit": a.lacam_timeout, "out": out}, f)
    rc, stdout, err, wall, peak, why = watched([sys.executable, __file__, "--lacam-child", spec],
                                               a.lacam_timeout + 60, a.cap_gb)
    row = {"process_s": wall, "peak_gb": peak, "plan": out}
    if why or rc != 0:
        return {**row, "status": why or f"exit {rc}: {err.strip()[-80:]}"}
    res = json.loads(stdout.strip().splitlines()[-1])
    if not os.path.exists(out):
        return {**row, "status": f"no solution in {a.lacam_timeout:g} s", "solver_s": res["solver_s"]}
    with open(out) as f:
        paths = json.load(f)["paths"]
    return {**row, "status": "ok", "solver_s": res["solver_s"], "arrivals": arrivals(paths)}


def lacam_child(spec_path: str) -> None:
    """In a child: LaCAM through ``bench_scale._pymapf_plan``; the plan as partial plan JSON."""
    sys.path.insert(0, HERE)
    from bench_scale import _pymapf_plan

    from jaxmrta import read_scenario
    from jaxmrta.inputs.gridmap import from_movingai, read_movingai

    with open(spec_path) as f:
        spec = json.load(f)
    roadmap = from_movingai(spec["map"])
    starts, goals = read_scenario(spec["scen"], read_movingai(spec["map"]), spec["N"])
    t0 = time.perf_counter()
    paths = _pymapf_plan(roadmap, starts.tolist(), goals.tolist(), spec["phi"], "lacam",
                         spec["time_limit"])
    dt = time.perf_counter() - t0
    if paths is not None:
        with open(spec["out"], "w") as f:
            json.dump({"assignment": spec["phi"], "paths": paths}, f)
    print(json.dumps({"solver_s": dt}))


def check(case: dict, row: dict, a) -> None:
    """``jaxmrta check`` on the row's plan, under "stay"; sets ``valid`` and ``problem``."""
    if not row.get("plan") or not os.path.exists(row["plan"]) or row.get("arrivals") is None:
        return
    rc, out, err, _, _, why = watched([a.jaxmrta, "check", case["instance"], row["plan"],
                                       "--semantics", "stay"], 600, a.cap_gb)
    row["valid"] = rc == 0
    if rc != 0:
        row["problem"] = why or (out.strip() or err.strip())[-120:]


# ---------------------------------------------------------------------------------------------
# The driver and the tables


def make_case(a, tmp: str) -> dict:
    map_path = find_map(a.map)
    free = read_map(map_path)
    graph, cells, index = grid_graph(free)
    if a.scen:
        scen = os.path.abspath(a.scen)
        starts, goals = read_scen(scen, index, a.robots)
    else:
        scen = os.path.join(tmp, "instance.scen")
        starts, goals = random_cells(graph, a.robots, a.seed)
    lb, b, phi, lengths, bound_s, cached = cached_bounds(map_path, graph, starts, goals)
    if not a.scen:
        write_scen(scen, map_path, free, cells, starts, goals, lengths)
    case = {"map": map_path, "name": os.path.basename(map_path)[:-4], "N": a.robots,
            "seed": None if a.scen else a.seed, "scen": scen, "V": int(graph.shape[0]),
            "LB": lb, "b": b, "phi": phi, "bound_s": bound_s, "bound_cached": cached, "dir": tmp,
            "instance": os.path.join(tmp, "instance.json"),
            "tswap": os.path.join(tmp, "instance-tswap.txt")}
    write_tswap_instance(case["tswap"], map_path, cells, starts, goals, a.timeout)
    r = subprocess.run([a.jaxmrta, "instance", "--roadmap", f"movingai:{map_path}", "--scen", scen,
                        "--robots", str(a.robots), "-o", case["instance"]],
                       capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"bench_peers: jaxmrta instance failed: {r.stderr.strip()}")
    case["solve_help"] = subprocess.run([a.jaxmrta, "solve", "--help"], capture_output=True,
                                        text=True).stdout
    return case


def figures(case: dict, row: dict) -> None:
    arr = row.pop("arrivals", None)
    if arr:
        row["soc"], row["makespan"] = sum(arr), max(arr)
        row["soc_lb"], row["mk_b"] = row["soc"] / case["LB"], row["makespan"] / case["b"]


def _f(x, fmt: str) -> str:
    return "-" if x is None else fmt % x


def _gb(x) -> str:
    return "-" if x is None else "<0.01" if x < 0.005 else f"{x:.2f}"


def table(case: dict, rows: list[dict], markdown: bool = False) -> str:
    base = next((r.get("solver_s") for r in rows if r["method"] == "tswap"
                 and r.get("valid")), None)
    m5 = next((r.get("process_s") for r in rows if r["method"] == "tswap-m5"
               and r.get("valid")), None)
    head = ["method", "status", "valid", "SoC", "SoC/LB", "makespan", "mk/b", "solver s",
            "process s", "peak GB", "/TSWAP", "process /m5"]
    lines = []
    for r in rows:
        ratio = (r["solver_s"] / base if base and r.get("solver_s") is not None else None)
        pm5 = (r["process_s"] / m5 if m5 and r.get("process_s") is not None else None)
        valid = "-" if r.get("valid") is None else ("yes" if r["valid"] else
                                                     f"NO: {r.get('problem', '')}")
        lines.append([r["method"], r["status"][:60], valid[:60], _f(r.get("soc"), "%d"),
                      _f(r.get("soc_lb"), "%.3f"), _f(r.get("makespan"), "%d"),
                      _f(r.get("mk_b"), "%.2f"), _f(r.get("solver_s"), "%.3f"),
                      _f(r.get("process_s"), "%.1f"), _gb(r.get("peak_gb")),
                      _f(ratio, "%.2g"), _f(pm5, "%.2g")])
    if markdown:
        return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
                         + ["| " + " | ".join(x) + " |" for x in lines])
    widths = [max(len(h), *(len(x[k]) for x in lines)) for k, h in enumerate(head)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(x, widths, strict=True))
                     for x in [head, *lines])


def _time_budget(rows: list[dict]):
    """``(budget s or None, note)``: TSWAP default's solver time (at least the floor); when it
    was killed past the timeout, the time it had run (a bound below its time)."""
    ts = next((q for q in rows if q["method"] == "tswap"), None)
    if ts is None or ts["status"].startswith("not built"):
        return None, "TSWAP default not run"
    if ts.get("valid") and ts.get("solver_s") is not None:
        if ts["solver_s"] < TIME_FLOOR:
            return None, f"TSWAP default {ts['solver_s']:.3f} s < {TIME_FLOOR:g} s: no time target"
        return ts["solver_s"], ""
    if "killed after" in ts["status"]:
        return ts["process_s"], f" (TSWAP default: {ts['status']})"
    return None, f"TSWAP default: {ts['status']}"


def targets(case: dict, rows: list[dict]) -> str:
    """One markdown line: ``mdta+gm/makespan`` against the targets (module docstring)."""
    r = next((q for q in rows if q["method"] == "mdta+gm/makespan"), None)
    head = f"* {case['name']} N = {case['N']}: "
    if r is None or r.get("soc") is None:
        return head + f"mdta+gm/makespan {r['status'] if r else 'not run'}: no plan"
    budget, note = _time_budget(rows)
    mk_max = max(case["b"] + MK_SLACK, math.ceil(MK_FACTOR * case["b"] - 1e-9))
    tests = [(r.get("valid") is True, "valid"),
             (r["soc_lb"] <= SOC_TARGET, f"SoC/LB {r['soc_lb']:.3f} <= {SOC_TARGET}"),
             (r["makespan"] <= mk_max, f"makespan {r['makespan']} <= {mk_max:g}"),
             (None if budget is None else r["solver_s"] <= budget,
              f"{r['solver_s']:.2f} s <= " + (f"{budget:.2f} s{note}" if budget is not None
                                              else f"- ({note})")),
             (r["peak_gb"] <= GB_TARGET, f"{r['peak_gb']:.2f} GB <= {GB_TARGET:g} GB")]
    verdict = ("all met" if all(ok for ok, _ in tests) else
               "not all met" if any(ok is False for ok, _ in tests) else "met where measured")
    mark = {True: "yes", False: "NO", None: "undetermined"}
    return head + verdict + ": " + "; ".join(f"{t} {mark[ok]}" for ok, t in tests)


def report(paths: list[str]) -> str:
    out = []
    cases = []
    for p in paths:
        with open(p) as f:
            cases.append(json.load(f))
    for c in cases:
        case = c["case"]
        out += [f"**{case['name']}**, N = {case['N']}, "
                + (f"seed {case['seed']}" if case["seed"] is not None
                   else f"`{os.path.basename(case['scen'])}`")
                + f" (V = {case['V']}; LB = {case['LB']}, b = {case['b']}; load {c['load']})",
                "", table(case, c["rows"], markdown=True), ""]
    out += ["Targets (mdta+gm with --objective makespan):", ""]
    out += [targets(c["case"], c["rows"]) for c in cases]
    return "\n".join(out)


#: The targets' cases (``--targets``): map, N, scenario (``None``: random, seed 0), memory cap.
TARGET_CASES = (
    ("room-32-32-4", 100, None, 4), ("random-32-32-10", 400, None, 4),
    ("maze-32-32-2", 100, None, 4), ("empty-32-32", 400, None, 4),
    ("random-64-64-10", 1000, None, 4), ("warehouse-10-20-10-2-1", 1000, None, 4),
    ("den520d", 2000, None, 4),
    ("warehouse-20-40-10-2-2", 10000, "warehouse-20-40-10-2-2-10000agents-1.scen", 10),
    ("empty-32-32", 100, None, 4), ("random-32-32-10", 100, "random-32-32-10-random-1.scen", 4),
    ("room-32-32-4", 200, None, 4), ("maze-32-32-2", 200, None, 4),
    ("random-64-64-10", 2000, None, 4), ("warehouse-10-20-10-2-1", 2000, None, 4),
    ("den520d", 1000, None, 4),
)


def run_case(a) -> dict:
    """One instance, every method of ``a.methods``: prints the table, returns the record."""
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    tmp = tempfile.mkdtemp(prefix="bench_peers-")
    case = make_case(a, tmp)
    origin = a.scen if a.scen else f"seed {a.seed}"
    print(f"# {case['name']} N = {case['N']} ({origin}); V = {case['V']}, LB = {case['LB']}, "
          f"b = {case['b']} ({case['bound_s']:.1f} s{', cached' if case['bound_cached'] else ''}); "
          f"{platform.node()}, {os.cpu_count()} cores, load {load}; files in {tmp}", flush=True)
    rows = []
    for m in a.methods:
        row = (run_tswap(m, case, a) if m in TSWAP_RUNS else run_ours(m, case, a)
               if m in OURS else run_lacam(case, a))
        row["method"] = m
        check(case, row, a)
        figures(case, row)
        if row.get("stated_b") is not None and row["stated_b"] != case["b"]:
            row["status"] += f" (states b = {row['stated_b']}, not {case['b']})"
        rows.append(row)
        print(f"#   {m}: {row['status']}", flush=True)
    print(table(case, rows), flush=True)
    load_after = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return {"case": {k: v for k, v in case.items() if k not in ("phi", "solve_help")},
            "rows": rows, "load": f"{load} -> {load_after}",
            "machine": f"{platform.node()}, {os.cpu_count()} cores",
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}


def run_targets(a) -> None:
    """Every case of :data:`TARGET_CASES`, one at a time, each saved as ``DIR/MAP-N.json``
    (a case already saved there is not run again), then the report of all."""
    os.makedirs(a.targets, exist_ok=True)
    saved = []
    for name, n, scen, cap in TARGET_CASES:
        path = os.path.join(a.targets, f"{name}-{n}.json")
        if a.cases and f"{name}-{n}" not in a.cases:
            continue
        if not os.path.exists(path):
            a.map, a.robots, a.seed, a.cap_gb = name, n, 0, cap
            a.scen = os.path.join(HERE, "maps", scen) if scen else None
            with open(path, "w") as f:
                json.dump(run_case(a), f, indent=1)
        saved.append(path)
    print(report(saved))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--map")
    ap.add_argument("--robots", type=int)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--scen", help="take the first --robots agents of this scenario")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds per method")
    ap.add_argument("--lacam-timeout", type=float, default=60.0, help="LaCAM's time limit")
    ap.add_argument("--cap-gb", type=float, default=4.0, help="resident memory cap per method")
    ap.add_argument("--methods", nargs="*", default=list(METHODS), choices=METHODS)
    ap.add_argument("--tswap", default=TSWAP_APP, help="tswap's app (default: %(default)s)")
    ap.add_argument("--jaxmrta", default=shutil.which("jaxmrta", path=os.path.dirname(
        sys.executable)) or "jaxmrta", help="the jaxmrta command (default: %(default)s)")
    ap.add_argument("--out", help="write the case and its rows as JSON")
    ap.add_argument("--report", nargs="*", help="print the markdown of saved --out files")
    ap.add_argument("--targets", metavar="DIR", help="run the targets' cases into DIR")
    ap.add_argument("--cases", nargs="*", metavar="MAP-N",
                    help="with --targets: only these cases of TARGET_CASES (e.g. den520d-1000)")
    ap.add_argument("--lacam-child", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.lacam_child:
        return lacam_child(a.lacam_child)
    if a.report:
        return print(report(a.report))
    if a.targets:
        return run_targets(a)
    if not a.map or not a.robots:
        ap.error("--map and --robots are required (or --report, --targets)")
    record = run_case(a)
    if a.out:
        with open(a.out, "w") as f:
            json.dump(record, f, indent=1)


if __name__ == "__main__":
    main()
