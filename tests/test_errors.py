"""errors.py is the home of every exception: the package raises no bare ValueError or
TypeError (a JaxmrtaError subclass is a ValueError with a one-line message), and defines no
exception class elsewhere."""

import ast
import pathlib

import pytest

import jaxmrta.errors as errors

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "jaxmrta"
SOURCES = sorted(p for p in PACKAGE.rglob("*.py") if p.name != "errors.py")


def raised_names(path: pathlib.Path) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Raise) and node.exc is not None:
            exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
            if isinstance(exc, ast.Name):
                out.append((node.lineno, exc.id))
    return out


@pytest.mark.parametrize("path", SOURCES, ids=[str(p.relative_to(PACKAGE)) for p in SOURCES])
def test_no_bare_value_or_type_error(path):
    bad = [(n, name) for n, name in raised_names(path) if name in ("ValueError", "TypeError")]
    assert not bad, f"{path.relative_to(PACKAGE)} raises {bad}"


def test_every_error_class_is_a_one_line_value_error():
    classes = [c for c in vars(errors).values() if isinstance(c, type)
               and issubclass(c, Exception)]
    assert len(classes) >= 9 and all(issubclass(c, errors.JaxmrtaError) for c in classes)
    assert issubclass(errors.JaxmrtaError, ValueError)


def test_no_exception_class_outside_errors_py():
    for path in SOURCES:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ClassDef):
                bases = [b.id for b in node.bases if isinstance(b, ast.Name)]
                assert not any(b.endswith(("Error", "Exception")) for b in bases), (
                    f"{path.relative_to(PACKAGE)} defines the exception {node.name}")
