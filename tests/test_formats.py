"""The MAPF tools' formats: solution text, .map export, plan rows."""

import pytest

from jaxmrta.errors import PlanError, RoadmapError
from jaxmrta.inputs import formats, gridmap
from jaxmrta.inputs import roadmap as rm


def test_solution_text_round_trip_and_header():
    R = rm.grid(3, 4)
    paths = [[0, 1, 2], [5, 5, 6, 10]]  # a wait, then unequal lengths
    text = formats.write_solution(paths, R)
    assert text.splitlines()[0] == "0:(0,0),(1,1),"
    assert text.splitlines()[3] == "3:(2,0),(2,2),"
    back = formats.read_solution("agents=2\nsolver=lacam\nsolution=\n" + text, R)
    assert back == [[0, 1, 2, 2], [5, 5, 6, 10]]


def test_solution_text_errors():
    R = rm.grid(2, 2)
    with pytest.raises(PlanError, match="no 't:"):
        formats.read_solution("agents=2\n\n", R)
    # a line that is neither a time step nor a header names its line
    with pytest.raises(PlanError, match="line 1: expected a time step"):
        formats.read_solution("hello\n", R)
    with pytest.raises(PlanError, match="line 3: expected a time step .* got 'hello world'"):
        formats.read_solution("0:(0,0),\n1:(1,0),\nhello world\n", R)
    with pytest.raises(PlanError, match="line 1: time step -1 where 0"):
        formats.read_solution("-1:(0,0),\n0:(0,0),\n", R)
    with pytest.raises(PlanError, match=r"line 1: expected the agents' cells"):
        formats.read_solution("0:((0,0)),(1,1),\n", R)
    with pytest.raises(PlanError, match="line 2: cell: an integer of 5000 digits"):
        formats.read_solution("0:(0,0),\n1:(" + "1" * 5000 + ",0),\n", R)
    with pytest.raises(PlanError, match="line 2: time step 2"):
        formats.read_solution("0:(0,0),\n2:(1,0),\n", R)
    with pytest.raises(PlanError, match=r"cell \(5,0\)"):
        formats.read_solution("0:(5,0),\n", R)
    with pytest.raises(PlanError, match="1 agents where line 1 has 2"):
        formats.read_solution("0:(0,0),(1,1),\n1:(0,1),\n", R)


def test_movingai_map_round_trip(tmp_path):
    text = "type octile\nheight 3\nwidth 4\nmap\n..@.\n....\n@...\n"
    (tmp_path / "a.map").write_text(text)
    R = gridmap.from_movingai(tmp_path / "a.map")
    assert formats.write_movingai_map(R) == text
    (tmp_path / "b.map").write_text(formats.write_movingai_map(rm.grid(2, 3)))
    assert gridmap.from_movingai(tmp_path / "b.map") == rm.grid(2, 3)


def test_not_a_grid_is_refused():
    with pytest.raises(RoadmapError, match="not grid cells"):
        formats.write_movingai_map(rm.hexagonal(3, 3))
    line = rm.from_edges(3, [(0, 1), (1, 2), (0, 2)], [[0, 0], [1, 0], [2, 0]])
    with pytest.raises(RoadmapError, match="not the 4-connected grid"):
        formats.write_movingai_map(line)


def test_plan_rows():
    R = rm.grid(2, 2)
    assert formats.plan_rows([[0, 1], [3]], R) == [(0, 0, 0, 0.0, 0.0), (0, 1, 1, 1.0, 0.0),
                                                   (1, 0, 3, 1.0, 1.0)]


def test_solution_text_in_tswap_layout():
    """Kei18/tswap's result file: a key=value header, ``internal_info`` lines, the instance's
    ``starts=`` and ``goals=`` cells, then the solution; robots end on any goal (unlabelled),
    so ``check_plan`` reads the assignment from the final cells."""
    from jaxmrta import check_plan, make_instance

    R = rm.grid(2, 3)
    inst = make_instance(R, [0, 2], [5, 3])
    head = ("instance=inst.txt\nagents=2\nmap_file=/tmp/g.map\nsolver=TSWAP\nsolved=1\nsoc=2\n"
            "makespan=1\ncomp_time=0\ninternal_info=\nelapsed_assignment:0\n"
            "estimated_makespan:1\nstarts=(0,0),(2,0),\ngoals=(2,1),(0,1),\nsolution=\n")
    paths = formats.read_solution(head + "0:(0,0),(2,0),\n1:(0,1),(2,1),\n", R)
    assert paths == [[0, 3], [2, 5]]
    assert check_plan(inst, {"paths": paths}) == (True, "")
    crossing = formats.read_solution(head + "0:(0,0),(2,0),\n1:(1,0),(1,0),\n", R)
    assert crossing == [[0, 1], [2, 1]]
    assert not check_plan(inst, {"paths": crossing})[0]
