"""Kernel benchmark: deployments per second for full conflict graphs, against the reference.

    python experiments/bench_kernels.py [--sizes 1000,10000] [--workers W] [--chunk C]
                                        [--reference 2] [--devices 1]

Prints one table: for (10x10 grid, N = 30) and (13x13 grid, N = 40) at each batch size B,
the compile time (first chunk, apart), deployments/s of ``iter_evaluate`` (D + trajectories
+ the conflict graph, bit-packed as an Evaluation holds it) with its defaults (``W`` chunks in
flight, one per core; chunks of ``default_chunk(N)``), the same with one chunk at a time
("1 thread"), the bit-packed graphs (``conflict_bits_batch``, lossless, ``uint32[B, N, N,
ceil(N^2/32)]``) with ``W`` threads, the plain-Python reference's deployments/s measured in
the same run, the ratio of the boolean rate to it, and the process's peak resident memory.
``--devices C`` exposes C host devices to XLA (each chunk is then split across them); it must
be set before JAX starts, so it is applied here.

A second table is the README's batch loop at (10x10 grid, N = 30): ``for sl, ev in
iter_evaluate(...): mdta_batch(ev.D, ev.bits)`` (a version whose ``mdta_batch`` takes only the
boolean graph runs it as its README wrote it, with ``ev.A``), deployments/s and its ratio to
the reference's rate measured in this run; the same loop with ``ev.A``; and ``ev.A`` alone
(unpacking the device evaluations that the loop yields, deployments/s).

``--targets`` prints instead the issue's figures, each run in a fresh process: the plain-Python
reference's deployments/s at (10x10 grid, N = 30); ``iter_evaluate`` at (10x10, N = 30) with its
defaults (D, trajectories and the packed graph, as a study gets them), deployments/s and its
ratio to the reference; the README's batch loop (as above) and its ratio; ``ev.A`` alone; and
``iter_evaluate`` at (13x13 grid, N = 40) with one thread.  ``--compare PATH`` runs the same
figures for the tree at PATH (``PYTHONPATH=PATH``, this script), alternating with this tree run
by run (A B, B A, ...), and prints each run, the medians and the ratios of this tree's medians
to the other's.  ``--repeats R`` runs per tree (default 2), ``--batch B`` deployments per figure.

``--memory`` prints instead the memory of the README's ``jax.vmap(evaluate_deployment)`` at
(10x10 grid, N = 30), each row in a fresh process: the peak resident memory the call adds
(over the process after imports, tables and deployments; compile included) for B = 50 and
200 deployments, and its growth per deployment against the output's bytes per deployment;
and XLA's memory analysis of the jitted vmapped function (temporary buffers / output).

``--scale`` prints instead the field-scale table, each row in a fresh process (so that its
peak resident memory is its own): building the roadmap (a MovingAI map or a 300k-vertex grid)
and, for N random distinct starts and goals (seed 0) on its largest component, the
goal-rooted tables (breadth-first search from the N goals, canonical next hops) with
``D [N, N]``, the Hungarian assignment on ``D`` (scipy, timed apart) and the N chosen
trajectories only (``assigned_trajectories``), compile time included (first call).
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import sys
import time
from concurrent.futures import ThreadPoolExecutor


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--devices", type=int, default=1)
    ap.add_argument("--sizes", default="1000,10000")
    ap.add_argument("--chunk", type=int, default=None, help="default: default_chunk(N)")
    ap.add_argument("--workers", type=int, default=None, help="default: the CPU count")
    ap.add_argument("--reference", type=int, default=2, help="deployments for the reference")
    ap.add_argument("--scale", action="store_true", help="the field-scale table instead")
    ap.add_argument("--scale-case", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--targets", action="store_true", help="the issue's figures, one process a run")
    ap.add_argument("--targets-case", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--compare", default=None, help="with --targets: another tree, interleaved")
    ap.add_argument("--repeats", type=int, default=2, help="with --targets: runs per tree")
    ap.add_argument("--batch", type=int, default=2000, help="with --targets: deployments a figure")
    ap.add_argument("--memory", action="store_true", help="the vmap memory table instead")
    ap.add_argument("--memory-case", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.scale_case:
        return scale_case(*args.scale_case.split(","))
    if args.scale:
        return scale_table()
    if args.targets_case:
        return targets_case(args.batch, args.reference)
    if args.targets:
        return targets_table(args.compare, args.repeats, args.batch, args.reference)
    if args.memory_case:
        return memory_case(*args.memory_case.split(","))
    if args.memory:
        return memory_table()
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "")
                               + f" --xla_force_host_platform_device_count={args.devices}")
    os.environ.setdefault("JAX_PLATFORMS", "cpu")

    import jax
    import numpy as np

    from jaxmrta import reference
    from jaxmrta.evaluation import default_chunk, default_workers, iter_evaluate, sample_deployments
    from jaxmrta.inputs import roadmap as rm
    from jaxmrta.kernels import conflict_bits_batch, roadmap_tables

    workers = args.workers or default_workers()
    sizes = [int(x) for x in args.sizes.split(",")]
    print(f"# jaxmrta kernel benchmark: {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, jax {jax.__version__}, "
          f"{jax.local_device_count()} {jax.default_backend()} device(s), {workers} workers")
    print("| roadmap | N | B | chunk | compile s | deployments/s | 1 thread | packed deployments/s "
          "| reference deployments/s | speed-up | peak RSS GB |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")

    def boolean_rate(R, s, g, chunk, w):
        t = time.perf_counter()
        for _, ev in iter_evaluate(R, s, g, chunk=chunk, workers=w):
            jax.block_until_ready(ev)  # D, trajectories and the packed graph, as studies get it
        return s.shape[0] / (time.perf_counter() - t)

    def packed_rate(tables, s, g, chunk, w):
        def one(lo):
            return jax.block_until_ready(conflict_bits_batch(tables, s[lo : lo + chunk],
                                                             g[lo : lo + chunk])).shape
        lows = [lo for lo in range(0, s.shape[0], chunk) if lo + chunk <= s.shape[0]]
        t = time.perf_counter()
        with ThreadPoolExecutor(w) as pool:
            list(pool.map(one, lows))
        return len(lows) * chunk / (time.perf_counter() - t)

    loops = []
    for (n, N) in [(10, 30), (13, 40)]:
        R = rm.grid(n, n)
        chunk = args.chunk or default_chunk(N)
        # Reference: plain Python on a few deployments of the same study.
        s, g = sample_deployments(0, R, N, args.reference)
        nbrs = reference.adjacency_lists(R.adjacency.tolist())
        t = time.perf_counter()
        for b in range(args.reference):
            xi = reference.trajectories(nbrs, np.asarray(s[b]).tolist(), np.asarray(g[b]).tolist())
            reference.conflict_graph(xi)
        ref_rate = args.reference / (time.perf_counter() - t)
        tables = roadmap_tables(R)
        for B in sizes:
            s, g = sample_deployments(0, R, N, B)
            s, g = np.asarray(s), np.asarray(g)
            t = time.perf_counter()
            boolean_rate(R, s[: 2 * chunk], g[: 2 * chunk], chunk, workers)  # compile
            jax.block_until_ready(conflict_bits_batch(tables, s[:chunk], g[:chunk]))
            compile_s = time.perf_counter() - t
            rate = boolean_rate(R, s, g, chunk, workers)
            single = boolean_rate(R, s, g, chunk, 1)
            packed = packed_rate(tables, s, g, chunk, workers)
            rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
            print(f"| {n}x{n} grid | {N} | {B} | {chunk} | {compile_s:.1f} | {rate:,.0f} | {single:,.0f} "
                  f"| {packed:,.0f} | {ref_rate:.2f} | {rate / ref_rate:,.0f}x | {rss:.1f} |", flush=True)
        if N == 30:
            loops.append(readme_loop(R, f"{n}x{n} grid", sizes[-1], ref_rate))
    print()
    print("| roadmap | N | B | README loop deployments/s | / reference | loop with ev.A | "
          "ev.A alone deployments/s | reference deployments/s |")
    print("|---|---|---|---|---|---|---|---|")
    for row in loops:
        print(row, flush=True)


def readme_loop(R, name: str, B: int, ref_rate: float) -> str:
    """The README's batch loop on ``B`` deployments of (R, N = 30), its ``ev.A`` variant and
    ``ev.A`` alone, as a table row (each timed after one untimed pass that compiles)."""
    import jax
    import numpy as np

    from jaxmrta import types
    from jaxmrta.kernels import mdta_batch

    try:
        from jaxmrta.evaluation import iter_evaluate, sample_deployments
    except ImportError:  # trees before jaxmrta/evaluation.py (--targets --compare)
        from jaxmrta.kernels import iter_evaluate, sample_deployments

    s, g = (np.asarray(x) for x in sample_deployments(1, R, 30, B))
    reads_bits = hasattr(types, "assignment_pairs")  # else mdta_batch takes bool A only

    def loop(graph):
        t = time.perf_counter()
        for _, ev in iter_evaluate(R, s, g, semantics="vanish"):
            jax.block_until_ready(mdta_batch(ev.D, graph(ev)))
        return B / (time.perf_counter() - t)

    readme = (lambda ev: ev.bits) if reads_bits else (lambda ev: ev.A)
    loop(readme)
    rate = loop(readme)
    with_A = loop(lambda ev: ev.A)
    evs = [ev for _, ev in iter_evaluate(R, s, g, semantics="vanish")]
    jax.block_until_ready(evs[0].A)
    t = time.perf_counter()
    for ev in evs:
        jax.block_until_ready(ev.A)
    unpack = B / (time.perf_counter() - t)
    return (f"| {name} | 30 | {B} | {rate:,.0f} | {rate / ref_rate:,.0f}x | "
            f"{with_A:,.0f} | {unpack:,.0f} | {ref_rate:.2f} |")


TARGET_FIGURES = [
    ("packed", "iter_evaluate 10x10 N=30 /s"), ("packed_x", "/ reference"),
    ("readme", "README loop /s"), ("readme_x", "/ reference"), ("ev_A", "ev.A alone /s"),
    ("single13", "13x13 N=40 1 thread /s"), ("reference", "reference /s"),
]


def targets_table(compare: str | None, repeats: int, batch: int, reference: int) -> None:
    """The issue's figures (module docstring, ``--targets``), one fresh process a run, this
    tree alternating with ``compare``'s."""
    import json
    import statistics
    import subprocess

    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    trees = [("this", here)] + ([("compare", os.path.abspath(compare))] if compare else [])
    print(f"# kernel targets: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}; this = {here}"
          + (f", compare = {trees[1][1]}" if compare else "") + f"; B = {batch}")
    print("| run | tree | load | " + " | ".join(name for _, name in TARGET_FIGURES) + " |")
    print("|---|---|---:|" + "---:|" * len(TARGET_FIGURES))
    got: dict[str, list[dict]] = {name: [] for name, _ in trees}
    for r in range(repeats):
        for name, path in (trees if r % 2 == 0 else trees[::-1]):
            env = dict(os.environ, PYTHONPATH=path, JAX_PLATFORMS="cpu")
            out = subprocess.run([sys.executable, os.path.abspath(__file__), "--targets-case",
                                  "--batch", str(batch), "--reference", str(reference)],
                                 check=True, capture_output=True, text=True, env=env, cwd=path)
            row = json.loads(out.stdout.strip().splitlines()[-1])
            got[name].append(row)
            print(f"| {r + 1} | {name} | {row['load']:.1f} | " + " | ".join(
                _figure(key, row[key]) for key, _ in TARGET_FIGURES) + " |", flush=True)
    print()
    print("| tree | median of | " + " | ".join(name for _, name in TARGET_FIGURES) + " |")
    print("|---|---:|" + "---:|" * len(TARGET_FIGURES))
    medians = {name: {key: statistics.median(row[key] for row in rows) for key, _ in TARGET_FIGURES}
               for name, rows in got.items()}
    for name, med in medians.items():
        print(f"| {name} | {len(got[name])} | " + " | ".join(
            _figure(key, med[key]) for key, _ in TARGET_FIGURES) + " |")
    if compare:
        print("| this / compare | | " + " | ".join(
            f"{medians['this'][key] / medians['compare'][key]:.2f}" for key, _ in TARGET_FIGURES)
            + " |")
        ref = medians["compare"]["reference"]
        print(f"\nThis tree against the compare tree's reference ({ref:.2f}/s): iter_evaluate "
              f"{medians['this']['packed'] / ref:,.0f}x, README loop {medians['this']['readme'] / ref:,.0f}x.")


def _figure(key: str, value: float) -> str:
    return f"{value:,.0f}x" if key.endswith("_x") else (
        f"{value:.2f}" if key == "reference" else f"{value:,.0f}")


def targets_case(batch: int, n_reference: int) -> None:
    """One run of the issue's figures in this process: a JSON line (``--targets``)."""
    import json

    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    load = os.getloadavg()[0]
    import jax
    import numpy as np

    import jaxmrta
    from jaxmrta import reference

    try:
        from jaxmrta.evaluation import iter_evaluate, sample_deployments
    except ImportError:  # trees before jaxmrta/evaluation.py
        from jaxmrta.kernels import iter_evaluate, sample_deployments

    def rate(R, s, g, **kw):
        t = time.perf_counter()
        for _, ev in iter_evaluate(R, s, g, **kw):
            jax.block_until_ready(ev)  # D, trajectories and the packed graph, as studies get it
        return s.shape[0] / (time.perf_counter() - t)

    R = jaxmrta.grid(10, 10)
    s, g = (np.asarray(x) for x in sample_deployments(0, R, 30, max(batch, n_reference)))
    nbrs = reference.adjacency_lists(R.adjacency.tolist())
    t = time.perf_counter()
    for b in range(n_reference):
        xi = reference.trajectories(nbrs, s[b].tolist(), g[b].tolist())
        reference.conflict_graph(xi)
    ref_rate = n_reference / (time.perf_counter() - t)
    rate(R, s[:100], g[:100])  # compile (more than a chunk: its shape)
    packed = rate(R, s[:batch], g[:batch])
    R13 = jaxmrta.grid(13, 13)
    s13, g13 = (np.asarray(x) for x in sample_deployments(0, R13, 40, batch // 2))
    rate(R13, s13[:100], g13[:100], workers=1)  # compile (more than a chunk: its shape)
    single13 = rate(R13, s13, g13, workers=1)
    cells = readme_loop(R, "", batch, ref_rate).split("|")
    readme, ev_A = (float(cells[i].replace(",", "")) for i in (4, 7))
    print(json.dumps(dict(load=load, reference=ref_rate, packed=packed, packed_x=packed / ref_rate,
                          readme=readme, readme_x=readme / ref_rate, ev_A=ev_A,
                          single13=single13, jaxmrta=jaxmrta.__file__)))


def memory_table() -> None:
    import subprocess

    print(f"# vmap(evaluate_deployment) memory at (10x10 grid, N = 30): "
          f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load {os.getloadavg()[0]:.2f}")
    print("| semantics | B | peak RSS added MB | output MB | added / output | growth per "
          "deployment / output per deployment | XLA temp / output (jitted) |")
    print("|---|---|---|---|---|---|---|")
    for semantics in ("vanish", "stay"):
        got = {}
        for B in (50, 200):
            out = subprocess.run([sys.executable, __file__, "--memory-case", f"{semantics},{B}"],
                                 check=True, capture_output=True, text=True).stdout.split()
            got[B] = [float(x) for x in out]
        slope = (got[200][0] - got[50][0]) / 150 / (got[200][1] / 200)
        for B, (added, output, temp) in got.items():
            print(f"| {semantics} | {B} | {added:.0f} | {output:.1f} | {added / output:.1f}x | "
                  f"{slope:.1f}x | {temp:.2f}x |", flush=True)


def memory_case(semantics: str, b: str) -> None:
    """Prints ``added-MB output-MB temp/output`` for the README's vmap call at B = ``b``."""
    import jax

    import jaxmrta

    B = int(b)
    R = jaxmrta.grid(10, 10)
    starts, goals = jaxmrta.sample_deployments(jax.random.key(0), R, n_robots=30, batch=B)
    tables = jaxmrta.roadmap_tables(R)
    jax.block_until_ready((starts, goals, tables))
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10
    f = jax.vmap(jaxmrta.evaluate_deployment, in_axes=(None, 0, 0, None))
    ev = jax.block_until_ready(f(tables, starts, goals, semantics))
    added = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10 - base
    output = sum(x.nbytes for x in jax.tree.leaves(ev)) / 2**20
    memory = jax.jit(f, static_argnums=3).lower(tables, starts, goals, semantics).compile()
    analysis = memory.memory_analysis()
    print(added, output, analysis.temp_size_in_bytes / analysis.output_size_in_bytes)


MAPS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "maps")
SCALE_CASES = [("random-32-32-10", 200), ("random-32-32-10", 400),
               ("warehouse-10-20-10-2-1", 1000), ("den520d", 2000), ("grid548x548", 0)]


def scale_table() -> None:
    import subprocess

    print(f"# field-scale tables: {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    print("| roadmap | V | N | roadmap s | tables + D s | Hungarian s | chosen paths s | T | "
          "peak RSS GB |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, N in SCALE_CASES:
        subprocess.run([sys.executable, __file__, "--scale-case", f"{name},{N}"], check=True)


def scale_case(name: str, n: str) -> None:
    N = int(n)
    import numpy as np

    from jaxmrta.inputs import roadmap as rm

    t = time.perf_counter()
    if name.startswith("grid"):
        rows, cols = (int(x) for x in name[4:].split("x"))
        R = rm.grid(rows, cols)
    else:
        from jaxmrta.inputs import gridmap

        R = gridmap.from_movingai(os.path.join(MAPS, f"{name}.map"))
    R.neighbour_table  # noqa: B018 - built here, timed with the roadmap
    t_roadmap = time.perf_counter() - t
    cells = ["-"] * 5
    if N:
        import jax
        import jax.numpy as jnp
        from scipy.optimize import linear_sum_assignment

        from jaxmrta.inputs.roadmap import largest_component
        from jaxmrta.kernels import assigned_trajectories, distance_matrix, goal_rooted_tables

        perm = np.random.default_rng(0).permutation(largest_component(R))
        s, g = jnp.asarray(perm[:N]), jnp.asarray(perm[N : 2 * N])
        t = time.perf_counter()
        tables = goal_rooted_tables(R, g)
        D = np.asarray(jax.jit(distance_matrix)(tables, s, g))
        t_tables = time.perf_counter() - t
        t = time.perf_counter()
        rows, cols = linear_sum_assignment(D)
        t_lsa = time.perf_counter() - t
        phi = np.empty(N, np.int32)
        phi[rows] = cols
        t = time.perf_counter()
        paths = jax.block_until_ready(jax.jit(assigned_trajectories)(tables, s, g, jnp.asarray(phi)))
        t_paths = time.perf_counter() - t
        assert (np.asarray(paths)[np.arange(N), D[np.arange(N), phi]] == np.asarray(g)[phi]).all()
        cells = [f"{t_tables:.2f}", f"{t_lsa:.2f}", f"{t_paths:.2f}", str(tables.horizon)]
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    print(f"| {name} | {R.n_vertices:,} | {N or '-'} | {t_roadmap:.2f} | {' | '.join(cells[:4])} "
          f"| {rss:.2f} |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
