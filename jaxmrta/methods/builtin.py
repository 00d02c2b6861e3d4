"""The built-in methods: each registered name is an alias for a pair of stages
(:mod:`jaxmrta.methods.assignment`, :mod:`jaxmrta.methods.planning`) with its label and
colour.  The names are those of the CLI, the study configs and the stored rows; the module
docstring of :mod:`jaxmrta.methods.registry` describes each."""

from __future__ import annotations

from .assignment import (
    MCTA,
    MDTA,
    BruteForce,
    DecentralMCTA,
    DecentralMDTA,
    RandomTA,
    RelaxedMCTA,
)
from .catalog import register
from .planning import FIELD_PRESET, DecentralExecution, GraphModification, NoPlanning, SpaceTime

register("mdta", MDTA(), NoPlanning(), label="MDTA", colour="#1f77b4")
register("mcta", MCTA(), NoPlanning(), label="MCTA", colour="#9467bd")
register("mdta+gm", MDTA(), GraphModification(), label="MDTA+GM", colour="#ff7f0e")
register("mcta+gm", MCTA(), GraphModification(), label="MCTA+GM", colour="#2ca02c")
register("rmcta", RelaxedMCTA(), NoPlanning())
register("rmcta+gm", RelaxedMCTA(), GraphModification())
register("mdta+st", MDTA(), SpaceTime(), label="MDTA+ST", colour="#17becf")
register("brute-force", BruteForce(), NoPlanning(), label="brute force", colour="#7f7f7f")
register("dec-mdta+gm", DecentralMDTA(), DecentralExecution(), label="dec. MDTA+GM",
         colour="#d62728")
register("dec-mcta+gm", DecentralMCTA(), DecentralExecution(), label="dec. MCTA+GM",
         colour="#8c564b")
register("dec-random+gm", RandomTA(), DecentralExecution(), label="dec. Random TA+GM",
         colour="#e377c2")
register("dec-auction+relay", DecentralMDTA(),
         DecentralExecution(preset=tuple(FIELD_PRESET.items())), label="dec. auction+relay",
         colour="#17becf")
