"""Same-sample exchange on zero-delay links: the rule, and the line that carries it.

The rule (README, "Timing conventions")
---------------------------------------
A line whose delay is a constant 0 s (``{ kind = "constant", delay = 0 }``, either timing) is a
**same-sample link**: the packet of tick k is sent *before either controller computes* and is
received in the same tick k. Every other line (any delay > 0, any time-varying profile) keeps the
packet semantics of :mod:`teleop_sim.core.channel`: the packet is sent after the controller computed
at tick k and is first seen ceil(d/Δt) ticks later (at least one).

What a same-sample packet of tick k carries is what its sender has at the start of tick k, after
``mj_step1`` and before any control is computed — written by the controller's
:meth:`~teleop_sim.core.controllers.base.SiteController.measure`:

- its **measurements**: q_k, q̇_k (the state at t_k, exactly current), and the force sensor and
  the joint acceleration as the sensor reads them at t_k, i.e. the values of the physics step
  that ended at t_k (evaluated at its start, t_k − h, under the torques τ_{k−1}). A force at t_k
  itself would depend on τ_k, which is not yet computed: that algebraic loop is the
  continuous-time one (Delgado's factor 1 − 1/γ), and a sampled sensor cannot close it either;
- every signal its controller **computes from the received packet** (a plant force f_h + τ
  that contains the motor command, an echoed force, wave variables, passivity energies): the
  value computed at tick k−1 — the command being applied at t_k. Families without a
  measurement phase (``wave_variables``, ``fr4c_impedance``) therefore send exactly what they
  sent before: their tick k−1 outbox, seen at tick k.

So on a zero-delay link positions, velocities, accelerations and force-sensor readings cross in
the same tick (a zero-delay force loop lags one physics step — the sensor — instead of one tick
plus one step), and computed signals keep one tick of transport. Loss still applies: a lost
packet is not received and the receiver holds the last one.

:class:`SameTickLine` implements the :class:`~teleop_sim.core.channel.link.Link` protocol with one
difference in order, flagged by ``same_tick = True`` for the loop: ``send(k)`` comes *before*
``receive(k)``, and the packet is visible in the tick it is sent. It draws its losses from the
schedule of the :class:`~teleop_sim.core.channel.DelayLine` it replaces (same seed, same lost
packets). :func:`with_same_tick_links` swaps it in for the zero-delay lines of a channel.
"""

from __future__ import annotations

import math

import numpy as np

from teleop_sim.core.channel.line import Channel, DelayLine
from teleop_sim.core.channel.profiles import ConstantDelay, LineConfig
from teleop_sim.core.channel.schedule import Block


def is_zero_delay(config: LineConfig) -> bool:
    """True for a constant 0 s line: the one case exchanged same-sample."""
    return isinstance(config, ConstantDelay) and config.delay == 0.0


class SameTickLine:
    """A zero-delay link: the packet sent at tick k is received at tick k (send first).

    Per tick: ``send(k, payload)`` copies the payload (unless the schedule loses it), then
    ``receive(k)`` returns it — or, for a lost packet, the last one received (``initial``
    before any). ``stats(k)``: (0 — NaN if lost —, lost, age (k − held tick)·Δt, NaN while
    ``initial`` is held). O(1) per tick; storage one payload and one schedule block.
    """

    same_tick = True

    def __init__(self, line: DelayLine) -> None:
        if not is_zero_delay(line.config):
            raise ValueError(f"a same-sample link needs a constant 0 s line; found "
                             f"{line.config!r}")
        self.config = line.config
        self.dt = line.dt
        self.width = line.width
        self._initial = line._initial.copy()
        self._schedule = line._schedule  # the replaced line's delays and losses (same seed)
        self.reset()

    @property
    def max_delay_ticks(self) -> int:
        return 0

    def reset(self) -> None:
        """Back to tick 0: same losses, ``initial`` held."""
        self._schedule.reset()
        self._block = Block(0, 0, [], [], [])
        self._out = self._initial.copy()
        self._current = -1  # send tick of the held packet (-1: initial)
        self._n_sent = 0
        self._n_received = 0

    def send(self, k: int, payload: np.ndarray) -> None:
        """Packet of tick k (shape (width,), copied), before :meth:`receive` of tick k."""
        if k != self._n_sent or self._n_received != k:
            raise RuntimeError(f"same-sample link: send({k}) after {self._n_sent} sends and "
                               f"{self._n_received} receives; expected send(k) before "
                               "receive(k), ticks in order")
        block = self._block
        if k >= block.end:
            block = self._block = self._schedule.block(block.end)
        if not block.lost[k - block.start]:
            row = np.array(payload, dtype=float)  # a new array: a held one is never written
            if row.shape != (self.width,):
                raise ValueError(f"same-sample link: payload of tick {k} has shape "
                                 f"{row.shape}; expected ({self.width},)")
            self._out = row
            self._current = k
        self._n_sent = k + 1

    def receive(self, k: int) -> np.ndarray:
        """The packet sent at tick k, or the last one received if it was lost."""
        if k != self._n_received or self._n_sent != k + 1:
            raise RuntimeError(f"same-sample link: receive({k}) needs send({k}) first")
        self._n_received = k + 1
        return self._out

    def stats(self, k: int) -> tuple[float, bool, float]:
        """``(delay, lost, age)`` of tick k, after its send and receive."""
        block = self._block
        i = k - block.start
        age = (k - self._current) * self.dt if self._current >= 0 else math.nan
        return block.delay[i], block.lost[i], age


def with_same_tick_links(channel: Channel) -> Channel:
    """``channel`` with each zero-delay line replaced by a :class:`SameTickLine` (in place)."""
    if is_zero_delay(channel.forward.config):
        channel.forward = SameTickLine(channel.forward)
    if is_zero_delay(channel.backward.config):
        channel.backward = SameTickLine(channel.backward)
    return channel
