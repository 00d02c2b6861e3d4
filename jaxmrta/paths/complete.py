"""Completion to a collision-free plan with waits: space-time repair, prioritized planning,
TSWAP and large-neighbourhood search, for the methods that allow waits.

Three layers, each used when the one before cannot finish:

1. **Graph modification with waits** (:func:`jaxmrta.paths.modify.modify_graphs` with
   ``options = TABLE_4_1 + WAIT_OPTIONS``; methods ``"mdta+gm"`` and ``"mcta+gm"`` with
   ``allow_wait=True``): Algorithm 3's loop with the six options of Table 4.1 and the two
   wait options 7 and 8 (robot ``i`` or ``k`` waits one step before ``p_col``).

2. **Space-time repair** (:func:`repair`): when no option resolves a collision, or the bound is
   reached, the robots involved in a remaining collision are released and replanned one by one
   with :func:`jaxmrta.paths.spacetime.plan_path` (A* on (vertex, time) with waits) against every
   other robot's fixed trajectory (the first step of :func:`plan_complete`).

3. **The complete fallback** (:func:`plan_complete`): a space-time repair of given
   trajectories if any; else prioritized planning in space-time from the assignment, with
   restarts that move a failing robot to the front of the order; and if that fails, TSWAP
   (:func:`tswap`), target swapping for unlabeled path finding (Okumura and Défago, "Solving
   simultaneously target assignment and path planning efficiently with time-independent
   execution", ICAPS 2022 / AIJ 2023).  Whichever succeeds, a seeded
   large-neighbourhood search (:func:`improve`, with goal exchanges inside each group) then
   lowers the sum of costs, never raising it and never introducing a collision: a fixed
   number of seeded iterations, then on while it keeps improving, within a time budget.

Why the fallback is complete (``"stay"``, connected roadmap, distinct starts and goals): TSWAP
is, by Okumura and Défago's argument (:mod:`jaxmrta.paths.tswap` gives it for these rules);
:func:`tswap` still bounds the steps and :func:`plan_complete` then says so in the plan's
status (never observed in the tests).  A plan collision-free under ``"stay"`` is
collision-free under ``"vanish"``, so the fallback serves both semantics.

The method ``"mdta+st"`` is layer 3 alone from the MDTA assignment and its canonical
trajectories (``allow_wait`` implied): a space-time planner without graph modification,
complete under ``"stay"`` (``experiments/BENCHMARKS.md``, "Waiting", compares it with the
``+gm`` methods).  Host code only: no JAX.

This module is the layer's entry point; the planners live in :mod:`~jaxmrta.paths.fallback`
(:func:`repair`, :func:`plan_complete`), :mod:`~jaxmrta.paths.prioritized` (prioritized
planning, its order, :func:`untangle`), :mod:`~jaxmrta.paths.tswap`, :mod:`~jaxmrta.paths.lns`
(:func:`improve`) and :mod:`~jaxmrta.paths.fields` (neighbour lists,
canonical paths).
"""

from .fallback import Completion as Completion
from .fallback import colliding as colliding
from .fallback import plan_complete as plan_complete
from .fallback import repair as repair
from .fields import neighbour_lists as neighbour_lists
from .lns import improve as improve
from .prioritized import prioritized as prioritized
from .prioritized import untangle as untangle
from .tswap import tswap as tswap
