"""The one size-limited reader (jaxmrta.io.read_bytes): every input kind is refused in one
line above its limit (jaxmrta.limits), a device as a regular file."""

import pytest

from jaxmrta import limits
from jaxmrta.cli import main
from jaxmrta.errors import JaxmrtaError
from jaxmrta.io import read_bytes, read_text


def test_read_bytes_refuses_above_the_limit_and_what_is_no_path(tmp_path):
    path = tmp_path / "f"
    path.write_bytes(b"x" * 10)
    assert read_bytes(path, "f", limit=10) == b"x" * 10
    with pytest.raises(JaxmrtaError, match="larger than 9 bytes"):
        read_bytes(path, "f", limit=9)
    with pytest.raises(JaxmrtaError, match="larger than 1 KiB"):
        read_bytes("/dev/zero", "f", limit=1024)
    with pytest.raises(JaxmrtaError, match="expected a file path, got int"):
        read_bytes(5, "f")  # never a file descriptor
    with pytest.raises(JaxmrtaError, match="cannot read f"):
        read_bytes(tmp_path, "f")
    path.write_bytes(b"\xff")
    with pytest.raises(JaxmrtaError, match="not UTF-8 text"):
        read_text(path, "f")


@pytest.fixture
def small_limits(monkeypatch):
    monkeypatch.setattr(limits, "MAX_INPUT_BYTES", 4096)
    monkeypatch.setattr(limits, "MAX_CONFIG_BYTES", 512)


def _padded(text: str, n: int = 8192) -> str:
    """``text`` with trailing spaces past ``n`` bytes (still valid in its format)."""
    return text + " " * n


@pytest.mark.parametrize("kind", ["instance", "plan", "solution text", "map", "roadmap JSON",
                                  "scenario", "config"])
def test_each_input_kind_above_its_limit_is_one_line(tmp_path, capsys, small_limits, kind):
    assert main(["instance", "--roadmap", "grid:4x4", "--starts", "0,0", "--goals", "3,3",
                 "-o", str(tmp_path / "i.json")]) == 0
    inst = tmp_path / "i.json"
    big = tmp_path / "big"
    argv = {
        "instance": ["solve", big, "--method", "mdta"],
        "plan": ["check", inst, big],
        "solution text": ["check", inst, big],
        "map": ["instance", "--roadmap", f"movingai:{big}", "--robots", "1", "-o", tmp_path / "o"],
        "roadmap JSON": ["instance", "--roadmap", f"json:{big}", "--robots", "1", "-o", tmp_path / "o"],
        "scenario": ["instance", "--roadmap", "grid:4x4", "--scen", big, "--robots", "1",
                     "-o", tmp_path / "o"],
        "config": ["study", big, "--db", tmp_path / "s.sqlite"],
    }[kind]
    body = {"instance": inst.read_text(), "plan": '{"paths": [[0, 1, 2, 3, 7, 11, 15]]}',
            "solution text": "0:(0,0)\n1:(1,0)\n",
            "map": "type octile\nheight 1\nwidth 2\nmap\n..\n",
            "roadmap JSON": inst.read_text(), "scenario": "version 1\n",
            "config": 'name = "x"\n'}[kind]
    big.write_text(_padded(body))
    capsys.readouterr()
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert "is larger than" in err and "jaxmrta.limits" in err and err.count("\n") == 1, err
    assert not (tmp_path / "o").exists() and not (tmp_path / "s.sqlite").exists()


def test_a_toml_nested_100000_deep_is_one_line(tmp_path, capsys):
    cfg = tmp_path / "deep.toml"
    cfg.write_text('name = "x"\nx = ' + "[" * 100_000 + "]" * 100_000 + "\n")
    assert main(["study", str(cfg), "--db", str(tmp_path / "s.sqlite")]) == 2
    err = capsys.readouterr().err
    assert "nested too deeply" in err and err.count("\n") == 1
    cfg.write_text('name = "x"\nx = ' + "{a = " * 2000 + "1" + "}" * 2000 + "\n")
    assert main(["study", str(cfg), "--db", str(tmp_path / "s.sqlite")]) == 2
    assert "nested too deeply" in capsys.readouterr().err
