"""The link interface: one direction of the channel, driven tick by tick.

Every simulated delay model is a :class:`~teleop_sim.core.channel.line.DelayLine`; the real
transport of split runs (a UDP socket between two processes,
:mod:`teleop_sim.core.channel.udp_link`) implements the same protocol, each process holding one
end of a line: the sender's ``send``, the receiver's ``receive`` and ``stats`` (whose delay of
a packet is known only when it arrives: the receiver's ``packet_log``). Neither claims
``same_tick``.

Contract (tick k = 0, 1, 2 … in order, for as long as the caller wants; nothing is sized by the
run's length):

- ``receive(k)`` returns the payload the receiver holds after tick k's reception, shape
  (width,): the newest packet by send time that has arrived, ``initial`` before any has. It
  needs ``send(k − 1)`` done. The caller reads it and must not write into it; it is valid until
  the next ``receive`` (an implementation may reuse the buffer): copy it to keep it.
- ``send(k, payload)`` hands over the payload of tick k (shape (width,)); the link copies it,
  so the caller may reuse its buffer. It needs ``receive(k − 1)`` done; within tick k the two
  calls may come in either order (a packet is never visible in the tick it is sent).
- ``stats(k)``, valid once both ``send(k)`` and ``receive(k)`` are done and before tick k + 1:
  ``(delay, lost, age)`` — the delay of the packet sent at k in s (NaN if lost; under theory
  timing τ(k·dt) of the read at k), whether it is lost, and the age k·dt − send time of the
  held packet in s (NaN while ``initial`` is held). These are the ``channel.*_delay``,
  ``*_lost`` and ``*_age`` signals of a run.
- ``reset()`` starts again at tick 0: same seed → the same packets.
- Work per tick is O(1) and storage does not depend on the run's length.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Link(Protocol):
    """One direction of the channel (see the module docstring for the contract)."""

    width: int
    """Floats per payload."""

    def reset(self) -> None:
        """Start again at tick 0 with the initial payload held (same seed → same packets)."""

    def send(self, k: int, payload: np.ndarray) -> None:
        """Hand over the payload (shape (width,), copied) sent at tick k."""

    def receive(self, k: int) -> np.ndarray:
        """Payload (shape (width,)) held after reception at tick k; valid until the next call."""

    def stats(self, k: int) -> tuple[float, bool, float]:
        """``(delay s or NaN, lost, age s or NaN)`` of tick k, after its send and receive."""
