"""jaxmrta.semantics: the collision semantics parsed once, its names kept as the contract, and
what differs between "vanish" and "stay" (where a robot is, whether it parks, the horizon)."""

import argparse
import json
import pickle
import random

import pytest

import jaxmrta
from jaxmrta import reference
from jaxmrta.constants import NO_VERTEX
from jaxmrta.errors import JaxmrtaError, SemanticsError
from jaxmrta.semantics import SEMANTICS, Semantics

NAMES = ("vanish", "stay")


def test_the_names_are_the_contract():
    assert SEMANTICS == NAMES and jaxmrta.SEMANTICS == NAMES
    assert jaxmrta.Semantics is Semantics
    assert [s.value for s in Semantics] == list(NAMES)
    for name in NAMES:
        s = Semantics.parse(name)
        assert isinstance(s, Semantics) and isinstance(s, str)
        assert s == name and str(s) == name and f"{s}" == name and repr(s) == repr(name)
        assert hash(s) == hash(name) and {name: 1}[s] == 1
        assert json.dumps({"semantics": s}, sort_keys=True) == json.dumps({"semantics": name})
        assert pickle.loads(pickle.dumps(s)) is s


def test_parse_returns_the_member_and_refuses_anything_else_in_one_line():
    assert Semantics.parse("vanish") is Semantics.VANISH
    assert Semantics.parse("stay") is Semantics.STAY
    assert Semantics.parse(Semantics.STAY) is Semantics.STAY
    for bad in ("Stay", "STAY", " stay", "", "parked", None, 1, ["stay"], b"stay"):
        with pytest.raises(SemanticsError) as e:
            Semantics.parse(bad)
        assert str(e.value) == f"unknown semantics {bad!r}: use 'vanish' or 'stay'"
        assert isinstance(e.value, JaxmrtaError) and isinstance(e.value, ValueError)


def test_parks_only_under_stay():
    assert Semantics.STAY.parks and not Semantics.VANISH.parks


@pytest.mark.parametrize("name", NAMES)
def test_position_against_the_oracles_padding(name):
    """Where a robot is at t: its path, then its goal ("stay") or nowhere ("vanish")."""
    s = Semantics.parse(name)
    rng = random.Random(7)
    for _ in range(50):
        path = [rng.randrange(9) for _ in range(rng.randint(1, 6))]
        for t in range(10):
            expected = path[t] if t < len(path) else (path[-1] if name == "stay" else NO_VERTEX)
            assert s.position(path, t) == expected
        assert s.position(tuple(path), 0) == path[0]
    assert s.position([], 0) == s.position((), 3) == NO_VERTEX


@pytest.mark.parametrize("name", NAMES)
def test_horizon_is_the_times_algorithm_1_compares(name):
    """Two trajectories collide by Definition 1 exactly when they do within the horizon: the
    oracle's verdict on the paths cut (vanish) or padded (stay) to it."""
    s = Semantics.parse(name)
    assert s.horizon(3, 5) == s.horizon(5, 3) == (5 if name == "stay" else 3)
    rng = random.Random(3)
    for _ in range(300):
        p, q = ([rng.randrange(5) for _ in range(rng.randint(1, 6))] for _ in range(2))
        H = s.horizon(len(p), len(q))
        at_p = [s.position(p, t) for t in range(H)]
        at_q = [s.position(q, t) for t in range(H)]
        meet = any(a == b != NO_VERTEX for a, b in zip(at_p, at_q, strict=True))
        swap = any(at_p[t] == at_q[t + 1] and at_p[t + 1] == at_q[t] and at_p[t] != at_p[t + 1]
                   for t in range(H - 1))
        assert (meet or swap) == reference.collide(p, q, name), (p, q, name)


def test_the_library_and_the_options_hold_the_member():
    from jaxmrta.decentral.options import DecentralOptions
    from jaxmrta.inputs.roadmap import grid
    from jaxmrta.study.config import config_from_dict

    assert DecentralOptions(rcom=2.0, semantics="stay").semantics is Semantics.STAY
    assert DecentralOptions(rcom=2.0).semantics is Semantics.VANISH
    with pytest.raises(SemanticsError):
        DecentralOptions(rcom=2.0, semantics="parked")
    inst = jaxmrta.make_instance(grid(3, 3), [0, 8], [2, 6])
    plan = jaxmrta.solve(inst, "mdta", semantics="stay")
    assert plan.semantics == "stay" and plan.to_json()["semantics"] == "stay"
    assert type(json.loads(json.dumps(plan.to_json()))["semantics"]) is str
    with pytest.raises(SemanticsError, match=r"^unknown semantics 'parked': use 'vanish' or 'stay'$"):
        jaxmrta.solve(inst, "mdta", semantics="parked")
    config = config_from_dict({"name": "s", "trials": 1, "roadmaps": ["grid:4x4"], "robots": [2],
                           "methods": ["mdta"], "semantics": "stay"})
    assert config.semantics is Semantics.STAY


def test_the_command_line_option_parses_and_refuses_as_argparse_does():
    from jaxmrta.cli.common import add_semantics

    parser = argparse.ArgumentParser(prog="p", exit_on_error=False)
    add_semantics(parser)
    assert parser.parse_args([]).semantics is Semantics.VANISH
    assert parser.parse_args(["--semantics", "stay"]).semantics is Semantics.STAY
    with pytest.raises(argparse.ArgumentError, match=r"invalid choice: 'parked' \(choose from "
                                                     r"'?vanish'?, '?stay'?\)"):
        parser.parse_args(["--semantics", "parked"])
    quiet = argparse.ArgumentParser(prog="p")
    add_semantics(quiet, default=None)
    assert quiet.parse_args([]).semantics is None


def test_the_kernels_branch_when_traced_and_compile_once_for_a_name_and_its_member():
    """``evaluate`` parses: a name and its member run one compiled program; the jitted kernel
    itself takes either and branches on ``parks`` when traced."""
    import jax.numpy as jnp
    import numpy as np

    from jaxmrta.evaluation import evaluate
    from jaxmrta.inputs.roadmap import grid
    from jaxmrta.kernels import batch, evaluate_deployment, roadmap_tables

    rm = grid(3, 4)
    tables = roadmap_tables(rm)
    starts, goals = jnp.array([1, 0], jnp.int32), jnp.array([2, 3], jnp.int32)
    bits = {}
    for name in NAMES:
        evaluate(rm, [1, 0], [2, 3], name)
        size = batch.evaluate_one._cache_size()
        for again in (name, Semantics.parse(name), name):
            host = evaluate(rm, [1, 0], [2, 3], again)
            assert batch.evaluate_one._cache_size() == size
        by_name = evaluate_deployment(tables, starts, goals, semantics=name)
        by_member = evaluate_deployment(tables, starts, goals, semantics=Semantics.parse(name))
        assert np.array_equal(by_name.bits, by_member.bits)
        assert np.array_equal(np.asarray(by_name.bits), host.bits)
        bits[name] = host.bits
    # the branch taken differs: robot 0 (vertex 1) parks on goal 0 (vertex 2) at t = 1 under
    # "stay", where robot 1's trajectory 0-1-2-3 to goal 1 passes at t = 2
    assert not np.array_equal(bits["vanish"], bits["stay"])
