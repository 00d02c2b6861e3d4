"""``jaxmrta study``, ``jaxmrta report``, ``jaxmrta demo`` and the figures."""

import os
import sys

import numpy as np
import pytest

from jaxmrta.cli import main
from jaxmrta.study import figures

HERE = os.path.dirname(os.path.abspath(__file__))


@pytest.fixture(autouse=True)
def _tests_on_path(monkeypatch):
    if HERE not in sys.path:
        monkeypatch.syspath_prepend(HERE)
    monkeypatch.setenv("JAXMRTA_STUDY_SOLVERS", "test_study_fake:fake_solve")


def test_study_then_report_exports_and_figures(tmp_path, capsys):
    config = tmp_path / "tiny.toml"
    config.write_text(
        'name = "tiny"\nchunk = 2\ntrials = 5\nroadmaps = ["grid:5x5"]\nrobots = [3]\n'
        'methods = ["mdta", "mdta+gm", "mcta+gm"]\nsolver = "test_study_fake:fake_solve"\n'
        'figures = ["fig6_3"]\n')
    out = tmp_path / "out"
    assert main(["study", str(config), "--executor", "inline", "--out", str(out),
                 "--no-progress", "--no-figures"]) == 0
    text = capsys.readouterr().out
    assert "study tiny: 5 trials run, 0 already stored" in text
    assert "| grid:5x5 | 3 | - | mdta | 5 | 0 |" in text
    assert "## Study `tiny`" in (out / "report.md").read_text()
    db = out / "tiny.sqlite"
    assert main(["study", str(config), "--executor", "inline", "--out", str(out),
                 "--no-progress", "--no-figures", "--trials", "6"]) == 0
    assert "1 trials run, 5 already stored" in capsys.readouterr().out
    md = tmp_path / "r.md"
    assert main(["report", str(db), "-o", str(md), "--csv", str(tmp_path / "r.csv"),
                 "--parquet", str(tmp_path / "r.parquet"), "--figures", str(tmp_path / "f")]) == 0
    report = md.read_text()
    assert "## Study `tiny`" in report and "median [Q1, Q3]" in report
    assert "MDTA colliding robot pairs per trial" in report
    assert (tmp_path / "r.csv").read_text().count("\n") == 1 + 6 * 3
    assert (tmp_path / "f" / "tiny" / "fig6_3.png").stat().st_size > 1000
    assert (tmp_path / "f" / "tiny" / "fig6_3.pdf").exists()


@pytest.mark.parametrize("argv, message", [
    (["study", "no-such.toml"], "cannot read study config"),
    (["report", "no-such.sqlite"], "no study database"),
    (["study", "experiments/fig6_3.toml", "--scheduler", "tcp://x:1"], "--scheduler needs"),
    (["study", "experiments/fig6_3.toml", "--workers", "0"], "positive integer"),
    (["report", "tests/data/study_v1.sqlite", "-o", "/nonexistent/dir/x.md"], "no folder"),
    (["report", "tests/data/study_v1.sqlite", "--csv", "/nonexistent/x.csv"], "no folder"),
    (["report", "experiments/fig6_3.toml"], "not a database"),
])
def test_bad_input_is_one_line_and_exit_2(argv, message, capsys, monkeypatch):
    monkeypatch.chdir(os.path.dirname(HERE))
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def _synthetic_rows():
    rng = np.random.default_rng(0)
    rows = []
    for rm in ("grid:13x13", "hex:8x8"):
        for N in (10, 20):
            for t in range(5):
                c = int(rng.integers(0, 4))
                for method, rcom in (("mdta", None), ("mdta+gm", None), ("mcta+gm", None),
                                     ("dec-mdta+gm", 2.0), ("dec-mdta+gm", 4.0),
                                     ("dec-random+gm", 2.0), ("dec-random+gm", 4.0)):
                    rows.append(dict(
                        roadmap=rm, n_robots=N, rcom=rcom, method=method, trial=t,
                        status="ok", mdta_collisions=c, collision_free=1,
                        wall_time=float(rng.uniform(1e-3, 1)), total_distance=int(3 * N + c),
                        loss=int(2 * (c > 1)), edge_removals=c, goal_exchanges=c // 2,
                        initial_collisions=c, initial_total_distance=3 * N,
                        execution_time=float(rng.uniform(1e-3, 1)) if rcom else None,
                        messages=int(rng.integers(100, 1000)) if rcom else None))
    return rows


@pytest.mark.parametrize("layout", sorted(figures.LAYOUTS))
def test_every_figure_layout_draws(layout, tmp_path):
    paths = figures.draw(_synthetic_rows(), layout, tmp_path, formats=("png",), dpi=40)
    assert [os.path.basename(p) for p in paths] == [f"{layout}.png"]
    assert os.path.getsize(paths[0]) > 1000


@pytest.mark.parametrize("layout", sorted(figures.LAYOUTS))
def test_every_figure_layout_draws_solve_plus_evaluation_time(layout, tmp_path):
    from jaxmrta.study import stats

    rows = [dict(r, evaluation_time=0.5) for r in _synthetic_rows()]
    assert all(stats.value(r, "time_with_evaluation") == stats.value(r, "time") + 0.5
               for r in rows)
    paths = figures.draw(rows, layout, tmp_path, formats=("png",), dpi=40,
                         time="solve+evaluation")
    assert os.path.getsize(paths[0]) > 1000
    with pytest.raises(figures.ConfigError, match="unknown figure time"):
        figures.draw(rows, layout, tmp_path, time="bogus")


def test_workers_are_capped_and_never_more_than_the_runs(tmp_path, capsys, monkeypatch):
    from jaxmrta.study import executors, runner

    monkeypatch.setattr(os, "cpu_count", lambda: 16)
    started = []

    def recording(name, workers, scheduler=None, warm=None):
        started.append((name, workers))
        return executors.make_executor("inline", 1, None, warm)

    monkeypatch.setattr(runner, "make_executor", recording)
    config = tmp_path / "c.toml"
    config.write_text('name = "c"\ntrials = 3\nroadmaps = ["grid:5x5"]\nrobots = [3]\n'
                      'methods = ["mdta", "mdta+gm", "mcta+gm"]\n'
                      'solver = "test_study_fake:fake_solve"\n')
    db = tmp_path / "c.sqlite"
    argv = ["study", str(config), "--db", str(db), "--no-progress", "--no-figures"]
    assert main(argv + ["--workers", "65"]) == 2  # 4 per CPU: 64
    assert "workers (at most 4 per CPU, 16 CPUs here)" in capsys.readouterr().err
    assert not db.exists() and started == []
    assert main(argv + ["--workers", "50"]) == 0  # 9 runs: 9 workers, not 50
    assert started == [("local", 9)]
