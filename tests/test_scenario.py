"""MovingAI scenarios and cell lists (jaxmrta.inputs.scenario, gridmap.GridMap): the shipped
random-32-32-10 scenario against a direct parse of the files, and every error case."""

import pathlib

import numpy as np
import pytest

import jaxmrta
from jaxmrta.errors import InstanceError, RoadmapError
from jaxmrta.inputs.gridmap import GridMap, read_movingai
from jaxmrta.inputs.roadmap import grid, hexagonal
from jaxmrta.inputs.scenario import parse_cells, read_scenario

MAPS = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "maps"
MAP = MAPS / "random-32-32-10.map"
SCEN = MAPS / "random-32-32-10-random-1.scen"


def direct_parse():
    """The map's free cells and the scenario's agents, read independently of the package:
    ``free[(x, y)]`` is True for a passable cell; agents are ``(sx, sy, gx, gy)``."""
    lines = MAP.read_text().splitlines()
    body = lines[lines.index("map") + 1:]
    free = {(x, y): ch in ".GS" for y, row in enumerate(body) for x, ch in enumerate(row)}
    agents = []
    for line in SCEN.read_text().splitlines()[1:]:
        f = line.split("\t")
        agents.append((int(f[4]), int(f[5]), int(f[6]), int(f[7])))
    return free, agents


@pytest.mark.parametrize("n", [10, 100, None])
def test_scenario_cells_match_the_files(n):
    free, agents = direct_parse()
    cells = read_movingai(MAP)
    starts, goals = read_scenario(SCEN, cells, n)
    taken = agents if n is None else agents[:n]
    assert len(starts) == len(goals) == len(taken)
    assert starts.dtype == goals.dtype == np.int32
    coords = np.asarray(cells.roadmap.coords)
    for i, (sx, sy, gx, gy) in enumerate(taken):
        assert free[(sx, sy)] and free[(gx, gy)]
        assert tuple(coords[starts[i]]) == (sx, sy) and tuple(coords[goals[i]]) == (gx, gy)
        assert cells.cell(int(starts[i])) == (sx, sy)
        assert cells.vertex_at(gx, gy) == goals[i]
    if n is None:
        assert len(taken) == 461


def test_scenario_instance_is_valid_and_plannable():
    cells = read_movingai(MAP)
    starts, goals = read_scenario(SCEN, cells, 20)
    inst = jaxmrta.make_instance(cells.roadmap, starts, goals)
    assert inst.n_robots == 20


def test_grid_map_tables():
    free, _ = direct_parse()
    cells = read_movingai(MAP)
    assert (cells.width, cells.height) == (32, 32)
    assert cells.roadmap.n_vertices == sum(free.values()) == 922
    for (x, y), ok in free.items():
        v = int(cells.vertex[y, x])
        assert (v >= 0) == ok
        if ok:
            assert cells.cell(v) == (x, y)
    g = GridMap.from_roadmap(grid(3, 5))
    assert (g.width, g.height) == (5, 3) and g.vertex_at(4, 2) == 14
    assert jaxmrta.from_movingai(MAP) == cells.roadmap
    with pytest.raises(RoadmapError, match="not grid cells"):
        GridMap.from_roadmap(hexagonal(2, 2))


def write_scen(tmp_path, lines, header="version 1"):
    path = tmp_path / "s.scen"
    path.write_text("\n".join([header, *lines]) + "\n")
    return path


def line(sx, sy, gx, gy, w=32, h=32):
    return "\t".join(map(str, [0, "random-32-32-10.map", w, h, sx, sy, gx, gy, 1.0]))


def blocked_cell():
    free, _ = direct_parse()
    return next(c for c, ok in free.items() if not ok)


@pytest.mark.parametrize(
    "lines, n, needle",
    [
        ([line(11, 6, 7, 18)], 2, "2 agents requested, the scenario has 1"),
        ([line(11, 6, 7, 18, w=64)], 1, ":2: scenario is for a 64x32 map"),
        ([line(11, 6, 40, 18)], 1, ":2: agent 0 goal: cell (40, 18) is outside the 32x32 grid"),
        ([line(11, 6, 7, 18), "3\tmap\t32\t32\t1\t2"], 1, ":3: expected 9 tab-separated fields"),
        ([line(11, 6, 7, 18), line("a", 6, 7, 18)], 1, ":3: width, height and the cells must be integers"),
        ([line(11, 6, 7, 18)], 0, "positive integer"),
    ],
)
def test_scenario_errors(tmp_path, lines, n, needle):
    with pytest.raises(InstanceError, match=None) as err:
        read_scenario(write_scen(tmp_path, lines), read_movingai(MAP), n)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_scenario_blocked_cell_and_header(tmp_path):
    x, y = blocked_cell()
    with pytest.raises(InstanceError, match=rf":3: agent 1 start: cell \({x}, {y}\) is blocked"):
        read_scenario(write_scen(tmp_path, [line(11, 6, 7, 18), line(x, y, 7, 18)]), read_movingai(MAP), 2)
    with pytest.raises(InstanceError, match="first line must be 'version 1'"):
        read_scenario(write_scen(tmp_path, [line(11, 6, 7, 18)], header="bogus"), read_movingai(MAP), 1)
    with pytest.raises(InstanceError, match="cannot read scenario"):
        read_scenario(tmp_path / "missing.scen", read_movingai(MAP), 1)


def test_parse_cells():
    g = grid(4, 4)
    assert parse_cells("0,0; 3,1;", g).tolist() == [0, 7]
    with pytest.raises(InstanceError, match="start 1: cell \\(4, 0\\) is outside the 4x4 grid"):
        parse_cells("0,0;4,0", g, "start")
    with pytest.raises(InstanceError, match="goal 0: expected a cell"):
        parse_cells("1;2", g, "goal")
    with pytest.raises(InstanceError, match="no start cells"):
        parse_cells("", g, "start")
    x, y = blocked_cell()
    with pytest.raises(InstanceError, match=f"cell \\({x}, {y}\\) is blocked"):
        parse_cells(f"{x},{y}", read_movingai(MAP))


def test_far_apart_integer_coordinates_are_not_cells():
    from jaxmrta.inputs.roadmap import from_edges

    far = from_edges(2, [(0, 1)], [[0, 0], [100_000, 100_000]])
    with pytest.raises(RoadmapError, match="spread over a 100001x100001 grid"):
        GridMap.from_roadmap(far)
