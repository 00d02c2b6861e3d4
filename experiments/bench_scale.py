"""The methods at field scale through ``jaxmrta.solve()``: the MovingAI benchmark maps,
hundreds to thousands of robots, "stay" with waits and "vanish", beside the field's planners
on the same assignments.

    .venv/bin/python experiments/bench_scale.py [--quick] [--timeout S] [--cases NAME ...]
        [--methods M ...] [--semantics S ...] [--out rows.jsonl]
    .venv/bin/python experiments/bench_scale.py --report rows.jsonl    # the markdown table

Instances: on each map (``jaxmrta.inputs.gridmap.from_movingai``), ``N`` distinct random starts and
``N`` distinct random goals in the largest connected component, from ``numpy`` seed 0; and on
random-32-32-10 the first ``N`` agents of ``random-32-32-10-random-1.scen``
(``jaxmrta.read_scenario``).  Every (instance, semantics, method) runs in a child process of
its own, under a timeout, and reports the time of the call alone (process start, map reading
and building the instance excluded), the peak resident set of that child during the call
(``VmHWM`` after a reset via ``/proc/self/clear_refs``, so it includes the roadmap held in
memory), the status, the sum of costs over the Hungarian bound (``SoC/LB``, ``LB`` the plan's
``lower_bound``: the MDTA total), the makespan over ``b`` (``makespan/b``, ``b`` the plan's
``makespan_lower_bound``: the least longest distance of any assignment; ``--objective
makespan`` gives our methods but dec-mdta+gm the lexicographic bottleneck assignment), and
whether the plan is valid, by ``jaxmrta.check_plan`` and
by this script's own check (below).

Methods, each timed as ``jaxmrta.solve(instance, method, semantics=..., allow_wait=...,
**opts)``:

* ``mdta+gm``: ``allow_wait=True`` under "stay", plain under "vanish".
* ``mdta+st``: space-time planning (waits are part of the method).
* ``mcta+gm`` (``N <= 400``): the lazy MCTA, then graph modification; ``allow_wait=True``
  under "stay"; ``time_limit`` = the timeout, so HiGHS stops and the call reports its status.
* ``dec-mdta+gm`` (``N <= 400``): ``rcom`` = the smallest radius that connects the start
  positions, at least 2: the longest edge of the Euclidean minimum spanning tree of the start
  coordinates (``scipy.sparse.csgraph.minimum_spanning_tree``), and 2 (the grid's
  ``required_rcom``) when that is shorter; ``allow_wait=True`` under "stay".
* ``lacam``, ``pibt``: ``pymapf`` (the ``bench`` extra), given each robot's MDTA goal, with a
  time limit of ``--pymapf-timeout`` seconds; run once per instance (they plan for "stay"),
  judged under "stay", and shown beside both semantics' rows.
* pogema's A* is reported "not run": pogema 1.4 pins ``numpy<=1.26.4``, which the project's
  jax cannot run with, and its A* is a per-agent policy inside an observation environment,
  not a planner of whole trajectories.

Validity, the script's own check (independent of the package): the assignment a permutation,
each trajectory from its start to its assigned goal along roadmap edges or waits, and per time
step no two robots on one vertex and no two crossing one edge (Definition 1): under "stay" a
robot stays on its goal after arrival; under "vanish" robot ``i`` takes part at times
``0 .. l(xi_i)`` only.  ``O(N T)``.  With ``N <= 100`` the plans are also checked pairwise by
``jaxmrta.reference.collide``.  ``check_plan`` (also ``O(N T)``) checks the plan's stated
figures as well; the pymapf plans go to it as partial plans (assignment and paths).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
MAPS = os.path.join(HERE, "maps")
CASES = {
    "random-32-32-10": (100, 200, 400),
    "warehouse-10-20-10-2-1": (200, 500, 1000),
    "den520d": (500, 1000, 2000),
}
SCEN = "random-32-32-10-random-1.scen"
OURS = ("mdta+gm", "mdta+st", "mcta+gm", "dec-mdta+gm")
PEERS = ("lacam", "pibt", "pogema-astar")
METHODS = OURS + PEERS
SEMANTICS = ("stay", "vanish")
#: Methods run only up to this many robots.
SMALL_ONLY = {"mcta+gm": 400, "dec-mdta+gm": 400}


# ---------------------------------------------------------------------------------------------
# Instances


def largest_component(roadmap) -> np.ndarray:
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import connected_components

    V = roadmap.n_vertices
    e = np.asarray(roadmap.edges)
    graph = csr_matrix((np.ones(len(e), np.int8), (e[:, 0], e[:, 1])), shape=(V, V))
    _, label = connected_components(graph, directed=False)
    return np.flatnonzero(label == np.bincount(label).argmax())


def random_agents(roadmap, n: int, seed: int = 0):
    cells = largest_component(roadmap)
    rng = np.random.default_rng(seed)
    return rng.choice(cells, n, replace=False).tolist(), rng.choice(cells, n, replace=False).tolist()


def scenario_agents(roadmap, n: int):
    from jaxmrta import read_scenario
    from jaxmrta.errors import InstanceError

    try:
        starts, goals = read_scenario(os.path.join(MAPS, SCEN), roadmap, n)
    except InstanceError:
        return None
    return starts.tolist(), goals.tolist()


def hungarian(roadmap, starts, goals):
    """The MDTA assignment, its total (the bound LB) and ``b`` (the least longest distance,
    the makespan bound), from goal distances (N x V)."""
    from jaxmrta.assign.objectives import assign
    from jaxmrta.paths.graphs import distances_from_goals

    D = distances_from_goals(roadmap, goals)[:, starts].T
    a = assign(D)
    return a.phi.tolist(), a.lower_bound, a.makespan_lower_bound


def connecting_rcom(roadmap, starts) -> float:
    """The longest edge of the Euclidean minimum spanning tree of the start coordinates, and
    at least 2: the smallest radius under which the robots' network is connected at t = 0."""
    from scipy.sparse.csgraph import minimum_spanning_tree
    from scipy.spatial.distance import pdist, squareform

    xy = np.asarray(roadmap.coords, dtype=np.float64)[starts]
    tree = minimum_spanning_tree(squareform(pdist(xy)))
    return max(2.0, float(tree.max()) if tree.nnz else 0.0)


# ---------------------------------------------------------------------------------------------
# The independent check


def check(roadmap, starts, goals, phi, paths, semantics: str) -> str:
    """"" when the plan is valid under ``semantics``, else what is wrong (module docstring)."""
    N = len(starts)
    if paths is None or len(paths) != N:
        return "no plan"
    if sorted(phi) != list(range(N)):
        return "assignment is not a permutation"
    e = np.asarray(roadmap.edges).tolist()
    edges = {(u, v) for u, v in e} | {(v, u) for u, v in e}
    for i, p in enumerate(paths):
        if p[0] != starts[i] or p[-1] != goals[phi[i]]:
            return f"robot {i} does not go from its start to its goal"
        if any(a != b and (a, b) not in edges for a, b in zip(p, p[1:], strict=False)):
            return f"robot {i} jumps"
    stay = semantics == "stay"
    T = max(len(p) for p in paths)
    prev = None
    for t in range(T):
        if stay:
            now = {i: (p[t] if t < len(p) else p[-1]) for i, p in enumerate(paths)}
        else:
            now = {i: p[t] for i, p in enumerate(paths) if t < len(p)}
        if len(set(now.values())) < len(now):
            return f"two robots on one vertex at t = {t}"
        if prev is not None:
            moved = {(prev[i], v) for i, v in now.items() if i in prev and prev[i] != v}
            if any((b, a) in moved for a, b in moved):
                return f"two robots cross one edge during ({t - 1}, {t})"
        prev = now
    if N <= 100:
        from jaxmrta import reference

        for i in range(N):
            for k in range(i + 1, N):
                if reference.collide(list(paths[i]), list(paths[k]), semantics):
                    return f"robots {i} and {k} collide (reference)"
    return ""


# ---------------------------------------------------------------------------------------------
# One (instance, semantics, method) in a child process


def _reset_peak() -> bool:
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _peak_gb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1e6
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6


def _pymapf_plan(roadmap, starts, goals, phi, algorithm: str, time_limit: float):
    import pymapf

    xy = np.asarray(roadmap.coords).astype(int)
    W, H = xy[:, 0].max() + 1, xy[:, 1].max() + 1
    blocked = np.ones((H, W), dtype=bool)
    blocked[xy[:, 1], xy[:, 0]] = False
    vertex = {(int(y), int(x)): v for v, (x, y) in enumerate(xy.tolist())}
    cell = [(int(y), int(x)) for x, y in xy.tolist()]
    agents = [pymapf.Agent(f"a{i}", cell[s], cell[goals[phi[i]]]) for i, s in enumerate(starts)]
    problem = pymapf.MAPFProblem(pymapf.GridMap(blocked.tolist()), agents)
    solver = (pymapf.LaCAM(time_limit=time_limit) if algorithm == "lacam"
              else pymapf.PIBT(time_limit=time_limit))
    sol = solver.solve(problem)
    if sol is None:
        return None
    from jaxmrta.paths.spacetime import trim

    return [trim([vertex[tuple(c)] for c in sol.paths[f"a{i}"]]) for i in range(len(starts))]


def _solve_options(method: str, semantics: str, spec: dict) -> dict:
    """The keyword options of the ``solve()`` call (module docstring)."""
    opts: dict = {"semantics": semantics}
    if spec.get("objective", "sum") != "sum" and method != "dec-mdta+gm":
        opts["objective"] = spec["objective"]
    if method in ("mdta+gm", "mcta+gm", "dec-mdta+gm") and semantics == "stay":
        opts["allow_wait"] = True
    if method == "mcta+gm":
        opts["time_limit"] = spec["timeout"]
    if method == "dec-mdta+gm":
        opts["rcom"] = spec["rcom"]
    return opts


def run_child(spec: dict) -> dict:
    from jaxmrta import check_plan, make_instance, solve

    with open(spec["roadmap"], "rb") as f:
        roadmap = pickle.load(f)
    starts, goals, method, semantics = (spec["starts"], spec["goals"], spec["method"],
                                        spec["semantics"])
    phi0, lower, b = spec["phi"], spec["lower"], spec["b"]
    instance = make_instance(roadmap, starts, goals)
    extra = {}
    _reset_peak()
    t0 = time.perf_counter()
    if method in OURS:
        plan = solve(instance, method, **_solve_options(method, semantics, spec))
        wall = time.perf_counter() - t0
        status, phi, paths = str(plan.status), list(plan.assignment), [list(p) for p in plan.paths]
        lower, b = plan.lower_bound, plan.makespan_lower_bound
        extra["planner"] = plan.stats.get("planner")
        judged = plan
    else:
        paths = _pymapf_plan(roadmap, starts, goals, phi0, method, spec["pymapf_timeout"])
        wall = time.perf_counter() - t0
        status, phi = ("ok" if paths is not None else "no solution"), phi0
        judged = {"assignment": phi, "paths": paths} if paths is not None else None
    peak = _peak_gb()
    problem = check(roadmap, starts, goals, phi, paths, semantics)
    ok, first = (check_plan(instance, judged, semantics) if judged is not None
                 else (False, "no plan"))
    soc = sum(len(p) - 1 for p in paths) if paths else None
    makespan = max(len(p) - 1 for p in paths) if paths else None
    return {"wall": wall, "rss": peak, "status": status,
            "ratio": soc / lower if soc is not None and lower else None,
            "makespan_ratio": makespan / b if makespan is not None and b else None,
            "valid": problem == "", "problem": problem,
            "check_plan": bool(ok), "check_problem": first, **extra}


# ---------------------------------------------------------------------------------------------
# The driver


def measure(spec: dict, timeout: float) -> dict:
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(spec, f)
    try:
        out = subprocess.run([sys.executable, __file__, "--child", f.name], capture_output=True,
                             text=True, timeout=timeout + 20)
    except subprocess.TimeoutExpired:
        return {"status": f"killed at {timeout + 20:.0f} s"}
    finally:
        os.unlink(f.name)
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["?"])[-1]
        return {"status": f"died (exit {out.returncode}: {last[:80]})"}
    return json.loads(out.stdout.strip().splitlines()[-1])


def not_run(method: str, N: int) -> str | None:
    if method == "pogema-astar":
        return "pogema pins numpy<=1.26.4; its A* is a per-agent policy"
    if N > SMALL_ONLY.get(method, N):
        return f"N > {SMALL_ONLY[method]}"
    if method in ("lacam", "pibt"):
        try:
            import pymapf  # noqa: F401
        except ImportError:
            return "pymapf not installed (pip install -e .[bench])"
    return None


def _fmt(r: dict, key: str, f: str) -> str:
    return (f % r[key]) if r.get(key) is not None else "-"


def _cell_time(r: dict | None) -> str:
    if r is None:
        return "-"
    if r.get("wall") is None:
        return r["status"]
    t = f"{r['wall']:.2f}"
    return t if r.get("valid") else f"{t} (no plan)"


def report(rows: list[dict]) -> str:
    """The markdown table of ``rows`` (our methods, each with LaCAM and PIBT of its
    instance), the time ratios to LaCAM and the median SoC/LB per size."""
    def peer(r, name):
        return next((q for q in rows if q["method"] == name and q["map"] == r["map"]
                     and q["N"] == r["N"] and q["agents"] == r["agents"]), None)

    out = ["| map | N | agents | semantics | method | time s | GB | status | SoC/LB | makespan/b "
           "| valid (own / check_plan) | LaCAM s | LaCAM SoC/LB | LaCAM makespan/b | PIBT s "
           "| PIBT SoC/LB | time / LaCAM |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["method"] not in OURS or r["status"].startswith("not run"):
            continue
        la, pi = peer(r, "lacam"), peer(r, "pibt")
        if r.get("wall") is None:
            ratio = "-"
        elif la and la.get("wall") and la.get("valid"):
            ratio = f"{r['wall'] / la['wall']:.2g}"
        elif la and (la.get("wall") or "killed" in la.get("status", "")):
            ratio = f"< {r['wall'] / (la.get('wall') or float(la['status'].split()[2])):.2g}"
        else:
            ratio = "-"
        valid = ("-" if r.get("valid") is None
                 else f"{r['valid']} / {r['check_plan']}"
                 + ("" if r["valid"] and r["check_plan"]
                    else f" ({r.get('problem') or r.get('check_problem')})"))
        out.append(f"| {r['map']} | {r['N']} | {r['agents']} | {r['semantics']} | {r['method']} | "
                   f"{_fmt(r, 'wall', '%.2f') if r.get('wall') is not None else r['status']} | "
                   f"{_fmt(r, 'rss', '%.2f')} | {r['status'] if r.get('wall') is not None else '-'} | "
                   f"{_fmt(r, 'ratio', '%.3f')} | {_fmt(r, 'makespan_ratio', '%.2f')} | "
                   f"{valid} | {_cell_time(la)} | {_fmt(la or {}, 'ratio', '%.3f')} | "
                   f"{_fmt(la or {}, 'makespan_ratio', '%.2f')} | {_cell_time(pi)} | "
                   f"{_fmt(pi or {}, 'ratio', '%.3f')} | {ratio} |")
    out.append("")
    out.append("Median SoC/LB of the valid plans per (map, N), our methods over both semantics "
               "and both kinds of agents (mdta+gm / mdta+st / all of ours run at that size):")
    out.append("")
    for (m, n), by in _medians(rows):
        cells = [f"{statistics.median(by[k]):.3f}" if by.get(k) else "-"
                 for k in ("mdta+gm", "mdta+st")]
        every = [x for v in by.values() for x in v]
        out.append(f"* {m} N = {n}: {cells[0]} / {cells[1]} / {statistics.median(every):.3f}")
    return "\n".join(out)


def _medians(rows):
    groups: dict = {}
    for r in rows:
        if r["method"] in OURS and r.get("valid") and r.get("ratio") is not None:
            by = groups.setdefault((r["map"], r["N"]), {})
            by.setdefault(r["method"], []).append(r["ratio"])
    return groups.items()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child")
    ap.add_argument("--report", help="print the markdown table of a --out file")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("--pymapf-timeout", type=float, default=60.0,
                    help="the time limit given to pymapf's LaCAM and PIBT")
    ap.add_argument("--quick", action="store_true", help="the smallest N of each map only")
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--sizes", nargs="*", type=int, help="only these N")
    ap.add_argument("--methods", nargs="*", default=list(METHODS))
    ap.add_argument("--semantics", nargs="*", default=list(SEMANTICS))
    ap.add_argument("--out", help="append one JSON row per case to this file")
    ap.add_argument("--objective", default="sum", choices=("sum", "makespan"),
                    help="the assignment objective of our methods (dec-mdta+gm: sum only)")
    args = ap.parse_args()
    if args.child:
        with open(args.child) as f:
            print(json.dumps(run_child(json.load(f))))
        return
    if args.report:
        with open(args.report) as f:
            print(report([json.loads(line) for line in f if line.strip()]))
        return
    from jaxmrta.inputs.gridmap import from_movingai

    print(f"# load average {os.getloadavg()}", flush=True)
    print(f"{'map':24} {'N':>5} {'agents':6} {'sem':6} {'method':11} {'time s':>8} {'GB':>5} "
          f"{'SoC/LB':>7} {'mk/b':>5} {'valid':11}  status", flush=True)
    tmp = tempfile.mkdtemp()
    for name in args.cases:
        t0 = time.perf_counter()
        roadmap = from_movingai(os.path.join(MAPS, f"{name}.map"))
        load = time.perf_counter() - t0
        path = os.path.join(tmp, f"{name}.pkl")
        with open(path, "wb") as f:
            pickle.dump(roadmap, f)
        print(f"# {name}: V = {roadmap.n_vertices}, from_movingai {load:.1f} s", flush=True)
        sizes = CASES[name][:1] if args.quick else CASES[name]
        for N in (n for n in sizes if not args.sizes or n in args.sizes):
            kinds = [("random", random_agents(roadmap, N))]
            if name == "random-32-32-10":
                scen = scenario_agents(roadmap, N)
                if scen is not None:
                    kinds.append(("scen", scen))
            for kind, (starts, goals) in kinds:
                phi, lower, b = hungarian(roadmap, starts, goals)
                rcom = connecting_rcom(roadmap, starts) if N <= 400 else None
                for method in args.methods:
                    for semantics in (args.semantics if method in OURS else ("stay",)):
                        reason = not_run(method, N)
                        if reason is not None:
                            r = {"status": f"not run ({reason})"}
                        else:
                            r = measure({"roadmap": path, "starts": starts, "goals": goals,
                                         "phi": phi, "lower": lower, "b": b,
                                         "objective": args.objective, "method": method,
                                         "semantics": semantics, "rcom": rcom,
                                         "timeout": args.timeout,
                                         "pymapf_timeout": args.pymapf_timeout},
                                        args.pymapf_timeout if method in PEERS
                                        else args.timeout)
                        r.update(map=name, N=N, agents=kind, method=method, semantics=semantics,
                                 rcom=rcom if method == "dec-mdta+gm" else None)
                        if args.out:
                            with open(args.out, "a") as f:
                                f.write(json.dumps(r) + "\n")
                        v = ("-" if r.get("valid") is None
                             else f"{r['valid']}/{r.get('check_plan')}")
                        print(f"{name:24} {N:>5} {kind:6} {semantics:6} {method:11} "
                              f"{_fmt(r, 'wall', '%.2f'):>8} {_fmt(r, 'rss', '%.2f'):>5} "
                              f"{_fmt(r, 'ratio', '%.3f'):>7} "
                              f"{_fmt(r, 'makespan_ratio', '%.2f'):>5} {v:11}  {r['status']} "
                              f"{r.get('problem', '')} {r.get('check_problem', '')}", flush=True)
    print(f"# load average {os.getloadavg()}", flush=True)


if __name__ == "__main__":
    main()
