"""Tests of teleop_sim.channel: arrival timelines, loss statistics, ordering, validation."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pydantic import TypeAdapter, ValidationError

from teleop_sim.channel import (
    ChannelConfig,
    DelayLine,
    GilbertElliottLoss,
    LineConfig,
    build_channel,
    draw_losses,
)
from teleop_sim.errors import ConfigError

from .conftest import indented_block_after

DATA = Path(__file__).parent / "data"
DT = 0.001
LINE = TypeAdapter(LineConfig)


def make_line(spec: dict, n: int = 2000, *, timing: str = "packet", seed: int = 0, **kw):
    return DelayLine(
        LINE.validate_python(spec),
        dt=kw.pop("dt", DT),
        n_ticks=n,
        width=1,
        initial=np.array([-1.0]),
        rng=np.random.default_rng(seed),
        timing=timing,
        base_dir=kw.pop("base_dir", DATA),
    )


def run_counter(line: DelayLine) -> np.ndarray:
    """Drive the line like the loop (receive then send), payload = send tick; return reads."""
    seen = np.empty(line.n_ticks)
    payload = np.zeros(1)
    for k in range(line.n_ticks):
        seen[k] = line.receive(k)[0]
        payload[0] = k
        line.send(k, payload)
    return seen


def newest_arrived_reference(arrival_ticks: list[int], n: int) -> np.ndarray:
    """Independent reference: newest send tick among packets with arrival <= k (-1: none)."""
    held = np.full(n, -1)
    best = -1
    by_arrival: dict[int, list[int]] = {}
    for j, a in enumerate(arrival_ticks):
        if a is not None and a < n:
            by_arrival.setdefault(a, []).append(j)
    for k in range(n):
        for j in by_arrival.get(k, []):
            best = max(best, j)
        held[k] = best
    return held


# --- exact arrival timelines -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("delay", "lag"),
    [(0.05, 50), (0.0, 1), (0.0105, 11), (0.001, 1), (0.0004, 1), (0.25, 250)],
)
def test_constant_delay_timeline_is_exact(delay: float, lag: int) -> None:
    # A delay of d s is seen ceil(d/dt) ticks later (0.05/0.001 is exactly 50 despite rounding),
    # and 0 s at the next tick because the loop reads before it sends.
    line = make_line({"kind": "constant", "delay": delay}, n=600)
    seen = run_counter(line)
    k = np.arange(600)
    expected = np.where(k >= lag, k - lag, -1.0)  # -1.0 is the initial payload
    np.testing.assert_array_equal(seen, expected)
    assert line.max_delay_ticks == lag
    np.testing.assert_array_equal(line.age[lag:], np.full(600 - lag, lag * DT))
    assert np.all(np.isnan(line.age[:lag]))
    assert line.delay[0] == delay


def test_asymmetric_delays_and_force_loop_back() -> None:
    # Cho & Park eq. (8): the slave obtains f_e(t - T1 - T2) by sending f_e to the master and
    # having it echoed back. With T1 = 50 ms forward, T2 = 20 ms backward: exactly 70 ticks.
    cfg = ChannelConfig.model_validate(
        {
            "forward": {"kind": "constant", "delay": 0.05},
            "backward": {"kind": "constant", "delay": 0.02},
        }
    )
    n = 400
    ch = build_channel(
        cfg,
        dt=DT,
        n_ticks=n,
        forward_width=1,
        backward_width=1,
        forward_initial=np.array([-1.0]),
        backward_initial=np.array([-1.0]),
        seed=3,
        base_dir=None,
    )
    at_slave = np.empty(n)
    at_master = np.empty(n)
    for k in range(n):
        rx_f = ch.forward.receive(k)
        rx_b = ch.backward.receive(k)
        at_slave[k], at_master[k] = rx_f[0], rx_b[0]
        ch.forward.send(k, rx_b.copy())  # master echoes what it received
        ch.backward.send(k, np.array([float(k)]))  # slave sends f_e(k) = k
    k = np.arange(n)
    np.testing.assert_array_equal(at_master, np.where(k >= 20, k - 20, -1.0))
    # Before tick 50 the slave holds the initial; then the echo of the master's initial until
    # the first real sample has made the round trip at tick 70.
    np.testing.assert_array_equal(at_slave, np.where(k >= 70, k - 70, -1.0))
    assert ch.forward.max_delay_ticks == 50 and ch.backward.max_delay_ticks == 20


def test_sinusoidal_delay_packet_timeline_matches_brute_force() -> None:
    # Do & Namerikawa Sec. 6: T(t) = 0.5 sin 0.3t + 0.6 s; 22 s covers a full period (20.9 s).
    n = 22000
    line = make_line(
        {"kind": "function", "offset": 0.6, "amplitude": 0.5, "angular_frequency": 0.3}, n=n
    )
    t = np.arange(n) * DT
    expected_delay = 0.5 * np.sin(0.3 * t) + 0.6
    # Same formula evaluated in a different order: equal to rounding (1e-12 s << 1 tick).
    np.testing.assert_allclose(line.delay, expected_delay, rtol=0, atol=1e-12)
    arrivals = [j + max(1, math.ceil(expected_delay[j] / DT - 1e-9)) for j in range(n)]
    np.testing.assert_array_equal(line.arrival, arrivals)
    np.testing.assert_array_equal(line.held, newest_arrived_reference(arrivals, n))
    seen = run_counter(line)
    np.testing.assert_array_equal(seen, np.where(line.held >= 0, line.held, -1.0))
    # |τ'| <= 0.15 < 1: packets stay in order, and the longest delay is 1.1 s.
    assert np.all(np.diff(line.arrival) >= 0)
    assert line.max_delay_ticks == 1100


def test_sinusoidal_delay_theory_timing_reads_t_minus_tau_t() -> None:
    n = 22000
    spec = {"kind": "function", "offset": 0.6, "amplitude": 0.5, "frequency": 0.3 / (2 * np.pi)}
    line = make_line(spec, n=n, timing="theory")
    k = np.arange(n)
    tau = 0.5 * np.sin(0.3 * k * DT) + 0.6
    # The read sample j satisfies j·dt <= t - τ(t) < (j+1)·dt (1e-9-tick tolerance on edges).
    j = line.held
    valid = j >= 0
    assert np.all(j[valid] - 1e-9 <= k[valid] - tau[valid] / DT)
    assert np.all(k[valid] - tau[valid] / DT < j[valid] + 1 + 1e-9)
    assert np.all(k[~valid] - tau[~valid] / DT < 1e-9)
    seen = run_counter(line)
    np.testing.assert_array_equal(seen, np.where(valid, j, -1.0))


def test_theory_timing_with_loss_holds_the_last_readable_sample() -> None:
    spec = {
        "kind": "function",
        "offset": 0.02,
        "amplitude": 0.015,
        "angular_frequency": 20.0,  # |τ'| up to 0.3
        "loss": {"kind": "bernoulli", "p": 0.25},
    }
    line = make_line(spec, n=3000, timing="theory")
    tau = 0.02 + 0.015 * np.sin(20.0 * np.arange(3000) * DT)
    held = -1
    for k in range(3000):
        j = min(math.floor(k - tau[k] / DT + 1e-9), k - 1)
        if j >= 0 and not line.lost[j]:
            held = j
        assert line.held[k] == held


def test_theory_and_packet_agree_for_constant_delay() -> None:
    a = make_line({"kind": "constant", "delay": 0.0375}, n=500, timing="packet")
    b = make_line({"kind": "constant", "delay": 0.0375}, n=500, timing="theory")
    np.testing.assert_array_equal(a.held, b.held)


def test_buffered_block_release_timeline() -> None:
    # Cho & Park Sec. 5: N = 4 samples are written, then sent together. With zero latency the
    # block released during tick 3's send is first seen at tick 4, and the receiver jumps to
    # its newest sample (3); the held send tick steps 3, 7, 11, ...
    line = make_line({"kind": "buffered", "size": 4}, n=20)
    seen = run_counter(line)
    expected = [-1, -1, -1, -1, 3, 3, 3, 3, 7, 7, 7, 7, 11, 11, 11, 11, 15, 15, 15, 15]
    np.testing.assert_array_equal(seen, expected)
    # Sample 4b+i waits (3 - i) ticks in the buffer: delays 3, 2, 1, 0 ms.
    np.testing.assert_allclose(line.delay[:8], [3e-3, 2e-3, 1e-3, 0.0] * 2, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(line.arrival[:8], [4, 4, 4, 4, 8, 8, 8, 8])


def test_buffered_block_with_latency_and_fifo() -> None:
    # Latency 2.5 ms after release at tick 4b+3: seen at 4b+3+ceil(2.5) = 4b+6.
    line = make_line({"kind": "buffered", "size": 4, "latency": 0.0025}, n=3000)
    k = np.arange(3000)
    release = (k // 4) * 4 + 3
    np.testing.assert_array_equal(line.arrival, release + 3)
    np.testing.assert_allclose(line.delay, (release - k) * DT + 0.0025, rtol=0, atol=1e-15)
    # FIFO of N = 4: sample j leaves when it is the oldest of a full buffer, i.e. in the send
    # of tick j + 3, and is seen at tick j + 4: a constant 4-tick delay.
    fifo = make_line({"kind": "buffered", "size": 4, "release": "fifo"}, n=3000)
    seen = run_counter(fifo)
    np.testing.assert_array_equal(seen, np.where(k >= 4, k - 4, -1.0))
    one = make_line({"kind": "buffered", "size": 1}, n=50)
    np.testing.assert_array_equal(one.held, make_line({"kind": "constant", "delay": 0.0}, 50).held)


# --- loss ----------------------------------------------------------------------------------------


def test_bernoulli_loss_rate_within_four_standard_errors() -> None:
    n, p = 200_000, 0.1
    line = make_line(
        {"kind": "constant", "delay": 0.0, "loss": {"kind": "bernoulli", "p": p}}, n=n, seed=11
    )
    lost = line.lost
    se = math.sqrt(p * (1 - p) / n)  # binomial standard error of the rate
    assert abs(lost.mean() - p) < 4 * se


def _runs(flags: np.ndarray) -> np.ndarray:
    padded = np.concatenate(([False], flags, [False])).astype(np.int8)
    edges = np.diff(padded)
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


def test_gilbert_elliott_burst_length_and_rate() -> None:
    n, p, r = 400_000, 0.02, 0.25
    cfg = GilbertElliottLoss(p=p, r=r)
    lost = draw_losses(cfg, n, np.random.default_rng(5))
    bursts = _runs(lost)
    # Bursts are Geometric(r): mean 1/r = 4, standard deviation sqrt(1-r)/r.
    se_burst = math.sqrt(1 - r) / r / math.sqrt(bursts.size)
    assert abs(bursts.mean() - 1 / r) < 4 * se_burst
    # Loss rate p/(p+r); a two-state chain's sample mean has asymptotic variance
    # π(1-π)(1+λ)/((1-λ) n) with λ = 1-p-r (its second eigenvalue).
    pi, lam = p / (p + r), 1 - p - r
    se_rate = math.sqrt(pi * (1 - pi) * (1 + lam) / ((1 - lam) * n))
    assert abs(lost.mean() - cfg.loss_rate) < 4 * se_rate
    # Bursty, unlike Bernoulli at the same rate, whose mean run is 1/(1-π) ≈ 1.08.
    assert bursts.mean() > 3


def test_lost_packets_keep_the_last_sample() -> None:
    line = make_line(
        {"kind": "constant", "delay": 0.003, "loss": {"kind": "bernoulli", "p": 0.3}}, n=5000
    )
    seen = run_counter(line)
    lost = line.lost
    assert 0.2 < lost.mean() < 0.4
    # What is seen at tick k is the newest non-lost sample sent at or before k-3.
    newest = -1.0
    for k in range(5000):
        if k >= 3 and not lost[k - 3]:
            newest = k - 3.0
        assert seen[k] == newest
    assert np.all(np.isnan(line.delay[lost])) and np.all(line.arrival[lost] == -1)
    assert not np.any(np.isin(seen, np.flatnonzero(lost)))


def test_late_packets_are_dropped(tmp_path: Path) -> None:
    # Packet 0 takes 10 ms, packet 1 takes 2 ms: 1 arrives (tick 3) before 0 (tick 10); the
    # receiver keeps 1 and ignores 0 when it shows up.
    trace = tmp_path / "reorder.csv"
    trace.write_text("0.000,0.010\n0.001,0.002\n0.002,0.002\n")
    line = make_line(
        {"kind": "trace", "file": str(trace), "interpolation": "previous", "beyond": "hold"},
        n=30,
    )
    seen = run_counter(line)
    assert line.arrival[0] == 10 and line.arrival[1] == 3
    assert 0.0 not in seen
    np.testing.assert_array_equal(seen[:4], [-1, -1, -1, 1])
    np.testing.assert_array_equal(seen[10:13], [8, 9, 10])


def test_jitter_reorders_but_receiver_is_monotone() -> None:
    line = make_line(
        {"kind": "jitter", "base": 0.01, "distribution": "exponential", "scale": 0.004}, n=20000
    )
    held = line.held
    assert np.all(np.diff(held) >= 0)
    arrival = line.arrival
    later_min = np.append(np.minimum.accumulate(arrival[::-1])[::-1][1:], np.iinfo(np.int64).max)
    overtaken = np.flatnonzero(arrival > later_min)  # a newer packet arrived strictly earlier
    # Many packets arrive after a newer one (exp. jitter of 4 ms at 1 ms spacing).
    assert overtaken.size > 1000
    assert not np.any(np.isin(overtaken, held))
    # Mean of base + Exp(4 ms) is 14 ms; 4 standard errors (std of Exp = its mean) of slack.
    assert abs(line.delay.mean() - 0.014) < 4 * 0.004 / math.sqrt(line.n_ticks)


# --- random and trace profiles -------------------------------------------------------------


def test_bounded_random_delay_respects_delgado_bounds() -> None:
    h, kappa, d = 0.25, 0.2, 0.45  # Delgado Fig. 15: h_max = 0.5 s (here 0.45), d = 0.45
    line = make_line(
        {"kind": "bounded_random", "h": h, "kappa": kappa, "d": d, "h_max": 0.5}, n=30000
    )
    tau = line.delay
    assert np.all(np.abs(tau - h) <= kappa + 1e-15)  # eq. (2), exact up to rounding
    assert np.max(np.abs(np.diff(tau))) <= d * DT * (1 + 1e-9)  # eq. (3) on the tick grid
    # It actually wanders: covers most of [h-κ, h+κ] and moves at rates near d.
    assert tau.max() - tau.min() > 1.6 * kappa
    assert np.max(np.abs(np.diff(tau))) > 0.9 * d * DT
    assert np.all(np.diff(line.arrival) >= 0)  # d < 1: no reordering


def test_same_seed_same_bits_and_reset_redraws_identically() -> None:
    spec = {
        "kind": "jitter",
        "base": 0.02,
        "distribution": "normal",
        "scale": 0.003,
        "loss": {"kind": "gilbert_elliott", "p": 0.05, "r": 0.3},
    }
    a = make_line(spec, n=3000, seed=42)
    b = make_line(spec, n=3000, seed=42)
    c = make_line(spec, n=3000, seed=43)
    np.testing.assert_array_equal(a.delay, b.delay)
    np.testing.assert_array_equal(a.lost, b.lost)
    assert not np.array_equal(a.lost, c.lost)
    first = (a.delay.copy(), a.lost.copy(), a.held.copy())
    a.reset()
    for before, after in zip(first, (a.delay, a.lost, a.held), strict=True):
        np.testing.assert_array_equal(before, after)


def test_forward_and_backward_draw_independently() -> None:
    spec = {
        "kind": "bounded_random",
        "h": 0.1,
        "kappa": 0.05,
        "d": 0.3,
        "loss": {"kind": "bernoulli", "p": 0.2},
    }
    cfg = ChannelConfig.model_validate({"forward": spec, "backward": spec})
    kw = dict(
        dt=DT,
        n_ticks=2000,
        forward_width=1,
        backward_width=1,
        forward_initial=np.zeros(1),
        backward_initial=np.zeros(1),
        base_dir=None,
    )
    ch = build_channel(cfg, seed=7, **kw)
    again = build_channel(cfg, seed=7, **kw)
    assert not np.array_equal(ch.forward.delay, ch.backward.delay)
    assert not np.array_equal(ch.forward.lost, ch.backward.lost)
    np.testing.assert_array_equal(ch.backward.delay, again.backward.delay)
    names = set(ch.diagnostics())
    assert {"channel.fwd_delay", "channel.bwd_lost", "channel.fwd_age"} <= names


def test_trace_replay_interpolation_and_repeat() -> None:
    rows = np.loadtxt(DATA / "udp_trace.csv", delimiter=",", skiprows=2)
    n = 51  # 0 .. 50 ms: the trace's span
    lin = make_line({"kind": "trace", "file": "udp_trace.csv"}, n=n)
    np.testing.assert_allclose(
        lin.delay, np.interp(np.arange(n) * DT, rows[:, 0], rows[:, 1]), rtol=0, atol=1e-15
    )
    prev = make_line({"kind": "trace", "file": "udp_trace.csv", "interpolation": "previous"}, n=n)
    idx = np.minimum(np.arange(n) // 10, 5)
    np.testing.assert_array_equal(prev.delay, rows[idx, 1])
    # repeat: period = span + last step = 60 ms; last row holds 10 ms, then wraps to the first.
    rep = make_line(
        {
            "kind": "trace",
            "file": "udp_trace.csv",
            "interpolation": "previous",
            "beyond": "repeat",
            "scale": 0.5,
            "offset": 0.001,
        },
        n=200,
    )
    np.testing.assert_array_equal(rep.delay[60:120], rep.delay[:60])
    np.testing.assert_allclose(
        rep.delay[:60], 0.5 * rows[np.arange(60) // 10, 1] + 0.001, rtol=0, atol=1e-15
    )
    hold = make_line({"kind": "trace", "file": "udp_trace.csv", "beyond": "hold"}, n=100)
    assert np.all(hold.delay[50:] == rows[-1, 1])


# --- validation ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"kind": "constant", "delay": -0.01}, "greater than or equal"),
        ({"kind": "constant", "delay": float("nan")}, "finite|greater than or equal"),
        ({"kind": "constant", "delay": float("inf")}, "finite"),
        ({"kind": "bounded_random", "h": 0.1, "kappa": 0.05, "d": 1.0}, "less than 1"),
        ({"kind": "bounded_random", "h": 0.1, "kappa": 0.2, "d": 0.5}, "kappa = 0.2 > h"),
        (
            {"kind": "bounded_random", "h": 0.1, "kappa": 0.05, "d": 0.5, "h_max": 0.12},
            "exceeds h_max",
        ),
        (
            {"kind": "function", "offset": 0.3, "amplitude": 0.5, "angular_frequency": 1.0},
            "negative",
        ),
        ({"kind": "function", "offset": 0.6, "amplitude": 0.5}, "exactly one"),
        (
            {
                "kind": "function",
                "offset": 0.6,
                "amplitude": 0.5,
                "angular_frequency": 1.0,
                "frequency": 1.0,
            },
            "exactly one",
        ),
        ({"kind": "buffered", "size": 0}, "greater than or equal to 1"),
        ({"kind": "jitter", "base": 0.01, "distribution": "pareto", "scale": 0.1}, "uniform"),
        ({"kind": "constant", "delay": 0.1, "loss": {"kind": "bernoulli", "p": 1.5}}, "less"),
        (
            {
                "kind": "constant",
                "delay": 0.1,
                "loss": {"kind": "gilbert_elliott", "p": 0.1, "r": 0.0},
            },
            "greater than 0",
        ),
        ({"kind": "constant", "delay": 0.1, "jitter": 0.1}, "Extra inputs"),
        ({"kind": "warp", "delay": 0.1}, "does not match any of the expected tags"),
    ],
)
def test_invalid_delay_configs_are_rejected(spec: dict, match: str) -> None:
    with pytest.raises(ValidationError, match=match):
        LINE.validate_python(spec)


def test_buffered_needs_packet_timing() -> None:
    with pytest.raises(ValidationError, match="needs timing = 'packet'"):
        ChannelConfig.model_validate(
            {"timing": "theory", "forward": {"kind": "buffered", "size": 3}}
        )
    with pytest.raises(ConfigError, match="needs timing"):
        make_line({"kind": "buffered", "size": 3}, timing="theory")


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (
            "0.0,0.01\n0.002,0.01\n0.001,0.01\n",
            "data row 3 .t = 0.001. does not come after data row 2",
        ),
        ("0.0,0.01\n0.001,0.01\n0.001,0.01\n", "strictly increasing"),
        ("0.0,0.01\n0.001,-0.002\n", "expected >= 0"),
        ("0.0,0.01\n0.001,nan\n", "non-finite"),
        ("0.0,0.01\n0.001,abc\n", "expected 2 numbers"),
        ("0.0,0.01\n0.001\n", "columns"),
        ("0.0,0.01,5\n0.001,0.01,5\n", "expected 2"),
        ("# nothing\n", "no data rows"),
    ],
)
def test_malformed_trace_files_are_rejected(tmp_path: Path, content: str, match: str) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(ConfigError, match=match):
        make_line({"kind": "trace", "file": "bad.csv", "beyond": "hold"}, base_dir=tmp_path)


def test_missing_or_short_trace_is_rejected(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        make_line({"kind": "trace", "file": "traces/none.csv"}, base_dir=tmp_path)
    # The run (2 s) is longer than the trace (50 ms) and beyond defaults to "error".
    with pytest.raises(ConfigError, match=r"trace ends at 0\.05 s"):
        make_line({"kind": "trace", "file": "udp_trace.csv"}, n=2000)


def test_bad_line_arguments_raise_config_error() -> None:
    cfg = LINE.validate_python({"kind": "constant", "delay": 0.01})
    good = dict(dt=DT, n_ticks=10, width=2, initial=np.zeros(2), rng=np.random.default_rng(0))
    for bad, match in [
        ({"dt": 0.0}, "dt"),
        ({"n_ticks": 0}, "n_ticks"),
        ({"initial": np.zeros(3)}, "shape"),
        ({"timing": "magic"}, "timing"),
    ]:
        with pytest.raises(ConfigError, match=match):
            DelayLine(cfg, **{**good, **bad})


# --- buffer and cost -------------------------------------------------------------------------


def test_receive_buffer_is_stable_and_sends_are_copied() -> None:
    line = make_line({"kind": "constant", "delay": 0.002}, n=10)
    payload = np.array([5.0])
    out0 = line.receive(0)
    line.send(0, payload)
    payload[0] = 99.0  # the caller reuses its outbox: the line must have copied it
    line.receive(1)
    line.send(1, payload)
    out2 = line.receive(2)
    assert out2 is out0 and out2[0] == 5.0
    line.reset()
    assert line.receive(0)[0] == -1.0  # back to the initial payload


def test_missing_send_is_detected() -> None:
    line = make_line({"kind": "constant", "delay": 0.002}, n=10)
    line.receive(0)
    line.receive(1)
    with pytest.raises(RuntimeError, match="not sent"):
        line.receive(2)


def test_per_tick_work_does_not_grow_with_delay() -> None:
    """A 500x longer delay keeps the same storage (one log row per tick) and the same per-tick
    work: receive copies one row only when the held packet changes, so over a run it copies
    once per new packet whatever the delay. (How long a tick takes is measured by
    ``teleop-sim bench``, whose delay case compares 1 ms with 10 s; no timing is asserted here.)
    """
    n = 2000
    copies = {}
    for delay in (0.002, 1.0):
        line = make_line({"kind": "constant", "delay": delay}, n=n)
        assert line.sent.shape == (n, 1)
        seen = []
        for k in range(n):
            out = line.receive(k)
            seen.append(out.copy())
            line.send(k, np.array([float(k)]))
        copies[delay] = int(np.count_nonzero(np.diff(line.held) != 0))
        # the log read back after the run equals what receive returned at every tick
        np.testing.assert_array_equal(line.received(), np.array(seen))
        lag = line.max_delay_ticks
        assert lag == round(delay / DT)
        np.testing.assert_array_equal(line.received()[lag:, 0], np.arange(n - lag))
    # one new packet per tick once packets flow, on either line
    assert copies == {d: n - round(d / DT) for d in copies}


def test_module_docstring_example_is_a_valid_channel_table() -> None:
    import tomllib

    import teleop_sim.channel as channel

    data = tomllib.loads(indented_block_after(channel.__doc__, "Example (TOML 1.0"))
    cfg = ChannelConfig.model_validate(data["channel"])
    assert cfg.timing == "packet" and cfg.backward.loss is not None


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ({"kind": "constant", "delay": 0.05}, 0.05),
        ({"kind": "function", "offset": 0.6, "amplitude": 0.5, "angular_frequency": 0.3}, 0.6),
        ({"kind": "bounded_random", "h": 0.25, "kappa": 0.2, "d": 0.45}, 0.25),
        ({"kind": "jitter", "base": 0.01, "distribution": "uniform", "scale": 0.004}, 0.012),
        ({"kind": "jitter", "base": 0.01, "distribution": "exponential", "scale": 0.004}, 0.014),
        (
            {"kind": "trace", "file": "udp_trace.csv"},
            (0.012 + 0.014 + 0.011 + 0.0135 + 0.02 + 0.0125) / 6,
        ),
        ({"kind": "buffered", "size": 4}, 0.0015),  # waits 3, 2, 1, 0 ticks: mean 1.5 ms
        ({"kind": "buffered", "size": 4, "release": "fifo", "latency": 0.002}, 0.005),
    ],
)
def test_nominal_delay(spec: dict, expected: float) -> None:
    from teleop_sim.channel import nominal_delay

    # Sums of a few decimal fractions: equal to rounding (1e-15 s).
    assert nominal_delay(LINE.validate_python(spec), DT, DATA) == pytest.approx(expected, abs=1e-15)
