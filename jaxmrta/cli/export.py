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

from ..errors import RoadmapError
from .common import check_writable, write_text

FORMATS = ("mapf-visualizer", "json", "csv")


def register(sub) -> None:
    p = sub.add_parser("export", help="write a plan for the MAPF tools (mapf-visualizer, CSV)")
    p.add_argument("instance", help="instance JSON")
    p.add_argument("plan", help="plan JSON")
    p.add_argument("--format", choices=FORMATS, default="mapf-visualizer",
                   help="mapf-visualizer (solution text and .map), json, csv (default: %(default)s)")
    p.add_argument("-o", "--output", required=True, help="output file")
    p.set_defaults(func=cmd_export)


def cmd_export(args) -> int:
    from .. import formats
    from ..instance import load_instance
    from .plan import fitting_plan

    check_writable(args.output)
    instance = load_instance(args.instance)
    data = fitting_plan(args.plan, instance)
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
        text = formats.write_solution(paths, instance.roadmap)
        try:
            grid_map = formats.write_movingai_map(instance.roadmap)
        except RoadmapError:
            grid_map = None
        write_text(args.output, text.rstrip("\n"))
        if grid_map is not None:
            write_text(os.path.splitext(args.output)[0] + ".map", grid_map.rstrip("\n"))
    return 0
