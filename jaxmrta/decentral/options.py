"""The options of the decentralized methods (:class:`DecentralOptions`): the thesis's
Chapter 5 by default, and the protocols beyond it."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

from ..errors import SolverError
from ..semantics import Semantics
from .loss import LOSS_TIMEOUT, check_loss
from .relay import RELAY_HOPS

#: Initial-assignment protocols (:class:`DecentralOptions` ``assignment``).
ASSIGNMENTS: tuple[str, ...] = ("cbaa", "auction")
#: Local resolutions (:class:`DecentralOptions` ``resolution``).
RESOLUTIONS: tuple[str, ...] = ("thesis", "swap", "local", "relay")
#: Bids of decentralized MCTA (:class:`DecentralOptions` ``bid``).
BIDS: tuple[str, ...] = ("thesis", "conditional")


@dataclasses.dataclass(frozen=True)
class DecentralOptions:
    """Options of the decentralized methods.

    Attributes:
      rcom: communication radius ``R_com`` (Euclidean, in coordinate units).
      semantics: the :class:`~jaxmrta.semantics.Semantics` (its name is parsed into it).
      allow_wait: a robot may stay on its vertex for a step, and where graph modification
        gives up the TSWAP handover finishes the run (module docstring).
      unsafe_rcom: run with ``rcom`` below :func:`.comm.required_rcom` (no guarantee;
        realized collisions are then reported in the plan).
      w1, w2: weights of the decentralized MCTA bid (5.6); ``w2=None`` picks
        :func:`.bids.default_w2`.
      max_steps: a cap on the time steps of graph modification; ``None`` is ``10 V``.
        Without ``allow_wait`` the run stops there; with it the fallback takes over.
      diameter_bound: the bound on the communication graph's diameter that the robots share,
        for CBAA's stopping rule (:mod:`.cbaa`); ``None``: the diameter at ``t = 0``.
      assignment: the initial assignment's protocol: ``"cbaa"`` (the thesis's, Appendix
        B.3) or ``"auction"`` (beyond the thesis: the distributed auction of
        :func:`.cbaa.run_auction`, within ``N * auction_epsilon`` of the optimum of the bids).
      auction_epsilon: the auction's bid increment ``epsilon``.
      resolution: how neighbours resolve their plans: ``"thesis"`` (Algorithms 5-7 as
        written) or ``"swap"`` (beyond the thesis: before Algorithm 7 two robots that meet
        exchange goals when that shortens their summed distance on the roadmap,
        :func:`.pairwise.improving_exchange`; where Algorithm 7 gives up, one of the pair
        waits until the other has passed, :func:`.pairwise.pair_waits`) or ``"local"``
        (beyond the thesis, needs ``allow_wait``: only what collides in the coming move is
        resolved now, by the cheapest of an exchange, the pair's waits and Algorithm 7, or a
        hold; the rest is deferred; :mod:`.execution`) or ``"relay"`` (beyond the thesis,
        needs ``allow_wait`` and ``"stay"``: ``"local"``, and every step each moving robot's
        plan is relayed ``relay_hops`` hops over the communication graph, so
        that a robot parked on it is sent on before that robot comes near; :mod:`.relay`).
      relay_hops: the hops of ``"relay"``'s flood (a positive integer).
      balance: beyond the thesis, with ``assignment="auction"``: the auction's bids are
        ``F_ij = D_ij + balance * D_ij^1.5`` (:func:`.bids.balanced_bids`, each robot's own
        row), so that of assignments of about the same total distance it prefers the one with
        the shorter moves; ``0``: the distance bids (5.7).
      balance_exchanges: beyond the thesis, before the first move every pair of neighbours
        exchanges goals when that keeps or lowers the pair's summed distance and lowers its
        summed squared distance (:func:`.pairwise.balancing_exchange`, in
        :func:`.execution.simulate`); needs every message (skipped under loss).
      bid: decentralized MCTA's expected collisions: ``"thesis"`` (eq. 5.3, every neighbour's
        goal uniform, ``p_kh = 1 / (N - 1)``) or ``"conditional"`` (beyond the thesis, its
        Chapter 7: given the goals the neighbours currently hold, updated every round,
        :func:`.bids.conditional_bids`).  Only ``dec-mcta+gm`` takes it (the others refuse another bid).
      loss: the probability that a send is lost (:mod:`.loss`; ``0``: every message
        arrives, the thesis's assumption).
      loss_seed: the seed of the losses' draws.
      loss_timeout: sub-rounds after which an unanswered send of a meeting times out.
    """

    rcom: float
    semantics: Semantics = Semantics.VANISH
    allow_wait: bool = False
    unsafe_rcom: bool = False
    w1: float = 1.0
    w2: float | None = None
    max_steps: int | None = None
    diameter_bound: int | None = None
    assignment: str = "cbaa"
    auction_epsilon: float = 1.0
    resolution: str = "thesis"
    relay_hops: int = RELAY_HOPS
    balance: float = 0.0
    balance_exchanges: bool = False
    bid: str = "thesis"
    loss: float = 0.0
    loss_seed: int = 0
    loss_timeout: int = LOSS_TIMEOUT

    def __post_init__(self) -> None:
        if self.assignment not in ASSIGNMENTS:
            raise SolverError(f"unknown decentralized assignment {self.assignment!r}: use one "
                              f"of {', '.join(ASSIGNMENTS)}")
        if self.resolution not in RESOLUTIONS:
            raise SolverError(f"unknown local resolution {self.resolution!r}: use one of "
                              f"{', '.join(RESOLUTIONS)}")
        if self.local and not self.allow_wait:
            raise SolverError(f"resolution={self.resolution!r} needs allow_wait=True: it "
                              "defers pairs and holds robots with waits")
        if (isinstance(self.relay_hops, bool) or not isinstance(self.relay_hops, int)
                or self.relay_hops < 1):
            raise SolverError(f"relay_hops must be a positive whole number of hops, got "
                              f"{self.relay_hops!r}")
        if (isinstance(self.balance, bool) or not isinstance(self.balance, int | float)
                or not math.isfinite(self.balance) or self.balance < 0):
            raise SolverError(f"balance must be a non-negative number, got {self.balance!r}")
        if self.balance and self.assignment != "auction":
            raise SolverError('balance needs assignment="auction": it shapes the auction\'s bids')
        if self.bid not in BIDS:
            raise SolverError(f"unknown bid {self.bid!r}: use one of {', '.join(BIDS)}")
        if self.bid == "conditional" and self.assignment != "cbaa":
            raise SolverError('bid="conditional" needs assignment="cbaa": the auction\'s '
                              "prices assume bids that do not change")
        check_loss(self.loss, self.loss_timeout)
        if (isinstance(self.loss_seed, bool) or not isinstance(self.loss_seed, int)
                or self.loss_seed < 0):
            raise SolverError(f"loss_seed must be a non-negative whole number, got {self.loss_seed!r}")
        object.__setattr__(self, "semantics", Semantics.parse(self.semantics))
        if self.resolution == "relay" and not self.semantics.parks:
            raise SolverError('resolution="relay" needs semantics="stay": it relays plans to '
                              "the robots parked on them, and under \"vanish\" none parks")

    @property
    def local(self) -> bool:
        """Whether the resolution is ``"local"``'s (``"local"`` or ``"relay"``)."""
        return self.resolution in ("local", "relay")

    @classmethod
    def from_any(cls, options) -> DecentralOptions:
        """From a :class:`DecentralOptions`, a mapping, or any object with these attributes.

        Unknown keys are ignored (the registry's options carry other methods' settings too).
        """
        if isinstance(options, cls):
            return options
        names = [f.name for f in dataclasses.fields(cls)]
        if isinstance(options, Mapping):
            values = {n: options[n] for n in names if options.get(n) is not None}
        else:
            values = {n: getattr(options, n) for n in names
                      if getattr(options, n, None) is not None}
        if "rcom" not in values:
            raise SolverError("decentralized methods need a communication radius: rcom")
        return cls(**values)
