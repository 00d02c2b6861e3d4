"""``jaxmrta instance`` and ``jaxmrta conflicts``."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from ..instance import load_instance, make_instance, save_instance
from ..roadmap import parse_spec


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def positive_float(text: str) -> float:
    """argparse type: a number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def integer(text: str) -> int:
    """argparse type: any integer."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None


def add_semantics(parser) -> None:
    parser.add_argument("--semantics", choices=("vanish", "stay"), default="vanish",
                        help="collision semantics: 'vanish' (thesis, default) or 'stay'")


def register(sub) -> None:
    p = sub.add_parser("instance", help="write a random instance JSON")
    p.add_argument("--roadmap", required=True,
                   help="grid:10x10 | hex:8x8 | movingai:PATH | json:PATH")
    p.add_argument("--robots", required=True, type=positive_int, help="number of robots N")
    p.add_argument("--seed", type=integer, default=0, help="random seed (trial 0 of this seed)")
    p.add_argument("--allow-goal-on-start", action="store_true",
                   help="let goals fall on start vertices (default: disjoint)")
    p.add_argument("-o", "--output", help="output file (default: stdout)")
    p.set_defaults(func=cmd_instance)

    p = sub.add_parser("conflicts", help="conflict graph and MDTA summary of an instance")
    p.add_argument("instance", help="instance JSON")
    add_semantics(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_conflicts)


def cmd_instance(args) -> int:
    from ..kernels import sample_deployments

    roadmap = parse_spec(args.roadmap)
    starts, goals = sample_deployments(args.seed, roadmap, args.robots, 1,
                                       disjoint=not args.allow_goal_on_start)
    instance = make_instance(roadmap, np.asarray(starts[0]).tolist(), np.asarray(goals[0]).tolist())
    if args.output:
        save_instance(instance, args.output)
    else:
        json.dump(instance.to_json(), sys.stdout)
        sys.stdout.write("\n")
    return 0


def conflict_summary(instance, semantics: str = "vanish") -> dict:
    """Conflict-graph edge count and the MDTA assignment's distance and collisions."""
    from scipy.optimize import linear_sum_assignment

    from ..kernels import assignment_collisions, evaluate

    ev = evaluate(instance.roadmap, instance.starts, instance.goals, semantics)
    D = np.asarray(ev.D)
    rows, cols = linear_sum_assignment(D)
    phi = np.empty(len(rows), dtype=np.int32)
    phi[rows] = cols
    return {
        "robots": instance.n_robots,
        "semantics": semantics,
        "conflict_edges": int(np.asarray(ev.A).sum()) // 2,
        "mdta_assignment": phi.tolist(),
        "mdta_total_distance": int(D[rows, cols].sum()),
        "mdta_collisions": int(assignment_collisions(ev.A, phi)),
    }


def cmd_conflicts(args) -> int:
    summary = conflict_summary(load_instance(args.instance), args.semantics)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"robots:               {summary['robots']}")
        print(f"semantics:            {summary['semantics']}")
        print(f"conflict-graph edges: {summary['conflict_edges']}")
        print(f"MDTA total distance:  {summary['mdta_total_distance']}")
        print(f"MDTA colliding pairs: {summary['mdta_collisions']}")
    return 0
