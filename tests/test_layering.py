"""The direction of imports (STYLE.md): kernels import no scipy, highspy or matplotlib;
the CPU solvers (assign/, paths/, decentral/) import no jax.  Checked on the source, statically, so
that the package's own __init__ re-exports do not hide a violation."""

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "jaxmrta"

RULES = [
    ("kernels/**/*.py", {"scipy", "highspy", "matplotlib"}),
    ("assign/**/*.py", {"jax", "jaxlib", "optax"}),
    ("paths/**/*.py", {"jax", "jaxlib", "optax"}),
    ("decentral/**/*.py", {"jax", "jaxlib", "optax"}),
    ("centralized.py", {"jax", "jaxlib", "optax"}),
    ("check.py", {"jax", "jaxlib", "optax", "highspy"}),
    ("reference.py", {"jax", "jaxlib", "optax", "numpy", "scipy"}),
]


def imported_roots(path: pathlib.Path) -> set[str]:
    roots = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            roots |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


@pytest.mark.parametrize("pattern, forbidden", RULES, ids=[r[0] for r in RULES])
def test_layering(pattern, forbidden):
    files = sorted(PACKAGE.glob(pattern))
    if pattern in ("kernels/**/*.py", "paths/**/*.py", "reference.py", "centralized.py",
                   "check.py"):
        assert files, f"no files match {pattern}"
    for path in files:
        bad = imported_roots(path) & forbidden
        assert not bad, f"{path.relative_to(PACKAGE)} imports {sorted(bad)}"
