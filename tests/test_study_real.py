"""The runner with the real methods of jaxmrta.solve, centralized and decentralized, on tiny
studies, and ``jaxmrta demo``."""

import json

import numpy as np

from jaxmrta import check_plan, make_instance, solve
from jaxmrta.cli import main
from jaxmrta.inputs.roadmap import grid
from jaxmrta.study import Store, config_from_dict, run_study


def test_tiny_study_with_every_method(tmp_path):
    cfg = config_from_dict(dict(
        name="real", trials=4, seed=3, roadmaps=["grid:5x5"], robots=[6],
        methods=["mdta", "mdta+gm", "mcta+gm", "dec-mdta+gm", "dec-mcta+gm", "dec-random+gm"],
        rcom=[2, 8], time_limit=30))
    res = run_study(cfg, tmp_path / "r.sqlite", executor="inline", progress=False)
    assert res.trials_run == 4 and res.errors == 0
    with Store(tmp_path / "r.sqlite") as store:
        rows = store.rows("real")
    assert len(rows) == 4 * (3 + 3 * 2)
    rm = grid(5, 5)
    for r in rows:
        assert r["status"] in ("ok", "no_collision_free_plan", "collisions"), r["error"]
        assert r["total_distance"] >= r["lower_bound"] and r["loss"] >= 0
        if r["status"] == "ok":
            assert r["collision_free"] == 1 and r["collisions"] == 0
        if r["status"] == "collisions":
            assert r["method"] == "mdta" and r["collisions"] > 0
        if r["method"] == "mdta":
            # The trial-level MDTA collisions are those of the MDTA method's plan.
            assert r["collisions"] == r["mdta_collisions"]
        if r["method"].startswith("dec-"):
            assert r["messages"] is not None and r["execution_time"] is not None
    # A stored deployment replays: solving it again gives the stored distance.
    r = next(r for r in rows if r["method"] == "mdta+gm")
    inst = make_instance(rm, json.loads(r["starts"]), json.loads(r["goals"]))
    plan = solve(inst, "mdta+gm")
    assert plan.total_distance == r["total_distance"]
    ok, problem = check_plan(inst, plan.to_json())
    assert ok, problem
    # Every deployment is connected at the smallest radius.
    from jaxmrta.study import communication_connected

    assert all(communication_connected(rm.coords, np.array(json.loads(r["starts"])), 2.0)
               for r in rows)


def test_demo_runs_and_prints_its_table(tmp_path, capsys):
    assert main(["demo", "--trials", "3", "--executor", "inline", "--out", str(tmp_path),
                 "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "study demo: 3 trials run" in out and "| grid:10x10 | 30 | - | mcta+gm | 3 |" in out
    assert (tmp_path / "fig6_3.png").exists()


def test_decentralized_options_in_a_study_reach_its_rows(tmp_path):
    """A study passes the decentralized options (the preset, the conditional bid, message
    loss) to the solves, and each row's stats hold the lost sends and time-outs."""
    cfg = config_from_dict(dict(
        name="decopts", trials=3, seed=1, semantics="stay", roadmaps=["grid:5x5"], robots=[6],
        methods=["dec-mdta+gm", "dec-mcta+gm", "dec-auction+relay"], rcom=[3], time_limit=30,
        options={"dec-mdta+gm": {"allow_wait": True, "loss": 0.2, "loss_seed": 4},
                 "dec-mcta+gm": {"bid": "conditional"}}))
    res = run_study(cfg, tmp_path / "d.sqlite", executor="inline", progress=False)
    assert res.errors == 0
    with Store(tmp_path / "d.sqlite") as store:
        rows = store.rows("decopts")
    assert len(rows) == 3 * 3
    stats = {(r["method"], r["trial"]): json.loads(r["stats"]) for r in rows}
    lossy = [s for (m, _), s in stats.items() if m == "dec-mdta+gm"]
    assert all(s["lost_sends"] > 0 for s in lossy) and sum(s["timeouts"] for s in lossy) > 0
    assert all(s["lost_sends"] == 0 for (m, _), s in stats.items() if m != "dec-mdta+gm")
    assert all(r["status"] == "ok" for r in rows if r["method"] == "dec-auction+relay")
