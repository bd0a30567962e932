"""The per-tick record of what the two links delivered, for a run of known length.

The links keep no history (:mod:`teleop_sim.core.channel.link`); a caller that wants the whole run
in memory records it. :class:`ChannelLog` is that record for the batch loop: per tick, after
both sends, :meth:`ChannelLog.record` copies each receiver's payload and the link's
:meth:`~teleop_sim.core.channel.link.Link.stats`. Its two :class:`LinkLog` carry the arrays the
run's signals are cut from (``<receiver>.received.*``, ``channel.{fwd,bwd}_{delay,lost,age}``).
It takes n_ticks · (width + 3) floats per link — the run's record, not the link's state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from teleop_sim.core.channel.line import Channel
from teleop_sim.core.channel.link import Link


class LinkLog:
    """What one link delivered at ticks 0 .. n_ticks−1.

    ``rx[k]`` (n_ticks, width): the payload held after receive(k); ``delay[k]``, ``lost[k]``,
    ``age[k]`` (n_ticks,): the link's stats of tick k (s, bool, s). Rows not yet recorded are NaN
    (``lost``: False).
    """

    def __init__(self, link: Link, n_ticks: int) -> None:
        self.link = link
        self.rx = np.full((n_ticks, link.width), np.nan)
        self.delay = np.full(n_ticks, np.nan)
        self.lost = np.zeros(n_ticks, dtype=bool)
        self.age = np.full(n_ticks, np.nan)

    def record(self, k: int, received: np.ndarray) -> None:
        """Tick k, after the link's send(k) and receive(k) (which returned ``received``)."""
        self.rx[k] = received
        self.delay[k], self.lost[k], self.age[k] = self.link.stats(k)

    def received(self, n: int | None = None) -> np.ndarray:
        """Payloads held at ticks 0 .. n−1 (default: all), shape (n, width), a new array."""
        return self.rx[:n].copy()


@dataclass
class ChannelLog:
    """Both links' :class:`LinkLog` (``forward``: what the slave got, ``backward``: the master)."""

    forward: LinkLog
    backward: LinkLog

    @classmethod
    def allocate(cls, channel: Channel, n_ticks: int) -> ChannelLog:
        """Empty logs of ``n_ticks`` ticks for both links of ``channel``."""
        return cls(LinkLog(channel.forward, n_ticks), LinkLog(channel.backward, n_ticks))

    def record(self, k: int, forward_rx: np.ndarray, backward_rx: np.ndarray) -> None:
        """Tick k, after both sends: what each receiver holds and each link's stats."""
        self.forward.record(k, forward_rx)
        self.backward.record(k, backward_rx)
