"""Figures and animation helpers."""

import os
import pathlib
import subprocess
import sys

import numpy as np

from jaxmrta import make_instance
from jaxmrta.inputs.roadmap import grid
from jaxmrta.methods.registry import solve
from jaxmrta.plot import animate_plan, collisions_at, plot_plan, positions, rcom_links, save_plot
from jaxmrta.testing import reference_evaluation

ROOT_ENV = dict(os.environ, PYTHONPATH=str(pathlib.Path(__file__).resolve().parents[1]))


def b1():
    inst = make_instance(grid(2, 3), [4, 2], [1, 0])
    return inst, reference_evaluation(inst)


def test_positions_and_collisions_per_step():
    inst, ev = b1()
    plan = solve(inst, "mdta", evaluation=ev)
    assert not plan.collision_free
    hits = [collisions_at(plan, t) for t in range(3)]
    assert any(v or e for v, e in hits)
    last = max(len(p) for p in plan.paths) + 1
    assert positions(plan, last, "vanish") == [-1, -1]
    assert positions(plan, last, "stay") == [p[-1] for p in plan.paths]


def test_swap_marked_as_edge():
    inst = make_instance(grid(1, 2), [0, 1], [1, 0])
    from jaxmrta.plan import Plan

    plan = Plan("x", "vanish", (0, 1), ((0, 1), (1, 0)), 2, ((0, 1),), 0)
    assert collisions_at(plan, 1) == (set(), {(0, 1)})
    assert inst.n_robots == 2


def test_figure_and_animation_files(tmp_path):
    inst, ev = b1()
    plan = solve(inst, "mdta", evaluation=ev)
    save_plot(inst, plan, tmp_path / "f.png")
    save_plot(inst, plan.to_json(), tmp_path / "f.pdf")
    save_plot(inst, None, tmp_path / "bare.svg")
    seen = []

    def links(t, pos):
        seen.append(t)
        return rcom_links(inst.roadmap.coords, 1.0)(t, pos)

    animate_plan(inst, plan, tmp_path / "a.gif", links=links)
    assert (tmp_path / "a.gif").read_bytes()[:3] == b"GIF"
    assert seen and min(seen) == 0
    ax = plot_plan(inst, plan)
    assert ax.get_title().startswith("mdta")


def test_matplotlib_is_imported_lazily():
    code = "import sys, jaxmrta.plot, jaxmrta.cli.plan; assert 'matplotlib' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, env=ROOT_ENV)


def test_grid_maps_are_drawn_with_row_0_at_the_top(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from jaxmrta.inputs.gridmap import from_movingai
    from jaxmrta.inputs.roadmap import hexagonal
    from jaxmrta.plot import draw_roadmap

    (tmp_path / "a.map").write_text("type octile\nheight 2\nwidth 3\nmap\n...\n.@.\n")
    for roadmap, top_down in ((from_movingai(tmp_path / "a.map"), True), (hexagonal(3, 3), False)):
        fig, ax = plt.subplots()
        draw_roadmap(ax, roadmap)
        assert ax.yaxis_inverted() == top_down
        plt.close(fig)


def test_an_animation_draws_one_frame_per_step_with_the_collisions_in_red(tmp_path):
    from PIL import Image

    inst, ev = b1()
    plan = solve(inst, "mdta", evaluation=ev)
    steps = max(len(p) for p in plan.paths)
    animate_plan(inst, plan, tmp_path / "a.gif", progress=True)
    with Image.open(tmp_path / "a.gif") as gif:
        assert gif.n_frames == steps
        reds = []
        for t in range(steps):
            gif.seek(t)
            rgb = np.asarray(gif.convert("RGB")).astype(int)
            reds.append(int(((rgb[..., 0] > 200) & (rgb[..., 1] < 60) & (rgb[..., 2] < 60)).sum()))
    hit = [bool(v or e) for v, e in (collisions_at(plan, t) for t in range(steps))]
    assert any(hit)
    assert all((r > 0) == h for r, h in zip(reds, hit, strict=True)), (reds, hit)


def test_a_large_animation_is_refused_with_its_limit(tmp_path, monkeypatch):
    import pytest

    from jaxmrta import limits
    from jaxmrta.errors import JaxmrtaError

    inst, ev = b1()
    plan = solve(inst, "mdta", evaluation=ev)
    positions_drawn = plan.n_robots * max(len(p) for p in plan.paths)
    monkeypatch.setattr(limits, "MAX_ANIMATED_POSITIONS", positions_drawn - 1)
    with pytest.raises(JaxmrtaError, match="MAX_ANIMATED_POSITIONS"):
        animate_plan(inst, plan, tmp_path / "a.gif")
    assert not (tmp_path / "a.gif").exists()


def test_markers_shrink_with_the_robots_and_the_roadmap():
    from jaxmrta.plot import marks

    small, big = marks(30, 100), marks(2000, 65_000)
    assert small["start"] == 60 and small["path"] == 2
    for key in ("start", "goal", "robot", "path", "vertex"):
        assert big[key] < small[key] / 4, key
