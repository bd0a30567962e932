"""Pace a tick loop to the wall clock: absolute deadlines, counted lateness, Δt never changed.

A :class:`Pacer` holds the loop's tick k until its deadline ``t0 + k·dt/speed`` (``t0`` = the
clock at :meth:`Pacer.start`). The deadlines are absolute, so a late tick does not shift the
later ones: when the loop falls behind (a slow tick, a descheduled process) the next ticks run
back to back until it has caught up, and the simulation clock (t_k = k·Δt) is never changed —
the physics is exactly that of the unpaced loop. How late each tick started is counted:

- *lateness* of tick k = (clock when :meth:`Pacer.wait` returns) − deadline_k, ≥ 0 (s): the
  sleep's overshoot for a tick on time, the backlog for a tick that was already due;
- an *overrun* is a tick whose deadline had already passed when :meth:`Pacer.wait` was called
  (the previous tick's work, or a stall, took longer than its share).

:meth:`Pacer.timing` reports ``realtime_factor`` (simulated seconds per wall second between
the start and the latest tick: ≈ ``speed`` when the loop keeps up, less when it cannot),
``lateness_p50_s``, ``lateness_p99_s``, ``lateness_max_s``, ``overruns``, ``ticks`` and
``wall_s``. The percentiles come from a fixed histogram of log-spaced bins
(:data:`BINS_PER_DECADE` per decade from :data:`LATENESS_MIN_S` to :data:`LATENESS_MAX_S`), so
memory does not grow with the run's length; a percentile is the upper edge of the bin holding
it (at most a factor 10^(1/BINS_PER_DECADE) ≈ 1.12 above the true value; 0 when the ticks below
it were exactly on time), the maximum is exact.

Sleeping is ``time.sleep`` until the deadline: Linux wakes a sleeper some 50-100 µs late, which
is counted as lateness like any other. Spinning for the last part would be more exact and would
burn a core the other processes of a shared machine need.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

LATENESS_MIN_S = 1e-7
"""Lower edge (s) of the histogram's first log bin; lateness below it (but > 0) lands in it."""
LATENESS_MAX_S = 100.0
"""Upper edge (s) of the last log bin; anything later lands in the last bin (max is exact)."""
BINS_PER_DECADE = 20


class Pacer:
    """Hold tick k until ``t0 + k·dt/speed`` on ``clock`` (s); count how late ticks start.

    ``dt`` is the simulation's tick period (s), ``speed`` the wall-clock speed-up (2.0: twice
    real time; 1.0: real time). ``clock`` returns seconds (default :func:`time.perf_counter`);
    ``sleep`` sleeps seconds (default :func:`time.sleep`) — a test passes a fake clock and a
    sleep that advances it.
    """

    def __init__(self, dt: float, *, speed: float = 1.0,
                 clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt = {dt!r}; expected a tick period > 0 (s)")
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"speed = {speed!r}; expected a factor > 0 (1.0 = real time)")
        self.dt = float(dt)
        self.speed = float(speed)
        self.clock = clock
        self.sleep = sleep
        self.period = self.dt / self.speed  # wall seconds per tick
        decades = math.log10(LATENESS_MAX_S / LATENESS_MIN_S)
        self._nbins = round(decades * BINS_PER_DECADE)
        # upper edges of the log bins; bin 0 (before them) counts ticks exactly on time
        self._edges = LATENESS_MIN_S * 10.0 ** (np.arange(1, self._nbins + 1) / BINS_PER_DECADE)
        self._counts = np.zeros(self._nbins + 1, dtype=np.int64)
        self.t0 = math.nan
        self._reset_counts()

    def _reset_counts(self) -> None:
        self._counts[:] = 0
        self.ticks = 0
        self.overruns = 0
        self.lateness_max = 0.0
        self.k_last = -1
        self.t_last = math.nan

    def start(self) -> None:
        """Start the clock: t0 = clock(); tick k's deadline is t0 + k·dt/speed. Resets the
        counts (a paused loop calls :meth:`start` again with its tick offset in mind)."""
        self._reset_counts()
        self.t0 = self.clock()

    def resume(self, k: int) -> None:
        """Re-anchor the deadlines so that tick k is due now (after a pause: the paused wall
        time is neither lateness nor simulated time); the counts are kept."""
        if math.isnan(self.t0):
            raise RuntimeError("Pacer.resume before Pacer.start")
        # realtime_factor = k_last·dt / (t_last − t0) then leaves the pause out too
        self.t0 = self.clock() - k * self.period

    def deadline(self, k: int) -> float:
        """Wall-clock time (s, on ``clock``) tick k is due."""
        return self.t0 + k * self.period

    def wait(self, k: int) -> None:
        """Sleep until tick k's deadline; if it has passed, count the lateness and return at
        once (the loop then catches up; Δt is never changed)."""
        if math.isnan(self.t0):
            raise RuntimeError("Pacer.wait before Pacer.start")
        due = self.t0 + k * self.period
        now = self.clock()
        if now > due:
            self.overruns += 1
        else:
            while now < due:  # sleep may return early (signals): sleep again
                self.sleep(due - now)
                now = self.clock()
        self._count(now - due)
        self.ticks += 1
        self.k_last = k
        self.t_last = now

    def _count(self, late: float) -> None:
        if late <= 0.0:
            self._counts[0] += 1
            return
        if late > self.lateness_max:
            self.lateness_max = late
        # bin i >= 1 holds lateness in (edge[i-2], edge[i-1]]; below LATENESS_MIN_S: bin 1
        i = int(np.searchsorted(self._edges, late, side="left")) + 1
        self._counts[min(i, self._nbins)] += 1

    def percentile(self, q: float) -> float:
        """Upper edge (s) of the histogram bin holding the q-quantile (0 < q <= 1) of the
        lateness, never above the exact maximum; NaN before any tick."""
        if self.ticks == 0:
            return math.nan
        rank = math.ceil(q * self.ticks)
        cum = np.cumsum(self._counts)
        i = int(np.searchsorted(cum, max(rank, 1), side="left"))
        if i == 0:
            return 0.0
        return float(min(self._edges[i - 1], self.lateness_max))

    def timing(self) -> dict[str, float]:
        """``realtime_factor`` (simulated s per wall s from the start to the latest tick's
        start; NaN before a second tick), ``lateness_p50_s``, ``lateness_p99_s``,
        ``lateness_max_s`` (s), ``overruns``, ``ticks``, ``wall_s`` (s from start to the
        latest tick's start), ``speed`` (the pace asked for)."""
        wall = self.t_last - self.t0 if self.ticks else 0.0
        sim = self.k_last * self.dt if self.ticks else 0.0
        return {
            "realtime_factor": sim / wall if wall > 0 else math.nan,
            "lateness_p50_s": self.percentile(0.5),
            "lateness_p99_s": self.percentile(0.99),
            "lateness_max_s": float(self.lateness_max) if self.ticks else math.nan,
            "overruns": float(self.overruns),
            "ticks": float(self.ticks),
            "wall_s": float(wall),
            "speed": self.speed,
        }
