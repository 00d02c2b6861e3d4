"""CPU task assignment (no JAX): MDTA (Hungarian), MCTA on HiGHS, brute force (Algorithm 2)."""

from .hungarian import conflicting_pairs as conflicting_pairs
from .hungarian import count_conflicts as count_conflicts
from .hungarian import solve_mdta as solve_mdta
from .hungarian import total_distance as total_distance
from .mcta import DEFAULT_FORMULATION as DEFAULT_FORMULATION
from .mcta import FORMULATIONS as FORMULATIONS
from .mcta import MctaResult as MctaResult
from .mcta import solve_mcta as solve_mcta
