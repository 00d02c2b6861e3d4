"""Nothing lost, nothing altered: every hostile command is refused with one line and exit 2,
and every file in its folder (inputs, the store, other programs' files) keeps its bytes;
no file appears.  Each case names the mechanism that refuses it."""

import hashlib
import json
import os
import sqlite3

import pytest

from jaxmrta.cli import main

CONFIG = ('name = "x"\ntrials = 2\nseed = 0\nroadmaps = ["grid:4x4"]\nrobots = [2]\n'
          'methods = ["mdta"]\n')


def _hashes(folder) -> dict:
    out = {}
    for root, _, names in os.walk(folder):
        for name in names:
            path = os.path.join(root, name)
            with open(path, "rb") as f:
                out[os.path.relpath(path, folder)] = hashlib.sha256(f.read()).hexdigest()
    return out


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("safe")
    old = os.getcwd()
    os.chdir(tmp)
    try:
        (tmp / "x.toml").write_text(CONFIG)
        assert main(["study", "x.toml", "--db", "s.sqlite", "--executor", "inline",
                     "--no-progress", "--no-figures"]) == 0
        os.remove("report.md")
        os.link("s.sqlite", "hard.sqlite")
        os.symlink("s.sqlite", "sym.md")
        app = sqlite3.connect("app.sqlite")  # another program's database
        app.execute("CREATE TABLE users (name TEXT)")
        app.execute("CREATE TABLE rows (x)")
        app.commit()
        app.close()
        # robot 0 arrives at vertex 1 at t = 1; robot 1 passes over it at t = 2: fine under
        # "vanish", a collision in the solution text, which keeps robot 0 there
        inst = {"roadmap": {"coords": [[x, 0] for x in range(4)] + [[0, 1]],
                            "edges": [[0, 1], [1, 2], [2, 3], [0, 4]]},
                "starts": [0, 4], "goals": [1, 3]}
        (tmp / "inst.json").write_text(json.dumps(inst))
        assert main(["solve", "inst.json", "--method", "mdta", "-o", "mdta.json"]) in (0, 3)
        vanish = dict(json.loads((tmp / "mdta.json").read_text()), semantics="vanish",
                      assignment=[0, 1], paths=[[0, 1], [4, 0, 1, 2, 3]], total_distance=5,
                      collisions=[], collision_free=True, status="ok", reason="")
        (tmp / "vanish.json").write_text(json.dumps(vanish))
        assert main(["check", "inst.json", "vanish.json"]) == 0  # a valid plan under "vanish"
        lying = dict(vanish, semantics="stay")  # collides under "stay", states no collision
        (tmp / "lying.json").write_text(json.dumps(lying))
        (tmp / "notes.txt").write_text("not a database\n")
        (tmp / "bad.toml").write_bytes(b'name = "x\xff"\n')
        (tmp / "seed.toml").write_text(CONFIG.replace("seed = 0", "seed = " + "9" * 23))
        (tmp / "digits.json").write_text('{"roadmap": {"coords": [[0, 0]], "edges": []}, '
                                         '"starts": [' + "1" * 5000 + '], "goals": [0]}')
        (tmp / "bool.json").write_text(json.dumps(dict(inst, starts=[0, True])))
        (tmp / "m.map").write_text("type octile\nheight 1\nwidth 3\nmap\n...\n")
        # a map with trees: its instance's .map (every blocked cell '@') is another text
        (tmp / "t.map").write_text("type octile\nheight 2\nwidth 3\nmap\n...\n.T.\n")
        assert main(["instance", "--roadmap", "movingai:t.map", "--starts", "0,0", "--goals",
                     "2,1", "-o", "t.json"]) == 0
        assert main(["solve", "t.json", "--method", "mdta", "-o", "tplan.json"]) == 0
        (tmp / "mine.map").write_text("my notes, not a map\n")
        for folder in ("user", "user2"):  # a report and a figure the user keeps
            os.mkdir(folder)
        (tmp / "user" / "report.md").write_text("# my own report\n")
        (tmp / "user2" / "fig6_3.pdf").write_bytes(b"%PDF-1.4 mine\n")
        os.makedirs("figs/x")
        for name, x in (("huge.json", 10**400), ("f32.json", 1e308)):  # beyond float32
            (tmp / name).write_text(json.dumps(dict(inst, roadmap=dict(
                inst["roadmap"], coords=[[x, 0]] + inst["roadmap"]["coords"][1:]))))
        (tmp / "huge.toml").write_text(CONFIG.replace('"grid:4x4"', '"json:huge.json"'))
        (tmp / "crowd.toml").write_text(CONFIG.replace("robots = [2]", "robots = [9]"))
        os.mkdir("adir")
        # cells outside the map: bad input (exit 2) in a scenario and in solution text alike
        (tmp / "out.scen").write_text("version 1\n0\tm.map\t3\t1\t0\t0\t3\t0\t3\n")
        (tmp / "out.txt").write_text("0:(0,0),(0,1)\n1:(1,0),(0,1)\n2:(1,0),(9,0)\n")
        (tmp / "figs" / "x" / "fig6_3.png").write_bytes(b"\x89PNG mine\n")
        yield tmp
    finally:
        os.chdir(old)


HOSTILE = [
    # outputs that are an input or the store (cli.common.check_writable: path and inode)
    ["report", "s.sqlite", "-o", "s.sqlite"],
    ["report", "s.sqlite", "--csv", "s.sqlite"],
    ["report", "s.sqlite", "--parquet", "s.sqlite"],
    ["report", "s.sqlite", "-o", "hard.sqlite"],
    ["report", "s.sqlite", "-o", "sym.md"],
    ["report", "s.sqlite", "-o", "a.md", "--csv", "a.md"],
    ["report", "s.sqlite", "--csv", "s.sqlite-wal"],
    ["solve", "inst.json", "--method", "mdta", "-o", "inst.json"],
    ["export", "inst.json", "vanish.json", "--format", "json", "-o", "vanish.json"],
    ["instance", "--roadmap", "movingai:m.map", "--robots", "1", "-o", "m.map"],
    # the report and figures of a study never go over its store (cli.study)
    ["study", "x.toml", "--db", "rep/report.md", "--executor", "inline"],
    ["study", "x.toml", "--db", "fig6_3.png", "--out", ".", "--executor", "inline"],
    ["study", "x.toml", "--db", "x.toml", "--executor", "inline"],
    # a store is ours only with our marker (study.store: application_id, or our tables)
    ["study", "x.toml", "--db", "app.sqlite", "--executor", "inline", "--no-figures"],
    ["study", "x.toml", "--db", "notes.txt", "--executor", "inline", "--no-figures"],
    # the solution text keeps arrived robots: a vanish plan that collides there is refused
    ["export", "inst.json", "vanish.json", "--format", "mapf-visualizer", "-o", "out.txt"],
    # a plan whose stated collisions are not its paths' is neither drawn nor exported
    ["export", "inst.json", "lying.json", "--format", "json", "-o", "out.json"],
    ["plot", "inst.json", "lying.json", "-o", "out.png"],
    # bad numbers, refused before a store or an allocation (jaxmrta.limits)
    ["study", "bad.toml", "--db", "new.sqlite"],
    ["study", "seed.toml", "--db", "new.sqlite"],
    ["study", "x.toml", "--trials", "1000000000000", "--db", "new.sqlite"],
    ["instance", "--roadmap", "grid:100000x100000", "--robots", "2", "-o", "big.json"],
    ["solve", "digits.json", "--method", "mdta", "-o", "p.json"],
    ["solve", "bool.json", "--method", "mdta", "-o", "p.json"],
    ["report", "notes.txt", "-o", "r.md"],
    ["report", "s.sqlite", "--study", "nosuch", "-o", "r.md"],
    # files nobody named are jaxmrta's to replace only with its marker (jaxmrta.outputs)
    ["export", "t.json", "tplan.json", "--format", "mapf-visualizer", "-o", "t.txt"],
    ["export", "t.json", "tplan.json", "--format", "mapf-visualizer", "-o", "mine.txt"],
    ["export", "t.json", "tplan.json", "--format", "mapf-visualizer", "-o", "t.map"],
    ["study", "x.toml", "--db", "user/new.sqlite", "--executor", "inline"],
    ["study", "x.toml", "--db", "user2/new.sqlite", "--executor", "inline"],
    ["report", "s.sqlite", "--figures", "figs"],
    # every input is read with a size limit (jaxmrta.inputs.io.read_bytes, jaxmrta.limits)
    ["solve", "/dev/zero", "--method", "mdta"],
    ["check", "inst.json", "/dev/zero"],
    ["instance", "--roadmap", "movingai:/dev/zero", "--robots", "1", "-o", "z.json"],
    ["instance", "--roadmap", "json:/dev/zero", "--robots", "1", "-o", "z.json"],
    ["instance", "--roadmap", "grid:4x4", "--scen", "/dev/zero", "--robots", "1", "-o", "z.json"],
    ["study", "/dev/zero", "--db", "new.sqlite"],
    # coordinates beyond float32 (jaxmrta.inputs.roadmap.from_edges)
    ["solve", "huge.json", "--method", "mdta"],
    ["solve", "f32.json", "--method", "mdta"],
    ["instance", "--roadmap", "json:huge.json", "--robots", "1", "-o", "z.json"],
    ["study", "huge.toml", "--db", "new.sqlite", "--executor", "inline"],
    # a study refused late leaves no store (cli.study); a store is a file, --out a folder
    ["study", "crowd.toml", "--db", "new.sqlite", "--executor", "inline"],
    ["study", "crowd.toml", "--out", "newdir", "--executor", "inline"],
    ["study", "x.toml", "--db", "new.sqlite", "--out", "new.sqlite", "--executor", "inline"],
    ["study", "x.toml", "--db", "adir", "--executor", "inline"],
    ["study", "x.toml", "--db", "new.sqlite", "--workers", "100000"],
    ["report", "s.sqlite", "--figures", "s.sqlite"],
    # the one rule for cells outside the map
    ["instance", "--roadmap", "movingai:m.map", "--scen", "out.scen", "--robots", "1", "-o", "z.json"],
    ["check", "inst.json", "out.txt"],
]


@pytest.mark.parametrize("argv", HOSTILE, ids=lambda a: " ".join(a)[:60])
def test_hostile_commands_change_no_file(folder, argv, capsys):
    before = _hashes(folder)
    capsys.readouterr()
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2, (argv, err)
    assert err.startswith("jaxmrta: error: ") and err.count("\n") == 1, err
    assert _hashes(folder) == before, argv
    assert not os.path.exists(folder / "newdir") and not os.path.exists(folder / "new.sqlite")


def test_the_store_still_reports_and_the_old_store_resumes(folder, tmp_path, capsys):
    assert main(["report", str(folder / "s.sqlite")]) == 0
    assert "## Study `x`" in capsys.readouterr().out
    import shutil

    old = tmp_path / "v1.sqlite"
    shutil.copy(os.path.join(os.path.dirname(__file__), "data", "study_v1.sqlite"), old)
    from jaxmrta.study.store import APPLICATION_ID, Store

    with Store(old) as store:  # a store from before the marker is ours: it gets the marker
        assert store.conn.execute("PRAGMA application_id").fetchone()[0] == APPLICATION_ID
        assert store.count() > 0


@pytest.mark.parametrize("argv", [
    ["solve", "inst.json", "--method", "mdta"],
    ["check", "inst.json", "vanish.json"],  # a valid plan: never "invalid" for a full disk
    ["report", "s.sqlite"],
    ["instance", "--roadmap", "grid:4x4", "--robots", "2"],
    ["--help"], ["--version"], ["solve", "--help"],  # argparse's own writes too
], ids=" ".join)
def test_a_full_stdout_is_one_line_and_exit_2(folder, argv, capsys, monkeypatch):
    full = open("/dev/full", "w")  # noqa: SIM115
    monkeypatch.setattr("sys.stdout", full)
    try:
        code = main(argv)
    finally:
        monkeypatch.undo()
        try:
            full.close()
        except OSError:
            pass
    err = capsys.readouterr().err
    assert code == 2, err
    assert err == "jaxmrta: error: cannot write to standard output: No space left on device\n"


def test_report_refuses_figures_into_a_file_before_printing(folder, capsys):
    assert main(["report", "s.sqlite", "--figures", "s.sqlite"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "--figures 's.sqlite' is a file" in err
