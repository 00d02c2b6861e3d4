"""check reads anyone's plan; export writes the MAPF tools' formats; plot refuses a plan of
another instance."""

import csv
import json

import pytest

from jaxmrta.cli import main
from jaxmrta.inputs import formats
from jaxmrta.inputs.gridmap import from_movingai


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("x")
    (d / "a.map").write_text("type octile\nheight 3\nwidth 4\nmap\n....\n.@@.\n....\n")
    assert main(["instance", "--roadmap", f"movingai:{d / 'a.map'}", "--robots", "3", "--seed", "2",
                 "-o", str(d / "i.json")]) == 0
    assert main(["solve", str(d / "i.json"), "--method", "mdta+st", "--semantics", "stay",
                 "--allow-wait", "-o", str(d / "p.json")]) == 0
    return d


def test_export_round_trips_through_check(files, capsys):
    out = files / "sol.txt"
    assert main(["export", str(files / "i.json"), str(files / "p.json"), "-o", str(out)]) == 0
    assert (files / "sol.map").read_text() == (files / "a.map").read_text()
    lines = out.read_text().splitlines()
    assert lines[0].startswith("0:(") and len(lines) == json.loads((files / "p.json").read_text())["makespan"] + 1
    capsys.readouterr()
    assert main(["check", str(files / "i.json"), str(out)]) == 0
    assert capsys.readouterr().out.startswith("ok")
    # The same text read back is the plan's paths, each padded at its goal.
    R = from_movingai(files / "a.map")
    paths = json.loads((files / "p.json").read_text())["paths"]
    back = formats.read_solution(out.read_text(), R)
    assert [p[:len(q)] for p, q in zip(back, paths, strict=True)] == paths


def test_check_reads_partial_plans_and_finds_their_collisions(files, capsys):
    plan = json.loads((files / "p.json").read_text())
    partial = files / "partial.json"
    partial.write_text(json.dumps({"paths": plan["paths"]}))
    assert main(["check", str(files / "i.json"), str(partial)]) == 0
    # Two robots meeting head-on in a corridor: the text plan collides (exit 1).
    line = files / "line.json"
    line.write_text(json.dumps({"roadmap": {"coords": [[0, 0], [1, 0], [2, 0]], "edges": [[0, 1], [1, 2]]},
                                "starts": [0, 2], "goals": [2, 0]}))
    text = files / "line.txt"
    text.write_text("0:(0,0),(2,0),\n1:(1,0),(1,0),\n2:(2,0),(0,0),\n")
    capsys.readouterr()
    assert main(["check", str(line), str(text)]) == 1
    assert "agents 0 and 1 collide (Definition 1, 'stay')" in capsys.readouterr().out
    # A cell that is not a free cell of the map: bad input, one line.
    bad = files / "bad.txt"
    starts = [formats.write_solution([[p[0]] for p in plan["paths"]], from_movingai(files / "a.map"))]
    bad.write_text(starts[0] + "1:(9,9),(0,0),(1,0),\n")
    capsys.readouterr()
    assert main(["check", str(files / "i.json"), str(bad)]) == 2
    assert "cell (9,9)" in capsys.readouterr().err


def test_export_csv_and_json(files):
    out = files / "p.csv"
    assert main(["export", str(files / "i.json"), str(files / "p.json"), "--format", "csv",
                 "-o", str(out)]) == 0
    rows = list(csv.reader(out.read_text().splitlines()))
    plan = json.loads((files / "p.json").read_text())
    assert rows[0] == ["robot", "t", "vertex", "x", "y"]
    assert len(rows) - 1 == sum(len(p) for p in plan["paths"])
    out = files / "copy.json"
    assert main(["export", str(files / "i.json"), str(files / "p.json"), "--format", "json",
                 "-o", str(out)]) == 0
    assert json.loads(out.read_text()) == plan


def test_plan_of_another_instance_is_bad_input(files, tmp_path, capsys):
    other = tmp_path / "o.json"
    assert main(["instance", "--roadmap", "grid:5x5", "--robots", "4", "--seed", "1", "-o", str(other)]) == 0
    capsys.readouterr()
    for argv in (["plot", str(other), str(files / "p.json"), "-o", str(tmp_path / "x.png")],
                 ["export", str(other), str(files / "p.json"), "-o", str(tmp_path / "x.txt")]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert "does not fit the instance" in err and err.count("\n") == 1
    assert main(["export", str(files / "i.json"), str(files / "p.json"), "-o", "/nonexistent/d/x.txt"]) == 2
    assert "no folder" in capsys.readouterr().err
