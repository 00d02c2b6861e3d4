"""Every public function, class and method in jaxmrta/ has a docstring (the guide's "code
speaks of itself").  Checked on the source, statically, like tests/test_layering.py.

Public: a name without a leading underscore, defined at a module's top level (also inside a
top-level ``if``/``try``/``with``), or in the body of a public class (recursively).  Not
checked: dunder methods (the data model says what they do; a constructor's arguments are
the class docstring's ``Args``), private names, and functions nested in functions (no caller
reaches them by name).
"""

import ast
import pathlib
import textwrap

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "jaxmrta"

#: ``"path/in/jaxmrta.py::Qualified.name": reason`` for a public definition allowed to lack a
#: docstring.  Empty: every public definition has one.
EXEMPT: dict[str, str] = {}

_DEFS = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)
_BLOCKS = (ast.If, ast.Try, ast.With)


def _definitions(body, prefix=""):
    """``(qualified name, node)`` of the public definitions in ``body``."""
    for node in body:
        if isinstance(node, _BLOCKS):
            for part in ("body", "orelse", "finalbody"):
                yield from _definitions(getattr(node, part, []), prefix)
            for handler in getattr(node, "handlers", []):
                yield from _definitions(handler.body, prefix)
        elif isinstance(node, _DEFS) and not node.name.startswith("_"):
            yield prefix + node.name, node
            if isinstance(node, ast.ClassDef):
                yield from _definitions(node.body, prefix + node.name + ".")


def undocumented(source: str) -> list[str]:
    """The qualified names of the public definitions of ``source`` without a docstring."""
    return [name for name, node in _definitions(ast.parse(source).body)
            if ast.get_docstring(node) is None]


def _package_undocumented() -> set[str]:
    """``"path::name"`` of every public definition in jaxmrta/ without a docstring."""
    return {f"{path.relative_to(PACKAGE).as_posix()}::{name}"
            for path in sorted(PACKAGE.rglob("*.py"))
            for name in undocumented(path.read_text(encoding="utf-8"))}


def test_every_public_definition_has_a_docstring():
    missing = sorted(_package_undocumented() - set(EXEMPT))
    assert not missing, ("public definitions without a docstring (write one: what it does, "
                         "shapes, the thesis's equation or algorithm):\n  " + "\n  ".join(missing))


def test_exemptions_are_still_needed():
    stale = sorted(set(EXEMPT) - _package_undocumented())
    assert not stale, f"exempt but documented or gone (drop them from EXEMPT): {stale}"


def test_the_package_is_scanned():
    files = list(PACKAGE.rglob("*.py"))
    assert len(files) > 50
    names = [name for path in files
             for name, _ in _definitions(ast.parse(path.read_text(encoding="utf-8")).body)]
    assert "solve" in [n.rsplit(".", 1)[-1] for n in names]
    assert any(n == "Plan.to_json" for n in names)


def test_the_check_finds_what_lacks_a_docstring():
    source = textwrap.dedent('''
        def documented():
            """Yes."""

        def bare(x):
            return x

        def _private():
            pass

        class Box:
            """A box."""

            def __init__(self):
                pass

            @property
            def size(self):
                return 1

            def _hidden(self):
                pass

            class Inner:
                def method(self):
                    """Yes."""

        class _Hidden:
            def method(self):
                pass

        if True:
            def conditional():
                pass

        def outer():
            """Yes."""
            def nested():
                pass
    ''')
    assert undocumented(source) == ["bare", "Box.size", "Box.Inner", "conditional"]
