"""Devices (teleop_sim.core.devices): the virtual coupling, the UDP packet format, and the
vendor adapters' mapping logic on recorded samples (the SDKs and devices are not here).

The recorded samples (``tests/data/devices/``) were constructed from each SDK's documented units
and frames (OpenHaptics: a column-major transform in mm, x right, y up, z toward the operator;
Force Dimension: m and m/s, x toward the operator, y right, z up), with labelled motions; the
tests assert what those documents say the motion is in the device frame (x right, y away from
the operator, z up; m, m/s, N), not the adapters' own formulas.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from teleop_sim.core.devices import DeviceConfig, HandleState, VirtualCoupling, saturate, udp
from teleop_sim.core.devices.forcedimension import fd_force, fd_position
from teleop_sim.core.devices.touch import (
    TOUCH_MAX_FORCE_N,
    VelocityEstimator,
    touch_force,
    touch_position,
)

DATA = Path(__file__).parent / "data" / "devices"


def _sample(name: str) -> np.ndarray:
    return np.loadtxt(DATA / name, delimiter=",", comments="#", skiprows=2)


# ----------------------------------------------------------------------------------------------
# the coupling
def _handle(p, v=(0.0, 0.0, 0.0)) -> HandleState:
    return HandleState(np.asarray(p, dtype=float), np.asarray(v, dtype=float))


def test_coupling_is_a_spring_damper_toward_the_scaled_handle():
    cfg = DeviceConfig(stiffness=200.0, damping=4.0, scale=2.0, offset=[0.1, -0.2])
    c = VirtualCoupling(cfg)
    # handle at (0.01, 0.02) m → target (0.1 + 0.02, −0.2 + 0.04); master at (0.1, −0.2) at rest
    f = c.force(_handle([0.01, 0.02, 0.5], [0.1, 0.0, 0.0]), np.array([0.1, -0.2]),
                np.array([0.0, 0.05]))
    # F = K (x_d − x_m) + B (s ṗ − ẋ_m): x: 200·0.02 + 4·(0.2 − 0) ; y: 200·0.04 + 4·(0 − 0.05)
    assert f[0] == pytest.approx(200 * 0.02 + 4 * 0.2, rel=1e-12)
    assert f[1] == pytest.approx(200 * 0.04 - 4 * 0.05, rel=1e-12)
    # the device feels the reaction, in its plane (z = 0: the coupling is planar)
    assert c.feedback == pytest.approx([-f[0], -f[1], 0.0], rel=1e-12)
    assert not c.saturated


def test_coupling_anchors_the_first_reading_on_the_initial_tip():
    c = VirtualCoupling(DeviceConfig(stiffness=300.0, damping=0.0))
    x0 = np.array([-0.15, 0.35])
    c.anchor(_handle([0.03, -0.01, 0.0]), x0)
    assert c.force(_handle([0.03, -0.01, 0.0]), x0, np.zeros(2)) == pytest.approx([0, 0])
    # 1 cm of handle motion to the right is 3 N at 300 N/m
    assert c.force(_handle([0.04, -0.01, 0.0]), x0, np.zeros(2))[0] == pytest.approx(3.0)


def test_feedback_is_saturated_to_the_smaller_limit_keeping_its_direction():
    c = VirtualCoupling(DeviceConfig(stiffness=1000.0, damping=0.0, offset=[0.0, 0.0],
                                     max_force=5.0), device_max_force=3.3)
    c.force(_handle([0.03, 0.04, 0.0]), np.zeros(2), np.zeros(2))  # 50 N toward (0.6, 0.8)
    assert np.linalg.norm(c.feedback) == pytest.approx(3.3, rel=1e-12)
    assert c.feedback[:2] / 3.3 == pytest.approx([-0.6, -0.8], rel=1e-12)
    assert c.saturated
    # the master side is not saturated: the coupling force is what the master gets
    assert np.linalg.norm(c.force_m) == pytest.approx(50.0)


def test_saturate_passes_small_forces_and_zeroes_non_finite_ones():
    f = np.array([1.0, 2.0, 2.0])
    assert saturate(f, 3.0)[0] is f and not saturate(f, 3.0)[1]
    assert np.all(saturate(np.array([np.inf, 0.0, 0.0]), 1.0)[0] == 0.0)


def test_device_table_is_validated_like_every_table():
    from teleop_sim.core.errors import ScenarioError
    from teleop_sim.core.scenario import load_scenario

    with pytest.raises(ScenarioError, match=r"device\.stiffness"):
        load_scenario("default", ["device.stiffness=-1"])
    with pytest.raises(ScenarioError, match=r"did you mean 'damping'"):
        load_scenario("default", ["device.dampin=1"])
    with pytest.raises(ScenarioError, match=r"device\.offset"):
        load_scenario("default", ["device.offset=[1.0]"])
    assert load_scenario("default", ["device.scale=0.5"]).device.scale == 0.5


# ----------------------------------------------------------------------------------------------
# the UDP packet format
def test_packets_round_trip_every_field():
    data = udp.encode(udp.HANDLE, 7, 12.5, math.nan, (0.1, -0.2, 0.3, 1.0, 2.0, -3.0, 5))
    pkt = udp.decode(data)
    assert (pkt.kind, pkt.seq, pkt.t_send) == (udp.HANDLE, 7, 12.5) and math.isnan(pkt.t_echo)
    assert pkt.body == (0.1, -0.2, 0.3, 1.0, 2.0, -3.0, 5)
    assert len(data) == udp.HEADER.size + udp.HANDLE_BODY.size == 80
    force = udp.decode(udp.encode(udp.FORCE, 1, 1.0, 12.5, (0.25, 1.5, -2.0, 0.0),
                                  flags=udp.FLAG_SATURATED))
    assert force.flags == udp.FLAG_SATURATED and force.body == (0.25, 1.5, -2.0, 0.0)
    assert udp.decode(udp.encode(udp.BYE, 2, 0.0, 0.0)).kind == udp.BYE


def test_foreign_and_other_version_packets_are_refused():
    good = udp.encode(udp.HANDLE, 1, 0.0, 0.0, (0, 0, 0, 0, 0, 0, 0))
    assert udp.decode(b"XXXX" + good[4:]) is None  # magic
    assert udp.decode(good[:4] + bytes([2]) + good[5:]) is None  # version 2
    assert udp.decode(good[:-1]) is None  # truncated
    assert udp.decode(good[:5] + bytes([9]) + good[6:]) is None  # unknown kind


@pytest.mark.parametrize("url", ["udp://localhost", "tcp://1.2.3.4:5", "udp://:47000",
                                 "udp://h:99999", "udp://h:1/path"])
def test_bad_device_addresses_are_clear_errors(url):
    with pytest.raises(udp.DeviceError, match="expected udp://HOST:PORT"):
        udp.parse_address(url)


# ----------------------------------------------------------------------------------------------
# vendor adapters on recorded samples
def test_touch_sample_maps_to_the_device_frame_in_metres():
    s = _sample("touch_sample.csv")
    t, transform, buttons = s[:, 0], s[:, 1:17], s[:, 17]
    p = np.array([touch_position(m) for m in transform])
    assert np.all(p[:10] == 0.0)
    # rows 10-19 move right by 0.5 mm per ms: device +x, metres
    assert p[19] == pytest.approx([0.005, 0.0, 0.0], abs=1e-12)
    # rows 20-29 move away from the operator (OpenHaptics −z): device +y
    assert p[29] - p[19] == pytest.approx([0.0, 0.002, 0.0], abs=1e-12)
    # rows 30-39 move up (OpenHaptics +y): device +z, with button 1 (bit 0) held
    assert p[39] - p[29] == pytest.approx([0.0, 0.0, 0.001], abs=1e-12)
    assert np.all(buttons[30:] == 1) and np.all(buttons[:30] == 0)
    # the servo loop's velocity: after 10 samples of a constant 0.5 m/s the 50 Hz low pass has
    # reached 1 − (1 − α)^9 = 94 % of it (α = 1 − e^(−2π·50·0.001) = 0.27); tolerance 7 %
    est = VelocityEstimator()
    v = np.array([est.update(pi, ti).copy() for pi, ti in zip(p, t, strict=True)])
    alpha = 1 - math.exp(-2 * math.pi * 50 * 0.001)
    assert v[19, 0] == pytest.approx(0.5 * (1 - (1 - alpha) ** 10), rel=1e-9)
    assert v[19, 0] == pytest.approx(0.5, rel=0.07)
    assert v[29, 1] == pytest.approx(0.2, rel=0.07)


def test_touch_force_is_openhaptics_frame_and_saturated():
    # pushing the operator's hand toward them (device −y) is OpenHaptics +z
    assert touch_force(np.array([0.0, -1.0, 0.0])) == pytest.approx([0.0, 0.0, 1.0])
    assert touch_force(np.array([0.5, 0.0, 0.25])) == pytest.approx([0.5, 0.25, 0.0])
    big = touch_force(np.array([10.0, 0.0, 0.0]))
    assert big == pytest.approx([TOUCH_MAX_FORCE_N, 0.0, 0.0])  # the Touch's 3.3 N peak


def test_forcedimension_sample_maps_to_the_device_frame():
    s = _sample("forcedimension_sample.csv")
    p = np.array([fd_position(r) for r in s[:, 1:4]])
    v = np.array([fd_position(r) for r in s[:, 4:7]])
    # toward the operator (SDK +x at 0.3 m/s) is device −y
    assert v[15] == pytest.approx([0.0, -0.3, 0.0])
    assert p[19, 1] == pytest.approx(-0.003, abs=1e-12)
    # to the operator's right (SDK +y) is device +x, with button 0 held
    assert v[25] == pytest.approx([0.2, 0.0, 0.0])
    assert p[29, 0] == pytest.approx(0.002, abs=1e-12)
    assert np.all(s[20:, 7] == 1)
    # a force pulling the hand away from the operator (device +y) is SDK −x; saturated
    assert fd_force(np.array([0.0, 2.0, 0.0]), 12.0) == pytest.approx([-2.0, 0.0, 0.0])
    assert np.linalg.norm(fd_force(np.array([30.0, 40.0, 0.0]), 12.0)) == pytest.approx(12.0)


@pytest.mark.parametrize("module, cls, sdk", [
    ("teleop_sim.core.devices.touch", "TouchDevice", "pyOpenHaptics"),
    ("teleop_sim.core.devices.forcedimension", "ForceDimensionDevice", "forcedimension_core"),
])
def test_a_missing_sdk_is_a_clear_error(module, cls, sdk):
    import importlib
    import importlib.util

    if importlib.util.find_spec(sdk) is not None:
        pytest.skip(f"{sdk} is installed here: the missing-SDK message cannot be shown")
    device = getattr(importlib.import_module(module), cls)()
    with pytest.raises(udp.DeviceError, match=r"teleop-sim\[devices\]"):
        device.open()
