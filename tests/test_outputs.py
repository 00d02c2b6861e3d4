"""The output guard (jaxmrta.outputs): a file nobody named is replaced only when jaxmrta
wrote it (its marker, or for a .map its very text), or with --force."""

import pytest

from jaxmrta.cli import main
from jaxmrta.errors import OutputError
from jaxmrta.outputs import MARKER, claim, is_marked

CONFIG = ('name = "x"\ntrials = 2\nseed = 0\nroadmaps = ["grid:4x4"]\nrobots = [2]\n'
          'methods = ["mdta"]\nfigures = ["fig6_3"]\n')


def test_claim_accepts_absent_marked_and_identical_files_only(tmp_path):
    path = tmp_path / "f"
    claim(path, "f")  # absent
    path.write_text("someone's\n")
    with pytest.raises(OutputError, match="did not write"):
        claim(path, "f")
    with pytest.raises(OutputError):
        claim(path, "f", content="another text\n")
    claim(path, "f", content="someone's\n")  # the very text it would write
    claim(path, "f", force=True)
    path.write_text(f"x\n<!-- {MARKER} -->\n")
    assert is_marked(path)
    claim(path, "f")
    with pytest.raises(OutputError, match="directory"):
        claim(tmp_path, "f")


def test_a_study_rewrites_its_own_report_and_figures_and_force_replaces_others(tmp_path, capsys):
    cfg = tmp_path / "x.toml"
    cfg.write_text(CONFIG)
    argv = ["study", str(cfg), "--db", str(tmp_path / "s.sqlite"), "--executor", "inline",
            "--no-progress"]
    assert main(argv) == 0
    for name in ("report.md", "fig6_3.png", "fig6_3.pdf"):
        assert is_marked(tmp_path / name), name
    assert main(argv) == 0  # its own files: replaced again
    (tmp_path / "fig6_3.png").write_bytes(b"\x89PNG the user's own figure")
    capsys.readouterr()
    assert main(argv) == 2
    assert "fig6_3.png" in capsys.readouterr().err
    assert (tmp_path / "fig6_3.png").read_bytes() == b"\x89PNG the user's own figure"
    assert main(argv + ["--force"]) == 0
    assert is_marked(tmp_path / "fig6_3.png")


def test_export_leaves_the_map_it_read_and_replaces_it_with_force(tmp_path, capsys):
    grid_map = tmp_path / "den.map"
    original = "type octile\nheight 2\nwidth 3\nmap\n...\nT..\n"
    grid_map.write_text(original)
    inst, plan, out = tmp_path / "i.json", tmp_path / "p.json", tmp_path / "den.txt"
    assert main(["instance", "--roadmap", f"movingai:{grid_map}", "--starts", "0,0",
                 "--goals", "2,1", "-o", str(inst)]) == 0
    assert main(["solve", str(inst), "--method", "mdta", "-o", str(plan)]) == 0
    capsys.readouterr()
    argv = ["export", str(inst), str(plan), "--format", "mapf-visualizer", "-o", str(out)]
    assert main(argv) == 2
    assert "den.map" in capsys.readouterr().err
    assert grid_map.read_text() == original and not out.exists()
    assert main(argv + ["--force"]) == 0
    assert grid_map.read_text() == original.replace("T", "@")
    assert main(argv) == 0  # the map there is now exactly the one it writes
