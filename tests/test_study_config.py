"""Study configs, deployments of a study, and the store."""

import glob
import json
import os
import sqlite3

import networkx as nx
import numpy as np
import pytest

from jaxmrta import ConfigError, grid
from jaxmrta.study import Store, communication_connected, config_from_dict, load_config, sample_group
from jaxmrta.study.store import NONDETERMINISTIC

EXPERIMENTS = os.path.join(os.path.dirname(__file__), "..", "experiments")

BASE = dict(name="t", trials=5, roadmaps=["grid:6x6"], robots=[4, 6], methods=["mdta", "mdta+gm"])


def test_every_experiment_config_loads():
    paths = sorted(glob.glob(os.path.join(EXPERIMENTS, "fig6_*.toml")))
    assert len(paths) == 8  # six figures, and 6.2, 6.3 with the full MCTA program
    names = {os.path.basename(p): load_config(p) for p in paths}
    assert names["fig6_3.toml"].trials == 500 and names["fig6_3.toml"].robots == (30,)
    assert names["fig6_2.toml"].roadmaps == ("grid:13x13", "hex:8x8")
    # Twin configs share their study, so the second one only draws its figure.
    assert names["fig6_4.toml"].groups() == names["fig6_5.toml"].groups()
    assert names["fig6_6.toml"].resample_rcom == 2.0


@pytest.mark.parametrize("change, message", [
    (dict(colour="red"), "unknown key 'colour'"),
    (dict(methods=["mdta", "teleport"]), "unknown method 'teleport'"),
    (dict(methods=["dec-mdta+gm"]), "need 'rcom'"),
    (dict(rcom=[4]), "no decentralized"),
    (dict(robots=[0]), "positive"),
    (dict(trials=0), "'trials'"),
    (dict(semantics="hover"), "'semantics'"),
    (dict(roadmaps=["ring:5"]), "unknown roadmap spec"),
    (dict(options={"mcta+gm": {}}), "does not list"),
    (dict(figures=["fig9_9"]), "unknown figure"),
    (dict(name="a b"), "'name'"),
])
def test_bad_configs_are_one_line_errors(change, message):
    with pytest.raises(ConfigError, match=message) as info:
        config_from_dict({**BASE, **change})
    assert "\n" not in str(info.value)


def test_bad_toml_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = [")
    with pytest.raises(ConfigError, match="malformed TOML"):
        load_config(bad)
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "missing.toml")


def test_config_hash_ignores_trials_and_method_list_but_not_the_seed():
    a = config_from_dict(BASE)
    hashes = {(g.n_robots, r.method): r.config_hash for g in a.groups() for r in g.runs}
    b = config_from_dict({**BASE, "trials": 50, "methods": ["mdta+gm", "mcta+gm", "mdta"]})
    for g in b.groups():
        for r in g.runs:
            if (g.n_robots, r.method) in hashes:
                assert hashes[(g.n_robots, r.method)] == r.config_hash
    c = config_from_dict({**BASE, "seed": 1})
    assert not set(hashes.values()) & {r.config_hash for g in c.groups() for r in g.runs}
    assert len(set(hashes.values())) == 2  # one per N; the method is a key of its own


def test_decentralized_runs_per_radius():
    cfg = config_from_dict({**BASE, "methods": ["dec-mdta+gm", "mdta+gm"], "rcom": [2, 3]})
    runs = cfg.groups()[0].runs
    assert [(r.method, r.rcom) for r in runs] == [("dec-mdta+gm", 2.0), ("dec-mdta+gm", 3.0),
                                                 ("mdta+gm", None)]
    assert cfg.resample_rcom == 2.0


def test_communication_graph_against_networkx():
    rng = np.random.default_rng(0)
    rm = grid(7, 7)
    for _ in range(40):
        starts = rng.permutation(49)[: rng.integers(2, 12)]
        R = float(rng.choice([1.0, 1.5, 2.0, 3.0]))
        G = nx.Graph()
        G.add_nodes_from(range(len(starts)))
        xy = rm.coords[starts].astype(float)
        for i in range(len(starts)):
            for k in range(i + 1, len(starts)):
                if np.hypot(*(xy[i] - xy[k])) <= R + 1e-9:
                    G.add_edge(i, k)
        assert communication_connected(rm.coords, starts, R) == nx.is_connected(G)


def test_deployments_are_reproducible_per_trial_and_connected_when_decentralized():
    cfg = config_from_dict({**BASE, "robots": [8], "methods": ["dec-mdta+gm"], "rcom": [2],
                            "trials": 6})
    rm = cfg.roadmap("grid:6x6")
    s6, g6, r6 = sample_group(cfg, rm, 8)
    s3, g3, r3 = sample_group(cfg.with_trials(3), rm, 8)
    np.testing.assert_array_equal(s6[:3], s3)
    np.testing.assert_array_equal(g6[:3], g3)
    np.testing.assert_array_equal(r6[:3], r3)
    assert all(communication_connected(rm.coords, s, 2.0) for s in s6)
    assert r6.sum() > 0  # 8 robots on 36 vertices are often disconnected at R = 2
    for s, g in zip(s6, g6, strict=True):
        assert len(set(s)) == 8 and len(set(g)) == 8 and not set(s) & set(g)
    # Centralized: no re-draws; different N gives different deployments.
    c = config_from_dict(BASE)
    s, _, r = sample_group(c, rm, 4)
    assert r.sum() == 0 and s.shape == (5, 4)


def test_unconnectable_radius_is_a_clear_error(monkeypatch):
    from jaxmrta.study import deployments

    monkeypatch.setattr(deployments, "MAX_ATTEMPTS", 5)
    cfg = config_from_dict({**BASE, "robots": [3], "methods": ["dec-mdta+gm"], "rcom": [0.5]})
    with pytest.raises(ConfigError, match="no connected deployment"):
        sample_group(cfg, cfg.roadmap("grid:6x6"), 3)


def _row(trial, method="mdta", **kw):
    return dict(study="s", config_hash="h", method=method, trial=trial, roadmap="grid:3x3",
                n_robots=2, status="ok", total_distance=3, collision_free=True, starts=[0, 1],
                stats={"x": 1}, **kw)


def test_store_writes_once_and_exports(tmp_path):
    db = tmp_path / "s.sqlite"
    with Store(db) as store:
        assert store.write([_row(0), _row(0, "mdta+gm")]) == 2
        assert store.write([_row(0), _row(1)]) == 1  # trial 0 of mdta already stored
        assert store.done_keys("s") == {("h", "mdta", 0), ("h", "mdta+gm", 0), ("h", "mdta", 1)}
        store.write([_row(2) | {"status": "error", "error": "boom"}])
        assert store.delete_errors("s") == 1
        rows = store.rows("s")
        assert len(rows) == 3 and rows[0]["collision_free"] == 1
        assert json.loads(rows[0]["starts"]) == [0, 1]
        assert store.export_csv(tmp_path / "s.csv") == 3
        assert store.export_parquet(tmp_path / "s.parquet") == 3
    import pyarrow.parquet as pq

    table = pq.read_table(tmp_path / "s.parquet")
    assert table.num_rows == 3 and "total_distance" in table.column_names
    assert (tmp_path / "s.csv").read_text().count("\n") == 4
    mode = sqlite3.connect(db).execute("PRAGMA journal_mode").fetchone()[0]
    assert mode == "wal"
    assert "wall_time" in NONDETERMINISTIC and "total_distance" not in NONDETERMINISTIC


def test_importing_the_package_and_the_study_commands_imports_no_matplotlib_or_dask():
    import subprocess
    import sys

    code = ("import sys, jaxmrta, jaxmrta.study, jaxmrta.cli.study; "
            "bad = {'matplotlib', 'distributed', 'pyarrow'} & set(sys.modules); "
            "assert not bad, bad")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=os.path.dirname(EXPERIMENTS))
    assert done.returncode == 0, done.stderr


@pytest.mark.parametrize("name", ["fig6_2", "fig6_3"])
def test_full_program_configs_share_the_default_configs_deployments(name):
    default = load_config(os.path.join(EXPERIMENTS, f"{name}.toml"))
    full = load_config(os.path.join(EXPERIMENTS, f"{name}_full.toml"))
    assert full.options == {"mcta+gm": {"formulation": "adjacency"}}
    same = ("trials", "seed", "semantics", "roadmaps", "robots", "methods", "time_limit",
            "disjoint", "figures")
    assert all(getattr(full, k) == getattr(default, k) for k in same)
    by_method = [{r.method: r.config_hash for r in g.runs} for g in (default.groups()[0],
                                                                     full.groups()[0])]
    assert by_method[0]["mdta+gm"] == by_method[1]["mdta+gm"]  # same deployments, same runs
    assert by_method[0]["mcta+gm"] != by_method[1]["mcta+gm"]  # another MCTA program


def test_mcta_rows_name_the_default_formulation_and_lazy_keeps_its_old_hash():
    """The MCTA runs' config hash names the default formulation (``"lazy-cliques"``), so its
    rows are not mixed with those written when ``"lazy"`` was the default; ``formulation =
    "lazy"`` gives the hash those rows have (the hash of a run with no options), and the
    trials receive the formulation."""
    import dataclasses

    cfg = load_config(os.path.join(EXPERIMENTS, "fig6_3.toml"))
    lazy = dataclasses.replace(cfg, options={"mcta+gm": {"formulation": "lazy"}})
    cliques = dataclasses.replace(cfg, options={"mcta+gm": {"formulation": "lazy-cliques"}})
    runs = [{r.method: r for r in c.groups()[0].runs} for c in (cfg, lazy, cliques)]
    assert runs[0]["mcta+gm"].options == (("formulation", "lazy-cliques"),)
    assert runs[1]["mcta+gm"].options == (("formulation", "lazy"),)
    assert runs[0]["mcta+gm"].config_hash == runs[2]["mcta+gm"].config_hash
    assert runs[0]["mcta+gm"].config_hash != runs[1]["mcta+gm"].config_hash
    assert runs[1]["mcta+gm"].config_hash == runs[1]["mdta+gm"].config_hash  # no options
    assert runs[0]["mdta+gm"] == runs[1]["mdta+gm"]  # the other methods are unchanged


def test_the_decentralized_options_config_loads_and_the_thesis_studies_keep_defaults():
    cfg = load_config(os.path.join(EXPERIMENTS, "decentral.toml"))
    assert "dec-auction+relay" in cfg.methods
    assert cfg.options["dec-mcta+gm"]["bid"] == "conditional"
    assert cfg.options["dec-mdta+gm"]["loss"] == 0.1
    for name in ("fig6_4", "fig6_5", "fig6_6", "fig6_7"):
        thesis = load_config(os.path.join(EXPERIMENTS, f"{name}.toml"))
        assert thesis.options == {} and "dec-auction+relay" not in thesis.methods
