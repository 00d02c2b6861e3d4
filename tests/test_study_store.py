"""Stored databases from before still report and resume; every new row records its
evaluation time; the decentralized studies re-draw only the starts, and the centralized
studies' deployments are those stored before."""

import dataclasses
import json
import os
import shutil

import numpy as np
import pytest

from jaxmrta.study import Store, config_from_dict, load_config, run_study, sample_group
from jaxmrta.study.report import report
from jaxmrta.study.store import COLUMN_NAMES

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data")
#: Written by the code as of f359c33 (before the runner split and evaluation_time) from
#: study_v1_old.toml (centralized + dec-mdta+gm) and study_v1_oldc.toml (centralized).
V1 = os.path.join(DATA, "study_v1.sqlite")


@pytest.fixture
def v1(tmp_path):
    db = tmp_path / "v1.sqlite"
    shutil.copy(V1, db)
    return db


def test_an_old_store_reports_read_only(v1):
    before = v1.read_bytes()
    text = report(str(v1))
    assert "## Study `old`" in text and "## Study `oldc`" in text
    assert "| grid:4x4 | 3 | 2.5 | dec-mdta+gm | 3 | 0 |" in text
    assert "| grid:5x5 | 5 | - | mcta+gm | 4 | 0 |" in text
    assert "time + evaluation" not in text.split("| roadmap")[1].split("\n")[0]  # no column
    assert v1.read_bytes() == before
    with Store(v1, readonly=True) as store:
        rows = store.rows("oldc")
    assert len(rows) == 24 and all(r["evaluation_time"] is None for r in rows)
    assert set(rows[0]) == set(COLUMN_NAMES)


def _lazy(cfg):
    """The config with MCTA's formulation of the time the store was written (``"lazy"``, then
    the default): its runs keep the stored config hashes."""
    return dataclasses.replace(cfg, options={"mcta+gm": {"formulation": "lazy"}})


def test_an_old_centralized_study_resumes_on_the_stored_deployments(v1):
    default = load_config(os.path.join(DATA, "study_v1_oldc.toml"))
    cfg = _lazy(default)
    with Store(v1) as store:  # opening it for writing adds the new column, keeps the rows
        old = {(r["config_hash"], r["method"], r["trial"]): r for r in store.rows("oldc")}
    stored = {(m, h) for h, m, _ in old}
    runs = [{r.method: r.config_hash for r in g.runs} for g in default.groups()]
    for hashes in runs:  # the default formulation's MCTA runs are new runs, the others not
        assert ("mcta+gm", hashes["mcta+gm"]) not in stored
        assert ("mdta+gm", hashes["mdta+gm"]) in stored and ("mdta", hashes["mdta"]) in stored
    res = run_study(cfg, v1, executor="inline", progress=False)
    assert res.trials_run == 0 and res.trials_done_before == 8  # same hashes: nothing to do
    res = run_study(cfg.with_trials(6), v1, executor="inline", progress=False)
    assert res.trials_run == 4 and res.rows_written == 12
    with Store(v1) as store:
        rows = store.rows("oldc")
    assert len(rows) == 36
    for r in rows:
        key = (r["config_hash"], r["method"], r["trial"])
        if key in old:
            assert r == old[key]  # stored rows untouched
        else:
            assert r["evaluation_time"] > 0
    # The centralized deployments are drawn as before, trial for trial.
    for N in cfg.robots:
        starts, goals, resamples = sample_group(cfg.with_trials(6), cfg.roadmap("grid:5x5"), N)
        stored = {r["trial"]: r for r in old.values() if r["n_robots"] == N}
        assert len(stored) == 4 and not resamples.any()
        for t, r in stored.items():
            assert json.loads(r["starts"]) == starts[t].tolist()
            assert json.loads(r["goals"]) == goals[t].tolist()
    text = report(str(v1), "oldc")
    assert "time + evaluation [s]" in text


def test_the_centralized_rows_of_an_old_study_are_rebuilt_identically(v1, tmp_path):
    """Deterministic columns of a centralized study, re-run from scratch, equal the stored ones."""
    from jaxmrta.study.store import NONDETERMINISTIC

    cfg = _lazy(load_config(os.path.join(DATA, "study_v1_oldc.toml")))
    run_study(cfg, tmp_path / "new.sqlite", executor="inline", progress=False)
    # Columns added after the store was written read NULL in its rows; the new rows fill them.
    added = ("sum_of_costs", "makespan", "makespan_lower_bound")
    keep = [c for c in COLUMN_NAMES if c not in NONDETERMINISTIC and c not in added]

    def row(r, c):
        # One deliberate change since the store was written: a plan that collides is never
        # "ok" (MDTA, MCTA alone): it says "collisions", with the count as its reason.
        if c in ("status", "reason") and r["status"] == "collisions":
            return "ok" if c == "status" else None
        return r[c]

    with Store(v1, readonly=True) as a, Store(tmp_path / "new.sqlite", readonly=True) as b:
        old = sorted(tuple(r[c] for c in keep) for r in a.rows("oldc"))
        new = sorted(tuple(row(r, c) for c in keep) for r in b.rows("oldc"))
        assert all(r["collisions"] > 0 for r in b.rows("oldc") if r["status"] == "collisions")
        assert all(r[c] is None for r in a.rows("oldc") for c in added)
        assert all(r["makespan"] >= r["makespan_lower_bound"] > 0 for r in b.rows("oldc"))
    assert old == new


def test_an_old_decentralized_study_reruns_under_new_hashes_and_reports(v1):
    cfg = load_config(os.path.join(DATA, "study_v1_old.toml"))
    with Store(v1, readonly=True) as store:
        old_hashes = {r["config_hash"] for r in store.rows("old")}
    res = run_study(cfg, v1, executor="inline", progress=False)
    assert res.trials_run == 6  # re-drawn deployments are new rows, never mixed with the old
    assert not set(res.config_hashes) & old_hashes
    with Store(v1) as store:
        assert store.count("old") == 48
    assert "| grid:4x4 | 4 | 2.5 | dec-mdta+gm | 3 | 0 |" in report(str(v1), "old")


def test_redraw_keeps_the_goals_and_moves_only_the_starts():
    base = dict(name="r", trials=12, seed=1, roadmaps=["grid:6x6"], robots=[8])
    cen = config_from_dict({**base, "methods": ["mdta"]})
    dec = config_from_dict({**base, "methods": ["dec-mdta+gm"], "rcom": [2]})
    rm = cen.roadmap("grid:6x6")
    s0, g0, r0 = sample_group(cen, rm, 8)
    s1, g1, r1 = sample_group(dec, rm, 8)
    np.testing.assert_array_equal(g1, g0)  # goals drawn once
    assert not r0.any() and r1.any()
    moved = r1 > 0
    np.testing.assert_array_equal(s1[~moved], s0[~moved])
    assert (s1[moved] != s0[moved]).any(axis=1).all()
    for s, g in zip(s1, g1, strict=True):
        assert len(set(s)) == 8 and not set(s) & set(g)
    # Deterministic per trial: the same whatever the number of trials.
    s2, g2, r2 = sample_group(dec.with_trials(5), rm, 8)
    np.testing.assert_array_equal(s2, s1[:5])
    np.testing.assert_array_equal(r2, r1[:5])
    # Without disjoint deployments a re-drawn start may be a goal, never another start.
    nd = config_from_dict({**base, "methods": ["dec-mdta+gm"], "rcom": [2], "disjoint": False})
    s3, g3, r3 = sample_group(nd, rm, 8)
    assert r3.any() and all(len(set(s)) == 8 for s in s3)


def test_new_rows_record_the_evaluation_of_the_source_each_method_read(tmp_path):
    cfg = config_from_dict(dict(name="e", trials=5, chunk=2, roadmaps=["grid:5x5"], robots=[3],
                                methods=["mdta", "mdta+gm"]))
    run_study(cfg, tmp_path / "e.sqlite", executor="inline", progress=False)
    with Store(tmp_path / "e.sqlite", readonly=True) as store:
        rows = store.rows("e")
    by_trial = {}
    for r in rows:
        assert r["evaluation_time"] > 0
        by_trial.setdefault(r["trial"], set()).add(r["evaluation_time"])
    # Both methods read the trial's one set of goal tables.
    assert len(by_trial) == 5 and all(len(v) == 1 for v in by_trial.values())
    text = report(str(tmp_path / "e.sqlite"))
    assert "time + evaluation [s]" in text and "median time + evaluation MDTA" not in text


@pytest.mark.parametrize("writes_fail", ["claims", "rows"])
def test_a_store_refused_for_writing_leaves_no_wal_or_shm(tmp_path, writes_fail):
    """A store that cannot be written (here: a trigger aborts the open's test write, as a
    read-only file does) is refused in one line and leaves no -wal or -shm beside it."""
    import sqlite3

    from jaxmrta.errors import JaxmrtaError

    db = tmp_path / "s.sqlite"
    Store(db).close()
    conn = sqlite3.connect(db)
    table = "claims" if writes_fail == "claims" else "rows"
    conn.execute(f"CREATE TRIGGER no_writes BEFORE INSERT ON {table} "
                 "BEGIN SELECT RAISE(ABORT, 'attempt to write a readonly database'); END")
    conn.commit()
    conn.close()
    before = sorted(os.listdir(tmp_path))
    if writes_fail == "claims":
        with pytest.raises(JaxmrtaError, match="cannot write the study database"):
            Store(db)
    else:  # the open's test write passes: the store opens, and closes cleanly
        Store(db).close()
    assert sorted(os.listdir(tmp_path)) == before == ["s.sqlite"]
