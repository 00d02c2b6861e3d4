import json
import subprocess
import sys

import pytest

from jaxmrta.cli import main


def run(args, capsys):
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def test_instance_then_conflicts_json(tmp_path, capsys):
    path = tmp_path / "i.json"
    code, _, _ = run(["instance", "--roadmap", "grid:6x6", "--robots", "8", "--seed", "3", "-o", str(path)], capsys)
    assert code == 0
    data = json.loads(path.read_text())
    assert len(data["starts"]) == len(data["goals"]) == 8
    code, out, _ = run(["conflicts", str(path), "--json"], capsys)
    summary = json.loads(out)
    assert code == 0
    assert {"conflict_edges", "mdta_total_distance", "mdta_collisions"} <= set(summary)
    assert summary["mdta_total_distance"] > 0
    code, out, _ = run(["conflicts", str(path), "--semantics", "stay"], capsys)
    assert code == 0 and "conflict-graph edges" in out


def test_instance_to_stdout_is_deterministic(capsys):
    _, a, _ = run(["instance", "--roadmap", "hex:2x2", "--robots", "3", "--seed", "5"], capsys)
    _, b, _ = run(["instance", "--roadmap", "hex:2x2", "--robots", "3", "--seed", "5"], capsys)
    assert a == b and json.loads(a)["starts"]


@pytest.mark.parametrize(
    "args, needle",
    [
        (["instance", "--roadmap", "grid:3x3", "--robots", "30"],
         "cannot place 30 starts and 30 goals on distinct vertices: they need 60 vertices"),
        (["instance", "--roadmap", "grid:4x4", "--robots", "9"],
         "they need 18 vertices, the roadmap's largest connected component has 16"),
        (["instance", "--roadmap", "torus:3", "--robots", "2"], "unknown roadmap spec"),
        (["instance", "--roadmap", "grid:3x3", "--robots", "-1"], "positive integer"),
        (["instance", "--roadmap", "movingai:/nonexistent.map", "--robots", "2"], "cannot read"),
        (["conflicts", "/nonexistent.json"], "cannot read"),
        (["conflicts", "x.json", "--semantics", "teleport"], "invalid choice"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, needle, capsys):
    code, out, err = run(args, capsys)
    assert code == 2
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_malformed_instance_file(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"roadmap": {"coords": [[0, 0], [1, 0]], "edges": [[0, 1]]}, "starts": [0, 0], "goals": [1, 0]}')
    code, _, err = run(["conflicts", str(bad)], capsys)
    assert code == 2 and "robots 0 and 1 are both at vertex 0" in err


def test_console_entry_point_runs_as_a_module(tmp_path):
    out = subprocess.run([sys.executable, "-m", "jaxmrta", "conflicts", str(tmp_path / "none.json")],
                         capture_output=True, text=True)
    assert out.returncode == 2 and out.stderr.startswith("jaxmrta: error:")
    assert "Traceback" not in out.stderr


MAPS = __import__("pathlib").Path(__file__).resolve().parents[1] / "experiments" / "maps"
MOVINGAI = f"movingai:{MAPS / 'random-32-32-10.map'}"
SCEN = str(MAPS / "random-32-32-10-random-1.scen")
G4 = ["instance", "--roadmap", "grid:4x4"]


def test_instance_from_scenario_takes_the_first_agents(tmp_path, capsys):
    from jaxmrta.inputs.gridmap import read_movingai
    from jaxmrta.inputs.scenario import read_scenario

    path = tmp_path / "s.json"
    code, _, err = run(["instance", "--roadmap", MOVINGAI, "--scen", SCEN, "--robots", "25", "-o", str(path)],
                       capsys)
    assert code == 0, err
    data = json.loads(path.read_text())
    starts, goals = read_scenario(SCEN, read_movingai(MAPS / "random-32-32-10.map"), 25)
    assert data["starts"] == starts.tolist() and data["goals"] == goals.tolist()
    first = open(SCEN).read().splitlines()[1].split("\t")
    assert data["roadmap"]["coords"][data["starts"][0]] == [float(first[4]), float(first[5])]


def test_instance_from_cells(tmp_path, capsys):
    code, out, _ = run(["instance", "--roadmap", "grid:3x4", "--starts", "0,0;3,2", "--goals", "1,0; 0,2"], capsys)
    assert code == 0
    data = json.loads(out)
    assert data["starts"] == [0, 11] and data["goals"] == [1, 8]
    code, out, _ = run(["instance", "--roadmap", MOVINGAI, "--starts", "11,6", "--goals", "7,18", "--robots", "1"],
                       capsys)
    assert code == 0
    data = json.loads(out)
    assert data["roadmap"]["coords"][data["starts"][0]] == [11.0, 6.0]


def test_conflicts_and_solve_name_cells(tmp_path, capsys):
    from jaxmrta.inputs.instance import make_instance, save_instance
    from jaxmrta.inputs.roadmap import grid

    path = tmp_path / "b1.json"
    save_instance(make_instance(grid(2, 3), [4, 2], [1, 0]), path)
    code, out, _ = run(["conflicts", str(path)], capsys)
    assert code == 0 and "robots 0 and 1 meet at vertex 1 (1, 0) at t = 1" in out
    code, out, _ = run(["conflicts", str(path), "--json"], capsys)
    assert json.loads(out)["mdta_colliding_pairs"] == [[0, 1]]
    code, out, _ = run(["solve", str(path), "--method", "mdta", "-o", str(tmp_path / "p.json")], capsys)
    assert code == 3 and "robots 0 and 1 meet at vertex 1 (1, 0) at t = 1" in out


@pytest.mark.parametrize(
    "args, needle",
    [
        (["instance", "--roadmap", MOVINGAI, "--scen", SCEN, "--robots", "462"],
         "462 agents requested, the scenario has 461"),
        (["instance", "--roadmap", "grid:31x32", "--scen", SCEN, "--robots", "2"], "scenario is for a 32x32 map"),
        (["instance", "--roadmap", MOVINGAI, "--scen", SCEN], "--scen needs --robots"),
        (["instance", "--roadmap", MOVINGAI, "--scen", SCEN, "--robots", "2", "--starts", "0,0"],
         "drop --starts"),
        (G4 + ["--starts", "0,0;1,1"], "--starts and --goals go together"),
        (G4 + ["--starts", "0,0;1,1", "--goals", "2,2"], "--starts gives 2 cells, --goals 1"),
        (G4 + ["--starts", "0,0", "--goals", "2,7"], "goal 0: cell (2, 7) is outside the 4x4 grid"),
        (G4 + ["--starts", "0,0", "--goals", "1,1", "--robots", "2"], "--robots 2, but --starts gives 1"),
        (G4 + ["--starts", "0,0;1,1", "--goals", "1,1;1,1"], "goals 0 and 1 are both at vertex 5"),
        (["instance", "--roadmap", "hex:2x2", "--starts", "0,0", "--goals", "1,1"], "has no cells"),
        (["instance", "--roadmap", "grid:4x4"], "--robots N is needed"),
        (G4 + ["--robots", "2", "--seed", "99999999999999999999999"], "--seed"),
        (G4 + ["--robots", "2", "-o", "/nonexistent/dir/x.json"], "no folder"),
    ],
)
def test_placement_errors_are_one_line(args, needle, capsys):
    code, out, err = run(args, capsys)
    assert code == 2 and out == ""
    assert needle in err and err.count("\n") == 1 and err.startswith("jaxmrta: error: ")
    assert "jaxmrta: error: jaxmrta" not in err


def test_usage_error_names_the_subcommand_once(capsys):
    code, _, err = run(["instance", "--roadmap", "grid:3x3", "--robots", "x"], capsys)
    assert code == 2 and err.startswith("jaxmrta: error: instance: argument --robots:")


def test_bad_json_roadmap_is_a_roadmap_error(tmp_path):
    from jaxmrta.errors import RoadmapError
    from jaxmrta.inputs.specs import parse_grid_spec, parse_spec

    bad = tmp_path / "r.json"
    bad.write_text('{"coords": [[0, 0]], "edges": [[0, 3]]}')
    with pytest.raises(RoadmapError, match="out of range"):
        parse_spec(f"json:{bad}")
    bad.write_text("[" * 100_000)
    with pytest.raises(RoadmapError, match="malformed JSON|nested too deeply"):
        parse_spec(f"json:{bad}")
    assert parse_grid_spec("grid:3x5").width == 5
