"""``jaxmrta solve``, ``jaxmrta check`` and ``jaxmrta plot``.

Exit codes: ``solve`` 0 for a collision-free plan, 3 otherwise (the plan is still written);
``check`` 0 for a valid, collision-free plan, 1 otherwise (the first problem is printed);
2 for bad input everywhere (one line on stderr).
"""

from __future__ import annotations

import json
import os
import sys

from .core import positive_float
from ..errors import JaxmrtaError, PlanError
from ..instance import load_instance
from ..io import read_json

EXIT_OK, EXIT_INVALID, EXIT_NO_PLAN = 0, 1, 3


def register(sub) -> None:
    from ..solve import METHODS

    p = sub.add_parser("solve", help="plan an instance with a method; write the plan JSON")
    p.add_argument("instance", help="instance JSON")
    p.add_argument("--method", required=True, choices=list(METHODS), metavar="M",
                   help=f"one of {', '.join(METHODS)}")
    p.add_argument("--semantics", choices=("vanish", "stay"), default="vanish",
                   help="collision semantics: 'vanish' (thesis, default) or 'stay'")
    p.add_argument("--time-limit", type=positive_float, metavar="S",
                   help="seconds for MCTA and graph modification")
    p.add_argument("--formulation", metavar="F",
                   help="MCTA formulation: lazy (default), adjacency, incidence, product, "
                        "conflict-free")
    p.add_argument("--rcom", type=positive_float, metavar="R",
                   help="communication radius (decentralized methods)")
    p.add_argument("--unsafe-rcom", action="store_true",
                   help="accept a radius below Assumption 2's (no collision-free guarantee)")
    p.add_argument("--allow-wait", action="store_true",
                   help="robots may wait on a vertex (the +gm, dec-*+gm and mdta+st methods)")
    p.add_argument("-o", "--output", help="plan JSON file (default: stdout)")
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("check", help="validate a plan independently of the solvers")
    p.add_argument("instance", help="instance JSON")
    p.add_argument("plan", help="plan JSON")
    p.add_argument("--semantics", choices=("vanish", "stay"), default=None,
                   help="collision semantics to check under (default: the plan's)")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("plot", help="draw an instance and a plan (Figure 6.1), or animate it")
    p.add_argument("instance", help="instance JSON")
    p.add_argument("plan", nargs="?", help="plan JSON (optional without --animate)")
    p.add_argument("-o", "--output", required=True, help="figure file: .png, .pdf, .svg; .gif "
                                                         "with --animate")
    p.add_argument("--animate", action="store_true", help="animate the robots step by step")
    p.add_argument("--rcom", type=positive_float, metavar="R",
                   help="draw communication links within this radius (animation)")
    p.set_defaults(func=cmd_plot)


def _load_plan(path: str):
    from ..plan import Plan

    data = read_json(path, PlanError)
    try:
        Plan.from_json(data)
    except PlanError as err:
        raise PlanError(f"{path}: {err}") from None
    return data


def cmd_solve(args) -> int:
    from ..solve import solve

    instance = load_instance(args.instance)
    options = {}
    if args.rcom is not None:
        options["rcom"] = args.rcom
    if args.allow_wait:
        options["allow_wait"] = True
    if args.unsafe_rcom:
        options["unsafe_rcom"] = True
    plan = solve(instance, args.method, semantics=args.semantics, time_limit=args.time_limit,
                 formulation=args.formulation, **options)
    text = json.dumps(plan.to_json())
    if args.output:
        try:
            with open(args.output, "w", encoding="utf-8") as f:
                f.write(text + "\n")
        except OSError as err:
            raise JaxmrtaError(f"cannot write {args.output!r}: {err}") from None
        print(f"{plan.method}: status {plan.status}, total distance {plan.total_distance} "
              f"(lower bound {plan.lower_bound}), {len(plan.collisions)} colliding pairs"
              + (f": {plan.reason}" if plan.reason else ""))
    else:
        print(text)
    return EXIT_OK if plan.collision_free else EXIT_NO_PLAN


def cmd_check(args) -> int:
    from ..check import check_plan

    instance = load_instance(args.instance)
    ok, problem = check_plan(instance, _load_plan(args.plan), args.semantics)
    if ok:
        print("ok: valid and collision-free")
        return EXIT_OK
    print(f"invalid: {problem}")
    return EXIT_INVALID


def cmd_plot(args) -> int:
    instance = load_instance(args.instance)
    plan = _load_plan(args.plan) if args.plan else None
    ext = os.path.splitext(args.output)[1].lower()
    if args.animate:
        if plan is None:
            raise JaxmrtaError("--animate needs a plan JSON")
        if ext != ".gif":
            raise JaxmrtaError(f"--animate writes a .gif, got {args.output!r}")
        from ..plot import animate_plan

        animate_plan(instance, plan, args.output, rcom=args.rcom)
    else:
        if ext not in (".png", ".pdf", ".svg"):
            raise JaxmrtaError(f"figure must be .png, .pdf or .svg, got {args.output!r}")
        from ..plot import save_plot

        save_plot(instance, plan, args.output)
    print(f"wrote {args.output}", file=sys.stderr)
    return EXIT_OK
