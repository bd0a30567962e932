"""Delay streams: the delay τ(t) of a time-based profile, computed a block of ticks at a time.

A stream maps the times of consecutive ticks (s, shape (n,), ``t = k·dt``, increasing) to their
delays (s, shape (n,)). Blocks must be asked for in tick order, each starting where the last one
ended; splitting a run into blocks of any sizes gives exactly the values one call over the whole
run gives. That is what lets a line compute its schedule incrementally for a run of unknown
length: the random streams draw from their generator in the same order as a single vectorised
draw would (numpy's ``Generator`` fills ``random``/``uniform``/``exponential``/``normal`` arrays
element by element from one bit stream, so consecutive draws of one method concatenate to one
draw of the summed size), the deterministic ones are elementwise, and a trace's table is read
once, at construction.

Each stream also states ``max_delay`` (s), an upper bound on every delay it can give (None: no
bound), which sizes the line's ring of packets, and ``end_time`` (s), the last time it has a
delay for (None: any time).

``buffered`` is not time-based (its delay comes from the sender's buffer) and has no stream:
see :func:`teleop_sim.core.channel.schedule.buffered_block`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Protocol

import numpy as np

from teleop_sim.core.channel.profiles import (
    BoundedRandomDelay,
    ConstantDelay,
    FunctionDelay,
    JitterDelay,
    LineConfig,
    TraceDelay,
)
from teleop_sim.core.channel.tables import check_increasing, read_numeric_csv, resolve_data_file
from teleop_sim.core.errors import ConfigError

# waypoints of a bounded_random delay are drawn in batches of this many; fixed, so a longer run
# draws the same prefix of waypoints (and so do the old full-run and the block-wise draws)
_WAYPOINT_BATCH = 256


class DelayStream(Protocol):
    """τ at the times of consecutive blocks of ticks (see the module docstring)."""

    max_delay: float | None
    """Upper bound on every delay (s); None when the profile has none (unbounded jitter)."""
    end_time: float | None
    """Last send/receive time with a delay (s); None: every time has one."""

    def reset(self, rng: np.random.Generator) -> None:
        """Start again from t = 0 drawing from ``rng`` (ignored by deterministic streams)."""

    def delays(self, t: np.ndarray) -> np.ndarray:
        """Delays (s, shape (n,)) at ``t`` (s, shape (n,)), the block right after the last one.

        Past ``end_time`` the delay is NaN.
        """


class ConstantStream:
    """τ = delay."""

    end_time = None

    def __init__(self, config: ConstantDelay) -> None:
        self.value = config.delay
        self.max_delay: float | None = config.delay

    def reset(self, rng: np.random.Generator) -> None:
        del rng

    def delays(self, t: np.ndarray) -> np.ndarray:
        return np.full(t.shape, self.value)


class FunctionStream:
    """τ(t) = offset + amplitude·sin(ω t + phase), evaluated elementwise (Do & Namerikawa)."""

    end_time = None

    def __init__(self, config: FunctionDelay) -> None:
        self.offset, self.amplitude = config.offset, config.amplitude
        self.omega, self.phase = config.omega, config.phase
        self.max_delay: float | None = config.offset + abs(config.amplitude)

    def reset(self, rng: np.random.Generator) -> None:
        del rng

    def delays(self, t: np.ndarray) -> np.ndarray:
        # max(.., 0) only removes rounding below zero when offset == |amplitude|.
        return np.maximum(self.offset + self.amplitude * np.sin(self.omega * t + self.phase), 0.0)


class BoundedRandomStream:
    """Delgado eqs (2)-(3): τ = h + η(t), η piecewise linear between random waypoints.

    The generator (see :class:`~teleop_sim.core.channel.profiles.BoundedRandomDelay`): η(0) uniform
    in [-κ, κ], then batches of 256 waypoints (targets uniform in [-κ, κ], then slopes uniform in
    [d/2, d]) drawn whenever the times asked for reach past the last waypoint. Only the
    waypoints from the segment holding the current block on are kept.
    """

    end_time = None

    def __init__(self, config: BoundedRandomDelay) -> None:
        self.h, self.kappa, self.d = config.h, config.kappa, config.d
        self.max_delay: float | None = config.h + config.kappa
        self._constant = config.kappa == 0.0 or config.d == 0.0
        self._rng: np.random.Generator | None = None
        self._knot_t = np.zeros(1)
        self._knot_v = np.zeros(1)

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng
        if self._constant:
            return
        self._knot_t = np.zeros(1)
        self._knot_v = np.array([rng.uniform(-self.kappa, self.kappa)])

    def delays(self, t: np.ndarray) -> np.ndarray:
        if self._constant or t.size == 0:
            return np.full(t.shape, self.h)
        assert self._rng is not None, "reset() first"
        rng, kappa, d = self._rng, self.kappa, self.d
        knot_t, knot_v = self._knot_t, self._knot_v
        # drop the waypoints before the segment holding t[0]; np.interp reads only the segment
        # around each time, so the values do not change
        first = max(int(np.searchsorted(knot_t, t[0], side="right")) - 1, 0)
        knot_t, knot_v = knot_t[first:], knot_v[first:]
        t_end = float(t[-1])
        new_t, new_v = [knot_t], [knot_v]
        last_t, last_v = float(knot_t[-1]), float(knot_v[-1])
        while last_t <= t_end:
            targets = rng.uniform(-kappa, kappa, size=_WAYPOINT_BATCH)
            slopes = rng.uniform(0.5 * d, d, size=_WAYPOINT_BATCH)
            values = np.concatenate(([last_v], targets))
            # A zero-length segment (target equal to the current value) has probability zero;
            # the floor keeps waypoint times strictly increasing for np.interp anyway.
            durations = np.maximum(np.abs(np.diff(values)) / slopes, 1e-12)
            times = last_t + np.cumsum(durations)
            new_t.append(times)
            new_v.append(targets)
            last_t, last_v = float(times[-1]), float(targets[-1])
        if len(new_t) > 1:
            knot_t, knot_v = np.concatenate(new_t), np.concatenate(new_v)
        self._knot_t, self._knot_v = knot_t, knot_v
        return self.h + np.interp(t, knot_t, knot_v)


def jitter_bound(config: JitterDelay) -> float | None:
    """Upper bound on a jitter delay (s): base + scale (uniform), else ``max_delay``; None for
    exponential or normal jitter (scale > 0) without ``max_delay``."""
    if config.distribution == "uniform" or config.scale == 0.0:
        upper = config.base + config.scale if config.distribution == "uniform" else config.base
    else:
        upper = math.inf
    if config.max_delay is not None:
        upper = min(upper, config.max_delay)
    return upper if math.isfinite(upper) else None


class JitterStream:
    """τ = clip(base + J, 0, max_delay), J i.i.d. per tick, drawn a block at a time."""

    end_time = None

    def __init__(self, config: JitterDelay) -> None:
        self.config = config
        self.max_delay: float | None = jitter_bound(config)
        self._rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng

    def delays(self, t: np.ndarray) -> np.ndarray:
        assert self._rng is not None, "reset() first"
        config, rng, n = self.config, self._rng, t.size
        if config.distribution == "uniform":
            jitter = rng.uniform(0.0, config.scale, size=n)
        elif config.distribution == "exponential":
            jitter = rng.exponential(config.scale, size=n) if config.scale > 0 else np.zeros(n)
        else:
            jitter = rng.normal(0.0, config.scale, size=n)
        upper = math.inf if config.max_delay is None else config.max_delay
        return np.clip(config.base + jitter, 0.0, upper)


class TraceStream:
    """Replay of a CSV ``send_time, delay`` table (read once, here), see ``TraceDelay``."""

    def __init__(self, config: TraceDelay, base_dir: Path | None) -> None:
        self.what = what = f"trace delay '{config.file}'"
        path = resolve_data_file(config.file, base_dir, what=what)
        table = read_numeric_csv(path, what=what, min_columns=2)
        if table.shape[1] != 2:
            raise ConfigError(
                f"{what}: {path} has {table.shape[1]} columns; expected 2 (send_time, delay)"
            )
        times, delays = table[:, 0], table[:, 1]
        check_increasing(times, what=f"{what} send_time")
        negative = np.flatnonzero(delays < 0.0)
        if negative.size:
            i = int(negative[0])
            raise ConfigError(
                f"{what}: data row {i + 1} has delay {float(delays[i])} s; expected >= 0"
            )
        times = times - times[0]
        delays = config.scale * delays + config.offset
        self.t_last = float(times[-1])
        self.period = math.inf
        if config.beyond == "repeat":
            if times.size < 2:
                raise ConfigError(f"{what}: beyond = 'repeat' needs at least 2 rows")
            self.period = self.t_last + float(times[-1] - times[-2])
            if config.interpolation == "linear":
                times = np.append(times, self.period)
                delays = np.append(delays, delays[0])
        self.config = config
        self._times, self._delays = times, delays
        # interpolation stays between rows, so the largest row bounds every delay
        self.max_delay: float | None = float(delays.max())
        self.end_time: float | None = self.t_last if config.beyond == "error" else None

    def past_end(self, t: float) -> str:
        """The error for a run that needs a delay at ``t`` (s) past the trace's end."""
        return (
            f"{self.what}: the run needs delays up to t = {t:.6g} s but the trace ends at "
            f"{self.t_last:.6g} s; use a longer trace or beyond = 'hold' / 'repeat'"
        )

    def reset(self, rng: np.random.Generator) -> None:
        del rng

    def delays(self, t: np.ndarray) -> np.ndarray:
        tq = t
        if self.config.beyond == "repeat":
            # Wrap with a tolerance: t = 60 ms must map to 0, not to 59.999... ms (fmod would).
            tq = np.maximum(t - self.period * np.floor(t / self.period + 1e-9), 0.0)
        times, delays = self._times, self._delays
        if self.config.interpolation == "linear":
            out = np.interp(tq, times, delays)
        else:
            idx = np.searchsorted(times, tq + 1e-12, side="right") - 1
            out = delays[np.clip(idx, 0, times.size - 1)]
        if self.end_time is not None:
            out = np.where(t > self.end_time + 1e-9, np.nan, out)
        return out


def make_stream(config: LineConfig, base_dir: Path | None) -> DelayStream:
    """The delay stream of ``config`` (not ``buffered``). Reads trace files now."""
    if isinstance(config, ConstantDelay):
        return ConstantStream(config)
    if isinstance(config, FunctionDelay):
        return FunctionStream(config)
    if isinstance(config, BoundedRandomDelay):
        return BoundedRandomStream(config)
    if isinstance(config, JitterDelay):
        return JitterStream(config)
    if isinstance(config, TraceDelay):
        return TraceStream(config, base_dir)
    raise ConfigError(f"delay kind '{config.kind}' has no time-based delay stream")
