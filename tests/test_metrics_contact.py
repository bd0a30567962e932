"""Contact metrics that survive impulses, on analytic force profiles (metrics.contact_metrics),
and their presence in a real run's metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.metrics import (
    CONTACT_FORCE_THRESHOLD,
    FORCE_PEAK_WINDOW,
    contact_metrics,
    moving_average,
)
from teleop_sim.engine.system import run

from .conftest import scenario_dict

DT = 1e-3


def test_held_force_with_a_one_tick_spike() -> None:
    """F = 2 N held on ticks 1000-2999 of 5000, plus a 500 N spike on tick 1500. The raw maximum
    is the spike; the 20 ms moving average counts it as 500·Δt/W = 25 N over the held 2 N."""
    f = np.zeros(5000)
    f[1000:3000] = 2.0
    f[1500] += 500.0
    m = contact_metrics(f, DT)
    assert FORCE_PEAK_WINDOW == 0.02
    # the window sum of 20 samples: 19·2 + 502 = 540 → /20 = 27 N (exact in binary)
    assert m["max_contact_force_filtered"] == pytest.approx(2.0 + 500.0 * DT / 0.02, rel=1e-14)
    assert m["contact_time_fraction"] == 2000 / 5000
    # impulse: 2 N for 2 s plus the spike's 500 N·1 ms = 4.5 N·s (rectangle rule, exact here)
    assert m["contact_impulse"] == pytest.approx(4.5, rel=1e-12)
    assert m["mean_contact_force"] == pytest.approx(4.5 / 2.0, rel=1e-12)


def test_short_pulse_and_held_force() -> None:
    # a pulse shorter than the window counts as its mean over W; one held longer counts fully
    f = np.zeros(1000)
    f[100:110] = 10.0  # 10 ms at 10 N
    assert contact_metrics(f, DT)["max_contact_force_filtered"] == pytest.approx(5.0, rel=1e-14)
    f[500:600] = 3.0  # 100 ms at 3 N
    assert contact_metrics(f, DT)["max_contact_force_filtered"] == pytest.approx(5.0, rel=1e-14)
    f[500:600] = 7.0
    assert contact_metrics(f, DT)["max_contact_force_filtered"] == pytest.approx(7.0, rel=1e-14)


def test_half_sine_impulse() -> None:
    """f = A sin(πt/τ) on [0, τ], A = 4 N, τ = 0.3 s: impulse 2Aτ/π = 0.7639 N·s; mean in
    contact 2A/π. Impulse to 1e-4 relative: the rectangle rule's error is O(Δt²/τ²) ≈ 1e-5 and
    the 0.24 ms at each end below θ = 0.01 N carry < 1e-6 N·s. The contact time is counted in
    whole ticks (t = 0 has f = 0 and t = τ lies outside), so it is τ within one tick, and the
    mean within Δt/τ = 3.3e-3 relative (asserted at 4e-3)."""
    t = np.arange(0, 1.0, DT)
    A, tau = 4.0, 0.3
    f = np.where(t < tau, A * np.sin(np.pi * t / tau), 0.0)
    m = contact_metrics(f, DT)
    assert m["contact_impulse"] == pytest.approx(2 * A * tau / math.pi, rel=1e-4)
    inside = np.count_nonzero(f > CONTACT_FORCE_THRESHOLD)
    assert m["contact_time_fraction"] == inside / t.size
    assert m["contact_time_fraction"] * 1.0 == pytest.approx(tau, abs=1.01 * DT)
    assert m["mean_contact_force"] == pytest.approx(2 * A / math.pi, rel=4e-3)
    # the 20 ms average of a 0.3 s half sine peaks at A·sinc-like (W/τ small): A·sin(πW/2τ)/(πW/2τ)
    x = math.pi * 0.02 / (2 * tau)
    assert m["max_contact_force_filtered"] == pytest.approx(A * math.sin(x) / x, rel=1e-4)


def test_never_in_contact_and_short_runs() -> None:
    m = contact_metrics(np.full(100, CONTACT_FORCE_THRESHOLD), DT)  # at θ is not above θ
    assert m["contact_time_fraction"] == 0.0 and m["contact_impulse"] == 0.0
    assert math.isnan(m["mean_contact_force"])
    np.testing.assert_array_equal(moving_average(np.array([1.0, 2.0, 6.0]), 20), [3.0])
    np.testing.assert_array_equal(moving_average(np.array([1.0, 2.0, 6.0]), 2), [1.5, 4.0])
    assert contact_metrics(np.zeros(0), DT) == {}


def test_run_metrics_carry_the_contact_metrics() -> None:
    """A 1-DOF push against a held spring (1 N for 0.4 s): the run's metrics are contact_metrics
    of its ‖slave.f‖, and the filtered peak is at most the raw one."""
    data = scenario_dict(slave={"environment": {"kind": "grasped_object", "mass": 0.0,
                                                "damping": 0.0, "stiffness": 30.0}})
    r = run(scenario_from_dict(data))
    fs = np.linalg.norm(r["slave.f"], axis=1)
    expected = contact_metrics(fs, DT)
    for name, value in expected.items():
        assert r.metrics[name] == value, name
    assert 0.0 < r.metrics["contact_time_fraction"] < 1.0
    assert r.metrics["max_contact_force_filtered"] <= r.metrics["max_contact_force"]
    assert r.metrics["T1_nominal"] == 0.05 and r.metrics["position_scale"] == 1.0
