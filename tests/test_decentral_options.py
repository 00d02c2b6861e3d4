"""decentral/options.py: DecentralOptions defaults to the thesis's Chapter 5, refuses every
inconsistent combination with one line, and is read from options, mappings or attributes."""

import dataclasses
import types

import pytest

from jaxmrta.decentral import options
from jaxmrta.decentral.options import DecentralOptions
from jaxmrta.errors import SolverError


def one_line(err) -> str:
    text = str(err.value)
    assert text and "\n" not in text
    return text


def test_the_defaults_are_the_thesis():
    o = DecentralOptions(rcom=2.0)
    assert (o.semantics, o.allow_wait, o.unsafe_rcom) == ("vanish", False, False)
    assert (o.assignment, o.resolution) == ("cbaa", "thesis")
    assert (o.w1, o.w2, o.max_steps, o.diameter_bound) == (1.0, None, None, None)
    assert not o.local
    assert o.assignment == options.ASSIGNMENTS[0] and o.resolution == options.RESOLUTIONS[0]


def test_options_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        DecentralOptions(rcom=2.0).rcom = 3.0


@pytest.mark.parametrize("assignment", options.ASSIGNMENTS)
@pytest.mark.parametrize("resolution", options.RESOLUTIONS)
def test_every_listed_protocol_is_accepted_where_its_needs_are_met(assignment, resolution):
    o = DecentralOptions(rcom=1.5, semantics="stay", allow_wait=True, assignment=assignment,
                         resolution=resolution)
    assert o.local == (resolution in ("local", "relay"))


@pytest.mark.parametrize("kw, word", [
    (dict(assignment="greedy"), "greedy"),
    (dict(assignment="CBAA"), "CBAA"),
    (dict(resolution="magic"), "magic"),
    (dict(resolution="local"), "allow_wait"),
    (dict(resolution="relay", semantics="stay"), "allow_wait"),
    (dict(resolution="relay", allow_wait=True), "stay"),
    (dict(relay_hops=0), "relay_hops"),
    (dict(relay_hops=-2), "relay_hops"),
    (dict(relay_hops=1.5), "relay_hops"),
    (dict(relay_hops=True), "relay_hops"),
    (dict(relay_hops="2"), "relay_hops"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_inconsistent_options_are_refused_with_one_line(kw, word):
    with pytest.raises(SolverError) as err:
        DecentralOptions(rcom=1.0, **kw)
    assert word in one_line(err)


def test_relay_hops_takes_any_positive_whole_number():
    for hops in (1, 2, 7):
        assert DecentralOptions(rcom=1.0, relay_hops=hops).relay_hops == hops


def test_from_any_returns_options_as_they_are():
    o = DecentralOptions(rcom=2.0, semantics="stay")
    assert options.DecentralOptions.from_any(o) is o


def test_from_any_reads_a_mapping_ignoring_unknown_keys_and_none():
    o = DecentralOptions.from_any({"rcom": 3.0, "semantics": "stay", "w2": None,
                                   "max_iterations": 5, "formulation": "lazy"})
    assert o == DecentralOptions(rcom=3.0, semantics="stay")


def test_from_any_reads_attributes_of_any_object():
    source = types.SimpleNamespace(rcom=2.5, allow_wait=True, resolution="local", w2=None,
                                   time_limit=3.0)
    assert DecentralOptions.from_any(source) == DecentralOptions(
        rcom=2.5, allow_wait=True, resolution="local")


@pytest.mark.parametrize("source", [{}, {"rcom": None, "semantics": "stay"},
                                    types.SimpleNamespace(semantics="stay")])
def test_from_any_needs_a_communication_radius(source):
    with pytest.raises(SolverError) as err:
        DecentralOptions.from_any(source)
    assert "rcom" in one_line(err)


def test_from_any_checks_what_it_reads():
    with pytest.raises(SolverError):
        DecentralOptions.from_any({"rcom": 1.0, "resolution": "local"})  # no allow_wait
