"""Task-space couplings (``space = "task"``) on two planar_2dof arms pressing an elastic wall.

The rig: both arms start at Do & Namerikawa's q = (45°, −90°) (tip (0.2828, 0) m), the operator
pushes the master's tip with a constant F_op = (0, −3) N from 0.1 s, 20 ms each way, and the
slave's tool is held by an elastic wall (``grasped_object`` with mass 0 and c = 1000 N/m in both
axes: Imaida & Senda's "constrained by elastic wall", which pulls back too, so the contact is
exact and cannot chatter). Statics then follow from each family's equations alone (below), with
x = z − z(q_0) the tips measured from their start:

- wall:                 f_s = c x_s                       (slave.f is the force ON the wall)
- PD (Imaida 19-20):    f_s = F_op,  x_m − x_s = F_op / K
- wave variables:       f_s = F_op,  x_sd − x_s = F_op / K_s  (x_sd the decoded command)
- γ-4C (Delgado 5-6):   f_s = K (x_m − x_s),  F_op − f_s = K (1 − 1/γ) x_s  (plant forces 0 at
                        rest; the local springs pull towards the starting tip)

In joint space none of these hold (the same torques balance J_mᵀ F_op against J_sᵀ f_s at
different q_m, q_s). Windows: the last 0.5 s of 4 s runs. Tolerances: the measured residual
transient (still decaying at 4 s; measured) is ~1e-4 N / 1e-6 m for the wave run, ~5e-4 N for
γ-4C and ~3e-3 N / 3e-5 m for PD; each bound is ~3× the measured value.

In free motion the task-space PD is also held against a reference integrator of the linearised
model Λ(q_0) ẍ = F, and its free-motion speed against the 1-DOF two-port's h11(0).
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.dynamics import ArmDynamics
from teleop_sim.core.errors import ScenarioError
from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.system import run

Q0 = [0.7853981633974483, -1.5707963267948966]
F_OP = np.array([0.0, -3.0])
C_WALL = 1000.0
K_PD = 100.0


def _scenario(controller: dict, duration: float = 4.0, master_arm: str = "planar_2dof") -> dict:
    return {
        "scenario": {"name": "task_space", "duration": duration, "control_period": 0.001,
                     "physics_timestep": 0.001, "seed": 0},
        "master": {"arm": master_arm, "q0": Q0 if master_arm == "planar_2dof" else [0.0]},
        "slave": {"arm": "planar_2dof", "q0": Q0,
                  "environment": {"kind": "grasped_object", "mass": 0.0, "damping": 0.0,
                                  "stiffness": C_WALL}},
        "operator": {"space": "task", "impedance": {"mass": 0.0, "damping": 0.0,
                                                    "stiffness": 0.0},
                     "force": [{"kind": "step", "value": float(F_OP[1]), "start": 0.1,
                                "axis": 1}]},
        "channel": {"forward": {"kind": "constant", "delay": 0.02},
                    "backward": {"kind": "constant", "delay": 0.02}},
        "controller": controller,
    }


def _settled(r, key: str) -> np.ndarray:
    a = r[key]
    return a[-500:].mean(axis=0)


def _tips(r) -> tuple[np.ndarray, np.ndarray]:
    x0 = r["slave.x"][0]  # both arms start at the same tip
    return _settled(r, "master.x") - x0, _settled(r, "slave.x") - x0


PD = {"kind": "pd", "space": "task", "K": K_PD, "D1": 20.0, "D2": 20.0}


@pytest.mark.parametrize("compensation", ["none", "bias"])
def test_task_pd_transmits_the_operator_force_to_the_wall(compensation: str) -> None:
    r = run(scenario_from_dict(_scenario({**PD, "compensation": compensation})))
    assert r.completed and not r.diverged
    xm, xs = _tips(r)
    fs, fm = _settled(r, "slave.f"), _settled(r, "master.f")
    np.testing.assert_allclose(fm, F_OP, rtol=0, atol=1e-9)  # the pushed force profile
    np.testing.assert_allclose(fs, F_OP, rtol=0, atol=1e-2)
    np.testing.assert_allclose(xs, F_OP / C_WALL, rtol=0, atol=1e-5)
    np.testing.assert_allclose(xm - xs, F_OP / K_PD, rtol=0, atol=1e-4)
    # the coordinates the family read are the recorded tips from their start
    np.testing.assert_allclose(_settled(r, "slave.ctrl.x_task"), xs, rtol=0, atol=1e-12)


def test_task_wave_transmits_the_force_and_tracks_the_decoded_command() -> None:
    wave = {"kind": "wave_variables", "space": "task", "b": 30.0, "K_s": 200.0, "B_s": 40.0,
            "B_m": 20.0}
    r = run(scenario_from_dict(_scenario(wave)))
    assert r.completed and not r.diverged
    _, xs = _tips(r)
    np.testing.assert_allclose(_settled(r, "slave.f"), F_OP, rtol=0, atol=3e-4)
    np.testing.assert_allclose(xs, F_OP / C_WALL, rtol=0, atol=1e-6)
    x_sd = _settled(r, "slave.ctrl.x_des")
    np.testing.assert_allclose(x_sd - xs, F_OP / wave["K_s"], rtol=0, atol=3e-6)


def test_task_gamma_4c_statics_with_the_start_as_reference() -> None:
    K, gamma = 100.0, 12.0
    ctrl = {"kind": "four_channel", "space": "task", "preset": "gamma-4C", "gamma": gamma,
            "K": K, "C_m": {"kp": K, "kv": 40.0}, "C_s": {"kp": K, "kv": 40.0}}
    r = run(scenario_from_dict(_scenario(ctrl)))
    assert r.completed and not r.diverged
    xm, xs = _tips(r)
    fs = _settled(r, "slave.f")
    np.testing.assert_allclose(fs, C_WALL * xs, rtol=0, atol=1e-6 * C_WALL)
    np.testing.assert_allclose(fs, K * (xm - xs), rtol=0, atol=1.5e-3)
    np.testing.assert_allclose(F_OP - fs, K * (1 - 1 / gamma) * xs, rtol=0, atol=1.5e-3)
    # and it is not the PD answer: the local springs keep 0.25 N of the push
    assert abs(fs[1] - F_OP[1]) > 0.2


def test_torques_are_the_jacobian_transpose_of_the_task_force() -> None:
    """τ = Jᵀ(q) F at every tick, with J from an independent Pinocchio model of the arm
    (compensation 'none'). Exact up to rounding: 1e-12 N·m."""
    r = run(scenario_from_dict(_scenario(PD, duration=0.3)))
    dyn = ArmDynamics.from_arm("planar_2dof")
    for k in (0, 57, 150, 299):
        for side in ("master", "slave"):
            jac = dyn.planar_jacobian(r[f"{side}.q"][k])
            np.testing.assert_allclose(r[f"{side}.tau"][k], jac.T @ r[f"{side}.ctrl.F_task"][k],
                                       rtol=0, atol=1e-12)


def test_bias_compensation_adds_the_model_terms() -> None:
    """τ − Jᵀ F = C q̇ + g − M J⁻¹ J̇ q̇ (planar_2dof has no joint damping), from an independent
    Pinocchio evaluation at recorded states. 1e-10 N·m: rounding of O(1) terms."""
    r = run(scenario_from_dict(_scenario({**PD, "compensation": "bias"}, duration=0.3)))
    dyn = ArmDynamics.from_arm("planar_2dof")
    for k in (40, 150, 299):
        q, qd = r["slave.q"][k], r["slave.qd"][k]
        jac = dyn.planar_jacobian(q)
        expect = dyn.bias(q, qd) - dyn.mass_matrix(q) @ np.linalg.solve(
            jac, dyn.planar_jdot_qdot(q, qd))
        got = r["slave.tau"][k] - jac.T @ r["slave.ctrl.F_task"][k]
        np.testing.assert_allclose(got, expect, rtol=0, atol=1e-10)


def test_task_tdpa_observes_the_tip_power_and_keeps_the_network_passive() -> None:
    """TDPA around the task-space PD (observer and damper on the tips). Statics are not asserted:
    the master's passivity controller is active on ~7 % of the ticks and the contact force
    creeps (−3.06 → −3.11 N over 1-4 s, TDPA's known position drift)."""
    ctrl = {"kind": "tdpa", "space": "task", "inner": {k: v for k, v in PD.items()
                                                        if k != "space"}}
    r = run(scenario_from_dict(_scenario(ctrl, duration=2.0)))
    assert r.completed and not r.diverged
    for side in ("master", "slave"):
        f, xd = r[f"{side}.ctrl.F_task"], r[f"{side}.ctrl.xd_task"]
        tau, qd = r[f"{side}.tau"], r[f"{side}.qd"]
        # the observer's port power is the tip power −F·ẋ, equal to −τ·q̇ (τ = Jᵀ F, ẋ = J q̇):
        # rounding of O(1) products, 1e-9 W
        np.testing.assert_allclose(np.sum(f * xd, axis=1), np.sum(tau * qd, axis=1), rtol=0,
                                   atol=1e-9)
        p = -np.sum(f * xd, axis=1)
        np.testing.assert_allclose(r[f"{side}.ctrl.tdpa_E_in"][-1],
                                   np.sum(np.maximum(p, 0.0)) * 0.001, rtol=1e-9)
        # passive up to the PC's dead band: |F| min_velocity Δt ~ 3e-9 J per tick
        assert r[f"{side}.ctrl.tdpa_W"].min() > -1e-8
    assert np.any(r["master.ctrl.tdpa_beta"] > 0.0)  # the controller did act


@pytest.mark.parametrize("controller, key, text", [
    ({"kind": "pd", "K": 1.0, "compensation": "bias"}, "controller", "space = 'task' only"),
    ({"kind": "pd", "K": 1.0, "space": "cartesian"}, "controller.space", "task"),
    ({"kind": "tdpa", "space": "task", "inner": {"kind": "pd", "K": 1.0, "space": "task"}},
     "controller", "given twice"),
    ({"kind": "four_channel", "space": "task", "preset": "PE", "deadzone": {"pos": 0.1}},
     "controller", "deadzone"),
])
def test_bad_task_space_settings_name_the_key(controller: dict, key: str, text: str) -> None:
    with pytest.raises(ScenarioError) as info:
        run(scenario_from_dict(_scenario(controller, duration=0.01)))
    msg = str(info.value)
    assert key in msg and text in msg


def test_task_space_needs_planar_two_joint_arms() -> None:
    with pytest.raises(ScenarioError) as info:
        run(scenario_from_dict(_scenario({"kind": "pd", "K": 1.0, "space": "task"},
                                         duration=0.01, master_arm="linear_1dof")))
    assert "planar 2-DOF" in str(info.value)


def _linear_reference(lam: np.ndarray, f_op: np.ndarray, K: float, D1: float, D2: float,
                      d: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Task-space PD on two point masses Λ ẍ = F (Λ constant, (2, 2) kg), discretised like the
    runtime: controller at tick k on (x_k, v_k) and the peer's values of tick k − d (its initial
    values before), then v_{k+1} = v_k + Δt a_k, x_{k+1} = x_k + Δt v_{k+1} (MuJoCo's Euler)."""
    n = len(f_op)
    li = np.linalg.inv(lam)
    xm, vm, xs, vs = (np.zeros((n, 2)) for _ in range(4))
    for k in range(n - 1):
        j = max(k - d, 0)
        fm = K * (xs[j] - xm[k]) + D2 * (vs[j] - vm[k]) - D1 * vm[k]
        fs = K * (xm[j] - xs[k]) + D2 * (vm[j] - vs[k]) - D1 * vs[k]
        vm[k + 1] = vm[k] + dt * li @ (f_op[k] + fm)
        xm[k + 1] = xm[k] + dt * vm[k + 1]
        vs[k + 1] = vs[k] + dt * li @ fs
        xs[k + 1] = xs[k] + dt * vs[k + 1]
    return xm, xs


@pytest.mark.parametrize("compensation", ["bias", "none"])
def test_task_pd_matches_a_linearised_reference_integrator(compensation: str) -> None:
    """Free motion, a 0.3 s push F = s·(0.1, −0.2) N, 20 ms delays: the arms' tips against the
    linear model Λ(q_0) ẍ = F of :func:`_linear_reference` (Λ from an independent
    ``task_inertia`` evaluation). What differs is only the configuration dependence of Λ (and,
    without compensation, Coriolis terms ∝ v²), first order in the displacement: measured
    0.39 % of the 2.5 mm peak at s = 1 and half of it at s = 0.5 (bound 1 % at s = 1; the
    error ratio between the amplitudes 2 ± 0.2, which a modelling error — a wrong mass, delay
    tick or sign — would not give)."""
    from teleop_sim.core.controllers.task_space import task_inertia

    K, D1, D2, d = 100.0, 5.0, 5.0, 20
    lam, _, _ = task_inertia(ArmDynamics.from_arm("planar_2dof"), np.array(Q0))
    rel = []
    for s in (1.0, 0.5):
        f = s * np.array([0.1, -0.2])
        data = _scenario({"kind": "pd", "space": "task", "K": K, "D1": D1, "D2": D2,
                          "compensation": compensation}, duration=1.0)
        data["slave"].pop("environment")
        data["operator"]["force"] = [
            {"kind": "step", "value": float(f[i]), "start": 0.0, "stop": 0.3, "axis": i}
            for i in (0, 1)]
        r = run(scenario_from_dict(data))
        xm, xs = _linear_reference(lam, r["master.f"], K, D1, D2, d, 0.001)
        err = max(np.abs(r["master.ctrl.x_task"] - xm).max(),
                  np.abs(r["slave.ctrl.x_task"] - xs).max())
        rel.append(err / np.abs(xm).max())
    assert rel[0] < 0.01
    assert 1.8 < rel[0] / rel[1] < 2.2


def test_task_pd_free_motion_speed_is_the_two_ports_h11() -> None:
    """A constant push F in free motion: both tips settle at ẋ = F / h11(0), with h11(0) =
    2 D1 + K (T1 + T2) the 1-DOF two-port's free-motion impedance (Imaida Table 2, from
    :func:`teleop_sim.core.controllers.pd.two_port`). With ``"bias"`` the tip obeys Λ(q) z̈ = F +
    f_env, so at a constant tip velocity Λ drops out and this holds in any direction and
    configuration, not only near q_0 (the tips travel 3 cm here). Measured 0.06 % off at
    3 s (the relative mode still settling; 0.24 % without the compensation, its Coriolis
    terms); bound 0.3 % of |ẋ|."""
    from teleop_sim.core.controllers.pd import PDParams, two_port

    K, D1, D2, T = 100.0, 20.0, 20.0, 0.02
    f = np.array([0.3, -0.4])
    data = _scenario({"kind": "pd", "space": "task", "K": K, "D1": D1, "D2": D2,
                      "compensation": "bias"}, duration=3.0)
    data["slave"].pop("environment")
    data["operator"]["force"] = [{"kind": "constant", "value": float(f[i]), "axis": i}
                                 for i in (0, 1)]
    r = run(scenario_from_dict(data))
    h11 = two_port(PDParams(K=K, D1=D1, D2=D2), m_m=1.0, m_s=1.0, T1=T,
                   T2=T).hybrid(np.array([1e-6]))[0, 0, 0]
    assert abs(abs(h11) - (2 * D1 + 2 * K * T)) < 1e-6  # ω = 1e-6 rad/s: O(ω) off 0
    v = f / abs(h11)
    for side in ("master", "slave"):
        got = r[f"{side}.xd"][-300:].mean(axis=0)
        assert np.linalg.norm(got - v) < 3e-3 * np.linalg.norm(v)
