"""jaxmrta.assign.formulations: the one table of which MCTA formulations are lazy, and both
places that ask it agree with it (the program runs without ``A`` exactly when the
formulation is lazy; the MCTA stage then needs only trajectories)."""

import numpy as np
import pytest

from jaxmrta import make_instance
from jaxmrta.assign import formulations, mcta
from jaxmrta.assign.hungarian import assignment_conflicts
from jaxmrta.errors import SolverError
from jaxmrta.inputs.roadmap import grid
from jaxmrta.methods.assignment import MCTA
from jaxmrta.testing import reference_evaluation


def test_the_table_names_every_formulation_once_and_the_default_is_lazy():
    names = [f.name for f in formulations.TABLE]
    assert len(set(names)) == len(names) and mcta.FORMULATIONS == tuple(names)
    assert formulations.is_lazy(None) and formulations.is_lazy(mcta.DEFAULT_FORMULATION)
    assert {f.name for f in formulations.TABLE if f.lazy} == {"lazy", "lazy-cliques"}
    assert not formulations.is_lazy("no-such-formulation")


@pytest.mark.parametrize("formulation", formulations.FORMULATIONS)
def test_a_formulation_runs_without_the_conflict_graph_exactly_when_it_is_lazy(formulation):
    inst = make_instance(grid(3, 3), [0, 2, 6], [8, 6, 2])
    ev = reference_evaluation(inst)
    A = np.asarray(ev.A, dtype=bool)
    lazy = formulations.is_lazy(formulation)
    assert MCTA().needs({"formulation": formulation}) == ("trajectories" if lazy else
                                                          "conflicts")
    paths = np.asarray(ev.paths) if formulation == "lazy-cliques" else None
    without_A = dict(conflicts=lambda phi: assignment_conflicts(A, phi), paths=paths)
    if lazy:
        r = mcta.solve_mcta(ev.D, formulation=formulation, **without_A)
        assert r.formulation == formulation
        assert r.collisions == mcta.solve_mcta(ev.D, A, formulation="adjacency").collisions
    else:
        with pytest.raises(SolverError, match="needs the conflict graph A"):
            mcta.solve_mcta(ev.D, formulation=formulation, **without_A)
