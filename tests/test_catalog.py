"""jaxmrta.methods.catalog: a method is a pair of stages; what it needs, takes, is and imports
follows from them, a new assignment stage is one class and one register call (no package file
changes), and no package module parses a method's name."""

import dataclasses
import pathlib
import re
import sys
from typing import ClassVar

import numpy as np
import pytest

import jaxmrta
from jaxmrta import SolverError, check_plan, make_instance
from jaxmrta.assign.objectives import bounds
from jaxmrta.inputs.roadmap import grid
from jaxmrta.methods.assignment import (
    MCTA,
    MDTA,
    Assigned,
    Assignment,
    BruteForce,
    DecentralMCTA,
    DecentralMDTA,
    RandomTA,
    RelaxedMCTA,
)
from jaxmrta.methods.catalog import METHODS, Method, first_alias, register
from jaxmrta.methods.planning import (
    FIELD_PRESET,
    DecentralExecution,
    GraphModification,
    NoPlanning,
    SpaceTime,
)
from jaxmrta.study import config_from_dict
from jaxmrta.study.trial import Task, _lazy_modules, run_trial, warm_up
from jaxmrta.testing import reference_evaluation

PACKAGE = pathlib.Path(jaxmrta.__file__).resolve().parent


@dataclasses.dataclass(frozen=True)
class Shift(Assignment):
    """A test-local assignment stage: robot ``i`` takes goal ``(i + shift) % N``."""

    shift: int = 0
    name: ClassVar[str] = "shift"
    options: ClassVar[tuple[str, ...]] = ("shift",)
    modules: ClassVar[tuple[str, ...]] = ("json.tool",)

    def needs(self, options):
        return "trajectories"

    def assign(self, source, options, network, name):
        D = np.asarray(source.D)
        shift = options.get("shift", self.shift)
        phi = (np.arange(len(D)) + shift) % len(D)
        return Assigned(phi, bounds(D, network), {"assign_time": 0.0})


@pytest.fixture
def shift_methods():
    made = [register("test-shift", Shift(), NoPlanning()),
            register("test-shift+gm", Shift(), GraphModification(), label="shift+GM")]
    try:
        yield made
    finally:
        for m in made:
            del METHODS[m.name]


def test_a_new_assignment_stage_runs_through_solve(shift_methods):
    alone, gm = shift_methods
    assert alone.options == {"shift"} and gm.options == {"shift", "max_iterations", "allow_wait"}
    assert (gm.kind, gm.initial, gm.planning, gm.waits, gm.label) == \
        ("centralized", "shift", "gm", True, "shift+GM")
    assert gm.needs_for({}) == "trajectories" and not gm.formulation
    inst = make_instance(grid(4, 4), [0, 3, 12], [15, 5, 10])
    plan = jaxmrta.solve(inst, "test-shift", shift=1)
    assert plan.method == "test-shift" and list(plan.assignment) == [1, 2, 0]
    assert check_plan(inst, plan)[0] == plan.collision_free
    planned = jaxmrta.solve(inst, "test-shift+gm", shift=2, allow_wait=True, semantics="stay")
    D = np.asarray(reference_evaluation(inst, "stay").D)
    assert planned.method == "test-shift+gm"
    assert planned.stats["initial_total_distance"] == sum(D[i, (i + 2) % 3] for i in range(3))
    assert check_plan(inst, planned)[0] == planned.collision_free
    with pytest.raises(SolverError, match="does not take option"):
        jaxmrta.solve(inst, "test-shift", max_iterations=3)


def test_a_new_assignment_stage_runs_through_the_study_warm_up_and_a_trial(shift_methods):
    N = 6
    cfg = config_from_dict(dict(name="t", trials=1, roadmaps=["grid:4x4"], robots=[N],
                                methods=["test-shift+gm", "mdta"],
                                options={"test-shift+gm": {"shift": 1}}))
    runs = cfg.groups()[0].runs
    assert "json.tool" in _lazy_modules(runs)
    sys.modules.pop("json.tool", None)
    warm_up(cfg.solver, runs)
    assert "json.tool" in sys.modules
    inst = make_instance(grid(4, 4), [0, 1, 2, 3, 4, 5], [10, 11, 12, 13, 14, 15])
    task = Task(study="t", trial=0, roadmap_spec="grid:4x4", roadmap=inst.roadmap,
                starts=inst.starts, goals=inst.goals, resamples=0, runs=runs,
                semantics="vanish", seed=0, time_limit=None, solver=cfg.solver)
    rows = {r["method"]: r for r in run_trial(task)}
    assert rows["test-shift+gm"]["status"] != "error", rows["test-shift+gm"].get("error")
    assert rows["test-shift+gm"]["initial_total_distance"] >= rows["mdta"]["total_distance"]


def test_the_registered_names_are_aliases_of_stage_pairs():
    pairs = {
        "mdta": (MDTA(), NoPlanning()), "mcta": (MCTA(), NoPlanning()),
        "mdta+gm": (MDTA(), GraphModification()), "mcta+gm": (MCTA(), GraphModification()),
        "rmcta": (RelaxedMCTA(), NoPlanning()), "rmcta+gm": (RelaxedMCTA(), GraphModification()),
        "mdta+st": (MDTA(), SpaceTime()), "brute-force": (BruteForce(), NoPlanning()),
        "dec-mdta+gm": (DecentralMDTA(), DecentralExecution()),
        "dec-mcta+gm": (DecentralMCTA(), DecentralExecution()),
        "dec-random+gm": (RandomTA(), DecentralExecution()),
        "dec-auction+relay": (DecentralMDTA(),
                              DecentralExecution(preset=tuple(FIELD_PRESET.items()))),
    }
    for name, (assignment, planner) in pairs.items():
        m = METHODS[name]
        assert (m.name, m.assignment, m.planner) == (name, assignment, planner)
    assert first_alias(DecentralMCTA(), "decentralized") == "dec-mcta+gm"
    assert first_alias(DecentralMDTA(), "decentralized") == "dec-mdta+gm"
    assert METHODS["mcta"].needs_for({"formulation": "adjacency"}) == "conflicts"
    assert METHODS["mcta"].needs_for({"formulation": None}) == "trajectories"


def test_register_refuses_what_is_not_a_pair_of_stages():
    with pytest.raises(SolverError, match="assignment stage and a planning stage"):
        register("x-pair", "mdta", NoPlanning())
    with pytest.raises(SolverError, match="assignment stage and a planning stage"):
        register("x-pair", MDTA(), "gm")
    with pytest.raises(SolverError, match="already registered"):
        register("mdta", MDTA(), NoPlanning())
    assert "x-pair" not in METHODS and isinstance(METHODS["mdta"], Method)


#: What parsing a method's name looks like: splitting at "+", a "dec-" prefix, a "+gm" or
#: "+st" suffix, or a name rebuilt from an initial assignment.
NAME_PARSING = re.compile(r'split\("\+"\)|startswith\("dec-"\)|endswith\("\+(gm|st)"\)'
                          r'|f"dec-\{')


def test_no_package_module_parses_a_method_name():
    found = [f"{p.relative_to(PACKAGE)}:{n}" for p in sorted(PACKAGE.rglob("*.py"))
             for n, line in enumerate(p.read_text().splitlines(), 1) if NAME_PARSING.search(line)]
    assert not found, f"method names parsed at {found}"
