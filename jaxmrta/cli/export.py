"""``jaxmrta export``: a plan in the formats of the multi-agent path-finding tools.

``--format mapf-visualizer`` writes the solution text that Kei18's mapf-visualizer, LaCAM and
PIBT use (and the ``.map`` beside it when the roadmap is a grid of cells), ``json`` the plan
JSON, ``csv`` one row per robot and time step: ``robot,t,vertex,x,y``.
"""

from __future__ import annotations

import csv
import io
import json
import os

from ..errors import JaxmrtaError, PlanError, RoadmapError

FORMATS = ("mapf-visualizer", "json", "csv")


def register(sub) -> None:
    p = sub.add_parser("export", help="write a plan for the MAPF tools (mapf-visualizer, CSV)")
    p.add_argument("instance", help="instance JSON")
    p.add_argument("plan", help="plan JSON")
    p.add_argument("--format", choices=FORMATS, default="mapf-visualizer",
                   help="mapf-visualizer (solution text and .map), json, csv (default: %(default)s)")
    p.add_argument("-o", "--output", required=True, help="output file")
    p.set_defaults(func=cmd_export)


def _write(path: str, text: str) -> None:
    try:
        with open(path, "w", encoding="utf-8", newline="") as f:
            f.write(text)
    except OSError as err:
        raise JaxmrtaError(f"cannot write {path!r}: {err.strerror or err}") from None


def cmd_export(args) -> int:
    from .. import formats
    from ..check import check_plan
    from ..instance import load_instance
    from ..io import read_json
    from ..plan import Plan

    instance = load_instance(args.instance)
    data = read_json(args.plan, PlanError)
    plan = Plan.from_json(data)
    ok, problem = check_plan(instance, plan)
    if not ok and "collid" not in problem:
        raise PlanError(f"{args.plan}: the plan does not fit the instance: {problem}")
    if args.format == "json":
        _write(args.output, json.dumps(plan.to_json()) + "\n")
    elif args.format == "csv":
        out = io.StringIO()
        w = csv.writer(out)
        w.writerow(("robot", "t", "vertex", "x", "y"))
        w.writerows(formats.plan_rows(plan.paths, instance.roadmap))
        _write(args.output, out.getvalue())
    else:
        text = formats.write_solution(plan.paths, instance.roadmap)
        try:
            grid_map = formats.write_movingai_map(instance.roadmap)
        except RoadmapError:
            grid_map = None
        _write(args.output, text)
        if grid_map is not None:
            _write(os.path.splitext(args.output)[0] + ".map", grid_map)
    return 0
