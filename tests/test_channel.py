"""Tests of teleop_sim.core.channel: the links' schedules, timelines, loss, bounded storage, errors.

The incremental links are checked against :func:`full_run_schedule`, a compact copy of the
former implementation, which drew every delay and loss of a run of known length at once with
vectorised numpy (kept here as the reference; it is not used by the package).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pydantic import TypeAdapter, ValidationError

from teleop_sim.core.channel import (
    Channel,
    ChannelConfig,
    ChannelLog,
    DelayLine,
    GilbertElliottLoss,
    LineConfig,
    Link,
    build_channel,
    draw_losses,
)
from teleop_sim.core.channel.loss import make_loss_stream
from teleop_sim.core.channel.schedule import BLOCK
from teleop_sim.core.errors import ConfigError

from .conftest import REPO, indented_block_after

DATA = Path(__file__).parent / "data"
DT = 0.001
LINE = TypeAdapter(LineConfig)
TOL = 1e-9  # the package's tick tolerance (profiles.TICK_TOL), restated for the reference


def make_line(spec: dict, *, timing: str = "packet", seed: int = 0, **kw) -> DelayLine:
    return DelayLine(
        LINE.validate_python(spec),
        dt=kw.pop("dt", DT),
        width=1,
        initial=np.array([-1.0]),
        rng=np.random.default_rng(seed),
        timing=timing,
        base_dir=kw.pop("base_dir", DATA),
        n_ticks=kw.pop("n_ticks", None),
    )


def drive(line: DelayLine, n: int, start: int = 0, *, send_first: bool = False) -> dict:
    """Step the line like the loop for ticks start .. n−1 (payload = send tick); return what the
    receiver held (``seen``, -1: initial) and the stats of every tick."""
    seen, delay, lost, age = (np.empty(n - start) for _ in range(4))
    payload = np.zeros(1)
    for k in range(start, n):
        payload[0] = k
        if send_first:
            line.send(k, payload)
            seen[k - start] = line.receive(k)[0]
        else:
            seen[k - start] = line.receive(k)[0]
            line.send(k, payload)
        delay[k - start], lost[k - start], age[k - start] = line.stats(k)
    return {"seen": seen, "delay": delay, "lost": lost.astype(bool), "age": age}


# --- the reference: the former full-run schedule ------------------------------------------


def _ref_bounded_random(t, kappa, d, rng):
    t_end = float(t.max())
    knot_t, knot_v = [np.zeros(1)], [np.array([rng.uniform(-kappa, kappa)])]
    last_t, last_v = 0.0, float(knot_v[0][0])
    while last_t <= t_end:
        targets = rng.uniform(-kappa, kappa, size=256)
        slopes = rng.uniform(0.5 * d, d, size=256)
        durations = np.maximum(np.abs(np.diff(np.concatenate(([last_v], targets)))) / slopes,
                               1e-12)
        times = last_t + np.cumsum(durations)
        knot_t.append(times)
        knot_v.append(targets)
        last_t, last_v = float(times[-1]), float(targets[-1])
    return np.interp(t, np.concatenate(knot_t), np.concatenate(knot_v))


def _ref_trace(c, t):
    rows = np.loadtxt(DATA / c.file, delimiter=",", comments="#", skiprows=2)
    times, delays = rows[:, 0] - rows[0, 0], c.scale * rows[:, 1] + c.offset
    if c.beyond == "repeat":
        period = times[-1] + (times[-1] - times[-2])
        if c.interpolation == "linear":
            times, delays = np.append(times, period), np.append(delays, delays[0])
        t = np.maximum(t - period * np.floor(t / period + 1e-9), 0.0)
    if c.interpolation == "linear":
        return np.interp(t, times, delays)
    return delays[np.clip(np.searchsorted(times, t + 1e-12, side="right") - 1, 0, None)]


def _ref_delays(c, t, rng):
    if c.kind == "constant":
        return np.full(t.shape, c.delay)
    if c.kind == "function":
        return np.maximum(c.offset + c.amplitude * np.sin(c.omega * t + c.phase), 0.0)
    if c.kind == "bounded_random":
        if c.kappa == 0.0 or c.d == 0.0:
            return np.full(t.shape, c.h)
        return c.h + _ref_bounded_random(t, c.kappa, c.d, rng)
    if c.kind == "jitter":
        n = t.size
        jitter = {"uniform": lambda: rng.uniform(0.0, c.scale, size=n),
                  "exponential": lambda: rng.exponential(c.scale, size=n),
                  "normal": lambda: rng.normal(0.0, c.scale, size=n)}[c.distribution]()
        return np.clip(c.base + jitter, 0.0, math.inf if c.max_delay is None else c.max_delay)
    assert c.kind == "trace"
    return _ref_trace(c, t)


def _ref_losses(c, n, rng):
    if c is None:
        return np.zeros(n, dtype=bool)
    if c.kind == "bernoulli":
        return rng.random(n) < c.p
    # Gilbert–Elliott by sojourns, vectorised; the run lengths come from two generators spawned
    # from the loss generator (the former code drew them from the loss generator itself, in an
    # order that depended on n; the links need an order that does not)
    good_rng, bad_rng = rng.spawn(2)
    start_bad = bool(rng.random() < c.p / (c.p + c.r))
    good = good_rng.geometric(c.p, size=n) if c.p > 0 else np.full(n, n)
    bad = bad_rng.geometric(c.r, size=n)
    runs = np.empty(2 * n, dtype=np.int64)
    runs[0::2], runs[1::2] = (bad, good) if start_bad else (good, bad)
    in_first = np.searchsorted(np.cumsum(runs), np.arange(n), side="right") % 2 == 0
    bad_state = in_first if start_bad else ~in_first
    return rng.random(n) < np.where(bad_state, c.loss_bad, c.loss_good)


def full_run_schedule(spec: dict, n: int, *, seed: int = 0, timing: str = "packet") -> dict:
    """The former ``DelayLine.reset``: every delay, loss and held packet of n ticks at once."""
    c = LINE.validate_python(spec)
    entropy = [int(x) for x in np.random.default_rng(seed).integers(0, 2**63, size=4,
                                                                    dtype=np.int64)]
    delay_ss, loss_ss = np.random.SeedSequence(entropy).spawn(2)
    delay_rng, loss_rng = np.random.default_rng(delay_ss), np.random.default_rng(loss_ss)
    ticks = np.arange(n, dtype=np.int64)
    lost = _ref_losses(c.loss, n, loss_rng)
    if timing == "packet":
        if c.kind == "buffered":
            release = ((ticks // c.size) * c.size + c.size - 1 if c.release == "block"
                       else ticks + c.size - 1)
            delay = (release - ticks) * DT + c.latency
            arrival = release + max(1, math.ceil(c.latency / DT - TOL))
        else:
            delay = _ref_delays(c, ticks * DT, delay_rng)
            arrival = ticks + np.maximum(np.ceil(delay / DT - TOL).astype(np.int64), 1)
        seen = ~lost & (arrival < n)
        newest = np.full(n, -1, dtype=np.int64)
        np.maximum.at(newest, arrival[seen], ticks[seen])
        held = np.maximum.accumulate(newest)
        delay = np.where(lost, np.nan, delay)
    else:
        delay = _ref_delays(c, ticks * DT, delay_rng)
        j = np.minimum(np.floor(ticks - delay / DT + TOL).astype(np.int64), ticks - 1)
        readable = j >= 0
        readable[readable] &= ~lost[j[readable]]
        last = np.maximum.accumulate(np.where(readable, ticks, -1))
        held = np.where(last >= 0, j[np.maximum(last, 0)], -1)
    age = np.where(held >= 0, (ticks - held) * DT, np.nan)
    return {"seen": np.where(held >= 0, held, -1).astype(float), "delay": delay, "lost": lost,
            "age": age}


BERNOULLI = {"kind": "bernoulli", "p": 0.2}
GILBERT = {"kind": "gilbert_elliott", "p": 0.05, "r": 0.3}
TRACE = {"kind": "trace", "file": "udp_trace.csv"}
# (spec, timings): every delay model, with and without loss; both timings where they exist
MODELS = [
    ({"kind": "constant", "delay": 0.05}, ("packet", "theory")),
    ({"kind": "constant", "delay": 0.0, "loss": GILBERT}, ("packet", "theory")),
    ({"kind": "function", "offset": 0.6, "amplitude": 0.5, "angular_frequency": 0.3},
     ("packet", "theory")),
    ({"kind": "function", "offset": 0.02, "amplitude": 0.015, "angular_frequency": 20.0,
      "loss": BERNOULLI}, ("packet", "theory")),
    # short segments: several batches of 256 waypoints within the run
    ({"kind": "bounded_random", "h": 0.01, "kappa": 0.005, "d": 0.9, "loss": BERNOULLI},
     ("packet", "theory")),
    ({"kind": "bounded_random", "h": 0.014, "kappa": 0.014, "d": 0.45, "h_max": 0.028},
     ("packet", "theory")),
    ({"kind": "jitter", "base": 0.02, "distribution": "uniform", "scale": 0.01},
     ("packet", "theory")),
    ({"kind": "jitter", "base": 0.01, "distribution": "exponential", "scale": 0.004,
      "loss": BERNOULLI}, ("packet",)),
    ({"kind": "jitter", "base": 0.02, "distribution": "normal", "scale": 0.003,
      "max_delay": 0.026, "loss": GILBERT}, ("packet", "theory")),
    ({**TRACE, "interpolation": "previous", "beyond": "repeat", "scale": 0.5, "offset": 0.001},
     ("packet", "theory")),
    ({**TRACE, "beyond": "repeat", "loss": BERNOULLI}, ("packet", "theory")),
    ({**TRACE, "beyond": "hold"}, ("packet",)),
    ({"kind": "buffered", "size": 4, "latency": 0.0025}, ("packet",)),
    ({"kind": "buffered", "size": 100, "release": "fifo", "loss": BERNOULLI}, ("packet",)),
]
CASES = [pytest.param(spec, timing, id=f"{spec['kind']}{i}-{timing}")
         for i, (spec, timings) in enumerate(MODELS) for timing in timings]


# --- incremental == the full-run schedule ---------------------------------------------------


@pytest.mark.parametrize(("spec", "timing"), CASES)
def test_every_model_equals_the_full_run_schedule(spec: dict, timing: str) -> None:
    # 5000 ticks cross four schedule blocks; exact equality: the same numpy expressions on the
    # same draws, only split in blocks
    n = 5000
    assert n > 4 * BLOCK
    got = drive(make_line(spec, timing=timing, seed=3), n)
    ref = full_run_schedule(spec, n, seed=3, timing=timing)
    for key in ("seen", "delay", "lost", "age"):
        np.testing.assert_array_equal(got[key], ref[key], err_msg=key)


@pytest.mark.parametrize(("spec", "timing"), CASES[::3])
def test_sending_before_receiving_within_a_tick_changes_nothing(spec: dict, timing: str) -> None:
    # a packet is never visible in the tick it is sent, so the order within a tick is free
    a = drive(make_line(spec, timing=timing), 3000)
    b = drive(make_line(spec, timing=timing), 3000, send_first=True)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


# --- bounded storage, runs of unknown length ------------------------------------------------


def storage(obj, seen: set[int] | None = None) -> int:
    """Elements held by a link: array sizes and container lengths, walking the package's own
    objects (not configs, generators or the payload buffers of fixed shape)."""
    seen = set() if seen is None else seen
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return obj.size
    if isinstance(obj, list | tuple):
        return len(obj) + sum(storage(x, seen) for x in obj)
    if isinstance(obj, dict):
        return len(obj) + sum(storage(x, seen) for x in obj.values())
    if type(obj).__module__.startswith("teleop_sim.core.channel") and hasattr(obj, "__dict__"):
        return sum(storage(v, seen) for v in vars(obj).values())
    return 0


@pytest.mark.parametrize(("spec", "timing"), CASES)
def test_storage_does_not_depend_on_the_run_length(spec: dict, timing: str) -> None:
    # A line told its run lasts 10^12 ticks allocates what an open-ended one does (the former
    # line allocated n_ticks rows), and stepping it over 16 blocks keeps its storage under one
    # cap set by its ring (a list of R payloads, a tag and a slot per row), one schedule block
    # (3 lists) and the streams' batches (<= 2 x 256 loss runs, the waypoints of about one
    # block, a trace's table), none of which is counted in ticks of the run.
    told = 51 if spec["kind"] == "trace" else 10**12  # a trace may be told its own span
    a = make_line(spec, timing=timing, n_ticks=told)
    b = make_line(spec, timing=timing, n_ticks=None)
    assert storage(a) == storage(b)
    ring = a.ring_ticks
    cap = 4 * ring + 3 * BLOCK + 2 * 256 + 2 * 1024
    sizes = []
    for block in range(16):
        drive(a, (block + 1) * BLOCK, start=block * BLOCK)
        sizes.append(storage(a))
    assert max(sizes) <= cap, (sizes, cap)
    if spec.get("distribution") != "exponential":
        assert a.ring_ticks == ring  # bounded delay: the ring never grows
    if "loss" not in spec and spec["kind"] != "bounded_random":
        # no batches at all: constant once the ring has filled (its first R ticks)
        assert len(set(sizes[ring // BLOCK + 1:])) == 1


def test_ring_rows_follow_the_delay_bound_not_the_run() -> None:
    # R = bound in ticks + 2 (one tick of rounding, lags of R - 1 at most)
    for spec, rows in [
        ({"kind": "constant", "delay": 0.05}, 52),
        ({"kind": "constant", "delay": 10.0}, 10002),
        ({"kind": "function", "offset": 0.6, "amplitude": 0.5, "frequency": 0.05}, 1102),
        ({"kind": "bounded_random", "h": 0.25, "kappa": 0.2, "d": 0.45}, 452),
        ({"kind": "jitter", "base": 0.01, "distribution": "uniform", "scale": 0.004}, 16),
        ({"kind": "jitter", "base": 0.01, "distribution": "normal", "scale": 0.004,
          "max_delay": 0.02}, 22),
        ({**TRACE, "beyond": "hold"}, 22),  # largest row: 20 ms
        ({"kind": "buffered", "size": 4, "latency": 0.0025}, 3 + 3 + 2),
    ]:
        assert make_line(spec).ring_ticks == rows, spec


def test_unbounded_jitter_grows_its_ring_and_stays_exact() -> None:
    # Exp(mean 8 ms) on 2 ms: the first guess (base + 3 scales = 26 ticks, ring 28) is passed
    # within the first few hundred packets (P(J > 24 ms) = e^-3 per packet).
    spec = {"kind": "jitter", "base": 0.002, "distribution": "exponential", "scale": 0.008,
            "loss": BERNOULLI}
    line = make_line(spec, seed=9)
    assert line.ring_ticks == 28
    got = drive(line, 4000)
    assert line.ring_ticks > 28 and line.ring_ticks > line.max_delay_ticks
    ref = full_run_schedule(spec, 4000, seed=9)
    for key in ("seen", "delay", "lost", "age"):
        np.testing.assert_array_equal(got[key], ref[key], err_msg=key)


def test_a_link_stepped_past_its_run_keeps_going_deterministically() -> None:
    # Built for a 51-tick run (the trace's span), stepped 100x longer: the trace repeats (its
    # period is 60 ms), and the first ticks are those of a run of the told length.
    spec = {**TRACE, "interpolation": "previous", "beyond": "repeat", "loss": GILBERT}
    short = drive(make_line(spec, n_ticks=51, seed=5), 51)
    line = make_line(spec, n_ticks=51, seed=5)
    long = drive(line, 5100)
    for key in short:
        np.testing.assert_array_equal(long[key][:51], short[key], err_msg=key)
    ref = full_run_schedule(spec, 5100, seed=5)
    for key in long:
        np.testing.assert_array_equal(long[key], ref[key], err_msg=key)
    period = 60
    kept = ~long["lost"][:-period] & ~long["lost"][period:]
    np.testing.assert_array_equal(long["delay"][period:][kept], long["delay"][:-period][kept])
    # waypoints of bounded_random: a 9000-tick drive starts with the 3000-tick one (prefix)
    br = {"kind": "bounded_random", "h": 0.01, "kappa": 0.005, "d": 0.9}
    a, b = drive(make_line(br, seed=2), 3000), drive(make_line(br, seed=2), 9000)
    np.testing.assert_array_equal(a["delay"], b["delay"][:3000])
    np.testing.assert_array_equal(b["delay"], full_run_schedule(br, 9000, seed=2)["delay"])


def test_a_trace_that_ends_stops_the_run_at_its_end() -> None:
    # beyond = 'error': with a known run length it is refused at construction; open-ended, the
    # tick after the last row (+1e-9 s) raises, and every tick before works.
    with pytest.raises(ConfigError, match=r"trace ends at 0\.05 s"):
        make_line(TRACE, n_ticks=2000)
    make_line(TRACE, n_ticks=51)  # 0 .. 50 ms: covered
    line = make_line(TRACE)
    drive(line, 51)
    line.receive(51)
    with pytest.raises(ConfigError, match=r"needs delays up to t = 0\.051 s.*ends at 0\.05 s"):
        line.send(51, np.zeros(1))
    theory = make_line(TRACE, timing="theory")
    drive(theory, 51)
    with pytest.raises(ConfigError, match="trace ends at"):
        theory.receive(51)


# --- exact arrival timelines ----------------------------------------------------------------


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


@pytest.mark.parametrize(
    ("delay", "lag"),
    [(0.05, 50), (0.0, 1), (0.0105, 11), (0.001, 1), (0.0004, 1), (0.25, 250)],
)
def test_constant_delay_timeline_is_exact(delay: float, lag: int) -> None:
    # A delay of d s is seen ceil(d/dt) ticks later (0.05/0.001 is exactly 50 despite rounding),
    # and 0 s at the next tick because the loop reads before it sends.
    line = make_line({"kind": "constant", "delay": delay})
    got = drive(line, 600)
    k = np.arange(600)
    np.testing.assert_array_equal(got["seen"], np.where(k >= lag, k - lag, -1.0))
    assert line.max_delay_ticks == lag
    np.testing.assert_array_equal(got["age"][lag:], np.full(600 - lag, lag * DT))
    assert np.all(np.isnan(got["age"][:lag]))
    assert got["delay"][0] == delay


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
    ch = build_channel(cfg, dt=DT, forward_width=1, backward_width=1,
                       forward_initial=np.array([-1.0]), backward_initial=np.array([-1.0]),
                       seed=3, base_dir=None)
    assert isinstance(ch, Channel) and isinstance(ch.forward, Link)
    log = ChannelLog.allocate(ch, n)
    for k in range(n):
        rx_f = ch.forward.receive(k)
        rx_b = ch.backward.receive(k)
        ch.forward.send(k, rx_b.copy())  # master echoes what it received
        ch.backward.send(k, np.array([float(k)]))  # slave sends f_e(k) = k
        log.record(k, rx_f, rx_b)
    k = np.arange(n)
    at_slave, at_master = log.forward.received()[:, 0], log.backward.received()[:, 0]
    np.testing.assert_array_equal(at_master, np.where(k >= 20, k - 20, -1.0))
    # Before tick 50 the slave holds the initial; then the echo of the master's initial until
    # the first real sample has made the round trip at tick 70.
    np.testing.assert_array_equal(at_slave, np.where(k >= 70, k - 70, -1.0))
    assert ch.forward.max_delay_ticks == 50 and ch.backward.max_delay_ticks == 20
    np.testing.assert_array_equal(log.backward.age[20:], np.full(n - 20, 0.02))
    assert not log.forward.lost.any() and np.all(log.forward.delay == 0.05)


def test_sinusoidal_delay_packet_timeline_matches_brute_force() -> None:
    # Do & Namerikawa Sec. 6: T(t) = 0.5 sin 0.3t + 0.6 s; 22 s covers a full period (20.9 s).
    n = 22000
    line = make_line({"kind": "function", "offset": 0.6, "amplitude": 0.5,
                      "angular_frequency": 0.3})
    got = drive(line, n)
    expected_delay = 0.5 * np.sin(0.3 * np.arange(n) * DT) + 0.6
    # Same formula evaluated in a different order: equal to rounding (1e-12 s << 1 tick).
    np.testing.assert_allclose(got["delay"], expected_delay, rtol=0, atol=1e-12)
    arrivals = [j + max(1, math.ceil(expected_delay[j] / DT - 1e-9)) for j in range(n)]
    held = newest_arrived_reference(arrivals, n)
    np.testing.assert_array_equal(got["seen"], np.where(held >= 0, held, -1.0))
    # |τ'| <= 0.15 < 1: packets stay in order, and the longest delay is 1.1 s.
    assert np.all(np.diff(arrivals) >= 0)
    assert line.max_delay_ticks == 1100


def test_sinusoidal_delay_theory_timing_reads_t_minus_tau_t() -> None:
    n = 22000
    spec = {"kind": "function", "offset": 0.6, "amplitude": 0.5, "frequency": 0.3 / (2 * np.pi)}
    got = drive(make_line(spec, timing="theory"), n)
    k = np.arange(n)
    tau = 0.5 * np.sin(0.3 * k * DT) + 0.6
    # The read sample j satisfies j·dt <= t - τ(t) < (j+1)·dt (1e-9-tick tolerance on edges).
    j = got["seen"]
    valid = j >= 0
    assert np.all(j[valid] - 1e-9 <= k[valid] - tau[valid] / DT)
    assert np.all(k[valid] - tau[valid] / DT < j[valid] + 1 + 1e-9)
    assert np.all(k[~valid] - tau[~valid] / DT < 1e-9)


def test_theory_timing_with_loss_holds_the_last_readable_sample() -> None:
    spec = {
        "kind": "function",
        "offset": 0.02,
        "amplitude": 0.015,
        "angular_frequency": 20.0,  # |τ'| up to 0.3
        "loss": {"kind": "bernoulli", "p": 0.25},
    }
    got = drive(make_line(spec, timing="theory"), 3000)
    tau = 0.02 + 0.015 * np.sin(20.0 * np.arange(3000) * DT)
    held = -1
    for k in range(3000):
        j = min(math.floor(k - tau[k] / DT + 1e-9), k - 1)
        if j >= 0 and not got["lost"][j]:
            held = j
        assert got["seen"][k] == held


def test_theory_and_packet_agree_for_constant_delay() -> None:
    a = drive(make_line({"kind": "constant", "delay": 0.0375}, timing="packet"), 500)
    b = drive(make_line({"kind": "constant", "delay": 0.0375}, timing="theory"), 500)
    np.testing.assert_array_equal(a["seen"], b["seen"])


def test_buffered_block_release_timeline() -> None:
    # Cho & Park Sec. 5: N = 4 samples are written, then sent together. With zero latency the
    # block released during tick 3's send is first seen at tick 4, and the receiver jumps to
    # its newest sample (3); the held send tick steps 3, 7, 11, ...
    got = drive(make_line({"kind": "buffered", "size": 4}), 20)
    expected = [-1, -1, -1, -1, 3, 3, 3, 3, 7, 7, 7, 7, 11, 11, 11, 11, 15, 15, 15, 15]
    np.testing.assert_array_equal(got["seen"], expected)
    # Sample 4b+i waits (3 - i) ticks in the buffer: delays 3, 2, 1, 0 ms.
    np.testing.assert_allclose(got["delay"][:8], [3e-3, 2e-3, 1e-3, 0.0] * 2, rtol=0,
                               atol=1e-15)


def test_buffered_block_with_latency_and_fifo() -> None:
    # Latency 2.5 ms after release at tick 4b+3: seen at 4b+3+ceil(2.5) = 4b+6, so tick k holds
    # the newest sample whose block ended by k - 3.
    got = drive(make_line({"kind": "buffered", "size": 4, "latency": 0.0025}), 3000)
    k = np.arange(3000)
    release = (k // 4) * 4 + 3
    np.testing.assert_allclose(got["delay"], (release - k) * DT + 0.0025, rtol=0, atol=1e-15)
    newest_released = ((k - 3 + 1) // 4) * 4 - 1
    np.testing.assert_array_equal(got["seen"], np.where(newest_released >= 0, newest_released,
                                                        -1))
    # FIFO of N = 4: sample j leaves when it is the oldest of a full buffer, i.e. in the send
    # of tick j + 3, and is seen at tick j + 4: a constant 4-tick delay.
    fifo = drive(make_line({"kind": "buffered", "size": 4, "release": "fifo"}), 3000)
    np.testing.assert_array_equal(fifo["seen"], np.where(k >= 4, k - 4, -1.0))
    one = drive(make_line({"kind": "buffered", "size": 1}), 50)
    np.testing.assert_array_equal(one["seen"],
                                  drive(make_line({"kind": "constant", "delay": 0.0}), 50)["seen"])


def test_late_packets_are_dropped(tmp_path: Path) -> None:
    # Packet 0 takes 10 ms, packet 1 takes 2 ms: 1 arrives (tick 3) before 0 (tick 10); the
    # receiver keeps 1 and ignores 0 when it shows up.
    trace = tmp_path / "reorder.csv"
    trace.write_text("0.000,0.010\n0.001,0.002\n0.002,0.002\n")
    spec = {"kind": "trace", "file": str(trace), "interpolation": "previous", "beyond": "hold"}
    seen = drive(make_line(spec), 30)["seen"]
    assert 0.0 not in seen
    np.testing.assert_array_equal(seen[:4], [-1, -1, -1, 1])
    np.testing.assert_array_equal(seen[10:13], [8, 9, 10])


def test_jitter_reorders_but_receiver_is_monotone() -> None:
    n = 20000
    got = drive(make_line({"kind": "jitter", "base": 0.01, "distribution": "exponential",
                           "scale": 0.004}), n)
    held = got["seen"]
    assert np.all(np.diff(held) >= 0)
    arrival = np.arange(n) + np.maximum(np.ceil(got["delay"] / DT - 1e-9), 1)
    later_min = np.append(np.minimum.accumulate(arrival[::-1])[::-1][1:], np.inf)
    overtaken = np.flatnonzero(arrival > later_min)  # a newer packet arrived strictly earlier
    # Many packets arrive after a newer one (exp. jitter of 4 ms at 1 ms spacing).
    assert overtaken.size > 1000
    assert not np.any(np.isin(overtaken, held))
    # Mean of base + Exp(4 ms) is 14 ms; 4 standard errors (std of Exp = its mean) of slack.
    assert abs(got["delay"].mean() - 0.014) < 4 * 0.004 / math.sqrt(n)


def test_bounded_random_delay_respects_delgado_bounds() -> None:
    h, kappa, d = 0.25, 0.2, 0.45  # Delgado Fig. 15: h_max = 0.5 s (here 0.45), d = 0.45
    tau = drive(make_line({"kind": "bounded_random", "h": h, "kappa": kappa, "d": d,
                           "h_max": 0.5}), 30000)["delay"]
    assert np.all(np.abs(tau - h) <= kappa + 1e-15)  # eq. (2), exact up to rounding
    assert np.max(np.abs(np.diff(tau))) <= d * DT * (1 + 1e-9)  # eq. (3) on the tick grid
    # It actually wanders: covers most of [h-κ, h+κ] and moves at rates near d.
    assert tau.max() - tau.min() > 1.6 * kappa
    assert np.max(np.abs(np.diff(tau))) > 0.9 * d * DT


def test_trace_replay_interpolation_and_repeat() -> None:
    rows = np.loadtxt(DATA / "udp_trace.csv", delimiter=",", skiprows=2)
    n = 51  # 0 .. 50 ms: the trace's span
    lin = drive(make_line(TRACE), n)["delay"]
    np.testing.assert_allclose(lin, np.interp(np.arange(n) * DT, rows[:, 0], rows[:, 1]),
                               rtol=0, atol=1e-15)
    prev = drive(make_line({**TRACE, "interpolation": "previous"}), n)["delay"]
    np.testing.assert_array_equal(prev, rows[np.minimum(np.arange(n) // 10, 5), 1])
    # repeat: period = span + last step = 60 ms; last row holds 10 ms, then wraps to the first.
    rep = drive(make_line({**TRACE, "interpolation": "previous", "beyond": "repeat",
                           "scale": 0.5, "offset": 0.001}), 200)["delay"]
    np.testing.assert_array_equal(rep[60:120], rep[:60])
    np.testing.assert_allclose(rep[:60], 0.5 * rows[np.arange(60) // 10, 1] + 0.001, rtol=0,
                               atol=1e-15)
    hold = drive(make_line({**TRACE, "beyond": "hold"}), 100)["delay"]
    assert np.all(hold[50:] == rows[-1, 1])


# --- loss -------------------------------------------------------------------------------------


def test_bernoulli_loss_rate_within_four_standard_errors() -> None:
    n, p = 200_000, 0.1
    lost = draw_losses(LINE.validate_python({"kind": "constant", "delay": 0.0, "loss": {
        "kind": "bernoulli", "p": p}}).loss, n, np.random.default_rng(11))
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


@pytest.mark.parametrize("loss", [BERNOULLI, GILBERT, {**GILBERT, "p": 0.0},
                                  {"kind": "gilbert_elliott", "p": 0.9, "r": 0.9,
                                   "loss_good": 0.1, "loss_bad": 0.7}])
def test_loss_streams_do_not_depend_on_how_the_run_is_cut(loss: dict) -> None:
    # Blocks of uneven sizes (runs crossing block edges) give the flags of one block, which
    # equal the vectorised reference; so a longer run starts with a shorter one's packets.
    cfg = LINE.validate_python({"kind": "constant", "delay": 0.0, "loss": loss}).loss
    n = 5000
    one = draw_losses(cfg, n, np.random.default_rng(8))
    stream = make_loss_stream(cfg)
    stream.reset(np.random.default_rng(8))
    sizes = [1, 7, 1000, 3, 2989, 1000]
    cut = np.concatenate([stream.block(s) for s in sizes])
    np.testing.assert_array_equal(cut, one)
    np.testing.assert_array_equal(one, _ref_losses(cfg, n, np.random.default_rng(8)))
    np.testing.assert_array_equal(draw_losses(cfg, 700, np.random.default_rng(8)), one[:700])


def test_lost_packets_keep_the_last_sample() -> None:
    got = drive(make_line({"kind": "constant", "delay": 0.003, "loss": {"kind": "bernoulli",
                                                                       "p": 0.3}}), 5000)
    seen, lost = got["seen"], got["lost"]
    assert 0.2 < lost.mean() < 0.4
    # What is seen at tick k is the newest non-lost sample sent at or before k-3.
    newest = -1.0
    for k in range(5000):
        if k >= 3 and not lost[k - 3]:
            newest = k - 3.0
        assert seen[k] == newest
    assert np.all(np.isnan(got["delay"][lost])) and np.all(got["delay"][~lost] == 0.003)
    assert not np.any(np.isin(seen, np.flatnonzero(lost)))


# --- seeds ------------------------------------------------------------------------------------


def test_same_seed_same_packets_and_reset_replays() -> None:
    spec = {"kind": "jitter", "base": 0.02, "distribution": "normal", "scale": 0.003,
            "loss": {"kind": "gilbert_elliott", "p": 0.05, "r": 0.3}}
    a = make_line(spec, seed=42)
    first = drive(a, 3000)
    second = drive(make_line(spec, seed=42), 3000)
    other = drive(make_line(spec, seed=43), 3000)
    a.reset()
    again = drive(a, 3000)
    for key in first:
        np.testing.assert_array_equal(first[key], second[key], err_msg=key)
        np.testing.assert_array_equal(first[key], again[key], err_msg=key)
    assert not np.array_equal(first["lost"], other["lost"])


def test_forward_and_backward_draw_independently() -> None:
    spec = {"kind": "bounded_random", "h": 0.1, "kappa": 0.05, "d": 0.3, "loss": BERNOULLI}
    cfg = ChannelConfig.model_validate({"forward": spec, "backward": spec})
    kw = dict(dt=DT, forward_width=1, backward_width=1, forward_initial=np.zeros(1),
              backward_initial=np.zeros(1), base_dir=None)
    ch, again = build_channel(cfg, seed=7, **kw), build_channel(cfg, seed=7, **kw)
    fwd, bwd, bwd2 = (drive(line, 2000) for line in (ch.forward, ch.backward, again.backward))
    assert not np.array_equal(fwd["delay"], bwd["delay"], equal_nan=True)
    assert not np.array_equal(fwd["lost"], bwd["lost"])
    np.testing.assert_array_equal(bwd["delay"], bwd2["delay"])


# --- the interface and its misuse -----------------------------------------------------------


def test_the_link_interface_is_a_small_documented_protocol() -> None:
    # a transport implements reset/send/receive/stats and width; every delay line is one
    line = make_line({"kind": "constant", "delay": 0.01})
    assert isinstance(line, Link)
    for name in ("reset", "send", "receive", "stats"):
        assert getattr(Link, name).__doc__, name
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("### Channel"):]
    section = section[:section.index("\n### ", 5)]
    for phrase in ("send(k, payload)", "receive(k)", "stats(k)", "reset()",
                   "teleop_sim.core.channel.Link"):
        assert phrase in section, phrase


def test_sends_are_copied_and_a_held_payload_is_never_overwritten() -> None:
    # The caller reuses its outbox: the line copies it. What receive returned stays as it was
    # while the line runs on (a held packet is not rewritten, also when its ring row is reused).
    line = make_line({"kind": "constant", "delay": 0.002, "loss": BERNOULLI}, seed=1)
    payload = np.array([5.0])
    kept = []
    for k in range(200):
        kept.append((k, line.receive(k)))
        payload[0] = k  # written in place every tick
        line.send(k, payload)
    held = [float(out[0]) for _, out in kept]
    np.testing.assert_array_equal(held, drive(make_line({"kind": "constant", "delay": 0.002,
                                                         "loss": BERNOULLI}, seed=1), 200)["seen"])
    line.reset()
    assert line.receive(0)[0] == -1.0  # back to the initial payload


def test_calls_out_of_order_are_refused() -> None:
    line = make_line({"kind": "constant", "delay": 0.002})
    line.receive(0)
    with pytest.raises(RuntimeError, match="not sent"):
        line.receive(1)  # send(0) is missing
    line.send(0, np.zeros(1))
    with pytest.raises(RuntimeError, match="out of order"):
        line.send(2, np.zeros(1))  # a tick skipped
    line.receive(1)
    with pytest.raises(RuntimeError, match="out of order"):
        line.stats(1)  # send(1) not done yet
    with pytest.raises(RuntimeError, match="out of order"):
        line.receive(5)
    line.send(1, np.zeros(1))
    delay, lost, age = line.stats(1)
    assert delay == 0.002 and not lost and math.isnan(age)  # still the initial held at tick 1
    line.receive(2)
    with pytest.raises(ValueError, match="shape"):
        line.send(2, np.zeros(2))  # a payload of the wrong width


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


def test_theory_timing_refuses_what_it_cannot_bound() -> None:
    with pytest.raises(ValidationError, match="needs timing = 'packet'"):
        ChannelConfig.model_validate(
            {"timing": "theory", "forward": {"kind": "buffered", "size": 3}}
        )
    with pytest.raises(ConfigError, match="needs timing"):
        make_line({"kind": "buffered", "size": 3}, timing="theory")
    # exponential/normal jitter has no largest delay: x(t - τ) could need any past sample
    jitter = {"kind": "jitter", "base": 0.01, "distribution": "normal", "scale": 0.002}
    with pytest.raises(ValidationError, match=r"backward is 'jitter'.*set max_delay"):
        ChannelConfig.model_validate({"timing": "theory", "backward": jitter})
    with pytest.raises(ConfigError, match="set max_delay"):
        make_line(jitter, timing="theory")
    ChannelConfig.model_validate({"timing": "theory", "backward": {**jitter, "max_delay": 0.1}})
    ChannelConfig.model_validate({"timing": "packet", "backward": jitter})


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


def test_bad_line_arguments_raise_config_error() -> None:
    cfg = LINE.validate_python({"kind": "constant", "delay": 0.01})
    good = dict(dt=DT, width=2, initial=np.zeros(2), rng=np.random.default_rng(0))
    for bad, match in [
        ({"dt": 0.0}, "dt"),
        ({"n_ticks": 0}, "n_ticks"),
        ({"initial": np.zeros(3)}, "shape"),
        ({"timing": "magic"}, "timing"),
        ({"width": 0}, "width"),
    ]:
        with pytest.raises(ConfigError, match=match):
            DelayLine(cfg, **{**good, **bad})


def test_missing_trace_is_rejected(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not found"):
        make_line({"kind": "trace", "file": "traces/none.csv"}, base_dir=tmp_path)


def test_module_docstring_example_is_a_valid_channel_table() -> None:
    import tomllib

    import teleop_sim.core.channel as channel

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
    from teleop_sim.core.channel import nominal_delay

    # Sums of a few decimal fractions: equal to rounding (1e-15 s).
    assert nominal_delay(LINE.validate_python(spec), DT, DATA) == pytest.approx(expected, abs=1e-15)
