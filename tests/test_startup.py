"""Start-up: ``--help`` and every bad-input error answer without importing JAX (checked on
``sys.modules`` in a fresh interpreter), the lazy package API, and the persistent
compilation cache's directory."""

import json
import os
import pathlib
import subprocess
import sys

import pytest

import jaxmrta
from jaxmrta import _jaxconfig
from jaxmrta.inputs.instance import make_instance, save_instance
from jaxmrta.inputs.roadmap import grid

MAPS = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "maps"

#: Runs the CLI in-process and reports its exit code and whether JAX was imported.
PROBE = """
import json, sys
from jaxmrta.cli import main
try:
    code = main(sys.argv[1:])
except SystemExit as exit:
    code = exit.code
print(json.dumps({"code": code, "jax": "jax" in sys.modules, "jaxlib": "jaxlib" in sys.modules}))
"""


def probe(*argv, env=None):
    out = subprocess.run([sys.executable, "-c", PROBE, *map(str, argv)], capture_output=True,
                         text=True, env=env, timeout=120)
    assert "Traceback" not in out.stderr, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1]), out.stderr


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("startup")
    save_instance(make_instance(grid(3, 3), [0, 1], [8, 7]), tmp / "inst.json")
    (tmp / "deep.json").write_text("[" * 100_000 + "]" * 100_000)
    (tmp / "plan.json").write_text("{}")
    return tmp


@pytest.mark.parametrize("argv", [["--help"], ["solve", "--help"], ["instance", "--help"],
                                  ["study", "--help"], ["check", "--help"]])
def test_help_imports_no_jax(argv):
    result, _ = probe(*argv)
    assert result == {"code": 0, "jax": False, "jaxlib": False}


def bad_inputs(tmp):
    inst, scen = tmp / "inst.json", MAPS / "random-32-32-10-random-1.scen"
    movingai = f"movingai:{MAPS / 'random-32-32-10.map'}"
    return [
        ["frobnicate"],
        ["instance", "--roadmap", "torus:3", "--robots", "2"],
        ["instance", "--roadmap", "grid:4x4", "--robots", "2", "--seed", "99999999999999999999999"],
        ["instance", "--roadmap", "grid:4x4", "--robots", "2", "-o", "/nonexistent/dir/x.json"],
        ["instance", "--roadmap", movingai, "--scen", scen, "--robots", "1000"],
        ["instance", "--roadmap", "grid:4x4", "--starts", "0,0;9,9", "--goals", "1,1;2,2"],
        ["instance", "--roadmap", "json:" + str(tmp / "deep.json"), "--robots", "2"],
        ["conflicts", tmp / "deep.json"],
        ["conflicts", tmp / "missing.json"],
        ["solve", tmp / "missing.json", "--method", "mdta"],
        ["solve", inst, "--method", "bogus"],
        ["solve", inst, "--method", "mdta", "--rcom", "2"],
        ["solve", inst, "--method", "mdta", "-o", "/nonexistent/dir/p.json"],
        ["solve", tmp / "deep.json", "--method", "mdta"],
        ["check", inst, tmp / "deep.json"],
        ["check", inst, tmp / "plan.json"],
        ["plot", inst, "-o", "/nonexistent/dir/x.png"],
        ["report", tmp / "missing.sqlite"],
    ]


def test_bad_input_errors_import_no_jax(files):
    for argv in bad_inputs(files):
        result, err = probe(*argv)
        assert result == {"code": 2, "jax": False, "jaxlib": False}, (argv, err)
        assert err.startswith("jaxmrta: error: ") and err.count("\n") == 1, (argv, err)
        assert "jaxmrta: error: jaxmrta" not in err


def test_scenario_instance_needs_no_jax(tmp_path):
    out = tmp_path / "inst.json"
    result, _ = probe("instance", "--roadmap", f"movingai:{MAPS / 'random-32-32-10.map'}",
                      "--scen", MAPS / "random-32-32-10-random-1.scen", "--robots", "5", "-o", out)
    assert result == {"code": 0, "jax": False, "jaxlib": False}
    assert len(json.loads(out.read_text())["starts"]) == 5


def test_import_jaxmrta_imports_no_jax():
    code = ("import sys, jaxmrta, jaxmrta.methods.registry, jaxmrta.inputs.instance, jaxmrta.check, "
            "jaxmrta.inputs.specs, jaxmrta.inputs.scenario; print('jax' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "False", out.stderr


def test_lazy_api():
    from jaxmrta.methods.registry import METHODS, solve

    assert jaxmrta.solve is solve and jaxmrta.METHODS is METHODS
    assert set(jaxmrta.__all__) <= set(dir(jaxmrta))
    for name in jaxmrta.__all__:
        assert getattr(jaxmrta, name) is not None
    assert jaxmrta.evaluation.evaluate is jaxmrta.evaluate
    with pytest.raises(AttributeError):
        jaxmrta.no_such_name  # noqa: B018
    star = subprocess.run([sys.executable, "-c", "from jaxmrta import *; print(solve.__module__, grid(2, 2))"],
                          capture_output=True, text=True, timeout=120)
    assert star.stdout.split() == ["jaxmrta.methods.registry", "Roadmap(V=4,", "E=4)"], star.stderr
    # importing the registry module first keeps jaxmrta.solve the function
    first = subprocess.run([sys.executable, "-c",
                            "import jaxmrta.methods.registry, jaxmrta; print(callable(jaxmrta.solve))"],
                           capture_output=True, text=True, timeout=120)
    assert first.stdout.strip() == "True", first.stderr


def test_the_moved_modules_are_still_attributes_of_the_package():
    """``jaxmrta.registry``, ``jaxmrta.roadmap`` ... reach the modules in ``methods/`` and
    ``inputs/``."""
    import jaxmrta
    from jaxmrta.inputs import roadmap
    from jaxmrta.methods import registry

    assert jaxmrta.registry is registry and jaxmrta.roadmap is roadmap
    assert jaxmrta.centralized.__name__ == "jaxmrta.methods.centralized"
    assert {"inputs", "methods"} <= set(dir(jaxmrta))


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    for key in ("JAXMRTA_CACHE_DIR", "JAXMRTA_NO_CACHE", "XDG_CACHE_HOME"):
        monkeypatch.delenv(key, raising=False)
    assert _jaxconfig.cache_dir() == os.path.join(os.path.expanduser("~"), ".cache", "jaxmrta", "jax")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert _jaxconfig.cache_dir() == str(tmp_path / "jaxmrta" / "jax")
    monkeypatch.setenv("JAXMRTA_CACHE_DIR", str(tmp_path / "c"))
    assert _jaxconfig.cache_dir() == str(tmp_path / "c")
    monkeypatch.setenv("JAXMRTA_CACHE_DIR", "")
    assert _jaxconfig.cache_dir() is None
    monkeypatch.setenv("JAXMRTA_CACHE_DIR", str(tmp_path / "c"))
    monkeypatch.setenv("JAXMRTA_NO_CACHE", "1")
    assert _jaxconfig.cache_dir() is None


CACHE_PROBE = """
import jax, jaxmrta
inst = jaxmrta.make_instance(jaxmrta.grid(3, 3), [0, 1], [8, 7])
jaxmrta.evaluate(inst.roadmap, inst.starts, inst.goals)
print(jax.config.jax_compilation_cache_dir)
"""


def test_kernels_write_the_persistent_cache(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("JAXMRTA_", "JAX_COMPILATION"))}
    cache = tmp_path / "cache"
    out = subprocess.run([sys.executable, "-c", CACHE_PROBE], capture_output=True, text=True,
                         env={**env, "JAXMRTA_CACHE_DIR": str(cache)}, timeout=300)
    assert out.stdout.strip() == str(cache), out.stderr
    assert any(name.startswith("jit_") for name in os.listdir(cache))
    off = subprocess.run([sys.executable, "-c", CACHE_PROBE], capture_output=True, text=True,
                         env={**env, "JAXMRTA_CACHE_DIR": ""}, timeout=300)
    assert off.stdout.strip() == "None", off.stderr


def test_solve_can_be_replaced(monkeypatch):
    monkeypatch.setattr(jaxmrta, "solve", len)
    assert jaxmrta.solve is len
    monkeypatch.undo()
    assert jaxmrta.solve.__module__ == "jaxmrta.methods.registry"
