"""The Pacer (teleop_sim.engine.pacing): absolute deadlines, lateness counts, fixed memory.

Most tests drive it with a fake clock (a pure function of the calls made: the clock advances
only when the loop "works" or "sleeps"), so every figure is known exactly; one test paces a
real loop on the real clock.
"""

from __future__ import annotations

import math
import time

import pytest

from teleop_sim.engine.pacing import BINS_PER_DECADE, Pacer


class FakeClock:
    """Seconds that advance only through ``work(s)`` and the pacer's ``sleep(s)``."""

    def __init__(self, t: float = 100.0) -> None:
        self.t = t
        self.sleeps: list[float] = []

    def __call__(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.sleeps.append(s)
        self.t += s

    def work(self, s: float) -> None:
        self.t += s


def _pacer(clock: FakeClock, dt: float = 0.001, speed: float = 1.0) -> Pacer:
    return Pacer(dt, speed=speed, clock=clock, sleep=clock.sleep)


def test_on_time_loop_sleeps_to_absolute_deadlines():
    clock = FakeClock()
    p = _pacer(clock)
    p.start()
    for k in range(1000):
        p.wait(k)
        # the tick starts exactly at its deadline t0 + k·dt (the fake sleep is exact)
        assert clock.t == pytest.approx(100.0 + k * 0.001, abs=1e-12)
        clock.work(0.0004)
    t = p.timing()
    assert t["overruns"] == 0 and t["ticks"] == 1000
    assert t["lateness_max_s"] == 0.0 and t["lateness_p99_s"] == 0.0
    # 999 ticks of simulated time in 999 periods of wall time: real time (rounding of t only)
    assert t["realtime_factor"] == pytest.approx(1.0, rel=1e-9)
    assert t["wall_s"] == pytest.approx(0.999, rel=1e-9)


def test_a_stall_is_caught_up_without_moving_later_deadlines():
    """A 5.2 ms stall at tick 10: ticks 11-15 are already due (overruns, run back to back),
    tick 16 is on time again at t0 + 16 ms — the deadlines are absolute."""
    clock = FakeClock()
    p = _pacer(clock)
    p.start()
    t0 = clock.t
    starts = {}
    for k in range(30):
        p.wait(k)
        starts[k] = clock.t
        clock.work(0.0001 + (0.0052 if k == 10 else 0.0))
    # tick 10 ends at t0 + 10 + 5.3 ms = t0 + 15.3 ms: ticks 11..15 are due (0.1 ms each)
    assert p.overruns == 5
    for k in range(11, 16):
        assert starts[k] > t0 + k * 0.001  # late: started at once, no sleep
    assert starts[16] == pytest.approx(t0 + 0.016, abs=1e-12)
    # the latest tick is 11: 4.3 ms late (15.3 ms − 11 ms)
    assert p.timing()["lateness_max_s"] == pytest.approx(0.0043, abs=1e-12)


def test_speed_scales_the_deadlines():
    clock = FakeClock()
    p = _pacer(clock, dt=0.001, speed=2.0)
    p.start()
    for k in range(101):
        p.wait(k)
    assert clock.t - 100.0 == pytest.approx(0.050, abs=1e-12)  # 100 ticks at 0.5 ms
    assert p.timing()["realtime_factor"] == pytest.approx(2.0, rel=1e-9)


def test_a_slow_loop_reports_its_real_time_factor_and_percentiles():
    """Every tick costs 2 ms of a 1 ms period: every tick after the first is an overrun, the
    loop runs at half real time, tick k is k ms late."""
    clock = FakeClock()
    p = _pacer(clock)
    p.start()
    n = 1001
    for k in range(n):
        p.wait(k)
        clock.work(0.002)
    t = p.timing()
    assert t["overruns"] == n - 1
    assert t["realtime_factor"] == pytest.approx(0.5, rel=1e-9)
    assert t["lateness_max_s"] == pytest.approx(1.0, rel=1e-9)  # tick 1000: 1 s late
    # lateness is uniform on 0 .. 1 s: the median 0.5 s and p99 0.99 s, within one bin
    # (percentiles are the upper edge of their bin: at most 10^(1/20) ≈ 12 % above)
    ratio = 10 ** (1 / BINS_PER_DECADE)
    assert 0.5 <= t["lateness_p50_s"] <= 0.5 * ratio
    assert 0.99 <= t["lateness_p99_s"] <= min(0.99 * ratio, 1.0)


def test_resume_after_a_pause_neither_counts_the_pause_nor_time():
    clock = FakeClock()
    p = _pacer(clock)
    p.start()
    for k in range(100):
        p.wait(k)
    clock.work(7.0)  # paused for 7 s of wall time at tick 100
    p.resume(100)
    for k in range(100, 201):
        p.wait(k)
    t = p.timing()
    assert t["overruns"] == 0 and t["lateness_max_s"] == 0.0
    assert t["realtime_factor"] == pytest.approx(1.0, rel=1e-9)


def test_an_early_wake_sleeps_again():
    """time.sleep may return early (a signal handler ran): wait sleeps the rest."""
    clock = FakeClock()
    short = []

    def sleep(s: float) -> None:
        short.append(s)
        clock.t += s / 2 if len(short) == 1 else s

    p = Pacer(0.001, clock=clock, sleep=sleep)
    p.start()
    p.wait(0)
    p.wait(1)
    assert len(short) == 2 and clock.t == pytest.approx(100.001, abs=1e-12)


def test_memory_does_not_grow_with_ticks():
    clock = FakeClock()
    p = _pacer(clock)
    p.start()
    size = p._counts.nbytes
    for k in range(20000):
        p.wait(k)
        clock.work(0.0011 if k % 7 == 0 else 0.0002)
    assert p._counts.nbytes == size and p.ticks == 20000


def test_bad_arguments_and_order():
    with pytest.raises(ValueError, match="dt"):
        Pacer(0.0)
    with pytest.raises(ValueError, match="speed"):
        Pacer(0.001, speed=math.inf)
    with pytest.raises(RuntimeError, match="start"):
        Pacer(0.001).wait(0)
    assert math.isnan(Pacer(0.001).timing()["realtime_factor"])


def test_real_clock_keeps_real_time():
    """200 ticks of 1 ms on the real clock (0.2 s). Tolerances are loose on purpose (a shared
    2-core machine): the loop must neither run ahead of the deadlines (it cannot: it sleeps
    until each) nor lose more than 20 % to sleeping's overshoot on average."""
    p = Pacer(0.001)
    p.start()
    t0 = time.perf_counter()
    for k in range(200):
        p.wait(k)
        assert time.perf_counter() >= p.deadline(k)
    wall = time.perf_counter() - t0
    t = p.timing()
    assert wall >= 0.199  # 199 periods at least: never ahead of the deadlines
    assert t["ticks"] == 200
    assert 0.8 < t["realtime_factor"] <= 1.0 + 1e-9
    assert t["lateness_p50_s"] <= t["lateness_p99_s"] <= t["lateness_max_s"] * 1.0 + 1e-12
