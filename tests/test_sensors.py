"""Sensor models (``[sensors]``): their statistics and exact discretisations on short 1-DOF runs.

The rig is the 1-DOF linear base scenario (PD, 50 ms, a 1 N step on the master from 0.1 s to
0.5 s). The controller's reads are the ``<side>.ctrl.sensor_*`` traces; the true values are the
record: the force the arm exerts on its hand is −``master.f3`` of the previous tick (a force
sensor reads the last physics step) and the joint position is ``master.q`` of the same tick.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_sim.core.errors import ScenarioError
from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.core.sensors import lowpass_alpha
from teleop_sim.engine.system import run

from .conftest import scenario_dict

DT = 0.001


def _run(sensors: dict, duration: float = 1.0, seed: int = 0, **changes):
    data = scenario_dict(sensors=sensors, **changes)
    data["scenario"] = {**data["scenario"], "duration": duration, "seed": seed}
    return run(scenario_from_dict(data))


def test_force_noise_is_seeded_white_gaussian_with_the_given_std() -> None:
    """The slave's tool is massless and free, so its true force is 0 and the reading is the
    noise alone: 3 axes × 2000 ticks. Tolerances: the std estimate of N = 6000 normal samples
    has a relative standard error 1/sqrt(2N) = 0.9 % (bound 3 %); the mean's is σ/sqrt(N)
    (bound 4 of them); the fraction within ±σ is 0.6827 ± 0.006 (bound 0.02); the lag-1
    autocorrelation of white noise is 0 ± 1/sqrt(N) (bound 0.05)."""
    sigma = 0.02
    r = _run({"slave": {"force": {"noise": sigma}}}, duration=2.0)
    f = r["slave.ctrl.sensor_f"][1:]
    assert f.shape == (1999, 3)
    x = f.ravel()
    assert abs(x.std() / sigma - 1.0) < 0.03
    assert abs(x.mean()) < 4 * sigma / math.sqrt(x.size)
    assert abs(np.mean(np.abs(x) < sigma) - 0.6827) < 0.02
    lag1 = np.corrcoef(f[1:, 0], f[:-1, 0])[0, 1]
    assert abs(lag1) < 0.05
    # seeded: the same seed gives the same readings, another seed other ones
    again = _run({"slave": {"force": {"noise": sigma}}}, duration=2.0)
    np.testing.assert_array_equal(again["slave.ctrl.sensor_f"], r["slave.ctrl.sensor_f"])
    other = _run({"slave": {"force": {"noise": sigma}}}, duration=2.0, seed=1)
    assert not np.array_equal(other["slave.ctrl.sensor_f"], r["slave.ctrl.sensor_f"])
    # the master's sensor has no model: its side reads the exact force
    assert "master.ctrl.sensor_f" not in r.arrays


def test_force_quantisation_rounds_to_the_resolution() -> None:
    """No noise or filter: the reading is the previous step's true force rounded to the
    nearest multiple of r, so it is a multiple of r and within r/2 of the truth (1e-12 N of
    rounding)."""
    res = 1.0 / 160.0  # ATI Nano17 SI-25-0.25, N
    r = _run({"master": {"force": {"resolution": res}}},
             operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                       "force": [{"kind": "table", "points": [[0.0, 0.0], [1.0, 2.9]]}]})
    sensed = r["master.ctrl.sensor_f"][1:]
    true = -r["master.f3"][:-1]
    steps = sensed / res
    np.testing.assert_allclose(steps, np.round(steps), rtol=0, atol=1e-9)
    assert np.max(np.abs(sensed - true)) <= res / 2 + 1e-12
    np.testing.assert_array_equal(sensed, np.round(true / res) * res)
    # a ramp of 0.46 r per tick sweeps 460 levels: the rounding error is uniform, std
    # r/sqrt(12) (N = 1000 samples: 5 %)
    err = (sensed - true)[:, 0]
    assert abs(err.std() / (res / math.sqrt(12.0)) - 1.0) < 0.05


def test_force_bandwidth_is_a_first_order_lowpass() -> None:
    """y_k = y_{k−1} + α (f_{k−1} − y_{k−1}), α = 1 − exp(−2π f_c Δt): equal to an independent
    recursion on the recorded true force to 1e-12 N, and the 1 N step reaches 1 − e⁻¹ after
    τ = 1/(2π f_c) to within one tick."""
    fc = 20.0
    r = _run({"master": {"force": {"bandwidth": fc}}})
    sensed = r["master.ctrl.sensor_f"][:, 0]
    true = -r["master.f3"][:, 0]
    alpha = lowpass_alpha(fc, DT)
    assert alpha == pytest.approx(1 - math.exp(-2 * math.pi * fc * DT), rel=1e-15)
    y = np.zeros_like(sensed)
    for k in range(1, len(y)):
        y[k] = y[k - 1] + alpha * (true[k - 1] - y[k - 1])
    np.testing.assert_allclose(sensed, y, rtol=0, atol=1e-12)
    step = 101  # the first tick that reads the step applied at 0.1 s
    tau_ticks = 1.0 / (2 * math.pi * fc) / DT
    # the arm pulls back on the hand: the reading goes to −1 N
    reached = np.argmax(sensed[step:] < -(1 - math.exp(-1)))
    assert abs(reached + 1 - tau_ticks) <= 1.0


def test_encoder_quantises_positions_and_differences_velocity() -> None:
    """A 2000-count encoder on each hinge of planar_2dof (Δq = 2π/2000 = 3.14 mrad): readings
    are multiples of Δq within Δq/2 of the true q of the tick, the velocity is their backward
    difference over Δt (exact to 1e-9 rad/s), and over a motion spanning many counts the
    rounding error is uniform: mean 0 (bound 0.1 Δq) and std Δq/sqrt(12) (5 %)."""
    counts = 2000
    step = 2 * math.pi / counts
    data = {
        "master": {"arm": "planar_2dof", "params": {}, "q0": [0.3, 0.5]},
        "slave": {"arm": "planar_2dof", "params": {}, "q0": [0.3, 0.5]},
        "operator": {"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                     "force": [{"kind": "sine", "amplitude": 1.0, "frequency": 1.0}]},
        "controller": {"kind": "pd", "K": 1.0, "D1": 0.1, "D2": 0.05},
    }
    r = _run({"master": {"encoder": {"counts": counts}}}, duration=2.0, **data)
    sq, q = r["master.ctrl.sensor_q"], r["master.q"]
    n_steps = sq / step
    np.testing.assert_allclose(n_steps, np.round(n_steps), rtol=0, atol=1e-9)
    assert np.max(np.abs(sq - q)) <= step / 2 + 1e-12
    assert np.ptp(q[:, 0]) > 50 * step  # the motion spans many counts
    sqd = r["master.ctrl.sensor_qd"]
    np.testing.assert_allclose(sqd[1:], np.diff(sq, axis=0) / DT, rtol=0, atol=1e-9)
    assert np.all(sqd[0] == 0.0)
    err = (sq - q)[:, 0]
    assert abs(err.mean()) < 0.1 * step
    assert abs(err.std() / (step / math.sqrt(12.0)) - 1.0) < 0.05


def test_encoder_velocity_filter_and_true_velocity() -> None:
    res = 1e-4
    r = _run({"master": {"encoder": {"resolution": res, "velocity_cutoff": 30.0}}})
    sq, sqd = r["master.ctrl.sensor_q"], r["master.ctrl.sensor_qd"]
    alpha = lowpass_alpha(30.0, DT)
    v = np.zeros_like(sqd)
    for k in range(1, len(v)):
        v[k] = v[k - 1] + alpha * ((sq[k] - sq[k - 1]) / DT - v[k - 1])
    np.testing.assert_allclose(sqd, v, rtol=0, atol=1e-9)
    r2 = _run({"master": {"encoder": {"resolution": res, "velocity": "true"}}})
    np.testing.assert_array_equal(r2["master.ctrl.sensor_qd"], r2["master.qd"][:, 0])


def test_the_controller_acts_on_what_it_reads() -> None:
    """Type A PD on the master: τ_m = K (x̂_s − x̃_m) − D1 ṽ_m with the sensed x̃_m, ṽ_m (the
    received slave position is exact: the slave has no model). 1e-12 N."""
    r = _run({"master": {"encoder": {"resolution": 1e-3}}})
    K, D1 = 10.0, 0.5
    xs_rx = r["master.received.q"][:, 0]
    x, v = r["master.ctrl.sensor_q"], r["master.ctrl.sensor_qd"]
    np.testing.assert_allclose(r["master.tau"][:, 0], K * (xs_rx - x) - D1 * v, rtol=0,
                               atol=1e-12)
    # and the record keeps the truth, not the reading
    assert not np.array_equal(r["master.q"][:, 0], x)


@pytest.mark.parametrize("sensors, key", [
    ({"master": {"encoder": {}}}, "sensors.master.encoder"),
    ({"slave": {"force": {"nois": 0.1}}}, "sensors.slave.force.nois"),
    ({"slave": {"force": {"noise": -1.0}}}, "sensors.slave.force.noise"),
    ({"master": {"encoder": {"counts": 2000}}}, "sensors.master.encoder"),  # a slide joint
])
def test_bad_sensor_settings_name_the_key(sensors: dict, key: str) -> None:
    with pytest.raises(ScenarioError) as info:
        _run(sensors, duration=0.01)
    assert key in str(info.value)


@pytest.mark.parametrize("name", ["do_namerikawa_free", "delgado_sine_g4c", "cho_park_stable",
                                  "yokokohji_fig8_case2", "imaida_peg_case2"])
def test_every_family_reads_through_the_sensor_models(name: str) -> None:
    """Shipped scenarios of five families, 0.3 s, with a noisy quantised force sensor and a
    2000-count (or 10 µm) encoder on both sides: the run completes and the controllers' torques
    differ from the exact-sensor run (each family reads the models, none bypasses them)."""
    from teleop_sim import load_scenario

    short = ["scenario.duration=0.3"]
    exact = run(load_scenario(name, overrides=short))
    models = []
    for side in ("master", "slave"):
        models += [f"sensors.{side}.force.noise=0.01", f"sensors.{side}.force.resolution=0.005",
                   f"sensors.{side}.encoder.counts=2000",
                   f"sensors.{side}.encoder.resolution=1e-5"]
    sensed = run(load_scenario(name, overrides=short + models))
    assert sensed.completed
    for side in ("master", "slave"):
        assert f"{side}.ctrl.sensor_f" in sensed.arrays
        assert not np.array_equal(sensed[f"{side}.tau"], exact[f"{side}.tau"])
