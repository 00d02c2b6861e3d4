"""io.py: reading JSON and text files raises the caller's error class with one line on every
failure, and returns what the file holds otherwise."""

import json

import pytest

from jaxmrta import io
from jaxmrta.errors import InstanceError, JaxmrtaError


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
