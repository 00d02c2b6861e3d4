"""Every example in the README runs as written: the command-line block line by line (each must
exit 0), and the Python blocks in order in one namespace.  The two install commands at the top
are what CI itself runs."""

import pathlib
import re
import shlex

import pytest

from jaxmrta.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def blocks(language: str, section: str) -> list[str]:
    body = README.split(f"\n## {section}\n", 1)[1].split("\n## ", 1)[0]
    return re.findall(rf"```{language}\n(.*?)```", body, flags=re.S)


@pytest.fixture()
def workdir(tmp_path, monkeypatch):
    (tmp_path / "experiments").symlink_to(ROOT / "experiments")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_command_line_examples_run(workdir, capsys):
    (commands,) = blocks("bash", "Command line")
    lines = [line for line in commands.splitlines() if line.strip()]
    assert len(lines) >= 10
    for line in lines:
        argv = shlex.split(line)
        assert argv[0] == "jaxmrta"
        code = main(argv[1:])
        out = capsys.readouterr()
        assert code == 0, (line, out.err[-300:])
    assert (workdir / "scen-plan.map").exists() and (workdir / "fig.gif").stat().st_size > 0
    assert "MDTA colliding robot pairs" in (workdir / "report.md").read_text()


def test_python_examples_run(workdir):
    namespace: dict = {}
    for code in blocks("python", "Library"):
        exec(compile(code, "README.md", "exec"), namespace)
    assert namespace["plan"].collision_free


def test_every_command_is_documented():
    from jaxmrta.cli import build_parser

    parser = build_parser()
    commands = parser._subparsers._group_actions[0].choices
    table = README.split("| command | options |", 1)[1].split("\n\n", 1)[0]
    for name, sub in commands.items():
        assert f"| `{name}` |" in table, name
        for action in sub._actions:
            for flag in action.option_strings:
                if flag.startswith("--") and flag not in ("--help", "--output"):
                    assert flag in table, (name, flag)


def test_layout_names_every_module():
    """The Layout block names each module of the package (a file stem, or its folder)."""
    body = README.split("\n## Layout\n", 1)[1].split("\n## ", 1)[0]
    words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", body))
    package = ROOT / "jaxmrta"
    missing = [str(p.relative_to(package)) for p in sorted(package.rglob("*.py"))
               if p.stem not in words and p.stem != "__init__"]
    assert not missing, f"README Layout does not name {missing}"
