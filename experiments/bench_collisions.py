"""The host collision check: the space-time occupancy table (jaxmrta.paths.collisions.collisions)
against the pairwise loop over first_collision it replaced, in one run.

Trajectories are random walks on a 64 x 64 grid with 10 % waits, lengths drawn from 50..300,
so most pairs never meet and some collide.  Both give the same pairs and collision points
(checked here at every size).

    .venv/bin/python experiments/bench_collisions.py [--sizes 200,1000,2000] [--seed 0]
"""

from __future__ import annotations

import argparse
import random
import time

from jaxmrta.inputs.roadmap import grid
from jaxmrta.paths.collisions import collisions, first_collision


def walks(rng: random.Random, adjacent, N: int, lo: int = 50, hi: int = 300):
    out = []
    for _ in range(N):
        p = [rng.randrange(len(adjacent))]
        for _ in range(rng.randint(lo, hi)):
            p.append(p[-1] if rng.random() < 0.1 else int(rng.choice(adjacent[p[-1]])))
        out.append(p)
    return out


def pairwise(paths, semantics):
    out = []
    for i in range(len(paths)):
        for k in range(i + 1, len(paths)):
            c = first_collision(paths[i], paths[k], semantics)
            if c is not None:
                out.append((i, k, c))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="200,1000,2000")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    adjacent = [a.tolist() for a in grid(64, 64).neighbours]
    print("| N | semantics | colliding pairs | pairwise loop s | occupancy table s | ratio |")
    print("|---|---|---|---|---|---|")
    for N in (int(x) for x in args.sizes.split(",")):
        paths = walks(random.Random(args.seed + N), adjacent, N)
        for semantics in ("vanish", "stay"):
            t0 = time.perf_counter()
            old = pairwise(paths, semantics)
            t1 = time.perf_counter()
            new = collisions(paths, semantics)
            t2 = time.perf_counter()
            assert new == old, "the two checks disagree"
            print(f"| {N} | {semantics} | {len(new)} | {t1 - t0:.2f} | {t2 - t1:.3f} | "
                  f"{(t1 - t0) / (t2 - t1):.0f}x |", flush=True)


if __name__ == "__main__":
    main()
