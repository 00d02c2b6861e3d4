"""Decentralized planning (Chapter 5): neighbourhoods within ``R_com``, CBAA coordination,
and per-step local graph modification (Algorithms 5, 6, 7).

Layout: :mod:`.comm` (neighbourhoods, the radius guarantee, the message rule), :mod:`.cbaa`
(Algorithms 10, 11), :mod:`.consensus` (Algorithm 11 for every robot at once: offers, or bid
by bid), :mod:`.bids` (the bids 5.3-5.7), :mod:`.pairwise` (Algorithm 7, pure logic on two
robots), :mod:`.execution` (Algorithms 5, 6), :mod:`.handover` (TSWAP), :mod:`.meeting` (one
meeting of Algorithm 5 and Algorithm 6), :mod:`.loss` (lost messages), :mod:`.relay` (the
relay of plans beyond ``R_com``), :mod:`.planning` (the robots' own distances and
trajectories, and what each pays for them) and :mod:`.methods` (the methods of Figure 5.1).
The candidate trajectories the methods read come from a
:class:`~jaxmrta.source.TrajectorySource`.

The methods ``"dec-mdta+gm"``, ``"dec-mcta+gm"`` and ``"dec-random+gm"`` are
:func:`solve_decentralized` with ``initial`` ``"mdta"``, ``"mcta"`` and ``"random"``.  Two
options go beyond the thesis (:class:`DecentralOptions`): ``assignment="auction"`` (a
distributed auction instead of CBAA's greedy consensus) and ``resolution="swap"`` (improving
goal exchanges and pair-chosen waits beside Algorithm 7) or ``resolution="local"`` (only what
collides in the coming move is resolved, by the cheapest of a goal exchange, the pair's
waits, Algorithm 7 or a hold; the rest is deferred) or ``resolution="relay"`` (``"local"``
with each moving robot's plan relayed a few hops, so that the robots parked on it are sent
on early, :mod:`.relay`); ``bid="conditional"`` (decentralized MCTA's expected collisions
given the goals the neighbours hold, :func:`.bids.conditional_bids`); ``loss=p`` (each send
lost with probability ``p``, :mod:`.loss`); the defaults are the thesis's.
"""

from ..errors import DisconnectedError as DisconnectedError
from ..errors import RcomError as RcomError
from .bids import conditional_bids as conditional_bids
from .bids import default_w2 as default_w2
from .bids import expected_collisions as expected_collisions
from .bids import local_conflict_rows as local_conflict_rows
from .bids import mcta_bids as mcta_bids
from .bids import mdta_bids as mdta_bids
from .cbaa import CBAAResult as CBAAResult
from .cbaa import diameter as diameter
from .cbaa import random_assignment as random_assignment
from .cbaa import run_auction as run_auction
from .cbaa import run_cbaa as run_cbaa
from .comm import CARRIED as CARRIED
from .comm import MESSAGE_KINDS as MESSAGE_KINDS
from .comm import MessageCounter as MessageCounter
from .comm import check_connected as check_connected
from .comm import check_connected_at as check_connected_at
from .comm import check_rcom as check_rcom
from .comm import components as components
from .comm import links as links
from .comm import links_over_time as links_over_time
from .comm import neighbourhoods as neighbourhoods
from .comm import required_rcom as required_rcom
from .execution import Execution as Execution
from .execution import simulate as simulate
from .loss import Channel as Channel
from .options import DecentralOptions as DecentralOptions
from .pairwise import modify_pair as modify_pair
from .planning import OwnPlanning as OwnPlanning
from .planning import PlanningCharges as PlanningCharges
