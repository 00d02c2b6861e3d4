"""Lost messages (beyond the thesis, which assumes that every message arrives).

The loss model ``loss = p`` (:class:`.options.DecentralOptions`): every send, one message from
one robot to one other in one round (the counting rule of :data:`.comm.MESSAGE_KINDS`), is
dropped independently with probability ``p``, drawn from ``numpy.random.default_rng
(loss_seed)`` in the order the simulation makes the sends, so a run is repeatable.  A lost
message is still a send: it counts in ``messages`` as any other, and in ``lost_sends``.

What a robot does without the message (each uses only what it sensed or was told):

* CBAA and the auction (:mod:`.cbaa`): a lost ``cbaa_bid`` is not seen; the receiver keeps
  its lists for that sender's entries, and hears them in a later round (every round a robot
  sends its whole lists) unless the sender stops first.  The stopping rule is unchanged; the
  robots may then stop on goals that are not distinct, and the method gives up and says
  which robots hold which goal.
* ``position`` (decentralized MCTA's bids): a robot builds its conflict rows from the
  neighbours whose positions arrived.
* A meeting of Algorithm 5 (robot ``i`` asks ``k`` for its state, :mod:`.meeting`): a lost
  request or reply *times out* after ``loss_timeout`` sub-rounds, during which ``i`` waits,
  and ``i`` asks again.  An outcome that changes ``k`` is acknowledged (``graph_ack``): ``k``
  applies the ``graph_send`` it received, ``i`` its part on the ack, or, when the send or the
  ack was lost, after the next reply of ``k`` says that ``k`` applied it.  So goals stay a
  permutation, and no robot moves on a plan that was not checked, within the step, against
  every neighbour's current plan (Proposition 3's argument).  After :data:`MAX_ATTEMPTS`
  attempts on one pair in one step the run gives up.
* The relay (:mod:`.relay`): a lost ``relay`` message carries no intention that round.  A
  relayed meeting's send over ``h`` hops may be lost on its first hop (it then times out as
  a neighbour's does); each forwarder retransmits a lost forward until it arrives, each
  retransmission a send of its own (``Channel.relayed``), since the sender cannot tell which
  forward failed.
* The TSWAP handover assumes every message arrives, so under loss it does not run:
  where graph modification gives up, the run ends ``"no_collision_free_plan"`` and says why.
"""

from __future__ import annotations

import numpy as np

from ..errors import SolverError

#: Sub-rounds after which an unanswered send times out by default: the round of the send and
#: the round of its answer.
LOSS_TIMEOUT = 2

#: Attempts of one meeting (one pair, one step) before the run gives up.  At ``p = 0.2`` an
#: attempt of four sends succeeds with probability ``0.8^4 = 0.41``, so all of 32 fail with
#: probability below ``10^-7``.
MAX_ATTEMPTS = 32


def check_loss(loss, timeout) -> None:
    """Raise :class:`SolverError` unless ``0 <= loss < 1`` and ``timeout`` is a positive
    whole number of sub-rounds."""
    if isinstance(loss, bool) or not isinstance(loss, int | float | np.integer | np.floating):
        raise SolverError(f"loss must be a probability, got {loss!r}")
    if not 0 <= float(loss) < 1:
        raise SolverError(f"loss must be a probability in [0, 1), got {loss!r}: with every "
                          "message lost no robot learns anything")
    if isinstance(timeout, bool) or not isinstance(timeout, int | np.integer) or timeout < 1:
        raise SolverError(f"loss_timeout must be a positive whole number of sub-rounds, got "
                          f"{timeout!r}")


class Channel:
    """The sends of one run under ``loss = p``: which arrive, and the tallies.

    Attributes:
      p: the probability that a send is lost.
      lost: sends lost so far.
      timeouts: time-outs so far (a meeting's unanswered send).
    """

    def __init__(self, p: float = 0.0, seed: int = 0, timeout: int = LOSS_TIMEOUT) -> None:
        self.p = float(p)
        self.timeout = int(timeout)
        self.lost = 0
        self.timeouts = 0
        self._tokens = 0
        self._rng = np.random.default_rng(seed) if self.p > 0 else None

    @property
    def lossy(self) -> bool:
        """Whether any send may be lost (then meetings are acknowledged)."""
        return self.p > 0

    def arrive(self, n: int) -> np.ndarray:
        """``bool[n]``: which of ``n`` sends arrive (all when ``p = 0``, no draw)."""
        if self._rng is None or n == 0:
            return np.ones(n, dtype=bool)
        ok = self._rng.random(n) >= self.p
        self.lost += int(n - ok.sum())
        return ok

    def send(self) -> bool:
        """Whether one send arrives."""
        return bool(self.arrive(1)[0])

    def relayed(self, hops: int) -> tuple[bool, int]:
        """A send over ``hops`` hops: ``(arrived, sends)``.  The first hop is the sender's
        own send, which may be lost; each forwarder retransmits a lost forward until it
        arrives (at most :data:`MAX_ATTEMPTS` times), so a send that left its sender
        arrives unless one forward fails that often.  ``sends`` counts every send made."""
        if not self.send():
            return False, 1
        sends = 1
        for _ in range(hops - 1):
            for _ in range(MAX_ATTEMPTS):
                sends += 1
                if self.send():
                    break
            else:
                return False, sends
        return True, sends

    def token(self) -> int:
        """A new transaction token (:mod:`.meeting`)."""
        self._tokens += 1
        return self._tokens

    def stats(self) -> dict:
        """``lost_sends`` and ``timeouts``, for the plan's stats."""
        return {"lost_sends": self.lost, "timeouts": self.timeouts}
