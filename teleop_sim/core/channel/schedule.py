"""A line's schedule — what happens to the packet of every tick — computed a block at a time.

For tick k the schedule gives:

``timing = "packet"``
    ``delay[k]``: the delay τ(k·dt) of the packet sent at k (s; NaN if lost), ``lost[k]``, and
    ``target[k]``: the tick from which the packet is visible, ``k + max(1, ceil(τ/dt))`` (the
    loop reads before it sends, so even a zero delay is seen at the next tick); for
    ``buffered``, the release tick plus ``max(1, ceil(latency/dt))``.
``timing = "theory"``
    ``delay[k]``: τ(k·dt) of the read at k (s), ``lost[k]`` (of the sample sent at k), and
    ``target[k]``: the sample the receiver reads, ``min(floor(k − τ/dt), k − 1)``.

Blocks of :data:`BLOCK` ticks are computed with the same numpy expressions the former full-run
schedule used, from streams that concatenate exactly (:mod:`.delays`, :mod:`.loss`), so every
tick's values are bit-identical to a schedule of the whole run, and storage is one block. A
block ends early at the first tick without a valid delay (past a trace's end); asking for that
tick raises :class:`~teleop_sim.core.errors.ConfigError`.

Random streams: the line's four entropy words seed ``SeedSequence(entropy).spawn(2)`` → the
delay generator and the loss generator, rebuilt at every :meth:`LineSchedule.reset`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from teleop_sim.core.channel.delays import DelayStream, TraceStream, make_stream
from teleop_sim.core.channel.loss import make_loss_stream
from teleop_sim.core.channel.profiles import TICK_TOL, BufferedDelay, LineConfig
from teleop_sim.core.errors import ConfigError

BLOCK = 1024
"""Ticks per schedule block (any size gives the same values; this one keeps numpy's per-call
overhead small next to the per-tick work and the storage at a few tens of kB)."""


@dataclass
class Block:
    """The schedule of ticks ``start .. end−1`` as Python lists (cheap per-tick indexing)."""

    start: int
    end: int
    delay: list[float]
    lost: list[bool]
    target: list[int]


def buffered_block(config: BufferedDelay, ticks: np.ndarray, dt: float) -> tuple[np.ndarray,
                                                                                np.ndarray]:
    """Delays (s) and visible-from ticks (int64) of the packets sent at ``ticks`` (buffered).

    Release tick r_j (block: the last tick of j's block; fifo: j + N − 1); visible from
    r_j + max(1, ceil(latency/dt)); delay (r_j − j)·dt + latency.
    """
    size = config.size
    if config.release == "block":
        release = (ticks // size) * size + (size - 1)
    else:
        release = ticks + (size - 1)
    travel = max(1, math.ceil(config.latency / dt - TICK_TOL))
    return (release - ticks) * dt + config.latency, release + travel


def lag_bound(config: LineConfig, stream: DelayStream | None, dt: float) -> int | None:
    """Largest ``k − target`` (theory) or ``target − k`` (packet) the line can produce (ticks);
    None when the delay has no bound (exponential or normal jitter without ``max_delay``)."""
    if isinstance(config, BufferedDelay):
        waits = config.size - 1
        return waits + max(1, math.ceil(config.latency / dt - TICK_TOL))
    assert stream is not None
    if stream.max_delay is None:
        return None
    return max(1, math.ceil(stream.max_delay / dt - TICK_TOL))


class LineSchedule:
    """Incremental schedule of one line (see the module docstring)."""

    def __init__(self, config: LineConfig, *, dt: float, timing: str, entropy: list[int],
                 base_dir: Path | None) -> None:
        self.config = config
        self.dt = dt
        self.timing = timing
        self._entropy = entropy
        self._stream = None if isinstance(config, BufferedDelay) else make_stream(config, base_dir)
        self._loss = make_loss_stream(config.loss)
        self.lag_bound = lag_bound(config, self._stream, dt)
        self.reset()

    @property
    def end_time(self) -> float | None:
        """Last tick time with a delay (s), None if unlimited (a trace with beyond='error')."""
        return None if self._stream is None else self._stream.end_time

    def check_horizon(self, n_ticks: int) -> None:
        """Raise :class:`ConfigError` now if a run of ``n_ticks`` ticks outlasts the delays."""
        end = self.end_time
        t_last = (n_ticks - 1) * self.dt
        if end is not None and t_last > end + 1e-9:
            raise ConfigError(self._past_end(t_last))

    def reset(self) -> None:
        """Rebuild the generators from the entropy; the next block starts at tick 0."""
        delay_ss, loss_ss = np.random.SeedSequence(self._entropy).spawn(2)
        if self._stream is not None:
            self._stream.reset(np.random.default_rng(delay_ss))
        self._loss.reset(np.random.default_rng(loss_ss))
        self._next = 0

    def block(self, k: int) -> Block:
        """The block starting at tick ``k``, which must be where the previous block ended."""
        if k != self._next:
            raise RuntimeError(f"schedule: block asked at tick {k}, expected {self._next}")
        dt = self.dt
        ticks = np.arange(k, k + BLOCK, dtype=np.int64)
        if self._stream is None:
            assert isinstance(self.config, BufferedDelay)
            delay, target = buffered_block(self.config, ticks, dt)
        else:
            delay = self._stream.delays(ticks * dt)
            bad = np.flatnonzero(~np.isfinite(delay) | (delay < 0.0))
            if bad.size:
                first = int(bad[0])
                if first == 0:
                    raise ConfigError(self._bad_delay(k, float(delay[0])))
                ticks, delay = ticks[:first], delay[:first]  # stop before the bad tick
            if self.timing == "packet":
                lag = np.maximum(np.ceil(delay / dt - TICK_TOL).astype(np.int64), 1)
                target = ticks + lag
            else:
                target = np.floor(ticks - delay / dt + TICK_TOL).astype(np.int64)
                target = np.minimum(target, ticks - 1)
        # the loss stream advances by exactly the ticks of this block (kept in tick order)
        lost = self._loss.block(ticks.size)
        if self.timing == "packet":
            delay = np.where(lost, np.nan, delay)
        self._next = k + ticks.size
        return Block(k, self._next, delay.tolist(), lost.tolist(), target.tolist())

    def _bad_delay(self, k: int, value: float) -> str:
        t = k * self.dt
        if isinstance(self._stream, TraceStream) and not math.isfinite(value):
            return self._past_end(t)
        return (f"delay line ({self.config.kind}): delay at t = {t:.6g} s is {value}; expected "
                "a finite delay >= 0")

    def _past_end(self, t: float) -> str:
        assert isinstance(self._stream, TraceStream)
        return self._stream.past_end(t)
