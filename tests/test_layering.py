"""The direction of imports (roadmap -> kernels -> host arrays -> CPU solvers -> plans ->
statistics, the README's Layout): kernels import no scipy, highspy or matplotlib;
the CPU solvers (assign/, paths/, decentral/) import no jax.  Checked on the source, statically, so
that the package's own __init__ re-exports do not hide a violation."""

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "jaxmrta"

RULES = [
    # kernels are pure: no CPU solvers, and no host scheduling (jaxmrta.evaluation's threads)
    ("kernels/**/*.py", {"scipy", "highspy", "matplotlib", "concurrent", "threading",
                         "multiprocessing", "os"}),
    ("assign/**/*.py", {"jax", "jaxlib", "optax"}),
    ("paths/**/*.py", {"jax", "jaxlib", "optax"}),
    ("decentral/**/*.py", {"jax", "jaxlib", "optax"}),
    ("methods/**/*.py", {"jax", "jaxlib", "optax"}),
    ("inputs/**/*.py", {"jax", "jaxlib", "optax", "highspy", "matplotlib"}),
    ("check.py", {"jax", "jaxlib", "optax", "highspy"}),
    ("reference.py", {"jax", "jaxlib", "optax", "numpy", "scipy"}),
    ("semantics.py", {"jax", "jaxlib", "optax", "numpy", "scipy"}),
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
    if pattern in ("kernels/**/*.py", "paths/**/*.py", "reference.py", "methods/**/*.py",
                   "inputs/**/*.py", "check.py", "semantics.py"):
        assert files, f"no files match {pattern}"
    for path in files:
        bad = imported_roots(path) & forbidden
        assert not bad, f"{path.relative_to(PACKAGE)} imports {sorted(bad)}"


# The jax-free layers import no jaxmrta module that imports jax (types.py, kernels/) either,
# so that the methods that need no kernel, --help and every bad-input error run without JAX.
JAX_FREE = ["constants.py", "errors.py", "semantics.py", "status.py", "inputs/**/*.py", "plan.py",
            "check.py", "methods/**/*.py", "source.py", "study/interrupts.py", "study/draws.py",
            "paths/**/*.py",
            "assign/**/*.py", "decentral/**/*.py", "cli/**/*.py"]


def module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def internal_imports(path: pathlib.Path, *, top_level_only: bool = False) -> set[str]:
    """The jaxmrta modules ``path`` imports, function-level imports included unless
    ``top_level_only``: ``from .a import b`` names ``a.b`` when that is a module, else ``a``."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else ast.walk(tree)
    out = set()
    for node in nodes:
        if isinstance(node, ast.If) and top_level_only:  # `if TYPE_CHECKING:` imports nothing
            continue
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "jaxmrta"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            elif node.module and node.module.split(".")[0] == "jaxmrta":
                mod = node.module
            else:
                continue
            for a in node.names:
                sub = f"{mod}.{a.name}"
                out.add(sub if sub in MODULES else mod)
    return out - {name}


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def test_no_import_cycle():
    """No cycle among the package's modules, counting imports inside functions too (a package
    is not counted as importing its own submodules through its lazy ``__init__``)."""
    import networkx as nx

    G = nx.DiGraph()
    for name, path in MODULES.items():
        for dep in internal_imports(path):
            if dep in MODULES and not name.startswith(dep + ".") and dep != "jaxmrta":
                G.add_edge(name, dep)
    assert G.number_of_edges() > 100 and G.has_edge("jaxmrta.plan", "jaxmrta.paths.collisions")
    cycles = list(nx.simple_cycles(G))
    assert not cycles, f"import cycles: {sorted(cycles, key=len)[:3]}"


#: What the kernels may import of the package: the types, the errors and the roadmap, below
#: them; never the evaluation pipeline, the solvers, the methods or the studies above them.
KERNEL_DEPENDENCIES = ("jaxmrta._jaxconfig", "jaxmrta.errors", "jaxmrta.inputs.roadmap",
                       "jaxmrta.kernels", "jaxmrta.semantics", "jaxmrta.types")


def test_kernels_import_nothing_above_them():
    for path in sorted(PACKAGE.glob("kernels/**/*.py")):
        bad = {m for m in internal_imports(path)
               if not any(m == d or m.startswith(d + ".") for d in KERNEL_DEPENDENCIES)}
        assert not bad, f"{path.relative_to(PACKAGE)} imports {sorted(bad)}"


@pytest.mark.parametrize("pattern", JAX_FREE)
def test_jax_free_layers_import_no_jax_module_at_import_time(pattern):
    heavy = {"jaxmrta.types", "jaxmrta.kernels", "jaxmrta.study"}
    for path in sorted(PACKAGE.glob(pattern)):
        bad = {m for m in internal_imports(path, top_level_only=True)
               if any(m == h or m.startswith(h + ".") for h in heavy)}
        assert not bad, f"{path.relative_to(PACKAGE)} imports {sorted(bad)} at import time"
