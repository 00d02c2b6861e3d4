"""A fake solver for the study runner's tests (importable by spawned workers and by a CLI
subprocess with ``tests/`` on ``PYTHONPATH``), and a check of it.

It returns real :class:`jaxmrta.Plan` objects, the MDTA assignment on the evaluation's D (its
own goal tables when given none) along its canonical paths, and misbehaves on demand,
deterministically per deployment (``sum(starts) % k == 0``): ``fail_mod=k`` raises,
``die_mod=k`` kills its worker process; ``sleep=s`` waits ``s`` seconds.  Where the
environment names a file in ``JAXMRTA_FAKE_LOG``, each call first appends a line
``<pid> <sum of starts>`` to it, so a test can wait for, or count, the calls that began.
"""

import os
import time

import numpy as np

from jaxmrta import Plan


def fake_solve(instance, method, *, semantics="vanish", time_limit=None, evaluation=None,
               fail_mod=0, die_mod=0, sleep=0.0, rcom=None):
    from scipy.optimize import linear_sum_assignment

    key = int(np.sum(instance.starts))
    log = os.environ.get("JAXMRTA_FAKE_LOG")
    if log:
        with open(log, "a") as f:
            f.write(f"{os.getpid()} {key}\n")
    if fail_mod and key % fail_mod == 0:
        raise RuntimeError(f"fake failure on starts summing to {key}")
    if die_mod and key % die_mod == 0:
        os._exit(3)
    if sleep:
        time.sleep(sleep)
    if evaluation is None:  # a method that needs nothing (decentralized): its own tables
        from jaxmrta.paths.tables import goal_tables

        evaluation = goal_tables(instance.roadmap, instance.starts, instance.goals)
    D = np.asarray(evaluation.D)
    r, c = linear_sum_assignment(D)
    total = int(D[r, c].sum())
    extra = 2 if method.endswith("+gm") and key % 3 == 0 else 0
    stats = {"wall_time": 1e-3, "edge_removals": key % 4, "goal_exchanges": key % 2,
             "initial_collisions": key % 5, "custom_counter": 7}
    if rcom is not None:
        stats["messages"] = int(10 * rcom)
        stats["execution_time"] = 2e-3
    # A real Plan, its figures the fake's own (the "+gm" total says the fake "modified" it)
    return Plan(method=method, semantics=semantics, assignment=tuple(int(j) for j in c),
                paths=tuple(evaluation.path(int(i), int(j)) for i, j in zip(r, c, strict=True)),
                total_distance=total + extra, collisions=(), lower_bound=total, stats=stats)


def test_fake_solve_is_deterministic():
    from jaxmrta import evaluate, grid, make_instance

    rm = grid(4, 4)
    inst = make_instance(rm, [0, 5, 10], [3, 12, 15])
    ev = evaluate(rm, inst.starts, inst.goals).to_numpy()
    a = fake_solve(inst, "mdta", evaluation=ev)
    b = fake_solve(inst, "mdta", evaluation=ev)
    assert a == b and a.loss == 0 and a.collision_free
