"""Relaxed MCTA (optax, batched on the device) against MDTA and exact MCTA (HiGHS).

    python experiments/bench_relaxed.py [--trials 100] [--robots 30] [--grid 10]

On the same deployments: trials whose initial assignment collides, total colliding pairs,
mean distance loss against MDTA, and time per trial (the relaxed kernel timed on the whole
batch, divided by the batch; MCTA timed per trial on HiGHS), then what graph modification
makes of the relaxed assignment ("rmcta+gm" against "mcta+gm").
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("JAX_PLATFORMS", "cpu")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--robots", type=int, default=30)
    ap.add_argument("--grid", type=int, default=10)
    ap.add_argument("--steps", type=int, default=150)
    args = ap.parse_args()

    import jax
    import numpy as np

    from jaxmrta.assign.hungarian import solve_mdta, total_distance
    from jaxmrta.assign.mcta import solve_mcta
    from jaxmrta.evaluation import evaluate, sample_deployments
    from jaxmrta.inputs import roadmap as rm
    from jaxmrta.inputs.instance import make_instance
    from jaxmrta.kernels import assignment_collisions
    from jaxmrta.kernels.relaxed import relaxed_mcta_batch
    from jaxmrta.methods.registry import solve
    from jaxmrta.types import Evaluation

    R = rm.grid(args.grid, args.grid)
    B, N = args.trials, args.robots
    s, g = sample_deployments(0, R, N, B)
    ev = evaluate(R, s, g)
    D, A = np.asarray(ev.D), np.asarray(ev.A)
    phi0 = np.stack([solve_mdta(D[b]) for b in range(B)]).astype(np.int32)
    col0 = np.array([int(assignment_collisions(ev.A[b], phi0[b])) for b in range(B)])
    f0 = np.array([total_distance(D[b], phi0[b]) for b in range(B)])

    jax.block_until_ready(relaxed_mcta_batch(ev.D, ev.A, phi0, steps=args.steps))  # compile
    t = time.perf_counter()
    phi_r, col_r, _ = relaxed_mcta_batch(ev.D, ev.A, phi0, steps=args.steps)
    jax.block_until_ready(phi_r)
    t_r = (time.perf_counter() - t) / B
    col_r = np.asarray(col_r)
    f_r = np.array([total_distance(D[b], np.asarray(phi_r[b])) for b in range(B)])

    t = time.perf_counter()
    mc = [solve_mcta(D[b], A[b]) for b in range(B)]
    t_m = (time.perf_counter() - t) / B
    col_m = np.array([int(assignment_collisions(ev.A[b], m.phi)) for b, m in enumerate(mc)])
    f_m = np.array([total_distance(D[b], m.phi) for b, m in enumerate(mc)])

    print(f"# relaxed MCTA: {args.grid}x{args.grid} grid, N = {N}, {B} trials, {args.steps} optax steps, "
          f"{os.cpu_count()} CPU cores")
    print("| initial assignment | trials with collisions | colliding pairs | mean loss vs MDTA | time per trial ms |")
    print("|---|---|---|---|---|")
    print(f"| MDTA (Hungarian) | {(col0 > 0).sum()} | {col0.sum()} | 0 | - |")
    print(f"| relaxed MCTA (optax, batched) | {(col_r > 0).sum()} | {col_r.sum()} | {np.mean(f_r - f0):.2f} "
          f"| {1e3 * t_r:.1f} |")
    print(f"| MCTA (HiGHS, default) | {(col_m > 0).sum()} | {col_m.sum()} | {np.mean(f_m - f0):.2f} "
          f"| {1e3 * t_m:.1f} |")
    print(f"ratio MCTA time / relaxed time per trial: {t_m / t_r:.2f}")

    rows = {}
    for method in ("rmcta+gm", "mcta+gm"):
        ok, loss, wall = 0, [], []
        for b in range(B):
            inst = make_instance(R, np.asarray(s[b]).tolist(), np.asarray(g[b]).tolist())
            plan = solve(inst, method, evaluation=Evaluation(D=D[b], paths=np.asarray(ev.paths[b]), A=A[b]))
            ok += plan.collision_free
            loss.append(plan.loss)
            wall.append(plan.stats["wall_time"])
        rows[method] = (ok, np.mean(loss), 1e3 * np.median(wall))
    print("| method | collision-free | mean loss | median wall ms |")
    print("|---|---|---|---|")
    for method, (ok, loss, wall) in rows.items():
        print(f"| {method} | {ok}/{B} | {loss:.2f} | {wall:.1f} |")


if __name__ == "__main__":
    main()
