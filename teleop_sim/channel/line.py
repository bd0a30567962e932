"""Delay lines (ring buffers with a precomputed reception schedule) and the two-line channel.

At :meth:`DelayLine.reset` the line draws the delay and the loss of every packet of the run and
computes, for every receive tick k, the send tick ``held[k]`` of the packet the receiver holds
(-1: still ``initial``). Per tick, :meth:`DelayLine.send` copies the payload into row k of the
packet log ``sent`` (n_ticks, width) and :meth:`DelayLine.receive` copies one row into the
output buffer when ``held`` changes, so the cost does not grow with the delay.

Why a log of the whole run rather than a ring of max_delay + 1 rows: each row is written once,
so what the receiver held at every tick is ``sent[held[k]]`` after the run
(:meth:`DelayLine.received`), bit-identical to what :meth:`receive` returned, without a per-tick
copy into the run's record. It takes the memory that copy took (n_ticks · width floats).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from ..config import ConfigModel
from ..errors import ConfigError
from .loss import draw_losses
from .profiles import (
    TICK_TOL,
    BoundedRandomDelay,
    BufferedDelay,
    ConstantDelay,
    FunctionDelay,
    JitterDelay,
    LineConfig,
    TraceDelay,
    buffered_schedule,
    make_sampler,
)
from .tables import read_numeric_csv, resolve_data_file

Timing = Literal["packet", "theory"]


class ChannelConfig(ConfigModel):
    """``[channel]``: timing semantics and the two lines (see :mod:`teleop_sim.channel`)."""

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
    def _buffered_needs_packets(self) -> ChannelConfig:
        if self.timing == "theory":
            for name in ("forward", "backward"):
                if isinstance(getattr(self, name), BufferedDelay):
                    raise ValueError(
                        f"{name} is 'buffered', whose delay comes from packet release; it "
                        "needs timing = 'packet', found 'theory'"
                    )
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
    """One direction of the channel. Built once per run; :meth:`reset` re-seeds.

    Diagnostics (preallocated, length n_ticks, filled at reset for the whole run since every
    random draw is made there):

    - ``delay[k]``: packet timing: delay of the packet sent at tick k (s; NaN if lost);
      theory timing: τ(k·dt) used by the read at tick k (s).
    - ``lost[k]``: the packet sent at tick k is lost (bool).
    - ``age[k]``: k·dt minus the send time of the packet held after receive(k) (s; NaN while
      ``initial`` is held).
    - ``arrival[k]``: tick at which the packet sent at k becomes visible (int64; -1 if lost;
      may be >= n_ticks). Packet timing only (all -1 for theory).
    - ``held[k]``: send tick of the packet held after receive(k) (int64; -1: ``initial``).
    """

    def __init__(
        self,
        config: LineConfig,
        *,
        dt: float,
        n_ticks: int,
        width: int,
        initial: np.ndarray,
        rng: np.random.Generator,
        timing: str = "packet",
        base_dir: Path | None = None,
    ) -> None:
        if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
            raise ConfigError(f"delay line: dt = {dt!r}; expected a finite time step > 0 (s)")
        if int(n_ticks) != n_ticks or n_ticks < 1:
            raise ConfigError(f"delay line: n_ticks = {n_ticks!r}; expected an integer >= 1")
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
        self.n_ticks = int(n_ticks)
        self.width = int(width)
        self.timing: str = timing
        self._initial = init.copy()
        # Draw fixed entropy once, so every reset() rebuilds the same child generators.
        self._entropy = [int(x) for x in rng.integers(0, 2**63, size=4, dtype=np.int64)]
        self._sampler = (
            None if isinstance(config, BufferedDelay) else make_sampler(config, base_dir)
        )

        n = self.n_ticks
        self.delay = np.full(n, np.nan)
        self.lost = np.zeros(n, dtype=bool)
        self.age = np.full(n, np.nan)
        self.arrival = np.full(n, -1, dtype=np.int64)
        self.held = np.full(n, -1, dtype=np.int64)
        self._out = self._initial.copy()
        self.sent = np.full((n, self.width), np.nan)
        """Packet log: row k is the payload sent at tick k (NaN until sent)."""
        # never rebound: their byte views stay valid
        self._sent_bytes = memoryview(self.sent).cast("B")
        self._out_bytes = memoryview(self._out).cast("B")
        self._row_bytes = 8 * self.width
        self._max_delay_ticks = 0
        self.reset()

    @property
    def max_delay_ticks(self) -> int:
        """Largest number of ticks between a send and the receive that first sees it."""
        return self._max_delay_ticks

    def reset(self) -> None:
        """Re-seed, redraw delays and losses for the whole run, clear the ring."""
        delay_ss, loss_ss = np.random.SeedSequence(self._entropy).spawn(2)
        delay_rng = np.random.default_rng(delay_ss)
        loss_rng = np.random.default_rng(loss_ss)
        n = self.n_ticks
        ticks = np.arange(n, dtype=np.int64)
        self.lost[:] = draw_losses(self.config.loss, n, loss_rng)
        if self.timing == "packet":
            lags = self._packet_schedule(ticks, delay_rng)
        else:
            lags = self._theory_schedule(ticks, delay_rng)
        self._max_delay_ticks = int(lags.max(initial=0))
        self.sent.fill(np.nan)
        held = self.held
        self.age[:] = np.where(held >= 0, (ticks - held) * self.dt, np.nan)
        self._out[:] = self._initial
        self._current = -1
        # Python ints for the per-tick lookups (numpy scalar indexing and comparison cost
        # several times more than list indexing)
        self._held_list = held.tolist()
        self._sent_list = [False] * n

    def _packet_schedule(self, ticks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Fill delay/arrival/held for packet timing; return lags (arrival - send) of packets."""
        n = self.n_ticks
        if isinstance(self.config, BufferedDelay):
            delay, arrival = buffered_schedule(self.config, n, self.dt)
        else:
            assert self._sampler is not None
            delay = self._sampler(ticks * self.dt, rng)
            self._check_delays(delay)
            # Read-then-send order: even a zero delay is first seen at the next tick.
            lag = np.maximum(np.ceil(delay / self.dt - TICK_TOL).astype(np.int64), 1)
            arrival = ticks + lag
        ok = ~self.lost
        self.delay[:] = np.where(ok, delay, np.nan)
        self.arrival[:] = np.where(ok, arrival, -1)
        seen = ok & (arrival < n)
        newest = np.full(n, -1, dtype=np.int64)
        # Newest by send time among everything arrived so far: older late arrivals lose.
        np.maximum.at(newest, arrival[seen], ticks[seen])
        self.held[:] = np.maximum.accumulate(newest)
        return arrival[seen] - ticks[seen]

    def _theory_schedule(self, ticks: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Fill delay/held for theory timing (read x(t - τ(t))); return lags of the reads."""
        assert self._sampler is not None
        tau = self._sampler(ticks * self.dt, rng)
        self._check_delays(tau)
        self.delay[:] = tau
        self.arrival[:] = -1
        j = np.floor(ticks - tau / self.dt + TICK_TOL).astype(np.int64)
        j = np.minimum(j, ticks - 1)
        readable = j >= 0
        readable[readable] &= ~self.lost[j[readable]]
        # A read of a lost (or not yet existing) sample keeps the last readable one.
        last = np.maximum.accumulate(np.where(readable, ticks, -1))
        self.held[:] = np.where(last >= 0, j[np.maximum(last, 0)], -1)
        return ticks[readable] - j[readable]

    def _check_delays(self, delay: np.ndarray) -> None:
        bad = np.flatnonzero(~np.isfinite(delay) | (delay < 0.0))
        if bad.size:
            k = int(bad[0])
            raise ConfigError(
                f"delay line ({self.config.kind}): delay at t = {k * self.dt:.6g} s is "
                f"{float(delay[k])}; expected a finite delay >= 0"
            )

    def send(self, k: int, payload: np.ndarray) -> None:
        """Packet sent at t = k·dt: copy ``payload`` (shape (width,)) into ``sent[k]``."""
        self.sent[k] = payload
        self._sent_list[k] = True

    def receive(self, k: int) -> np.ndarray:
        """Payload (shape (width,)) of the newest packet by send time arrived by tick k.

        Holds ``initial`` before anything has arrived. Returns the same buffer every tick; it
        is valid until the next receive.
        """
        j = self._held_list[k]
        if j != self._current:
            if j >= 0:
                if not self._sent_list[j]:
                    raise RuntimeError(
                        f"delay line: tick {k} needs the packet sent at tick {j}, which was not "
                        "sent (send(k) must be called for every tick, after receive(k))"
                    )
                # a byte copy of the row through memoryviews (~0.07 µs under out[:] = sent[j])
                w = self._row_bytes
                self._out_bytes[:] = self._sent_bytes[j * w:j * w + w]
            else:
                self._out[:] = self._initial
            self._current = j
        return self._out

    def received(self, n: int | None = None) -> np.ndarray:
        """What :meth:`receive` returned at ticks 0 .. n−1 (default: all), (n, width), new array.

        Valid once those ticks have been received; rows are ``sent[held[k]]`` or ``initial``.
        """
        held = self.held[: self.n_ticks if n is None else n]
        out = np.empty((held.size, self.width))
        have = held >= 0
        out[have] = self.sent[held[have]]
        out[~have] = self._initial
        return out


@dataclass
class Channel:
    """The two lines of a run."""

    forward: DelayLine
    backward: DelayLine

    def reset(self) -> None:
        """Reset both lines (same draws as at construction)."""
        self.forward.reset()
        self.backward.reset()

    def diagnostics(self) -> dict[str, np.ndarray]:
        """Per-tick arrays under their signal names ``channel.{fwd,bwd}_{delay,lost,age}``."""
        out: dict[str, np.ndarray] = {}
        for short, line in (("fwd", self.forward), ("bwd", self.backward)):
            out[f"channel.{short}_delay"] = line.delay
            out[f"channel.{short}_lost"] = line.lost
            out[f"channel.{short}_age"] = line.age
        return out


def build_channel(
    config: ChannelConfig,
    *,
    dt: float,
    n_ticks: int,
    forward_width: int,
    backward_width: int,
    forward_initial: np.ndarray,
    backward_initial: np.ndarray,
    seed: int,
    base_dir: Path | None,
) -> Channel:
    """Both lines, with independent generators spawned from ``seed`` (forward, backward)."""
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
