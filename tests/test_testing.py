"""The conformance kit (jaxmrta.testing) over every registered method, and the kit itself:
it must catch a method that breaks a contract."""

import dataclasses

import pytest

from jaxmrta.errors import SolverError
from jaxmrta.methods.registry import METHODS, register_method, solve
from jaxmrta.testing import check_method, small_instance, star_instance


@pytest.mark.slow
@pytest.mark.parametrize("name", list(METHODS))
def test_every_registered_method_conforms(name):
    assert check_method(name) >= 2 * 5 * 3  # both semantics, five instances, three runs


def test_the_kit_refuses_an_unknown_method():
    with pytest.raises(SolverError, match="unknown method"):
        check_method("no-such-method")


def _register(name, fn, **kw):
    register_method(name, fn, needs="trajectories", **kw)


def test_the_kit_catches_a_status_that_lies():
    def lying(instance, evaluation, options):  # MDTA's plan, always declared "ok"
        plan = solve(instance, "mdta", evaluation=evaluation, semantics=options["semantics"])
        return dataclasses.replace(plan, method="liar", status="ok", reason="")

    _register("liar", lying)
    try:
        with pytest.raises(AssertionError, match="status ok but check_plan"):
            check_method("liar")
    finally:
        del METHODS["liar"]


def test_the_kit_catches_a_plan_under_another_name():
    def renamed(instance, evaluation, options):
        return solve(instance, "mdta", evaluation=evaluation, semantics=options["semantics"])

    _register("renamed", renamed)
    try:
        with pytest.raises(AssertionError, match="named 'mdta'"):
            check_method("renamed")
    finally:
        del METHODS["renamed"]


def test_kit_instances_are_seeded_and_small():
    assert small_instance(3).starts.tolist() == small_instance(3).starts.tolist()
    assert all(small_instance(s).n_robots <= 3 for s in range(8))
    plan = solve(star_instance(), "mdta+gm")
    assert plan.status == "no_collision_free_plan"  # the star needs waits
