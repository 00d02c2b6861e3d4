"""``jaxmrta solve``, ``check`` and ``plot``: exit codes and one-line errors."""

import json
import os
import pathlib
import subprocess
import sys

import pytest

from jaxmrta.cli import main
from jaxmrta.inputs.instance import make_instance, save_instance
from jaxmrta.inputs.roadmap import from_edges, grid


@pytest.fixture()
def files(tmp_path):
    star = make_instance(from_edges(4, [(0, 1), (0, 2), (0, 3)],
                                    [[0, 0], [-1, 0], [1, 0], [0, 1]]), [1, 2], [0, 3])
    b1 = make_instance(grid(2, 3), [4, 2], [1, 0])
    save_instance(star, tmp_path / "star.json")
    save_instance(b1, tmp_path / "b1.json")
    return tmp_path


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_collision_free_exit_0_and_check_ok(files, capsys):
    plan = files / "plan.json"
    code, out, err = run(capsys, "solve", files / "b1.json", "--method", "mdta+gm", "-o", plan)
    assert code == 0 and "status ok" in out
    data = json.loads(plan.read_text())
    assert data["collision_free"] and data["method"] == "mdta+gm"
    code, out, _ = run(capsys, "check", files / "b1.json", plan)
    assert code == 0 and out.startswith("ok")


def test_solve_colliding_plan_exit_3_but_written(files, capsys):
    plan = files / "plan.json"
    code, out, _ = run(capsys, "solve", files / "b1.json", "--method", "mdta", "-o", plan)
    assert code == 3
    data = json.loads(plan.read_text())
    assert data["status"] == "collisions" and not data["collision_free"]  # exit 3 is never "ok"
    code, out, _ = run(capsys, "check", files / "b1.json", plan)
    assert code == 1 and "robots 0 and 1 collide" in out


def test_star_no_plan_exit_3_with_reason(files, capsys):
    plan = files / "plan.json"
    code, out, _ = run(capsys, "solve", files / "star.json", "--method", "mcta+gm",
                       "--semantics", "stay", "--time-limit", "5", "-o", plan)
    assert code == 3
    data = json.loads(plan.read_text())
    assert data["status"] == "no_collision_free_plan" and data["reason"]
    assert data["semantics"] == "stay"


def test_solve_to_stdout_and_formulation(files, capsys):
    code, out, _ = run(capsys, "solve", files / "b1.json", "--method", "mcta",
                       "--formulation", "conflict-free")
    assert code == 3
    data = json.loads(out)
    assert data["status"] == "no_collision_free_plan" and "infeasible" in data["reason"]


@pytest.mark.parametrize("argv, words", [
    (["solve", "{d}/b1.json", "--method", "nope"], "invalid choice"),
    (["solve", "{d}/missing.json", "--method", "mdta"], "cannot read"),
    (["solve", "{d}/b1.json", "--method", "mdta", "--time-limit", "-1"], "positive"),
    (["solve", "{d}/b1.json", "--method", "mcta", "--formulation", "quadratic"], "formulation"),
    (["solve", "{d}/b1.json", "--method", "mdta", "--formulation", "adjacency"], "formulation"),
    (["check", "{d}/b1.json", "{d}/garbage.json"], "malformed JSON"),
    (["check", "{d}/b1.json", "{d}/notplan.json"], "lacks"),
    (["plot", "{d}/b1.json", "-o", "{d}/fig.bmp"], ".png"),
    (["plot", "{d}/b1.json", "-o", "{d}/fig.gif", "--animate"], "needs a plan"),
])
def test_bad_input_exit_2_one_line(files, capsys, argv, words):
    (files / "garbage.json").write_text("{not json")
    (files / "notplan.json").write_text(json.dumps({"method": "x"}))
    code, out, err = run(capsys, *[a.format(d=files) for a in argv])
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("jaxmrta: error:") and words in err
    assert "Traceback" not in err


def test_check_names_first_problem(files, capsys):
    plan = files / "plan.json"
    run(capsys, "solve", files / "b1.json", "--method", "mdta+gm", "-o", plan)
    data = json.loads(plan.read_text())
    data["paths"][0][0] = 5
    plan.write_text(json.dumps(data))
    code, out, _ = run(capsys, "check", files / "b1.json", plan)
    assert code == 1 and "path of robot 0 starts at 5" in out


def test_plot_png_pdf_and_gif(files, capsys):
    plan = files / "plan.json"
    run(capsys, "solve", files / "b1.json", "--method", "mdta", "-o", plan)
    for name in ("fig.png", "fig.pdf"):
        code, _, _ = run(capsys, "plot", files / "b1.json", plan, "-o", files / name)
        assert code == 0 and (files / name).stat().st_size > 0
    code, _, _ = run(capsys, "plot", files / "b1.json", "-o", files / "bare.png")
    assert code == 0
    code, _, _ = run(capsys, "plot", files / "b1.json", plan, "-o", files / "anim.gif",
                     "--animate", "--rcom", "1.5")
    assert code == 0 and (files / "anim.gif").read_bytes()[:3] == b"GIF"


def test_module_entry_point_subprocess(files):
    r = subprocess.run([sys.executable, "-m", "jaxmrta", "check", str(files / "b1.json"),
                        str(files / "missing.json")], capture_output=True, text=True,
                       cwd=str(files), env=dict(os.environ, PYTHONPATH=str(
                           pathlib.Path(__file__).resolve().parents[1])))
    assert r.returncode == 2 and r.stderr.count("\n") == 1


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["solve", "{b1}", "--method", "mdta", "--allow-wait"],
         "--allow-wait is not an option of mdta: the methods that take it are mdta+gm, mcta+gm"),
        (["solve", "{b1}", "--method", "mdta+gm", "--rcom", "2"], "--rcom is not an option of mdta+gm"),
        (["solve", "{b1}", "--method", "mdta", "--formulation", "lazy"],
         "--formulation is not an option of mdta: the methods that take it are mcta, mcta+gm"),
        (["solve", "{b1}", "--method", "dec-mdta+gm", "--rcom", "0.5"], "pass --unsafe-rcom to run"),
        (["solve", "{b1}", "--method", "mdta", "-o", "/nonexistent/dir/p.json"], "no folder"),
        (["plot", "{b1}", "-o", "/nonexistent/dir/x.png"], "no folder"),
        (["plot", "{b1}", "{plan}", "--animate", "-o", "/nonexistent/dir/x.gif"], "no folder"),
        (["report", "{db}", "-o", "/nonexistent/dir/r.md"], "no folder"),
        (["report", "{db}", "--csv", "/nonexistent/dir/r.csv"], "--csv '/nonexistent/dir/r.csv': no folder"),
    ],
)
def test_errors_speak_the_command_line(files, capsys, argv, needle):
    plan = files / "plan.json"
    run(capsys, "solve", files / "b1.json", "--method", "mdta+gm", "-o", plan)
    db = files / "x.sqlite"
    db.write_bytes(b"")
    args = [a.format(b1=files / "b1.json", plan=plan, db=db) for a in argv]
    code, out, err = run(capsys, *args)
    assert code == 2 and needle in err and err.count("\n") == 1, err
    assert "unsafe_rcom" not in err and "allow_wait" not in err


STAR = from_edges(4, [(0, 1), (0, 2), (0, 3)])  # centre 0, leaves 1, 2, 3


def test_cli_solve_allow_wait_then_check(tmp_path, capsys):
    inst = tmp_path / "star.json"
    inst.write_text(json.dumps(make_instance(STAR, [1, 2], [0, 3]).to_json()))
    out = tmp_path / "plan.json"
    code = main(["solve", str(inst), "--method", "mdta+st", "--semantics", "stay",
                 "--allow-wait", "-o", str(out)])
    assert code == 0
    assert json.loads(out.read_text())["allow_wait"] is True
    assert main(["check", str(inst), str(out)]) == 0
    code = main(["solve", str(inst), "--method", "mdta", "--allow-wait"])
    assert code == 2 and "--allow-wait is not an option of mdta" in capsys.readouterr().err


def test_a_time_limit_that_abandons_the_kernels_ends_the_process_cleanly(tmp_path):
    """A fresh process imports JAX and compiles the conflict kernels inside the limit: at
    0.3 s the evaluation is abandoned; the process writes its plan and exits 3 (not killed by
    tearing JAX down under the running compilation)."""
    inst, plan = tmp_path / "i.json", tmp_path / "p.json"
    assert main(["instance", "--roadmap", "grid:8x8", "--robots", "20", "--seed", "4",
                 "-o", str(inst)]) == 0
    r = subprocess.run([sys.executable, "-m", "jaxmrta", "solve", str(inst), "--method", "mcta",
                        "--formulation", "adjacency", "--time-limit", "0.3", "-o", str(plan)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode in (0, 3), r.stderr
    data = json.loads(plan.read_text())
    if data["status"] == "time_limit":
        assert r.returncode == 3 and "conflict graph" in data["reason"]
    from jaxmrta import check_plan, load_instance

    ok, problem = check_plan(load_instance(inst), data)
    assert ok == data["collision_free"] and (ok or "collide" in problem), problem


def test_every_decentralized_option_is_a_flag_with_its_choices(files, capsys):
    """solve --help lists the decentralized flags and their choices; the flags give the plan
    the library gives for the same options; a flag of a method that does not take it is bad
    input."""
    from jaxmrta.cli.plan import DECENTRAL_FLAGS
    from jaxmrta.inputs.instance import load_instance
    from jaxmrta.methods.registry import DECENTRAL_OPTIONS, solve

    assert {o for o, *_ in DECENTRAL_FLAGS.values()} | {"rcom", "allow_wait", "unsafe_rcom",
                                                        "objective"} == set(DECENTRAL_OPTIONS)
    assert main(["solve", "--help"]) == 0  # argparse's exit, as the command's code
    text = " ".join(capsys.readouterr().out.split())
    for words in ("one of cbaa, auction", "one of thesis, swap, local, relay",
                  "one of thesis, conditional", "--loss", "--loss-timeout", "--relay-hops"):
        assert words in text
    inst = make_instance(grid(6, 6), [0, 1, 2, 7, 8], [35, 34, 33, 28, 27])
    save_instance(inst, files / "six.json")
    out = files / "dec.json"
    code, _, err = run(capsys, "solve", files / "six.json", "--method", "dec-mdta+gm",
                       "--semantics", "stay", "--rcom", "3", "--allow-wait", "--assignment",
                       "auction", "--resolution", "relay", "--relay-hops", "3", "--loss",
                       "0.1", "--loss-seed", "2", "-o", out)
    assert code == 0, err
    got = json.loads(out.read_text())
    want = solve(load_instance(files / "six.json"), "dec-mdta+gm", semantics="stay", rcom=3.0,
                 allow_wait=True, assignment="auction", resolution="relay", relay_hops=3,
                 loss=0.1, loss_seed=2)
    assert got["paths"] == [list(p) for p in want.paths]
    assert got["stats"]["lost_sends"] == want.stats["lost_sends"] > 0
    code, _, err = run(capsys, "solve", files / "six.json", "--method", "mdta+gm", "--loss",
                       "0.1")
    assert code == 2 and "--loss is not an option of mdta+gm" in err
    code, _, err = run(capsys, "solve", files / "six.json", "--method", "dec-mdta+gm",
                       "--rcom", "3", "--loss", "1")
    assert code == 2 and "probability" in err and err.count("\n") == 1


def test_the_balance_flags_give_the_library_s_plan_and_refuse_in_the_command_s_terms(files,
                                                                                   capsys):
    """--balance and --balance-exchanges pass the options dec-auction+relay turns on; a
    combination the options refuse is one line naming the flags, exit 2."""
    from jaxmrta.inputs.instance import load_instance
    from jaxmrta.methods.registry import solve

    inst = make_instance(grid(7, 7), [0, 1, 2, 8, 9, 10], [48, 47, 46, 40, 39, 38])
    save_instance(inst, files / "seven.json")
    out = files / "bal.json"
    code, _, err = run(capsys, "solve", files / "seven.json", "--method", "dec-mdta+gm",
                       "--semantics", "stay", "--rcom", "3", "--allow-wait", "--assignment",
                       "auction", "--balance", "0.05", "--balance-exchanges", "on", "-o", out)
    assert code == 0, err
    want = solve(load_instance(files / "seven.json"), "dec-mdta+gm", semantics="stay",
                 rcom=3.0, allow_wait=True, assignment="auction", balance=0.05,
                 balance_exchanges=True)
    assert json.loads(out.read_text())["paths"] == [list(p) for p in want.paths]
    code, _, err = run(capsys, "solve", files / "seven.json", "--method", "dec-mdta+gm",
                       "--rcom", "3", "--balance", "0.05")
    assert code == 2 and err.count("\n") == 1
    assert "--balance needs --assignment auction" in err
    for bad in ("maybe", "2"):
        code, _, err = run(capsys, "solve", files / "seven.json", "--method", "dec-mdta+gm",
                           "--rcom", "3", "--balance-exchanges", bad)
        assert code == 2 and "expected on or off" in err and err.count("\n") == 1
    code, _, err = run(capsys, "solve", files / "seven.json", "--method", "dec-mdta+gm",
                       "--rcom", "3", "--balance", "-1")
    assert code == 2 and "expected a number >= 0" in err
