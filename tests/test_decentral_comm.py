"""Neighbourhoods, the R_com guarantee, message counters."""

import math

import numpy as np
import pytest

from jaxmrta import JaxmrtaError, grid, hexagonal
from jaxmrta.decentral import (
    CARRIED,
    MESSAGE_KINDS,
    MessageCounter,
    RcomError,
    check_rcom,
    components,
    links_over_time,
    neighbourhoods,
    required_rcom,
)
from jaxmrta.errors import SolverError
from jaxmrta.inputs.roadmap import from_edges


def test_required_rcom_unit_grid_is_two():
    assert required_rcom(grid(4, 5)) == pytest.approx(2.0)
    assert required_rcom(grid(1, 1)) == 0.0


def test_required_rcom_hexagonal_unit_edges():
    # Two hops on a unit hexagonal lattice span at most sqrt(3) (120 degree angle).
    assert required_rcom(hexagonal(2, 2)) == pytest.approx(math.sqrt(3), rel=1e-5)


def test_required_rcom_long_edges():
    line = from_edges(3, [(0, 1), (1, 2)], coords=[[0, 0], [3, 0], [4, 0]])
    assert required_rcom(line) == pytest.approx(4.0)


def test_check_rcom_refuses_below_two_unless_unsafe():
    r = grid(3, 3)
    assert check_rcom(r, 2) == pytest.approx(2.0)
    assert check_rcom(r, 7.5) == pytest.approx(2.0)
    with pytest.raises(RcomError, match="below 2.*unsafe_rcom=True") as info:
        check_rcom(r, 1.5)
    assert isinstance(info.value, JaxmrtaError)
    assert check_rcom(r, 1.5, unsafe_rcom=True) == pytest.approx(2.0)
    for bad in (0, -1, float("nan"), float("inf"), "2", True):
        with pytest.raises(RcomError):
            check_rcom(r, bad, unsafe_rcom=True)


def test_neighbourhoods_brute_force():
    rng = np.random.default_rng(3)
    r = grid(6, 6)
    coords = r.coords.astype(float)
    for _ in range(20):
        N = int(rng.integers(1, 12))
        pos = rng.choice(36, size=N, replace=False)
        present = rng.random(N) < 0.8
        rcom = float(rng.choice([1.0, 2.0, 2.5, 3.0, 10.0]))
        nbrs = neighbourhoods(r.coords, pos, present, rcom)
        for i in range(N):
            expect = {k for k in range(N) if k != i and present[i] and present[k]
                      and np.linalg.norm(coords[pos[i]] - coords[pos[k]]) <= rcom}
            assert nbrs[i] == expect
        assert all(i in nbrs[k] for i in range(N) for k in nbrs[i])


def test_radius_exactly_on_a_vertex_counts():
    r = hexagonal(2, 2)
    need = required_rcom(r)
    us = [u for u in range(r.n_vertices)]
    coords = r.coords.astype(float)
    u, v = max(((a, b) for a in us for b in us if a < b),
               key=lambda p: -abs(np.linalg.norm(coords[p[0]] - coords[p[1]]) - need))
    assert neighbourhoods(r.coords, [u, v], [True, True], need)[0] == {1}


def test_components():
    assert components([{1}, {0}, set(), {4}, {3}]) == [[0, 1], [2], [3, 4]]


def test_links_over_time_vanish_and_stay():
    r = grid(1, 5)  # a line 0 - 1 - 2 - 3 - 4
    paths = [[0, 1, 2], [4, 3]]
    assert links_over_time(r, paths, 2.0, "vanish") == [[], [(0, 1)], []]
    assert links_over_time(r, paths, 2.0, "stay") == [[], [(0, 1)], [(0, 1)]]


def test_message_counter():
    c = MessageCounter()
    c.send("cbaa_bid", 3)
    c.send("graph_send")
    assert c.total == 4
    c.send("cbaa_winner", 3)  # carried by the cbaa_bid messages: parts, not messages
    c.send("wait_send")  # carried by the graph_send message
    assert c.total == 4 and sum(c.as_dict().values()) == 8
    assert set(CARRIED) <= set(MESSAGE_KINDS) and set(CARRIED.values()) <= set(MESSAGE_KINDS)
    assert list(c.as_dict()) == list(MESSAGE_KINDS)
    assert c.as_dict()["cbaa_bid"] == 3
    with pytest.raises(SolverError):
        c.send("gossip")
