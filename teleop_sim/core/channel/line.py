"""Delay lines: the simulated links, each a ring of the packets in flight fed by its schedule.

A :class:`DelayLine` implements :class:`~teleop_sim.core.channel.link.Link` for every delay model.
Its :class:`~teleop_sim.core.channel.schedule.LineSchedule` gives, a block of ticks at a time, the
delay, loss and target tick of each packet; the line keeps the last R payloads in a ring
indexed by send tick (R = the largest lag in ticks + 2), and under packet timing one slot per
visible-from tick holding the newest packet that becomes visible then. ``send`` stores a copy of
the payload as a new array (never written again), so ``receive`` hands out the held packet's
array itself: a tick costs one payload copy and a few list operations, whatever the delay;
storage is R payloads plus one schedule block, whatever the run's length.

What bounds R: the delay model's bound (constant: delay; function: offset + |amplitude|;
bounded_random: h + κ; uniform jitter: base + scale; trace: its largest row; buffered: N − 1
ticks in the buffer plus the latency; any jitter: ``max_delay``). Exponential or normal jitter
without ``max_delay`` has none: under packet timing the ring grows (doubling) to the largest lag
drawn so far — a lag is known when its packet is sent — so it tracks the largest delay drawn,
which grows like the logarithm of the run's length (exponential: about base + scale·ln N); set
``max_delay`` to bound it. Under theory timing such a line is refused (the receiver could need
any past sample).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from teleop_sim.core.channel.delays import jitter_bound
from teleop_sim.core.channel.link import Link
from teleop_sim.core.channel.profiles import (
    TICK_TOL,
    BoundedRandomDelay,
    BufferedDelay,
    ConstantDelay,
    FunctionDelay,
    JitterDelay,
    LineConfig,
    TraceDelay,
)
from teleop_sim.core.channel.schedule import Block, LineSchedule
from teleop_sim.core.channel.tables import read_numeric_csv, resolve_data_file
from teleop_sim.core.config import ConfigModel
from teleop_sim.core.errors import ConfigError

Timing = Literal["packet", "theory"]


def _unbounded_in_theory(name: str, config: LineConfig) -> str:
    assert isinstance(config, JitterDelay)
    return (f"{name} is 'jitter' with distribution '{config.distribution}' and no max_delay; "
            "under timing = 'theory' the receiver may read any past sample, so its history "
            "needs a bound: set max_delay (s), or use timing = 'packet'")


class ChannelConfig(ConfigModel):
    """``[channel]``: timing semantics and the two lines (see :mod:`teleop_sim.core.channel`)."""

    timing: Timing = Field(
        default="packet",
        description="'packet': delay by send time, packets arrive at send + τ(send); "
        "'theory': the receiver reads x(t - τ(t))",
    )
    forward: LineConfig = Field(
        default_factory=lambda: ConstantDelay(delay=0.0),
        description="master → slave line (default: no delay)",
    )
    backward: LineConfig = Field(
        default_factory=lambda: ConstantDelay(delay=0.0),
        description="slave → master line (default: no delay)",
    )

    @model_validator(mode="after")
    def _theory_lines(self) -> ChannelConfig:
        if self.timing == "theory":
            for name in ("forward", "backward"):
                line = getattr(self, name)
                if isinstance(line, BufferedDelay):
                    raise ValueError(
                        f"{name} is 'buffered', whose delay comes from packet release; it "
                        "needs timing = 'packet', found 'theory'"
                    )
                if isinstance(line, JitterDelay) and jitter_bound(line) is None:
                    raise ValueError(_unbounded_in_theory(name, line))
        return self


def nominal_delay(config: LineConfig, dt: float, base_dir: Path | None = None) -> float:
    """Nominal one-way delay (s) of a line config, for controllers that take T1 / T2.

    constant: delay; function: offset; bounded_random: h; jitter: base + E[J] (normal: base,
    ignoring the clip at 0); trace: the mean of the trace rows (scaled, offset); buffered:
    the mean wait in the buffer plus latency, block (N-1)/2·dt, fifo (N-1)·dt.
    """
    if isinstance(config, ConstantDelay):
        return config.delay
    if isinstance(config, FunctionDelay):
        return config.offset
    if isinstance(config, BoundedRandomDelay):
        return config.h
    if isinstance(config, JitterDelay):
        mean = {"uniform": 0.5 * config.scale, "exponential": config.scale, "normal": 0.0}
        value = config.base + mean[config.distribution]
        return value if config.max_delay is None else min(value, config.max_delay)
    if isinstance(config, TraceDelay):
        what = f"trace delay '{config.file}'"
        table = read_numeric_csv(resolve_data_file(config.file, base_dir, what=what), what=what)
        return config.scale * float(np.mean(table[:, 1])) + config.offset
    assert isinstance(config, BufferedDelay)
    waits = 0.5 * (config.size - 1) if config.release == "block" else config.size - 1.0
    return waits * dt + config.latency


class DelayLine:
    """One direction of the channel for any delay model; a :class:`Link`.

    Built once; :meth:`reset` (also run at construction) re-seeds. ``n_ticks``, when the run's
    length is known, only lets a trace with ``beyond = "error"`` that is too short be refused
    now instead of at the tick where it ends; nothing is sized by it, and the line may be
    stepped for any number of ticks.
    """

    def __init__(
        self,
        config: LineConfig,
        *,
        dt: float,
        width: int,
        initial: np.ndarray,
        rng: np.random.Generator,
        timing: str = "packet",
        base_dir: Path | None = None,
        n_ticks: int | None = None,
    ) -> None:
        if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
            raise ConfigError(f"delay line: dt = {dt!r}; expected a finite time step > 0 (s)")
        if n_ticks is not None and (int(n_ticks) != n_ticks or n_ticks < 1):
            raise ConfigError(f"delay line: n_ticks = {n_ticks!r}; expected an integer >= 1 "
                              "or None (a run of unknown length)")
        if int(width) != width or width < 1:
            raise ConfigError(f"delay line: width = {width!r}; expected an integer >= 1")
        if timing not in ("packet", "theory"):
            raise ConfigError(f"delay line: timing = {timing!r}; expected 'packet' or 'theory'")
        if timing == "theory" and isinstance(config, BufferedDelay):
            raise ConfigError("delay line: a 'buffered' delay needs timing = 'packet'")
        init = np.asarray(initial, dtype=float)
        if init.shape != (width,):
            raise ConfigError(
                f"delay line: initial payload has shape {init.shape}; expected ({width},)"
            )
        self.config = config
        self.dt = float(dt)
        self.width = int(width)
        self.timing: str = timing
        self._packet = timing == "packet"
        self._initial = init.copy()
        # Draw fixed entropy once, so every reset() rebuilds the same generators.
        entropy = [int(x) for x in rng.integers(0, 2**63, size=4, dtype=np.int64)]
        self._schedule = LineSchedule(config, dt=self.dt, timing=timing, entropy=entropy,
                                      base_dir=base_dir)
        bound = self._schedule.lag_bound
        if bound is None:
            if not self._packet:
                raise ConfigError(f"delay line: {_unbounded_in_theory('the line', config)}")
            assert isinstance(config, JitterDelay)
            # a first guess (a few jitter scales); the ring doubles when a longer lag is drawn,
            # which happens a few times early in a run and then ever more rarely
            bound = max(1, math.ceil((config.base + 3.0 * config.scale) / self.dt))
        if n_ticks is not None:
            self._schedule.check_horizon(int(n_ticks))
        # +2: a lag at the bound may round one tick up; a ring of R holds lags <= R - 1
        self._ring_ticks0 = bound + 2
        self.reset()

    @property
    def max_delay_ticks(self) -> int:
        """Largest lag so far (ticks): packet timing, visible-from minus send tick of a packet
        that was not lost; theory timing, k minus the sample read at k."""
        return self._max_lag

    @property
    def ring_ticks(self) -> int:
        """Rows in the ring of payloads (R): the storage, fixed by the delay bound."""
        return self._ring_ticks

    def reset(self) -> None:
        """Back to tick 0: same generators, empty ring, ``initial`` held."""
        self._schedule.reset()
        r = self._ring_ticks = self._ring_ticks0
        self._ring: list[np.ndarray | None] = [None] * r  # j % R: the payload sent at tick j
        self._tag = [-1] * r  # send tick whose payload ring[j % R] holds (-1: none, or lost)
        self._best = [-1] * r  # packet timing: newest packet visible from tick a, at a % R
        self._block = Block(0, 0, [], [], [])
        self._out = self._initial.copy()  # the held payload (a fresh copy of initial)
        self._current = -1  # send tick of the held packet (-1: initial)
        self._n_sent = 0
        self._n_received = 0
        self._max_lag = 0
        self._override: tuple[float, int] | None = None  # set_delay: (delay s, lag ticks)

    # --- live mode: a delay changed while running (teleop_sim.apps.live) -------------------
    def set_delay(self, delay: float | None) -> None:
        """From the next ``send`` on, every packet gets the constant ``delay`` (s) instead of
        the schedule's (None: back to the schedule); the schedule's losses still apply.

        Packet timing only: the packet sent at k is visible from k + max(1, ceil(delay/Δt)),
        as a constant line's would be; packets already in flight keep their arrival times
        (after a shorter delay a newer packet overtakes them, and the receiver drops the older
        ones, as always). O(1); a longer delay than the ring holds grows it (see
        :meth:`_grow`). :meth:`reset` clears it.
        """
        if delay is None:
            self._override = None
            return
        if not self._packet:
            raise ConfigError("delay line: a delay can be changed while running only under "
                              "timing = 'packet' (theory reads x(t − τ(t)) from a bounded "
                              "history)")
        if not (isinstance(delay, int | float) and math.isfinite(delay) and delay >= 0.0):
            raise ConfigError(f"delay line: delay = {delay!r}; expected a finite delay >= 0 (s)")
        lag = max(1, math.ceil(float(delay) / self.dt - TICK_TOL))
        self._override = (float(delay), lag)

    def _next_block(self) -> Block:
        block = self._block = self._schedule.block(self._block.end)
        if not self._packet and block.target:
            # a sample is overwritten R ticks after it was sent: reads must stay within R - 1
            lag = max(k - j for k, j in zip(range(block.start, block.end), block.target,
                                            strict=True))
            if lag >= self._ring_ticks:
                raise RuntimeError(f"delay line: a read {lag} ticks back exceeds the ring of "
                                   f"{self._ring_ticks} (the delay bound is wrong)")
        return block

    def send(self, k: int, payload: np.ndarray) -> None:
        """Packet of tick k: a copy of ``payload`` (shape (width,)) goes into the ring (unless
        the schedule loses it)."""
        if k != self._n_sent or self._n_received < k:
            raise RuntimeError(self._order(k, "send"))
        block = self._block
        if k >= block.end:
            block = self._next_block()
        i = k - block.start
        ring_ticks = self._ring_ticks
        if block.lost[i]:
            self._tag[k % ring_ticks] = -1  # never read: not stored
            self._n_sent = k + 1
            return
        # a new array: the one a receiver holds is never overwritten
        row = np.array(payload, dtype=float)
        if row.size != self.width:
            raise ValueError(f"delay line: payload of tick {k} has shape {row.shape}; expected "
                             f"({self.width},)")
        if self._packet:
            override = self._override
            visible = block.target[i] if override is None else k + override[1]
            lag = visible - k
            if lag >= ring_ticks:
                self._grow(k, lag)
                ring_ticks = self._ring_ticks
            if lag > self._max_lag:
                self._max_lag = lag
            self._tag[k % ring_ticks] = k
            # sends come in tick order, so the last one written is the newest visible then
            self._best[visible % ring_ticks] = k
        else:
            self._tag[k % ring_ticks] = k
        self._ring[k % ring_ticks] = row
        self._n_sent = k + 1

    def receive(self, k: int) -> np.ndarray:
        """Payload (shape (width,)) held after reception at tick k: the newest packet by send
        time visible by tick k (packet timing) or the sample ``k − τ(k·dt)/dt`` unless lost
        (theory); ``initial`` before any. The line never writes into the returned array
        (callers must not either); a new packet is another array."""
        if k != self._n_received or self._n_sent < k:
            raise RuntimeError(self._order(k, "receive"))
        ring_ticks = self._ring_ticks
        if self._packet:
            slot = k % ring_ticks
            j = self._best[slot]
            if j >= 0:
                self._best[slot] = -1  # consumed; the slot now serves tick k + R
                if j > self._current:  # an older packet arriving late is dropped
                    self._out = self._ring[j % ring_ticks]
                    self._current = j
        else:
            block = self._block
            if k >= block.end:
                block = self._next_block()
            j = block.target[k - block.start]
            # readable: the sample exists and was not lost (a read of a lost sample keeps the
            # last readable one, which may be newer: the literal x(t - τ(t)))
            if j >= 0 and self._tag[j % ring_ticks] == j:
                if k - j > self._max_lag:
                    self._max_lag = k - j
                if j != self._current:
                    self._out = self._ring[j % ring_ticks]
                    self._current = j
        self._n_received = k + 1
        return self._out

    def stats(self, k: int) -> tuple[float, bool, float]:
        """``(delay, lost, age)`` of tick k once its send and receive are done (see
        :class:`~teleop_sim.core.channel.link.Link`)."""
        if k != self._n_sent - 1 or k != self._n_received - 1:
            raise RuntimeError(self._order(k, "stats"))
        block = self._block  # holds k: send(k) loaded it
        i = k - block.start
        current = self._current
        age = (k - current) * self.dt if current >= 0 else math.nan
        if self._override is not None:  # set_delay (live mode): its delay, NaN if lost
            lost = block.lost[i]
            return (math.nan if lost else self._override[0]), lost, age
        return block.delay[i], block.lost[i], age

    def _grow(self, k: int, lag: int) -> None:
        """Packet timing, in send(k) before row k is written: a ring that holds ``lag``."""
        old, new = self._ring_ticks, max(2 * self._ring_ticks, lag + 2)
        ring: list[np.ndarray | None] = [None] * new
        tag, best = [-1] * new, [-1] * new
        for j in range(max(0, k - old + 1), k):  # the rows still live: the last R - 1 sends
            if self._tag[j % old] == j:
                ring[j % new] = self._ring[j % old]
                tag[j % new] = j
        # every unconsumed slot is for a tick a in [n_received, n_received + R - 1], one each
        for a in range(self._n_received, self._n_received + old):
            best[a % new] = self._best[a % old]
        self._ring, self._tag, self._best, self._ring_ticks = ring, tag, best, new

    def _order(self, k: int, what: str) -> str:
        return (f"delay line: {what}({k}) out of order (sent up to tick {self._n_sent - 1}, "
                f"received up to {self._n_received - 1}); each tick k needs receive(k) and "
                "send(k) in turn, receive(k) after send(k - 1) (the packet sent at k - 1 was "
                "not sent), send(k) after receive(k - 1), stats(k) after both")


@dataclass
class Channel:
    """The two links of a run: master → slave (``forward``) and slave → master (``backward``)."""

    forward: Link
    backward: Link

    def reset(self) -> None:
        """Reset both links (same packets as after construction)."""
        self.forward.reset()
        self.backward.reset()


def build_channel(
    config: ChannelConfig,
    *,
    dt: float,
    forward_width: int,
    backward_width: int,
    forward_initial: np.ndarray,
    backward_initial: np.ndarray,
    seed: int,
    base_dir: Path | None,
    n_ticks: int | None = None,
) -> Channel:
    """Both lines, with independent generators spawned from ``seed`` (forward, backward).

    ``n_ticks``: the run's length when known (checks a trace covers it, see
    :class:`DelayLine`); None for a run of unknown length.
    """
    fwd_ss, bwd_ss = np.random.SeedSequence(seed).spawn(2)
    common = {"dt": dt, "n_ticks": n_ticks, "timing": config.timing, "base_dir": base_dir}
    forward = DelayLine(
        config.forward,
        width=forward_width,
        initial=forward_initial,
        rng=np.random.default_rng(fwd_ss),
        **common,
    )
    backward = DelayLine(
        config.backward,
        width=backward_width,
        initial=backward_initial,
        rng=np.random.default_rng(bwd_ss),
        **common,
    )
    return Channel(forward=forward, backward=backward)
