import json

import jax
import numpy as np
import pytest

from jaxmrta.errors import InstanceError
from jaxmrta.evaluation import sample_deployments
from jaxmrta.inputs import instance as inst
from jaxmrta.inputs import roadmap as rm


def test_round_trip(tmp_path):
    I = inst.make_instance(rm.grid(3, 3), [0, 1], [7, 8])
    path = tmp_path / "i.json"
    inst.save_instance(I, path)
    J = inst.load_instance(path)
    assert J.roadmap == I.roadmap
    assert J.starts.tolist() == [0, 1] and J.goals.tolist() == [7, 8]
    assert set(json.loads(path.read_text())) == {"roadmap", "starts", "goals"}


@pytest.mark.parametrize(
    "starts, goals, message",
    [
        ([0, 9], [7, 8], "robot 1 is at vertex 9, out of range"),
        ([0, 1], [7, -1], "goal 1 is at vertex -1"),
        ([0, 0], [7, 8], "robots 0 and 1 are both at vertex 0"),
        ([0, 1], [8, 8], "goals 0 and 1 are both at vertex 8"),
        ([0, 1], [8], "as many goals as robots"),
        ([], [], "no robot"),
        ([0, 1.5], [7, 8], "robot 1 is not an integer"),
    ],
)
def test_invalid_instances_name_the_culprit(starts, goals, message):
    with pytest.raises(InstanceError, match=message):
        inst.make_instance(rm.grid(3, 3), starts, goals)


def test_disconnected_roadmap_without_finite_assignment():
    R = rm.from_edges(4, [(0, 1), (2, 3)])
    inst.make_instance(R, [0, 2], [1, 3])  # each robot has a goal in its component
    with pytest.raises(InstanceError, match="no assignment has all distances finite"):
        inst.make_instance(R, [0, 1], [2, 3])


def test_malformed_json_is_one_line(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"roadmap": ')
    with pytest.raises(InstanceError, match="malformed JSON") as err:
        inst.load_instance(path)
    assert "\n" not in str(err.value)
    path.write_text('{"roadmap": {"coords": [[0, 0]], "edges": []}, "starts": [0]}')
    with pytest.raises(InstanceError, match="lacks 'goals'"):
        inst.load_instance(path)


@pytest.mark.parametrize("disjoint", [True, False])
def test_sample_deployments_valid_and_chunk_independent(disjoint):
    R = rm.grid(5, 5)
    key = jax.random.key(7)
    s, g = sample_deployments(key, R, 6, 10, disjoint=disjoint)
    assert s.shape == g.shape == (10, 6) and s.dtype == np.int32
    for b in range(10):
        assert len(set(np.asarray(s[b]).tolist())) == 6
        assert len(set(np.asarray(g[b]).tolist())) == 6
        if disjoint:
            assert not set(np.asarray(s[b]).tolist()) & set(np.asarray(g[b]).tolist())
    s2, g2 = sample_deployments(key, R, 6, 3, disjoint=disjoint, first=4)
    np.testing.assert_array_equal(s2, s[4:7])
    np.testing.assert_array_equal(g2, g[4:7])


def test_sampling_stays_in_the_largest_component():
    R = rm.from_edges(7, [(0, 1), (2, 3), (3, 4), (4, 5), (5, 6)])
    s, g = sample_deployments(0, R, 2, 20)
    assert set(np.asarray(s).ravel().tolist()) | set(np.asarray(g).ravel().tolist()) <= {2, 3, 4, 5, 6}
    with pytest.raises(InstanceError, match="largest connected component has 5"):
        sample_deployments(0, R, 3, 1)


def test_make_instance_takes_any_integer_array():
    import jax

    from jaxmrta import grid, make_instance, sample_deployments

    R = grid(4, 4)
    starts, goals = sample_deployments(jax.random.key(3), R, n_robots=5, batch=2)
    inst = make_instance(R, starts[1], goals[1])
    assert inst.starts.tolist() == np.asarray(starts[1]).tolist()
    assert make_instance(R, np.array([0, 1], np.int64), (2, 3)).goals.tolist() == [2, 3]
    with pytest.raises(InstanceError, match="robot 1 is not an integer"):
        make_instance(R, [0, 1.5], [2, 3])
    with pytest.raises(InstanceError, match="flat list"):
        make_instance(R, [[0, 1]], [2, 3])


def test_from_networkx_collapses_a_multigraph():
    import networkx as nx

    from jaxmrta import from_networkx
    from jaxmrta.errors import RoadmapError

    G = nx.MultiGraph([(0, 1), (0, 1), (1, 2)])
    R = from_networkx(G, pos={0: (0, 0), 1: (1, 0), 2: (2, 0)})
    assert R.edges.tolist() == [[0, 1], [1, 2]]
    with pytest.raises(RoadmapError, match="self-loop"):
        from_networkx(nx.MultiGraph([(0, 0)]), pos={0: (0, 0)})
    with pytest.raises(RoadmapError, match="networkx graph"):
        from_networkx([(0, 1)])
