"""io.py: reading JSON and text files raises the caller's error class with one line on every
failure and returns what the file holds otherwise; the one size-limited reader
(io.read_bytes) refuses every input kind in one line above its limit (jaxmrta.limits), a
device as a regular file."""

import json

import pytest

from jaxmrta import limits
from jaxmrta.cli import main
from jaxmrta.errors import InstanceError, JaxmrtaError
from jaxmrta.inputs import io
from jaxmrta.inputs.io import read_bytes, read_text


class MyError(JaxmrtaError):
    """A caller's error class."""


def one_line(err: pytest.ExceptionInfo) -> str:
    text = str(err.value)
    assert text and "\n" not in text and "Traceback" not in text
    return text


def test_read_json_returns_the_document(tmp_path):
    doc = {"a": [1, 2.5, None, True], "b": {"c": "é"}, "n": -3}
    path = tmp_path / "doc.json"
    path.write_text(json.dumps(doc, ensure_ascii=False), encoding="utf-8")
    assert io.read_json(path) == doc
    assert io.read_json(str(path), MyError) == doc


@pytest.mark.parametrize("error", [JaxmrtaError, MyError, InstanceError])
def test_read_json_raises_the_given_class_for_a_missing_file(tmp_path, error):
    path = tmp_path / "absent.json"
    with pytest.raises(error) as err:
        io.read_json(path, error)
    assert type(err.value) is error
    one_line(err)


def test_read_json_default_error_is_jaxmrta_error_a_value_error(tmp_path):
    with pytest.raises(JaxmrtaError) as err:
        io.read_json(tmp_path / "absent.json")
    assert isinstance(err.value, ValueError)
    one_line(err)


@pytest.mark.parametrize("content", [
    b"\xff\xfe\x00{",  # not UTF-8
    b'{"a": 1,}',  # malformed
    b"",  # empty
    b"[" * 200_000,  # nested too deeply
    b'{"n": ' + b"9" * 5000 + b"}",  # an integer past the interpreter's digit limit
], ids=["encoding", "malformed", "empty", "deep", "long-integer"])
def test_read_json_one_line_error_for_bad_files(tmp_path, content):
    path = tmp_path / "bad.json"
    path.write_bytes(content)
    with pytest.raises(MyError) as err:
        io.read_json(path, MyError)
    assert type(err.value) is MyError
    one_line(err)


def test_read_json_on_a_directory_is_an_error_not_a_crash(tmp_path):
    with pytest.raises(MyError) as err:
        io.read_json(tmp_path, MyError)
    one_line(err)


def test_parse_json_names_where_the_text_came_from():
    assert io.parse_json('{"x": [1, 2]}', "here") == {"x": [1, 2]}
    for text in ('{"x": ', "[" * 200_000, "1" * 5000, "{'x': 1}"):
        with pytest.raises(MyError) as err:
            io.parse_json(text, "the-source", MyError)
        assert "the-source" in one_line(err)
    with pytest.raises(JaxmrtaError):
        io.parse_json("nope", "default class")


def test_read_lines_splits_lines_in_the_given_encoding(tmp_path):
    path = tmp_path / "map.txt"
    path.write_bytes("type octile\r\nheight 1\nwidth 2\nmap\n.é".encode("latin-1"))
    assert io.read_lines(path, "map", MyError, encoding="latin-1") == [
        "type octile", "height 1", "width 2", "map", ".é"]
    assert io.read_lines(tmp_path / "map.txt", "map", encoding="latin-1")[-1] == ".é"
    empty = tmp_path / "empty.txt"
    empty.write_text("")
    assert io.read_lines(empty, "file") == []


@pytest.mark.parametrize("make", ["missing", "encoding", "directory"])
def test_read_lines_one_line_error_names_what_it_reads(tmp_path, make):
    path = tmp_path / "f.map"
    if make == "encoding":
        path.write_bytes(b"\xff\xfe\xfa")
    elif make == "directory":
        path.mkdir()
    with pytest.raises(MyError) as err:
        io.read_lines(path, "MovingAI map", MyError)
    assert type(err.value) is MyError
    assert "MovingAI map" in one_line(err)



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
