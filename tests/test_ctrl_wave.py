"""Wave variables (``kind = "wave_variables"``): the channel is passive for any constant delay.

Energy balance: the energy that has entered the channel, E(k) = Σ (F_m ẋ_m − F_s ẋ_sd) Δt
(power in at the master minus power out at the slave), must equal the energy of the waves in
flight, Δt/2 (Σ u_m² over the last d1 ticks + Σ v_s² over the last d2 ticks), and so be >= 0.
The two-port (:func:`teleop_sim.core.controllers.wave.two_port`) gives the static force transmission
against which the settled run is compared.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.controllers.wave import Plant, WaveParams, two_port
from teleop_sim.core.errors import ScenarioError
from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.system import run

from .conftest import scenario_dict

DT = 0.001
WAVE = {"kind": "wave_variables", "b": 5.0, "K_s": 100.0, "B_s": 20.0, "B_m": 1.0}


def _scenario(T1: float, T2: float, duration: float, force: list, stiffness: float = 50.0):
    data = scenario_dict(
        scenario={"duration": duration},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0}, "force": force},
        slave={"environment": {"kind": "grasped_object", "mass": 0.5, "damping": 0.5,
                               "stiffness": stiffness}},
        channel={"forward": {"kind": "constant", "delay": T1},
                 "backward": {"kind": "constant", "delay": T2}},
    )
    data["controller"] = dict(WAVE)
    return data


@pytest.mark.parametrize("T1, T2, arm", [(0.0, 0.0, "linear_1dof"), (0.05, 0.05, "linear_1dof"),
                                         (0.02, 0.3, "linear_1dof"), (0.5, 0.5, "linear_1dof"),
                                         (0.04, 0.1, "planar_2dof")])
def test_channel_energy_equals_the_waves_in_flight(T1: float, T2: float, arm: str) -> None:
    """Tolerance 1e-12 J: the identity is exact algebra per tick; what is left is the rounding
    of ~5000 accumulated products of O(1) numbers (~1e-15 each). For the 2-DOF arm every
    quantity is the sum over the joints (one wave pair per joint)."""
    force = [{"kind": "step", "value": 2.0, "start": 0.1, "stop": 1.0},
             {"kind": "sine", "amplitude": 1.0, "angular_frequency": 7.0, "start": 1.5}]
    data = _scenario(T1, T2, 5.0, force)
    if arm != "linear_1dof":
        force[0]["value"] = force[1]["amplitude"] = 0.2
        for side, q0 in (("master", [0.3, 0.5]), ("slave", [0.0, 0.5])):
            data[side] = {"arm": arm, "q0": q0}
        data["controller"] = {"kind": "wave_variables", "b": 1.0, "K_s": 20.0, "B_s": 2.0}
    r = run(scenario_from_dict(data))
    assert r.completed
    tr = {k: r[k] if r[k].ndim == 2 else r[k][:, None]
          for k in (f"{s}.ctrl.{n}" for s in ("master", "slave") for n in ("u", "v", "power"))}
    um, vm = tr["master.ctrl.u"], tr["master.ctrl.v"]
    us, vs = tr["slave.ctrl.u"], tr["slave.ctrl.v"]
    pm, ps = tr["master.ctrl.power"].sum(1), tr["slave.ctrl.power"].sum(1)
    # the transform's power identity at each port
    np.testing.assert_allclose(pm, 0.5 * np.sum(um**2 - vm**2, 1), rtol=0, atol=1e-12)
    np.testing.assert_allclose(ps, 0.5 * np.sum(us**2 - vs**2, 1), rtol=0, atol=1e-12)
    um, vs = np.sqrt(np.sum(um**2, 1)), np.sqrt(np.sum(vs**2, 1))
    # a zero delay is one tick of transport
    d1, d2 = max(1, round(T1 / DT)), max(1, round(T2 / DT))
    E = np.cumsum(pm - ps) * DT
    c_u = np.concatenate([[0.0], np.cumsum(um**2)])
    c_v = np.concatenate([[0.0], np.cumsum(vs**2)])
    k = np.arange(E.size)
    flight = 0.5 * DT * ((c_u[k + 1] - c_u[np.maximum(k + 1 - d1, 0)])
                         + (c_v[k + 1] - c_v[np.maximum(k + 1 - d2, 0)]))
    np.testing.assert_allclose(E, flight, rtol=0, atol=1e-12)
    assert E.min() >= -1e-12
    # the test is not vacuous: energy went through the channel both ways
    assert np.max(pm) > 0.01 and np.min(ps) < -0.001 and np.max(ps) > 0.01
    # the master torque is the transform's force (plus local damping): eq. F_m = b ẋ − √(2b) v
    b, bm = (WAVE["b"], WAVE["B_m"]) if arm == "linear_1dof" else (1.0, 0.0)
    qd = r["master.qd"]
    v_in = r["master.received.v"]
    np.testing.assert_allclose(r["master.tau"], -(b * qd - np.sqrt(2 * b) * v_in) - bm * qd,
                               rtol=0, atol=1e-12)


def test_static_force_transmission_matches_the_two_port() -> None:
    """A constant 1 N on the master against a 200 N/m spring at the slave, T = 0.1 s each way.

    At DC the wave channel passes force unchanged (u = −v in steady state gives F_m = F_s), so
    f_env = f_h, and the slave sits at x_s = f_h/c. The two-port's static ratio V2/V1 is taken
    at ω = 1e-7 rad/s with the termination V2 = Z_env (−I2), Z_env the grasped object.
    Settling: after 30 s the run is within 1e-6 N of its end value (measured), so 1e-4
    relative.
    """
    c = 200.0
    r = run(scenario_from_dict(_scenario(0.1, 0.1, 30.0,
                                         [{"kind": "step", "value": 1.0, "start": 0.1}],
                                         stiffness=c)))
    assert r.completed
    model = two_port(WaveParams(**{k: v for k, v in WAVE.items() if k != "kind"}),
                     Plant(1.0, 0.0, 1.0, 0.0), T1=0.1, T2=0.1)
    w = np.array([1e-7])
    s = 1j * w[0]
    ker = model.two_port(w).kernel[0]
    z_env = 0.5 * s + 0.5 + c / s  # the grasped object m_w s + b_w + c_w/s
    A = np.array([[ker[0, 0], ker[0, 1], ker[0, 3]],
                  [ker[1, 0], ker[1, 1], ker[1, 3]],
                  [0.0, z_env, 1.0]])
    _, i2, v2 = np.linalg.solve(A, -np.array([ker[0, 2], ker[1, 2], 0.0]))
    assert abs(v2 - 1.0) < 1e-6  # the model's static force gain is 1
    np.testing.assert_allclose(r["slave.f"][-1, 0], v2.real, rtol=1e-4)
    np.testing.assert_allclose(r["slave.q"][-1, 0], (-i2 / s).real, rtol=1e-4)
    # the master drifted: wave variables do not hold x_m = x_s
    assert r["master.q"][-1, 0] > 2 * r["slave.q"][-1, 0]


def test_user_errors() -> None:
    data = _scenario(0.0, 0.0, 1.0, [])
    data["controller"] = {"kind": "wave_variables", "b": 0.0, "K_s": 1.0, "B_s": 1.0}
    with pytest.raises(ScenarioError, match=r"controller\.b"):
        scenario_from_dict(data)
    data["controller"] = {"kind": "wave_variables", "b": 1.0, "K_s": 1.0}
    with pytest.raises(ScenarioError, match="B_s"):
        scenario_from_dict(data)
