"""Scenario files as a study's trials (jaxmrta.study.scenarios), kept plans and the files
``report --plans`` writes (jaxmrta.study.plans), the scaling table and figure."""

import json
import os
import shutil

import numpy as np
import pytest

from jaxmrta import ConfigError
from jaxmrta.cli import main
from jaxmrta.errors import JaxmrtaError
from jaxmrta.study import Store, load_config, run_study, sample_group
from jaxmrta.study.plans import MANIFEST, stem

W = H = 32
MAP = "test-32-32.map"
AGENTS = 60


def _free(rng):
    free = np.ones((H, W), bool)
    free[rng.random((H, W)) < 0.1] = False
    return free


def write_map(folder, free):
    body = "\n".join("".join("." if f else "@" for f in row) for row in free)
    (folder / MAP).write_text(f"type octile\nheight {H}\nwidth {W}\nmap\n{body}\n")


def write_scen(path, free, rng, agents=AGENTS, map_name=MAP):
    """``agents`` agents on distinct free cells (starts distinct, goals distinct)."""
    cells = np.argwhere(free)  # (y, x)
    starts = cells[rng.choice(len(cells), agents, replace=False)]
    goals = cells[rng.choice(len(cells), agents, replace=False)]
    lines = ["version 1"] + [f"0\t{map_name}\t{W}\t{H}\t{sx}\t{sy}\t{gx}\t{gy}\t0"
                             for (sy, sx), (gy, gx) in zip(starts, goals, strict=True)]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture
def maps(tmp_path):
    """A 32x32 map with 10% blocked cells and two scenario files for it, in ``maps/``."""
    rng = np.random.default_rng(7)
    folder = tmp_path / "maps"
    folder.mkdir()
    free = _free(rng)
    # One connected component: keep the largest (the others blocked), so every instance is valid.
    import networkx as nx

    g = nx.grid_2d_graph(H, W)
    g.remove_nodes_from([tuple(c) for c in np.argwhere(~free)])
    keep = max(nx.connected_components(g), key=len)
    free = np.zeros((H, W), bool)
    for y, x in keep:
        free[y, x] = True
    write_map(folder, free)
    for name in ("test-32-32-b.scen", "test-32-32-a.scen"):
        write_scen(folder / name, free, rng)
    return tmp_path, free, rng


def write_config(folder, **extra):
    base = {"name": "scen", "semantics": "stay", "roadmaps": [f"movingai:maps/{MAP}"],
            "robots": [20, 40], "methods": ["mdta+gm", "mdta+st"],
            "scenarios": ["maps/test-32-32-*.scen"],
            "options": {"mdta+gm": {"allow_wait": True}}}
    base.update(extra)
    lines = []
    tables = {}
    for k, v in base.items():
        if v is None:
            continue
        if k == "scenarios" and isinstance(v, dict):  # an inline table
            lines.append(f"{k} = {{" + ", ".join(f"{json.dumps(a)} = {json.dumps(b)}"
                                                  for a, b in v.items()) + "}")
        elif isinstance(v, dict):
            tables[k] = v
        else:
            lines.append(f"{k} = {json.dumps(v)}")
    for k, v in tables.items():
        for sub, opts in v.items():
            lines.append(f'[{k}."{sub}"]')
            lines += [f"{o} = {json.dumps(x)}" for o, x in opts.items()]
    path = folder / "study.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_trial_k_is_the_kth_file_read_as_instance_scen_reads_it(maps, capsys):
    tmp, _, _ = maps
    config = load_config(write_config(tmp))
    assert config.trials == 2  # the number of files
    spec = config.roadmaps[0]
    files = [os.path.basename(p) for p, _ in config.scenarios[spec]]
    assert files == ["test-32-32-a.scen", "test-32-32-b.scen"]  # sorted by name
    for N in config.robots:
        starts, goals, resamples = sample_group(config, config.roadmap(spec), N, spec)
        assert starts.shape == goals.shape == (2, N) and not resamples.any()
        for k, name in enumerate(files):
            out = tmp / f"{k}-{N}.json"
            assert main(["instance", "--roadmap", f"movingai:{tmp / 'maps' / MAP}", "--scen",
                         str(tmp / "maps" / name), "--robots", str(N), "-o", str(out)]) == 0
            inst = json.loads(out.read_text())
            assert starts[k].tolist() == inst["starts"] and goals[k].tolist() == inst["goals"]
            assert config.scenario(spec, k) == name


def test_the_config_hash_follows_the_files_content(maps):
    tmp, free, rng = maps
    path = write_config(tmp)
    before = [r.config_hash for g in load_config(path).groups() for r in g.runs]
    assert [r.config_hash for g in load_config(write_config(tmp, trials=1)).groups()
            for r in g.runs] == before  # trials is not part of it
    write_scen(tmp / "maps" / "test-32-32-b.scen", free, rng)  # new agents, same name
    after = [r.config_hash for g in load_config(write_config(tmp)).groups() for r in g.runs]
    assert len(set(after)) == len(after) and not set(after) & set(before)


@pytest.mark.parametrize("change, message", [
    (dict(robots=[20, 61]), "61 agents requested, the scenario has 60"),
    (dict(scenarios=["maps/none-*.scen"]), "matches no file"),
    (dict(trials=3), "'trials' = 3 is more than the 2 scenario files"),
    (dict(scenarios=["maps/other.scen"]), "a scenario for map 'other.map'"),
    (dict(scenarios={"movingai:maps/x.map": ["maps/*.scen"]}), "'roadmaps' does not list"),
    (dict(scenarios=["maps/*.scen", "dup/*.scen"]), "two files named"),
    (dict(roadmaps=["hex:4x4"]), "need a roadmap of grid cells"),
])
def test_bad_scenarios_are_one_line_errors_at_load(maps, change, message):
    tmp, free, rng = maps
    write_scen(tmp / "maps" / "other.scen", free, rng, map_name="other.map")
    if "dup/*.scen" in change.get("scenarios", []):
        (tmp / "dup").mkdir()
        shutil.copy(tmp / "maps" / "test-32-32-a.scen", tmp / "dup")
        (tmp / "maps" / "other.scen").unlink()
    with pytest.raises(ConfigError, match=message) as info:
        load_config(write_config(tmp, **change))
    assert "\n" not in str(info.value)


def test_trials_above_the_files_from_the_command_line(maps):
    tmp, _, _ = maps
    config = load_config(write_config(tmp))
    with pytest.raises(ConfigError, match="--trials = 3 is more than the 2 scenario files"):
        config.with_trials(3, "--trials")


def test_a_table_gives_scenarios_to_some_roadmaps_only(maps):
    tmp, _, _ = maps
    config = load_config(write_config(
        tmp, roadmaps=[f"movingai:maps/{MAP}", "grid:8x8"], robots=[5],
        scenarios={f"movingai:maps/{MAP}": ["maps/test-32-32-*.scen"]}))
    assert config.trials == 2 and list(config.scenarios) == [config.roadmaps[0]]
    assert config.scenario("grid:8x8", 0) is None
    random = random_config(tmp)
    # The grid's runs hash as a study without scenarios does.
    grid_hashes = {r.config_hash for g in config.groups() if g.roadmap_spec == "grid:8x8"
                   for r in g.runs}
    assert grid_hashes == {r.config_hash for g in random.groups() for r in g.runs}


def random_config(tmp):
    path = tmp / "random.toml"
    path.write_text('name = "r"\nsemantics = "stay"\nroadmaps = ["grid:8x8"]\nrobots = [5]\n'
                    'methods = ["mdta+gm", "mdta+st"]\n[options."mdta+gm"]\nallow_wait = true\n')
    return load_config(path)


def test_kept_plans_are_written_and_pass_check(maps, capsys):
    tmp, _, _ = maps
    config = load_config(write_config(tmp, keep_plans=True))
    db = tmp / "scen.sqlite"
    result = run_study(config, db, executor="inline", progress=False)
    assert result.errors == 0 and result.rows_written == 2 * 2 * 2
    with Store(db, readonly=True) as store:
        rows = store.rows("scen")
    assert {r["scenario"] for r in rows} == {"test-32-32-a.scen", "test-32-32-b.scen"}
    assert all(r["scenario"] == config.scenario(r["roadmap"], r["trial"]) for r in rows)
    assert all(r["lower_bound"] > 0 and r["makespan_lower_bound"] > 0 for r in rows)
    assert all(isinstance(r["plan"], bytes) and r["plan"] for r in rows)

    out = tmp / "plans"
    md = tmp / "report.md"
    assert main(["report", str(db), "--plans", str(out), "-o", str(md)]) == 0
    assert "8 kept runs written" in capsys.readouterr().err
    names = sorted(p for p in os.listdir(out) if p != MANIFEST)
    assert len(names) == 16
    assert "scen__test-32-32__40__1__mdta+st.plan.json" in names
    for r in rows:
        s = stem(r)
        inst, plan = out / f"{s}.instance.json", out / f"{s}.plan.json"
        assert main(["check", str(inst), str(plan)]) == 0
        data = json.loads(plan.read_text())
        assert data["method"] == r["method"] and data["sum_of_costs"] == r["sum_of_costs"]
        assert data["makespan_lower_bound"] == r["makespan_lower_bound"]
        assert json.loads(inst.read_text())["starts"] == json.loads(r["starts"])
    capsys.readouterr()
    report = md.read_text()
    assert "| runs | success | SoC/LB | makespan/b | solve time [s] |" in report
    assert "| 40 | - | mdta+st | 2 | 100% |" in report

    # Its own files are written again; a file it did not write, or one changed, is refused.
    assert main(["report", str(db), "--plans", str(out), "-o", str(md)]) == 0
    capsys.readouterr()
    victim = out / names[0]
    victim.write_text(victim.read_text() + " ")  # changed since: no longer its own
    assert main(["report", str(db), "--plans", str(out), "-o", str(md)]) == 2
    err = capsys.readouterr().err.strip()
    assert "refusing to overwrite" in err and "\n" not in err
    foreign = tmp / "foreign"
    foreign.mkdir()
    (foreign / names[1]).write_text("mine\n")
    assert main(["report", str(db), "--plans", str(foreign)]) == 2
    assert (foreign / names[1]).read_text() == "mine\n"
    assert not (foreign / names[0]).exists()  # nothing written before the refusal
    (foreign / names[1]).unlink()
    (foreign / MANIFEST).write_text('{"files": {}}\n')  # not the command's own record
    assert main(["report", str(db), "--plans", str(foreign)]) == 2
    assert "is not the record" in capsys.readouterr().err
    assert sorted(os.listdir(foreign)) == [MANIFEST]
    capsys.readouterr()

    # The default figure of a study with several N: the scaling layout.
    assert main(["report", str(db), "-o", str(md), "--figures", str(tmp / "fig")]) == 0
    png = tmp / "fig" / "scen" / "scaling.png"
    assert png.stat().st_size > 10_000
    if os.environ.get("JAXMRTA_KEEP_FIGURE"):
        shutil.copy(png, os.environ["JAXMRTA_KEEP_FIGURE"])


def test_plans_are_off_by_default(maps):
    tmp, _, _ = maps
    config = load_config(write_config(tmp, robots=[10], methods=["mdta"], options={}))
    assert not config.keep_plans
    db = tmp / "off.sqlite"
    run_study(config, db, executor="inline", progress=False)
    with Store(db, readonly=True) as store:
        rows = store.rows()
    assert rows and all(r["plan"] is None for r in rows)


def test_every_row_of_a_trial_gets_both_bounds():
    from types import SimpleNamespace

    from jaxmrta.assign.objectives import bounds
    from jaxmrta.study.plans import fill_bounds

    rows = [{"status": "error"}, {"status": "ok", "lower_bound": 7, "makespan_lower_bound": 3}]
    assert fill_bounds(rows)[0] == {"status": "error", "lower_bound": 7, "makespan_lower_bound": 3}
    D = np.array([[1, 4, 2], [3, 1, 5], [2, 2, 1]], np.int32)
    rows = [{"status": "error"}, {"status": "error"}]
    fill_bounds(rows, SimpleNamespace(D=D))
    assert {(r["lower_bound"], r["makespan_lower_bound"]) for r in rows} == {bounds(D)} == {(3, 1)}
    assert fill_bounds([{"status": "error"}]) == [{"status": "error"}]  # nothing to take them from


def test_a_packed_plan_reads_back_as_its_plan_json():
    from jaxmrta import grid, make_instance, solve
    from jaxmrta.study.config import roadmap_digest
    from jaxmrta.study.plans import pack, unpack

    rm = grid(6, 6)
    inst = make_instance(rm, [0, 7, 14, 35], [35, 28, 1, 0])
    plan = solve(inst, "mdta+gm", semantics="stay", allow_wait=True)
    digest, data = unpack(pack(plan, rm))
    want = plan.to_json()
    del want["stats"]
    assert digest == roadmap_digest(rm) and data == want
    assert pack(plan, rm) == pack(plan, rm)
    with pytest.raises(JaxmrtaError, match="unreadable"):
        unpack(b"jMP1" + pack(plan, rm)[4:-3])


def test_the_scaling_summary_counts_failures_and_takes_ratios_of_solved_runs():
    from jaxmrta.study.report import scaling_table
    from jaxmrta.study.stats import scaling_summary

    base = dict(roadmap="grid:8x8", n_robots=10, rcom=None, method="mdta+st", lower_bound=100,
                makespan_lower_bound=10)
    rows = [dict(base, trial=t, status="ok", sum_of_costs=100 + t, makespan=10 + t,
                 solve_time=0.1 * (t + 1)) for t in range(11)]
    rows += [dict(base, trial=11, status="time_limit", sum_of_costs=500, makespan=90,
                  solve_time=5.0),
             dict(base, trial=12, status="error", solve_time=0.01)]
    (e,) = scaling_summary(rows)
    assert e["runs"] == 13 and e["success"] == 11 / 13
    assert e["soc_ratio"] == pytest.approx((1.01, 1.05, 1.09))  # P10, median, P90 of 11 solved
    assert e["makespan_ratio"] == pytest.approx((1.1, 1.5, 1.9))
    times = [0.1 * (t + 1) for t in range(11)] + [5.0]  # the error has no time
    assert e["solve_time"] == pytest.approx(tuple(np.percentile(times, [10, 50, 90])))
    assert "| grid:8x8 | 10 | - | mdta+st | 13 | 85% | 1.05 [1.01, 1.09] |" in scaling_table(rows)


def test_files_are_ordered_by_name_with_numbers_as_numbers(maps):
    tmp, free, rng = maps
    for k in (10, 2, 1):
        write_scen(tmp / "maps" / f"test-32-32-random-{k}.scen", free, rng)
    config = load_config(write_config(tmp, scenarios=["maps/test-32-32-random-*.scen"]))
    spec = config.roadmaps[0]
    assert [config.scenario(spec, k) for k in range(3)] == [
        "test-32-32-random-1.scen", "test-32-32-random-2.scen", "test-32-32-random-10.scen"]


def test_the_study_command_prints_the_scaling_table_and_draws_the_figure(maps, capsys):
    tmp, _, _ = maps
    path = write_config(tmp, robots=[10, 20], methods=["mdta"], options={})
    out = tmp / "out"
    assert main(["study", str(path), "--out", str(out), "--no-progress"]) == 0
    text = capsys.readouterr().out
    assert "| roadmap | N | R_com | method | runs | success |" in text
    assert (out / "scaling.png").exists() and not (out / "fig6_2.png").exists()
