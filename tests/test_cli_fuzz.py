"""The command line never crashes: whatever the input files hold, every command ends with
exit code 0, 1, 2 or 3 and never lets an exception (a traceback) escape."""

import json
import string

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from jaxmrta.cli import main

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**30, 10**30) | st.floats(allow_nan=True)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=8), inner, max_size=5),
    max_leaves=30,
)

# Shapes close to real instances and plans, so that validation goes deep.
instance_like = st.fixed_dictionaries({
    "roadmap": st.one_of(json_values, st.fixed_dictionaries({
        "coords": st.lists(st.lists(st.integers(-2, 5) | st.floats(allow_nan=True), max_size=3), max_size=6),
        "edges": st.lists(st.lists(st.integers(-1, 6) | st.booleans(), max_size=3), max_size=8)})),
    "starts": st.lists(st.integers(-1, 6) | st.text(max_size=2) | st.booleans(), max_size=4)
    | json_values,
    "goals": st.lists(st.integers(-1, 6), max_size=4) | json_values,
})
plan_like = st.dictionaries(
    st.sampled_from(["method", "semantics", "assignment", "paths", "total_distance",
                     "collision_free", "collisions", "lower_bound", "status", "loss",
                     "allow_wait", "stats", "sum_of_costs", "makespan",
                     "makespan_lower_bound"]),
    json_values | st.lists(st.lists(st.integers(-1, 4), max_size=4), max_size=3)
    | st.sampled_from(["vanish", "stay", "ok", "mdta"]),
)
contents = st.one_of(
    st.binary(max_size=200),
    json_values.map(lambda v: json.dumps(v).encode()),
    instance_like.map(lambda v: json.dumps(v).encode()),
    plan_like.map(lambda v: json.dumps(v).encode()),
    st.text(string.printable, max_size=200).map(str.encode),
)
toml_values = st.one_of(
    st.integers(-5, 10**20).map(str), st.sampled_from(["nan", "inf", "-inf", "true", '"x"', '".."',
                                                       '"os:getcwd"', "[3, 3]", "[inf]", "[]"]),
)
toml_keys = st.sampled_from(["name", "roadmap", "robots", "trials", "seed", "methods",
                             "semantics", "rcom", "connect_rcom", "time_limit", "solver", "batch"])

fuzz = settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))


def run(argv):
    code = main([str(a) for a in argv])
    assert code in (0, 1, 2, 3), (argv, code)
    return code


def valid_instance(tmp_path):
    path = tmp_path / "valid.json"
    if not path.exists():
        run(["instance", "--roadmap", "grid:3x3", "--robots", "2", "--seed", "0", "-o", path])
    return path


@fuzz
@given(data=contents, which=st.sampled_from(["instance", "plan"]))
def test_check_and_solve_never_crash(tmp_path_factory, data, which):
    tmp = tmp_path_factory.mktemp("f")
    bad = tmp / "bad.json"
    bad.write_bytes(data)
    good = valid_instance(tmp)
    if which == "instance":
        run(["conflicts", bad])
        run(["solve", bad, "--method", "mdta"])
        run(["check", bad, good])
        run(["instance", "--roadmap", f"json:{bad}", "--robots", "2", "-o", tmp / "x.json"])
    else:
        run(["check", good, bad])
        run(["plot", good, bad, "-o", tmp / "x.png"])


@fuzz
@given(pairs=st.dictionaries(toml_keys, toml_values, max_size=6))
def test_study_configs_never_crash(tmp_path_factory, pairs):
    tmp = tmp_path_factory.mktemp("s")
    text = "\n".join(f"{k} = {v}" for k, v in pairs.items())
    cfg = tmp / "c.toml"
    cfg.write_text(text)
    run(["study", cfg, "--trials", "1", "--db", tmp / "s.sqlite", "--executor", "inline",
         "--no-figures"])


@fuzz
@given(data=contents, arg=st.text(max_size=12))
def test_odd_arguments_and_reports_never_crash(tmp_path_factory, data, arg):
    tmp = tmp_path_factory.mktemp("r")
    f = tmp / "r.sqlite"
    f.write_bytes(data)
    before = f.read_bytes()
    run(["report", f])
    assert f.read_bytes() == before
    run(["instance", "--roadmap", arg, "--robots", "2", "-o", tmp / "i.json"])
    run(["instance", "--roadmap", "grid:3x3", "--robots", arg, "-o", tmp / "i.json"])
    run(["instance", "--roadmap", "grid:3x3", "--robots", "2", "--seed", arg, "-o", tmp / "i.json"])


@fuzz
@given(objective=st.sampled_from(["sum", "makespan", "", "Makespan", "max"]) | st.text(max_size=8),
       slack=st.sampled_from(["0", "2", "-1", "x", "1e3", ""]) | st.none(),
       method=st.sampled_from(["mdta", "mdta+gm", "brute-force", "rmcta", "dec-mdta+gm"]))
def test_objective_flags_never_crash(tmp_path_factory, objective, slack, method):
    tmp = tmp_path_factory.mktemp("o")
    argv = ["solve", valid_instance(tmp), "--method", method, "--objective", objective]
    argv += [] if slack is None else ["--slack", slack]
    argv += ["--rcom", "3"] if method.startswith("dec-") else []
    code = run(argv + ["-o", tmp / "p.json"])
    if objective not in ("sum", "makespan"):
        assert code == 2


@fuzz
@given(data=contents, which=st.sampled_from(["solve", "export", "plot", "report", "instance",
                                             "study"]))
def test_no_command_writes_over_its_input(tmp_path_factory, data, which):
    """Whatever the input holds, a command whose output is one of its inputs (or the store)
    is refused with exit 2 and the input keeps its bytes."""
    tmp = tmp_path_factory.mktemp("o")
    good = valid_instance(tmp)
    bad = tmp / "in.json"
    bad.write_bytes(data)
    plan = tmp / "plan.json"
    run(["solve", good, "--method", "mdta", "-o", plan])
    argv = {
        "solve": ["solve", bad, "--method", "mdta", "-o", bad],
        "export": ["export", good, plan, "--format", "json", "-o", plan],
        "plot": ["plot", good, plan, "-o", tmp / "x.png"],
        "report": ["report", bad, "--csv", bad],
        "instance": ["instance", "--roadmap", f"json:{bad}", "--robots", "2", "-o", bad],
        "study": ["study", bad, "--db", bad, "--executor", "inline", "--no-figures"],
    }[which]
    files = {p: p.read_bytes() for p in (bad, plan, good)}
    code = run(argv)
    assert code == 2 or which == "plot"
    assert {p: p.read_bytes() for p in files} == files


# Shapes close to the MAPF tools' files, so that their readers go deep.
cell = st.tuples(st.integers(-2, 4), st.integers(-2, 4)).map(lambda c: "({},{})".format(*c))
solution_text = st.lists(
    st.one_of(
        st.tuples(st.integers(-1, 6), st.lists(cell, max_size=3)).map(
            lambda t: f"{t[0]}:" + ",".join(t[1]) + ","),
        st.sampled_from(["agents=2", "soc=6", "soc=x", "makespan=3", "makespan=-1",
                         "solution=", "", "garbage"]),
    ), max_size=8).map(lambda lines: "\n".join(lines).encode())
map_text = st.tuples(
    st.sampled_from(["octile", "hexagon", "", "octile extra"]),
    st.sampled_from(["1", "2", "3", "-2", "0", "x", "99999999999999999999"]),
    st.sampled_from(["1", "2", "3", "-1", "0", ""]),
    st.lists(st.text(".@TGSW\r", max_size=4), max_size=4),
).map(lambda m: (f"type {m[0]}\nheight {m[1]}\nwidth {m[2]}\nmap\n" + "\n".join(m[3])).encode())
scenario_text = st.lists(
    st.lists(st.sampled_from(["0", "x.map", "3", "2", "-1", "9", "1.5", "x", ""]),
             min_size=8, max_size=10).map("\t".join),
    max_size=3).map(lambda lines: ("version 1\n" + "\n".join(lines)).encode())


def grid_map(tmp_path):
    path = tmp_path / "good.map"
    path.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n.@.\n")
    return path


@fuzz
@given(data=st.one_of(contents, solution_text, map_text, scenario_text),
       which=st.sampled_from(["solution text", "map", "scenario"]))
def test_solution_text_maps_and_scenarios_never_crash(tmp_path_factory, data, which):
    tmp = tmp_path_factory.mktemp("t")
    bad = tmp / "bad"
    bad.write_bytes(data)
    good = valid_instance(tmp)
    if which == "solution text":
        run(["check", good, bad])
        run(["export", good, bad, "--format", "json", "-o", tmp / "x.json"])
    elif which == "map":
        run(["instance", "--roadmap", f"movingai:{bad}", "--robots", "1", "-o", tmp / "x.json"])
    else:
        run(["instance", "--roadmap", f"movingai:{grid_map(tmp)}", "--scen", bad, "--robots", "1",
             "-o", tmp / "x.json"])


@fuzz
@given(claims=st.dictionaries(
    st.sampled_from(["makespan", "sum_of_costs", "makespan_lower_bound", "loss", "status",
                     "collisions", "assignment", "semantics"]),
    json_values | st.sampled_from(["ok", "collisions", "stay", 3, 6])
    | st.lists(st.lists(st.integers(-1, 3), max_size=3), max_size=3)))
def test_partial_plans_with_any_stated_figure_never_crash_nor_vouch_for_a_false_one(
        tmp_path_factory, claims):
    """A partial plan on the README's cells.json: whatever it states, check ends in 0, 1 or
    2, and says "ok" only when every stated figure is the true one."""
    tmp = tmp_path_factory.mktemp("p")
    inst = tmp / "cells.json"
    run(["instance", "--roadmap", "grid:4x4", "--starts", "0,0;3,0", "--goals", "3,3;0,3",
         "-o", inst])
    plan = tmp / "p.json"
    plan.write_text(json.dumps({"paths": [[0, 4, 8, 12], [3, 7, 11, 15]], **claims}))
    code = run(["check", inst, plan])
    truth = {"makespan": 3, "sum_of_costs": 6, "makespan_lower_bound": 3, "loss": 0}
    if code == 0:
        for key, value in claims.items():
            if key in truth:
                assert value == truth[key] and type(value) is int, (key, value)
            elif key == "status":
                assert value in ("ok", "time_limit"), value
