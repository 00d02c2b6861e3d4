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


def _library_calls():
    import numpy as np

    import jaxmrta

    inst = jaxmrta.make_instance(jaxmrta.grid(4, 4), [0, 3], [12, 15])
    noop = lambda instance, evaluation, options: None  # noqa: E731
    return {
        "allow_wait='no'": (lambda: jaxmrta.solve(inst, "mdta+gm", allow_wait="no"),
                            "allow_wait must be True or False, got 'no'"),
        "allow_wait=1": (lambda: jaxmrta.solve(inst, "mdta+gm", allow_wait=1), "True or False"),
        "solve(dict)": (lambda: jaxmrta.solve(inst.to_json(), "mdta"), "takes an Instance"),
        "solve(None)": (lambda: jaxmrta.solve(None, "mdta"), "got NoneType"),
        "solve(str)": (lambda: jaxmrta.solve("inst.json", "mdta"), "got str"),
        "make_instance(None)": (lambda: jaxmrta.make_instance(None, [0], [1]), "takes a Roadmap"),
        "load_instance(5)": (lambda: jaxmrta.load_instance(5), "takes a file path, got int"),
        "load_instance(None)": (lambda: jaxmrta.load_instance(None), "got NoneType"),
        "check_plan(None)": (lambda: jaxmrta.check_plan(None, {"paths": []}), "takes an Instance"),
        "mdta_batch(D[2, 3])": (lambda: jaxmrta.mdta_batch(np.zeros((2, 3)), None),
                                r"D must be int32\[B, N, N\], got shape \[2, 3\]"),
        "mdta_batch(A None)": (lambda: jaxmrta.mdta_batch(np.zeros((2, 3, 3), np.int32), None),
                               "A must be the batch's conflict graphs"),
        "register built-in": (lambda: jaxmrta.register_method("mdta", noop), "replace=True"),
        "register ''": (lambda: jaxmrta.register_method("", noop), "non-empty string"),
        "register 5": (lambda: jaxmrta.register_method(5, noop), "non-empty string"),
        "register non-callable": (lambda: jaxmrta.register_method("x-new", 5), "callable"),
    }


CALLS = list(_library_calls())


@pytest.mark.parametrize("name", CALLS)
def test_library_calls_with_bad_arguments_raise_one_line(name):
    call, message = _library_calls()[name]
    with pytest.raises(errors.JaxmrtaError, match=message) as info:
        call()
    assert "\n" not in str(info.value)


def test_replacing_a_method_takes_replace_true_and_plans_state_makespan_and_soc():
    import jaxmrta
    from jaxmrta.methods.registry import METHODS

    inst = jaxmrta.make_instance(jaxmrta.grid(4, 4), [0, 3], [12, 15])
    builtin = METHODS["mdta"]
    try:
        jaxmrta.register_method("mdta", builtin.fn, builtin.options, replace=True,
                                needs="trajectories")
        plan = jaxmrta.solve(inst, "mdta")
    finally:
        METHODS["mdta"] = builtin
    assert "x-new" not in METHODS
    assert (plan.makespan, plan.sum_of_costs) == (3, 6)
    data = plan.to_json()
    assert (data["makespan"], data["sum_of_costs"]) == (plan.makespan, plan.sum_of_costs)
