"""``jaxmrta solve``, ``jaxmrta check`` and ``jaxmrta plot``.

Exit codes: ``solve`` 0 for a collision-free plan, 3 otherwise (the plan is still written);
``check`` 0 for a valid, collision-free plan, 1 otherwise (the first problem is printed);
2 for bad input everywhere (one line on stderr).
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import sys

from ..errors import JaxmrtaError, PlanError, SolverError
from .common import (
    EXIT_INVALID,
    EXIT_NO_PLAN,
    EXIT_OK,
    add_semantics,
    check_writable,
    nonnegative_int,
    positive_float,
    positive_int,
    write_text,
)

#: Command-line flags of method options: flag -> the keyword of :func:`jaxmrta.solve`.
OPTION_FLAGS = {"--rcom": "rcom", "--allow-wait": "allow_wait", "--unsafe-rcom": "unsafe_rcom",
                "--objective": "objective", "--slack": "slack"}

#: At most this many collisions are described after ``solve -o``'s summary line.
SHOWN_COLLISIONS = 10

#: Key :func:`load_plan` sets in a plan read from solution text.
TEXT_KEY = "from_solution_text"

#: A line of the MAPF tools' solution text: ``t:(x,y),...``.
_SOLUTION_LINE = re.compile(r"^\s*\d+\s*:\s*\(", re.M)


class _MethodNames:
    """The method registry's names (:data:`jaxmrta.methods.registry.METHODS`), read when argparse first
    checks or lists them, so that registering the command imports no solver."""

    @staticmethod
    def _names() -> list[str]:
        from ..methods.registry import METHODS

        return list(METHODS)

    def __contains__(self, name) -> bool:
        return name in self._names()

    def __iter__(self):
        return iter(self._names())


class _DecentralChoices:
    """The values of a decentralized option (a tuple of :mod:`jaxmrta.decentral.options`),
    read when argparse first checks or lists them, so that registering the command imports
    no solver."""

    def __init__(self, name: str) -> None:
        self.name = name

    def _values(self) -> tuple[str, ...]:
        from ..decentral import options

        return getattr(options, self.name)

    def __contains__(self, value) -> bool:
        return value in self._values()

    def __iter__(self):
        return iter(self._values())


def _probability(text: str) -> float:
    """argparse type: a number in ``[0, 1)``."""
    import argparse

    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 <= value < 1:
        raise argparse.ArgumentTypeError(f"expected a probability in [0, 1), got {text!r}")
    return value


def _nonnegative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    import argparse

    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}")
    return value


def _on_off(text: str) -> bool:
    """argparse type: ``on`` or ``off`` (also ``true``/``false``, ``yes``/``no``, ``1``/``0``)."""
    import argparse

    value = {"on": True, "true": True, "yes": True, "1": True,
             "off": False, "false": False, "no": False, "0": False}.get(text.strip().lower())
    if value is None:
        raise argparse.ArgumentTypeError(f"expected on or off, got {text!r}")
    return value


#: The decentralized methods' options as flags (:class:`jaxmrta.decentral.DecentralOptions`):
#: flag -> (keyword, argparse type, choices or None, help).
DECENTRAL_FLAGS = {
    "--assignment": ("assignment", str, _DecentralChoices("ASSIGNMENTS"),
                     "initial assignment protocol: cbaa (the thesis's, the default), auction "
                     "(a distributed auction, within N*epsilon of the least total)"),
    "--auction-epsilon": ("auction_epsilon", positive_float, None,
                          "the auction's bid increment (default 1)"),
    "--resolution": ("resolution", str, _DecentralChoices("RESOLUTIONS"),
                     "how neighbours resolve their plans: thesis (Algorithms 5-7, the "
                     "default); local needs --allow-wait, relay --allow-wait and --semantics "
                     "stay"),
    "--relay-hops": ("relay_hops", positive_int, None, "hops of the relay's flood (default 12)"),
    "--balance": ("balance", _nonnegative_float, None,
                  "with --assignment auction: bids D + BALANCE * D^1.5, which prefer short "
                  "moves among assignments of about the same total (default 0; "
                  "dec-auction+relay: 0.05)"),
    "--balance-exchanges": ("balance_exchanges", _on_off, None,
                            "on or off: neighbours exchange goals before the first move where "
                            "that shortens or evens out their moves (lossless runs only; "
                            "default off; dec-auction+relay: on)"),
    "--bid": ("bid", str, _DecentralChoices("BIDS"),
              "dec-mcta+gm's expected collisions: thesis (eq. 5.3, the default), "
              "conditional (given the goals the neighbours hold now)"),
    "--w1": ("w1", positive_float, None, "weight of the distance in dec-mcta+gm's bid (5.6)"),
    "--w2": ("w2", positive_float, None, "weight of the expected collisions in (5.6)"),
    "--max-steps": ("max_steps", positive_int, None,
                    "cap on the time steps of graph modification (default 10 V)"),
    "--diameter-bound": ("diameter_bound", positive_int, None,
                         "the network diameter bound of CBAA's stopping rule (default: the "
                         "diameter at t = 0)"),
    "--loss": ("loss", _probability, None,
               "probability that a message is lost, each send independently (default 0)"),
    "--loss-seed": ("loss_seed", nonnegative_int, None, "seed of the losses (default 0)"),
    "--loss-timeout": ("loss_timeout", positive_int, None,
                       "sub-rounds after which an unanswered send times out (default 2)"),
}


def _add_decentral_flags(p) -> None:
    """The :data:`DECENTRAL_FLAGS` as one argument group."""
    group = p.add_argument_group("decentralized methods (dec-*)")
    for flag, (keyword, kind, choices, text) in DECENTRAL_FLAGS.items():
        metavar = keyword.split("_")[-1].upper()
        if choices is not None:
            text += " (one of %(choices)s)"
        group.add_argument(flag, dest=keyword, type=kind, choices=choices, metavar=metavar,
                           help=text)


def register(sub) -> None:
    """Add the ``solve``, ``check`` and ``plot`` commands to the subparsers ``sub``."""
    p = sub.add_parser("solve", help="plan an instance with a method; write the plan JSON")
    p.add_argument("instance", help="instance JSON")
    p.add_argument("--method", required=True, choices=_MethodNames(), metavar="M",
                   help="one of %(choices)s")
    add_semantics(p)
    p.add_argument("--time-limit", type=positive_float, metavar="S",
                   help="seconds for the whole solve (distance tables, kernels, MCTA, graph "
                        "modification); the best plan so far when it passes")
    p.add_argument("--formulation", metavar="F",
                   help="MCTA formulation: lazy-cliques (default), lazy, adjacency, incidence, "
                        "product, conflict-free")
    p.add_argument("--rcom", type=positive_float, metavar="R",
                   help="communication radius (decentralized methods)")
    p.add_argument("--unsafe-rcom", action="store_true",
                   help="accept a radius below Assumption 2's (no collision-free guarantee)")
    p.add_argument("--allow-wait", action="store_true",
                   help="robots may wait on a vertex (the +gm, dec-*+gm and mdta+st methods)")
    p.add_argument("--objective", metavar="O",
                   help="assignment objective: sum (eq. B.1, default) or makespan (the least "
                        "longest distance b, then the least sum within b + slack)")
    p.add_argument("--slack", type=nonnegative_int, metavar="K",
                   help="steps above b a distance may take with --objective makespan "
                        "(default 1; 0: the lexicographic bottleneck assignment)")
    p.add_argument("-o", "--output", help="plan JSON file (default: stdout)")
    _add_decentral_flags(p)
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("check", help="validate a plan independently of the solvers")
    p.add_argument("instance", help="instance JSON")
    p.add_argument("plan", help="plan JSON (ours, or only 'paths'), or the MAPF tools' "
                                "solution text (t:(x,y),...)")
    add_semantics(p, default=None, help="collision semantics to check under (default: the "
                                        "plan's; 'stay' for a plan that names none)")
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


def load_plan(path: str, instance):
    """Plan JSON (ours, or a partial plan: ``paths``, optionally ``assignment``), or the MAPF
    tools' solution text (``t:(x,y),(x,y),...`` lines, :mod:`jaxmrta.inputs.formats`), as the
    mapping :func:`jaxmrta.check.check_plan` reads; the text format is a partial plan under
    ``"stay"``.  Raises :class:`PlanError` with one line."""
    from ..check import is_partial
    from ..inputs.io import parse_json, read_text
    from ..plan import Plan

    text = read_text(path, "plan", PlanError)

    try:
        data = parse_json(text, path, PlanError)
    except PlanError:
        if not _SOLUTION_LINE.search(text):
            raise
        from ..inputs.formats import read_solution, solution_figures

        try:
            paths = read_solution(text, instance.roadmap)
        except JaxmrtaError as err:
            raise PlanError(f"{path}: {err}") from None
        return {"paths": [_arrived(p) for p in paths], "semantics": "stay", TEXT_KEY: True,
                **solution_figures(text)}
    try:
        if not isinstance(data, dict) or not is_partial(data):
            Plan.from_json(data)
    except PlanError as err:
        raise PlanError(f"{path}: {err}") from None
    return data


def _arrived(path: list[int]) -> list[int]:
    """A path of solution text without its last vertex's trailing repeats (the text keeps an
    arrived agent on its goal up to the last line): the path up to its arrival."""
    end = len(path)
    while end > 1 and path[end - 1] == path[end - 2]:
        end -= 1
    return path[:end]


def fitting_plan(path: str, instance):
    """:func:`load_plan`, refused (bad input, exit 2) when it does not fit the instance."""
    from ..check import plan_fits

    data = load_plan(path, instance)
    problem = plan_fits(instance, data)
    if problem:
        raise PlanError(f"{path}: the plan does not fit the instance: {problem}")
    return data


def stated_plan(path: str, instance):
    """:func:`fitting_plan`, refused (bad input) when its stated ``collisions`` or
    ``collision_free`` are not what its paths give (Definition 1 under its semantics, by
    :func:`jaxmrta.check.colliding_pairs`): a figure or an export must not repeat a false
    claim."""
    from ..check import colliding_pairs, is_partial

    data = fitting_plan(path, instance)
    if is_partial(data):
        return data
    semantics = data.get("semantics", "vanish")
    actual = colliding_pairs([list(p) for p in data["paths"]], semantics)
    stated = sorted((min(i, k), max(i, k)) for i, k in data.get("collisions") or [])
    free = data.get("collision_free", not stated)
    if actual != stated or free != (not actual):
        raise PlanError(f"{path}: the plan states {len(stated)} colliding pairs but its paths "
                        f"have {len(actual)} under {semantics!r}: run 'jaxmrta check' on it")
    return data


def _options(args) -> dict:
    """The keyword options of :func:`jaxmrta.solve` the flags ask for, refused (in the
    command line's terms) when the method takes no such option."""
    from ..assign.objectives import check_objective
    from ..methods.registry import METHODS

    entry = METHODS[args.method]
    if args.objective is not None or args.slack is not None:
        check_objective(args.objective or "sum", args.slack)
    requested = {"rcom": args.rcom is not None, "allow_wait": args.allow_wait,
             "unsafe_rcom": args.unsafe_rcom,
             "objective": args.objective not in (None, "sum"), "slack": args.slack is not None}
    requested.update({option: getattr(args, option) is not None
                  for option, *_ in DECENTRAL_FLAGS.values()})
    for flag, option in {**OPTION_FLAGS, **{f: o for f, (o, *_) in DECENTRAL_FLAGS.items()}}.items():
        if requested[option] and option not in entry.options:
            takers = [m for m, e in METHODS.items() if option in e.options]
            raise SolverError(f"{flag} is not an option of {args.method}: the methods that take it "
                              f"are {', '.join(takers)}")
    if args.formulation is not None and not entry.formulation:
        takers = [m for m, e in METHODS.items() if e.formulation]
        raise SolverError(f"--formulation is not an option of {args.method}: the methods that "
                          f"take it are {', '.join(takers)}")
    options = {"rcom": args.rcom} if args.rcom is not None else {}
    options.update({option: True for option in ("allow_wait", "unsafe_rcom") if requested[option]})
    options.update({option: getattr(args, option) for option in ("objective", "slack")
                    if requested[option]})
    options.update({option: getattr(args, option) for option, *_ in DECENTRAL_FLAGS.values()
                    if requested[option]})
    return options


def _in_cli_terms(message: str) -> str:
    """A library message with its keyword options spelled as this command's flags."""
    for flag, option in OPTION_FLAGS.items():
        message = re.sub(rf"\b{option}=True\b", flag, message)
    for flag, (option, *_) in DECENTRAL_FLAGS.items():
        # assignment="auction" -> --assignment auction; a message opening "balance needs ..."
        message = re.sub(rf"\b{option}=['\"]?([\w.+-]+)['\"]?", rf"{flag} \1", message)
        message = re.sub(rf"^{option} needs\b", f"{flag} needs", message)
    return message


def process_seconds() -> float | None:
    """Seconds since this process started (interpreter start and imports included), from
    ``/proc`` (Linux; 10 ms ticks); ``None`` where that cannot be read."""
    try:
        with open("/proc/self/stat") as f:
            started = int(f.read().rsplit(")", 1)[1].split()[19])
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - started / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return None


def cmd_solve(args) -> int:
    """``jaxmrta solve``: plan an instance with ``--method`` (:func:`jaxmrta.solve`) and write the
    plan JSON (to standard output, or to ``-o`` with a one-line summary and the first colliding
    pairs); returns 0 when the plan is collision-free, else 3."""
    from ..inputs.instance import load_instance
    from ..methods.registry import solve

    if args.output:
        check_writable(args.output, inputs={"instance": args.instance})
    instance = load_instance(args.instance)
    options = _options(args)
    try:
        plan = solve(instance, args.method, semantics=args.semantics, time_limit=args.time_limit,
                     formulation=args.formulation, **options)
    except JaxmrtaError as err:
        raise type(err)(_in_cli_terms(str(err))) from None
    if (since_start := process_seconds()) is not None:
        plan = dataclasses.replace(plan, stats=dict(plan.stats, process_time=since_start))
    text = json.dumps(plan.to_json())
    if not args.output:
        print(text)
        return EXIT_OK if plan.collision_free else EXIT_NO_PLAN
    write_text(args.output, text)
    print(f"{plan.method}: status {plan.status}, total distance {plan.total_distance} "
          f"(lower bound {plan.lower_bound}), makespan {plan.extras.get('makespan')} "
          f"(lower bound {plan.makespan_lower_bound}), {len(plan.collisions)} colliding pairs"
          + (f": {plan.reason}" if plan.reason else ""))
    if plan.collisions:
        from .core import cells_of, describe_collisions

        shown = [list(pair) for pair in plan.collisions[:SHOWN_COLLISIONS]]
        for line in describe_collisions([list(p) for p in plan.paths], shown, plan.semantics,
                                        cells_of(instance.roadmap)):
            print(f"  {line}")
        if len(plan.collisions) > SHOWN_COLLISIONS:
            print(f"  ... and {len(plan.collisions) - SHOWN_COLLISIONS} more")
    return EXIT_OK if plan.collision_free else EXIT_NO_PLAN


def cmd_check(args) -> int:
    """``jaxmrta check``: validate a plan (JSON or solution text) against an instance with the
    independent checker (:func:`jaxmrta.check.check_plan`); prints ``ok`` and returns 0, or the
    first problem (in the text's agents and cells for solution text) and returns 1."""
    from ..check import check_plan
    from ..inputs.instance import load_instance

    instance = load_instance(args.instance)
    plan = load_plan(args.plan, instance)
    ok, problem = check_plan(instance, plan, args.semantics)
    if ok:
        print("ok: valid and collision-free")
        return EXIT_OK
    if plan.get(TEXT_KEY):
        problem = in_text_terms(problem, instance.roadmap)
    print(f"invalid: {problem}")
    return EXIT_INVALID


def in_text_terms(message: str, roadmap) -> str:
    """A checker's message about a plan read from solution text, in the text's terms: its
    agents (``robot 3`` -> ``agent 3``) and cells (``vertex 12`` -> ``cell (2,1)``)."""
    from ..inputs.gridmap import GridMap

    grid = GridMap.from_roadmap(roadmap)

    def cell(v: str) -> str:
        return "cell ({},{})".format(*grid.cell(int(v)))

    message = re.sub(r"\brobot(s?) (\d+)", r"agent\1 \2", message)
    message = re.sub(r"\bsum_of_costs\b", "soc", message)
    message = re.sub(r"\bmoves (\d+) -> (\d+)",
                     lambda m: f"moves {cell(m.group(1))} -> {cell(m.group(2))}", message)
    message = re.sub(r"\b(starts|ends) at (\d+), not at its (start|goal)( \d+ \(vertex \d+\)| \d+)",
                     lambda m: f"{m.group(1)} at {cell(m.group(2))}, not at its {m.group(3)}"
                               + (m.group(4) if "(" in m.group(4) else f" {cell(m.group(4))}"),
                     message)
    return re.sub(r"\b(?:goal )?vertex (\d+)",
                  lambda m: ("goal " if m.group(0).startswith("goal") else "") + cell(m.group(1)),
                  message)


def cmd_plot(args) -> int:
    """``jaxmrta plot``: draw an instance and optionally a plan to a ``.png``, ``.pdf`` or
    ``.svg`` figure, or with ``--animate`` the plan as a ``.gif``; returns the exit code."""
    from ..inputs.instance import load_instance

    ext = os.path.splitext(args.output)[1].lower()
    if args.animate and ext != ".gif":
        raise JaxmrtaError(f"--animate writes a .gif, got {args.output!r}")
    if not args.animate and ext not in (".png", ".pdf", ".svg"):
        raise JaxmrtaError(f"figure must be .png, .pdf or .svg, got {args.output!r}")
    if args.animate and args.plan is None:
        raise JaxmrtaError("--animate needs a plan JSON")
    check_writable(args.output, inputs={"instance": args.instance, "plan": args.plan})
    instance = load_instance(args.instance)
    plan = stated_plan(args.plan, instance) if args.plan else None
    if args.animate:
        from ..plot import animate_plan

        animate_plan(instance, plan, args.output, rcom=args.rcom, progress=sys.stderr.isatty())
    else:
        from ..plot import save_plot

        save_plot(instance, plan, args.output)
    print(f"wrote {args.output}", file=sys.stderr)
    return EXIT_OK
