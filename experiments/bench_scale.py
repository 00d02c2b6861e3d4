"""The planners at field scale: the MovingAI benchmark maps, hundreds to thousands of robots,
"stay" with waits, beside the field's planners on the same assignments.

    .venv/bin/python experiments/bench_scale.py [--quick] [--timeout S] [--cases NAME ...]

Instances: on each map (``jaxmrta.roadmap.from_movingai``), ``N`` distinct random starts and
``N`` distinct random goals in the largest connected component, from ``numpy`` seed 0; and on
random-32-32-10 the first ``N`` agents of ``random-32-32-10-random-1.scen`` (x the column, y
the row).  Every (instance, method) runs in a child process of its own, under a timeout, and
reports the time of the method call alone (process start, map reading and the instance
excluded), the peak resident set of that child during the call (``VmHWM`` after a reset via
``/proc/self/clear_refs``, so it includes the roadmap held in memory), the status, the sum of
costs over the Hungarian bound (``LB``: the MDTA total), and whether the plan is valid by this
script's own check (below).

Methods:

* ``mdta+st``: the registered method's body, ``jaxmrta.paths.complete.solve_spacetime``,
  called without the evaluation (``jaxmrta.solve`` would first build the dense evaluation,
  V x V tables and the N^4 conflict graph).
* ``planners``: the planner layer alone, as ``mdta+st`` uses it: goal distances, MDTA,
  ``plan_complete`` (the plan builder's all-pairs collision recount left out).
* ``mdta+gm``: ``jaxmrta.solve(..., "mdta+gm", allow_wait=True)``; it needs the dense
  evaluation, so it is reported "not run (reason)" above ``--gm-max`` robots.
* ``lacam``, ``pibt``: ``pymapf`` (the ``bench`` extra), given each robot's MDTA goal;
  LaCAM with a time limit equal to the timeout.
* pogema's A* is reported "not run": pogema 1.4 pins ``numpy<=1.26.4``, which the project's
  jax cannot run with, and its A* is a per-agent policy inside an observation environment,
  not a planner of whole trajectories.

Validity (independent of the package's checks): moves along roadmap edges or waits, each
trajectory from its start to its assigned goal, the assignment a permutation, and, per time
step up to the makespan, no two robots on one vertex and no two crossing one edge, robots
parked on their goals after arrival ("stay").  ``O(N T)``.  With ``N <= 100`` the plans are
also checked pairwise by ``jaxmrta.reference.collide`` (Definition 1).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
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
METHODS = ("mdta+st", "planners", "mdta+gm", "lacam", "pibt", "pogema-astar")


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
    cell = {(int(x), int(y)): v for v, (x, y) in enumerate(np.asarray(roadmap.coords).tolist())}
    with open(os.path.join(MAPS, SCEN)) as f:
        rows = [line.split("\t") for line in f.read().splitlines()[1:] if line.strip()]
    if n > len(rows):
        return None
    starts = [cell[(int(r[4]), int(r[5]))] for r in rows[:n]]
    goals = [cell[(int(r[6]), int(r[7]))] for r in rows[:n]]
    return starts, goals


def hungarian(roadmap, starts, goals):
    """The MDTA assignment and its total (the bound LB), from goal distances (N x V)."""
    from jaxmrta.assign.hungarian import solve_mdta
    from jaxmrta.paths.graphs import distances_from_goals

    D = distances_from_goals(roadmap, goals)[:, starts].T
    phi = solve_mdta(D).tolist()
    return phi, int(D[np.arange(len(phi)), phi].sum())


# ---------------------------------------------------------------------------------------------
# The independent check


def check(roadmap, starts, goals, phi, paths) -> str:
    """"" when the plan is valid under "stay", else what is wrong (module docstring)."""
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
    T = max(len(p) for p in paths)
    prev = [p[0] for p in paths]
    for t in range(T):
        now = [p[t] if t < len(p) else p[-1] for p in paths]
        if len(set(now)) < N:
            return f"two robots on one vertex at t = {t}"
        if t:
            moved = {(a, b) for a, b in zip(prev, now, strict=True) if a != b}
            if any((b, a) in moved for a, b in moved):
                return f"two robots cross one edge during ({t - 1}, {t})"
        prev = now
    if N <= 100:
        from jaxmrta import reference

        for i in range(N):
            for k in range(i + 1, N):
                if reference.collide(list(paths[i]), list(paths[k]), "stay"):
                    return f"robots {i} and {k} collide (reference)"
    return ""


# ---------------------------------------------------------------------------------------------
# One (instance, method) in a child process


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


def run_child(spec: dict) -> dict:
    with open(spec["roadmap"], "rb") as f:
        roadmap = pickle.load(f)
    starts, goals, method = spec["starts"], spec["goals"], spec["method"]
    phi0, lower = spec["phi"], spec["lower"]
    _reset_peak()
    t0 = time.perf_counter()
    status, phi, paths = "ok", phi0, None
    if method == "mdta+st":
        from jaxmrta.instance import Instance
        from jaxmrta.paths.complete import solve_spacetime

        inst = Instance(roadmap, np.asarray(starts, np.int32), np.asarray(goals, np.int32))
        plan = solve_spacetime(inst, None, {"semantics": "stay"})
        status, phi, paths = plan.status, list(plan.assignment), [list(p) for p in plan.paths]
    elif method == "planners":
        from jaxmrta.assign.hungarian import solve_mdta
        from jaxmrta.paths.fallback import plan_complete
        from jaxmrta.paths.fields import neighbour_lists, shortest_path
        from jaxmrta.paths.graphs import distances_from_goals

        dist = distances_from_goals(roadmap, goals)
        phi = solve_mdta(dist[:, starts].T).tolist()
        nbrs = neighbour_lists(roadmap)
        initial = [shortest_path(nbrs, dist[j], s) for s, j in zip(starts, phi, strict=True)]
        phi, paths, how = plan_complete(nbrs, starts, goals, phi, dist, "stay", initial=initial)
        status = "ok" if paths is not None else "failed"
    elif method == "mdta+gm":
        from jaxmrta import make_instance, solve

        plan = solve(make_instance(roadmap, starts, goals), "mdta+gm", semantics="stay",
                     allow_wait=True)
        status, phi, paths = plan.status, list(plan.assignment), [list(p) for p in plan.paths]
    else:
        paths = _pymapf_plan(roadmap, starts, goals, phi0, method, spec["timeout"])
        status = "ok" if paths is not None else "no solution"
    wall = time.perf_counter() - t0
    peak = _peak_gb()
    problem = check(roadmap, starts, goals, phi, paths)
    soc = sum(len(p) - 1 for p in paths) if paths else None
    return {"wall": wall, "rss": peak, "status": status,
            "ratio": soc / lower if soc is not None and lower else None,
            "valid": problem == "", "problem": problem}


# ---------------------------------------------------------------------------------------------
# The driver


def measure(spec: dict, timeout: float) -> dict:
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump(spec, f)
    try:
        out = subprocess.run([sys.executable, __file__, "--child", f.name], capture_output=True,
                             text=True, timeout=timeout + 30)
    except subprocess.TimeoutExpired:
        return {"status": f"timeout ({timeout:.0f} s)"}
    finally:
        os.unlink(f.name)
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["?"])[-1]
        return {"status": f"died (exit {out.returncode}: {last[:60]})"}
    return json.loads(out.stdout.strip().splitlines()[-1])


def not_run(method: str, N: int, args) -> str | None:
    if method == "pogema-astar":
        return "pogema pins numpy<=1.26.4; its A* is a per-agent policy"
    if method == "mdta+gm" and N > args.gm_max:
        return "solve() builds the dense V x V / N^4 evaluation"
    if method in ("lacam", "pibt"):
        try:
            import pymapf  # noqa: F401
        except ImportError:
            return "pymapf not installed (pip install -e .[bench])"
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--child")
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--quick", action="store_true", help="the smallest N of each map only")
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--methods", nargs="*", default=list(METHODS))
    ap.add_argument("--gm-max", type=int, default=0,
                    help="run mdta+gm (through solve()) up to this many robots")
    args = ap.parse_args()
    if args.child:
        with open(args.child) as f:
            print(json.dumps(run_child(json.load(f))))
        return
    from jaxmrta.roadmap import from_movingai

    rows = []
    print(f"{'map':24} {'N':>5} {'agents':6} {'method':9} {'time s':>8} {'RSS GB':>7} "
          f"{'SoC/LB':>7} {'valid':5}  status", flush=True)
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
        for N in sizes:
            kinds = [("random", random_agents(roadmap, N))]
            if name == "random-32-32-10":
                scen = scenario_agents(roadmap, N)
                if scen is not None:
                    kinds.append(("scen", scen))
            for kind, (starts, goals) in kinds:
                phi, lower = hungarian(roadmap, starts, goals)
                for method in args.methods:
                    reason = not_run(method, N, args)
                    if reason is not None:
                        r = {"status": f"not run ({reason})"}
                    else:
                        r = measure({"roadmap": path, "starts": starts, "goals": goals,
                                     "phi": phi, "lower": lower, "method": method,
                                     "timeout": args.timeout}, args.timeout)
                    r.update(map=name, N=N, agents=kind, method=method)
                    rows.append(r)
                    fmt = lambda k, f: (f % r[k]) if r.get(k) is not None else "-"  # noqa: E731
                    print(f"{name:24} {N:>5} {kind:6} {method:9} {fmt('wall', '%.2f'):>8} "
                          f"{fmt('rss', '%.2f'):>7} {fmt('ratio', '%.3f'):>7} "
                          f"{str(r.get('valid', '-')):5}  {r['status']} {r.get('problem', '')}",
                          flush=True)
    print("\nTime ratios to LaCAM's in the same run (method time / lacam time):")
    for r in rows:
        if r["method"] in ("mdta+st", "planners") and r.get("wall") is not None:
            lacam = next((q for q in rows if q["method"] == "lacam" and q["map"] == r["map"]
                          and q["N"] == r["N"] and q["agents"] == r["agents"]), None)
            if lacam and lacam.get("wall") and lacam.get("valid"):
                print(f"  {r['map']} N={r['N']} {r['agents']} {r['method']}: "
                      f"{r['wall'] / lacam['wall']:.2f}")


if __name__ == "__main__":
    main()
