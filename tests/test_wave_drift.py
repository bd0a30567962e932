"""Wave drift compensation (``drift = "wave_integral"``, Niemeyer & Slotine 2004).

1-DOF rig (1 kg arms, b = 5, K_s = 100, B_s = 20, B_m = 1), a 1 N sine at 2 Hz on the master for
n cycles, then 2 s with the hand's 10 N·s/m damping only. Drift = x_sd − x_m at the end (x_sd
the slave's decoded position command). With the plain transform every wave sample is used as
often as the channel delivers it, so a delay that varies in step with the motion pumps a drift
that grows by the same amount every cycle; with wave integrals the slave decodes the master's
integral at whatever send time arrives, and at rest x_sd = x_m whatever was lost or reordered.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.system import run

from .conftest import scenario_dict

F_HZ = 2.0


def _drift(drift: str, cycles: int, channel: dict) -> float:
    data = scenario_dict(
        scenario={"duration": cycles / F_HZ + 2.0},
        operator={"impedance": {"mass": 0.0, "damping": 10.0, "stiffness": 0.0},
                  "force": [{"kind": "sine", "amplitude": 1.0, "frequency": F_HZ,
                             "stop": cycles / F_HZ}]},
        channel=channel)
    data["controller"] = {"kind": "wave_variables", "b": 5.0, "K_s": 100.0, "B_s": 20.0,
                          "B_m": 1.0, "drift": drift}
    r = run(scenario_from_dict(data))
    assert r.completed and not r.diverged
    return float(r["slave.ctrl.x_des"][-1] - r["master.q"][-1, 0])


VARYING = {"forward": {"kind": "function", "offset": 0.2, "amplitude": 0.15, "frequency": F_HZ},
           "backward": {"kind": "function", "offset": 0.2, "amplitude": 0.15, "frequency": F_HZ,
                        "phase": 1.0}}


def test_drift_grows_per_cycle_without_compensation_and_stays_bounded_with_it() -> None:
    """Time-varying delay T(t) = 0.2 + 0.15 sin(4πt) s in step with the motion. Measured: plain
    −0.0233 m after 2 cycles, −0.0693 m after 6 (×2.98: linear growth, bound 2.5-3.5); wave
    integral 7.8e-4 and 9.4e-4 m (the master still creeps at ~1 cm/s after 2 s; bound 2e-3 m,
    and 6 cycles add at most 50 % to 2 cycles' drift)."""
    plain = [_drift("none", n, VARYING) for n in (2, 6)]
    comp = [_drift("wave_integral", n, VARYING) for n in (2, 6)]
    assert abs(plain[1]) > 0.05
    assert 2.5 < plain[1] / plain[0] < 3.5
    assert max(abs(c) for c in comp) < 2e-3
    assert abs(comp[1]) < 1.5 * abs(comp[0])


def test_wave_integrals_restore_x_sd_equal_x_m_under_jitter_and_loss() -> None:
    """Exponential jitter (20 ms + Exp(30 ms), reordering: late packets are dropped) and 20 %
    Bernoulli loss on both lines, 4 cycles. At rest x_sd = x_m is an identity of the integrals
    (module docstring of teleop_sim.core.controllers.wave); measured 7e-8 m (what is left of the
    settling), bound 1e-6 m. The plain transform keeps ~1e-4 m (measured), bound > 2e-5 m."""
    line = {"kind": "jitter", "base": 0.02, "distribution": "exponential", "scale": 0.03,
            "loss": {"kind": "bernoulli", "p": 0.2}}
    channel = {"forward": line, "backward": line}
    assert abs(_drift("wave_integral", 4, channel)) < 1e-6
    assert abs(_drift("none", 4, channel)) > 2e-5


@pytest.mark.parametrize("T, arm", [(0.0, "linear_1dof"), (0.05, "linear_1dof"),
                                    (0.05, "planar_2dof")])
def test_wave_integral_equals_the_plain_transform_on_a_lossless_constant_delay(
        T: float, arm: str) -> None:
    """Each tick's increment of U is u Δt, so with every packet delivered once the decoded waves
    equal the plain ones up to the rounding of (U + uΔt − U)/Δt: 1e-9 m (rad) over 1 s. The
    2-DOF case runs the per-joint (vector) code path."""
    ch = {"forward": {"kind": "constant", "delay": T}, "backward": {"kind": "constant",
                                                                      "delay": T}}
    base = scenario_dict(channel=ch)
    if arm != "linear_1dof":
        for side in ("master", "slave"):
            base[side] = {"arm": arm, "q0": [0.3, 0.5]}
        base["operator"]["force"][0]["value"] = 0.2
    out = []
    for drift in ("none", "wave_integral"):
        data = {**base, "controller": {"kind": "wave_variables", "b": 5.0, "K_s": 100.0,
                                       "B_s": 20.0, "drift": drift}}
        out.append(run(scenario_from_dict(data)))
    np.testing.assert_allclose(out[1]["slave.q"], out[0]["slave.q"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(out[1]["master.q"], out[0]["master.q"], rtol=0, atol=1e-9)
