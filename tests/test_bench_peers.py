"""experiments/bench_peers.py without tswap: its own map reading, instance writers, log reader
and bounds, against jaxmrta's readers, bench_scale's draw and brute force."""

import importlib.util
import itertools
import pathlib

import numpy as np
import pytest

from jaxmrta import read_scenario
from jaxmrta.inputs.gridmap import from_movingai

EXPERIMENTS = pathlib.Path(__file__).resolve().parents[1] / "experiments"
MAP = EXPERIMENTS / "maps" / "random-32-32-10.map"


def _load(name):
    spec = importlib.util.spec_from_file_location(name, EXPERIMENTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


bp = _load("bench_peers")


def test_grid_graph_is_jaxmrtas_roadmap():
    graph, cells, index = bp.grid_graph(bp.read_map(str(MAP)))
    R = from_movingai(MAP)
    assert np.array_equal(cells, np.asarray(R.coords).astype(int))
    ours = {tuple(sorted(e)) for e in zip(*graph.nonzero(), strict=True)}
    assert ours == {tuple(sorted(e)) for e in np.asarray(R.edges).tolist()}
    assert index[cells[7][1], cells[7][0]] == 7


def test_random_draw_and_scen_round_trip(tmp_path):
    free = bp.read_map(str(MAP))
    graph, cells, index = bp.grid_graph(free)
    starts, goals = bp.random_cells(graph, 60, seed=3)
    assert len(set(starts)) == len(set(goals)) == 60
    scale = _load("bench_scale")
    assert scale.random_agents(from_movingai(MAP), 60, seed=3) == (starts.tolist(), goals.tolist())
    scen = tmp_path / "x.scen"
    bp.write_scen(str(scen), str(MAP), free, cells, starts, goals, [0] * 60)
    s, g = read_scenario(scen, from_movingai(MAP), 60)
    assert s.tolist() == starts.tolist() and g.tolist() == goals.tolist()
    s2, g2 = bp.read_scen(str(scen), index, 40)
    assert s2.tolist() == starts[:40].tolist() and g2.tolist() == goals[:40].tolist()


def test_tswap_instance_text(tmp_path):
    free = bp.read_map(str(MAP))
    graph, cells, index = bp.grid_graph(free)
    starts, goals = bp.random_cells(graph, 5, seed=0)
    path = tmp_path / "t.txt"
    bp.write_tswap_instance(str(path), str(MAP), cells, starts, goals, timeout=2.5)
    lines = path.read_text().splitlines()
    assert lines[:2] == [f"map_file={MAP}", "agents=5"] and "max_comp_time=2500" in lines
    agents = [[int(c) for c in ln.split(",")] for ln in lines if ln[0].isdigit()]
    assert [index[y, x] for x, y, _, _ in agents] == starts.tolist()
    assert [index[y, x] for _, _, x, y in agents] == goals.tolist()


def test_read_tswap_log_and_arrivals():
    text = ("agents=2\nsolver=TSWAP\nsolved=1\ncomp_time=12\ninternal_info=\n"
            "elapsed_assignment:3\nstarts=(0,0),(2,0),\ngoals=(2,1),(0,1),\nsolution=\n"
            "0:(0,0),(2,0),\n1:(0,1),(2,0),\n2:(0,1),(2,1),\n3:(0,1),(2,1),\n")
    solved, ms, paths = bp.read_tswap_log(text)
    assert (solved, ms) == (True, 12)
    assert paths == [[("0", "0"), ("0", "1"), ("0", "1"), ("0", "1")],
                     [("2", "0"), ("2", "0"), ("2", "1"), ("2", "1")]]
    assert bp.arrivals(paths) == [1, 2]
    assert bp.arrivals([[4]]) == [0]
    assert bp.read_tswap_log(text.replace("solved=1", "solved=0"))[0] is False


@pytest.mark.parametrize("seed", range(12))
def test_bounds_against_brute_force(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 7))
    D = rng.integers(0, 9, size=(n, n)).astype(np.int32)
    lb, b, phi = bp.bounds(D)
    perms = list(itertools.permutations(range(n)))
    assert lb == min(sum(D[i, p[i]] for i in range(n)) for p in perms)
    assert b == min(max(D[i, p[i]] for i in range(n)) for p in perms)
    assert sorted(phi) == list(range(n)) and sum(D[i, phi[i]] for i in range(n)) == lb


def test_distances_by_batches_match_one_search():
    from scipy.sparse.csgraph import shortest_path

    graph, _, _ = bp.grid_graph(bp.read_map(str(MAP)))
    starts, goals = bp.random_cells(graph, 300, seed=1)
    D = bp.distances(graph, starts, goals)
    full = shortest_path(graph, unweighted=True, indices=goals)[:, starts].T
    assert D.dtype == np.int32 and np.array_equal(D, full.astype(np.int32))
