"""``jaxmrta export``: a plan in the formats of the multi-agent path-finding tools.

``--format mapf-visualizer`` writes the solution text that Kei18's mapf-visualizer, LaCAM and
PIBT use (and the ``.map`` beside it when the roadmap is a grid of cells), ``json`` the plan
JSON, ``csv`` one row per robot and time step: ``robot,t,vertex,x,y``.

The solution text keeps an arrived robot on its goal (``"stay"``), so a plan that collides
under ``"stay"`` (a ``"vanish"`` plan whose robot passes over another's goal after it
arrived) is refused for it, naming the first collision: no tool would play it as the plan
it is.  A plan whose stated collisions are not its paths' is refused in every format.
"""

from __future__ import annotations

import csv
import io
import json
import os

from ..errors import PlanError, RoadmapError
from .common import add_force, check_not_input, check_writable, write_text

FORMATS = ("mapf-visualizer", "json", "csv")


def register(sub) -> None:
    """Add the ``export`` command to the subparsers ``sub``."""
    p = sub.add_parser("export", help="write a plan for the MAPF tools (mapf-visualizer, CSV)")
    p.add_argument("instance", help="instance JSON")
    p.add_argument("plan", help="plan JSON")
    p.add_argument("--format", choices=FORMATS, default="mapf-visualizer",
                   help="mapf-visualizer (solution text and .map), json, csv (default: %(default)s)")
    p.add_argument("-o", "--output", required=True, help="output file")
    add_force(p, "the .map beside -o")
    p.set_defaults(func=cmd_export)


def cmd_export(args) -> int:
    """``jaxmrta export``: write a plan in the MAPF tools' formats (``--format``): a
    mapf-visualizer solution text with the roadmap's ``.map`` beside it (the plan must be
    collision-free under ``"stay"``, the text's semantics), the plan JSON, or CSV rows
    ``robot, t, vertex, x, y``; returns the exit code."""
    from ..inputs import formats
    from ..inputs.instance import load_instance
    from ..outputs import claim
    from .plan import stated_plan

    inputs = {"instance": args.instance, "plan": args.plan}
    check_writable(args.output, inputs=inputs)
    beside = os.path.splitext(args.output)[0] + ".map"
    if args.format == "mapf-visualizer":
        check_not_input(beside, "the .map beside -o", {"-o output": args.output})
        check_writable(beside, "the .map beside -o", inputs=inputs)
    instance = load_instance(args.instance)
    data = stated_plan(args.plan, instance)
    paths = data["paths"]
    if args.format == "json":
        write_text(args.output, json.dumps(data))
    elif args.format == "csv":
        out = io.StringIO()
        w = csv.writer(out)
        w.writerow(("robot", "t", "vertex", "x", "y"))
        w.writerows(formats.plan_rows(paths, instance.roadmap))
        write_text(args.output, out.getvalue().rstrip("\n"))
    else:
        _check_stay(args.plan, paths, instance)
        text = formats.write_solution(paths, instance.roadmap)
        try:
            grid_map = formats.write_movingai_map(instance.roadmap)
        except RoadmapError:
            grid_map = None
        else:
            grid_map = grid_map.rstrip("\n")
            claim(beside, "the .map beside -o", force=args.force, content=grid_map + "\n")
        write_text(args.output, text.rstrip("\n"))
        if grid_map is not None:
            write_text(beside, grid_map)
    return 0


def _check_stay(path: str, paths, instance) -> None:
    """Refuse paths that collide under ``"stay"``, the solution text's semantics (Definition 1
    by :func:`jaxmrta.check.colliding_pairs`, the independent validator)."""
    from ..check import colliding_pairs
    from ..semantics import Semantics
    from .core import cells_of, describe_collisions

    pairs = colliding_pairs([list(p) for p in paths], Semantics.STAY)
    if pairs:
        first = describe_collisions([list(p) for p in paths], pairs[:1], Semantics.STAY,
                                    cells_of(instance.roadmap))[0]
        raise PlanError(f"{path}: the solution text keeps arrived robots on their goals "
                        f"('stay'), and there {first} ({len(pairs)} colliding pairs): solve "
                        "with --semantics stay, or export --format json or csv")
