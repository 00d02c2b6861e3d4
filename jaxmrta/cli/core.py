"""``jaxmrta instance`` and ``jaxmrta conflicts``.

Robots can be placed at random (``--seed``), from a MovingAI scenario (``--scen``, the first
``--robots`` agents) or at cells (``--starts``/``--goals`` as ``"x,y;x,y;..."``) on roadmaps
whose vertices are grid cells (``grid:``, ``movingai:``); vertex ids stay the plans' language,
cells are printed beside them.
"""

from __future__ import annotations

import json
import sys

from ..errors import InstanceError
from .common import (
    EXIT_OK,
    add_semantics,
    check_writable,
    positive_int,
    seed,
    spec_files,
    write_text,
)


def register(sub) -> None:
    """Add the ``instance`` and ``conflicts`` commands to the subparsers ``sub``."""
    p = sub.add_parser("instance", help="write an instance JSON: random, from a .scen file, or at cells")
    p.add_argument("--roadmap", required=True,
                   help="grid:ROWSxCOLS (rows first: grid:4x3 is 3 cells wide) | hex:ROWSxCOLS | "
                        "movingai:PATH | json:PATH")
    p.add_argument("--robots", type=positive_int,
                   help="number of robots N (random placement and --scen; with --starts, a check)")
    p.add_argument("--seed", type=seed, default=0, help="random seed (trial 0 of this seed)")
    p.add_argument("--allow-goal-on-start", action="store_true",
                   help="let random goals fall on start vertices (default: disjoint)")
    p.add_argument("--scen", metavar="SCEN",
                   help="MovingAI scenario: the first --robots agents' starts and goals")
    p.add_argument("--starts", metavar="CELLS", help='start cells "x,y;x,y;..." (x column, y row)')
    p.add_argument("--goals", metavar="CELLS", help='goal cells "x,y;x,y;...", as many as --starts')
    p.add_argument("-o", "--output", help="output file (default: stdout)")
    p.set_defaults(func=cmd_instance)

    p = sub.add_parser("conflicts", help="conflict graph and MDTA summary of an instance")
    p.add_argument("instance", help="instance JSON")
    add_semantics(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_conflicts)


def _placement(args) -> str:
    """``"random"``, ``"scen"`` or ``"cells"``, after checking the options go together."""
    if args.scen is not None:
        if args.starts is not None or args.goals is not None:
            raise InstanceError("--scen gives starts and goals: drop --starts/--goals")
        if args.robots is None:
            raise InstanceError("--scen needs --robots N (the first N agents)")
        return "scen"
    if (args.starts is None) != (args.goals is None):
        raise InstanceError("--starts and --goals go together")
    if args.starts is not None:
        return "cells"
    if args.robots is None:
        raise InstanceError("--robots N is needed for a random instance")
    return "random"


def _deployment(args):
    """``(roadmap, starts, goals)`` as the options ask."""
    from ..inputs.specs import parse_grid_spec, parse_spec

    placement = _placement(args)
    if placement == "random":
        roadmap = parse_spec(args.roadmap)
        from ..evaluation import sample_deployments

        starts, goals = sample_deployments(args.seed, roadmap, args.robots, 1,
                                           disjoint=not args.allow_goal_on_start)
        return roadmap, starts[0].tolist(), goals[0].tolist()
    from ..inputs.scenario import parse_cells, read_scenario

    cells = parse_grid_spec(args.roadmap)
    if placement == "scen":
        starts, goals = read_scenario(args.scen, cells, args.robots)
        return cells.roadmap, starts.tolist(), goals.tolist()
    starts = parse_cells(args.starts, cells, "start")
    goals = parse_cells(args.goals, cells, "goal")
    if len(starts) != len(goals):
        raise InstanceError(f"--starts gives {len(starts)} cells, --goals {len(goals)}")
    if args.robots is not None and args.robots != len(starts):
        raise InstanceError(f"--robots {args.robots}, but --starts gives {len(starts)} cells")
    return cells.roadmap, starts.tolist(), goals.tolist()


def cmd_instance(args) -> int:
    """``jaxmrta instance``: write an instance JSON (random deployment, a MovingAI scenario's
    agents, or given cells) to ``-o`` or standard output; returns the exit code."""
    from ..inputs.instance import make_instance

    if args.output:
        check_writable(args.output, inputs={"roadmap file": spec_files(args.roadmap),
                                            "scenario": args.scen})
    roadmap, starts, goals = _deployment(args)
    text = json.dumps(make_instance(roadmap, starts, goals).to_json())
    if args.output:
        write_text(args.output, text)
    else:
        sys.stdout.write(text + "\n")
    return EXIT_OK


def cells_of(roadmap):
    """The :class:`~jaxmrta.inputs.gridmap.GridMap` of a roadmap whose vertices are cells, else
    ``None``."""
    from ..errors import RoadmapError
    from ..inputs.gridmap import GridMap

    try:
        return GridMap.from_roadmap(roadmap)
    except RoadmapError:
        return None


def name_vertex(v: int, cells) -> str:
    """``"12"``, or ``"12 (2, 1)"`` with its cell when the roadmap has cells."""
    return f"{v} {cells.cell(v)}" if cells is not None else str(v)


def describe_collisions(paths, pairs, semantics: str, cells) -> list[str]:
    """:func:`jaxmrta.paths.collisions.describe_pair` for each colliding pair ``(i, k)`` of
    ``paths`` (vertex lists), at its first collision
    (:func:`jaxmrta.paths.collisions.first_collision`), vertices named with their cells."""
    from ..paths.collisions import describe_pair, first_collision

    return [describe_pair(i, k, first_collision(paths[i], paths[k], semantics),
                          lambda v: name_vertex(v, cells)) for i, k in pairs]


def conflict_summary(instance, semantics: str = "vanish") -> dict:
    """Conflict-graph edge count and the MDTA assignment's distance and colliding pairs
    (:func:`jaxmrta.methods.registry.mdta_conflicts`)."""
    from ..methods.registry import mdta_conflicts

    return mdta_conflicts(instance, semantics)[0]


def cmd_conflicts(args) -> int:
    """``jaxmrta conflicts``: print the conflict-graph edge count and the MDTA assignment's total
    distance and colliding pairs, each pair at its first collision (``--json``: the summary as
    JSON); returns the exit code."""
    from ..inputs.instance import load_instance

    instance = load_instance(args.instance)
    from ..methods.registry import mdta_conflicts

    summary, paths = mdta_conflicts(instance, args.semantics)
    if args.json:
        print(json.dumps(summary))
        return EXIT_OK
    print(f"robots:               {summary['robots']}")
    print(f"semantics:            {summary['semantics']}")
    print(f"conflict-graph edges: {summary['conflict_edges']}")
    print(f"MDTA total distance:  {summary['mdta_total_distance']}")
    print(f"MDTA colliding pairs: {summary['mdta_collisions']}")
    for line in describe_collisions(paths, summary["mdta_colliding_pairs"], args.semantics,
                                    cells_of(instance.roadmap)):
        print(f"  {line}")
    return EXIT_OK
