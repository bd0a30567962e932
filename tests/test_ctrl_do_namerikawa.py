"""Do & Namerikawa (2010) family ``fr4c_impedance`` on the identified 2-DOF planar arms.

Start q = (45°, −90°) (tip (0.2828, 0) m), paper gains (Sec. 6) unless a test says otherwise.
Task-space kinematics for the checks are the closed-form 2-link ones (l1 = l2 = 0.2 m), written
here independently of Pinocchio (which the controller uses).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_sim.core.controllers.do_namerikawa import cubic_coefficients, variable_damping
from teleop_sim.core.errors import TeleopSimError
from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.result import Result
from teleop_sim.engine.system import run

from .conftest import scenario_dict

Q0 = [math.radians(45.0), math.radians(-90.0)]
L1 = L2 = 0.2
PAPER_DELAY = {"kind": "function", "offset": 0.6, "amplitude": 0.5, "angular_frequency": 0.3}


def planar_scenario(*, duration: float, slave_q0=None, slave_qd0=None, forward=None,
                    backward=None, controller: dict | None = None, timing: str = "packet",
                    operator: dict | None = None, external_force: list | None = None) -> dict:
    data = scenario_dict(
        scenario={"duration": duration},
        master={"arm": "planar_2dof", "params": {}, "q0": Q0},
        slave={"arm": "planar_2dof", "params": {}, "q0": slave_q0 or Q0,
               **({"qd0": slave_qd0} if slave_qd0 else {}),
               **({"external_force": external_force} if external_force else {})},
        operator=operator or {"space": "task", "force": [],
                              "impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0}},
        channel={"timing": timing, "forward": forward or PAPER_DELAY,
                 "backward": backward or PAPER_DELAY},
    )
    data["controller"] = {"kind": "fr4c_impedance", **(controller or {})}
    return data


def task_kinematics(q: np.ndarray, qd: np.ndarray,
                    qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form tip velocity and acceleration (N, 2) of the 2-link arm."""
    s1, c1 = np.sin(q[:, 0]), np.cos(q[:, 0])
    s12, c12 = np.sin(q[:, 0] + q[:, 1]), np.cos(q[:, 0] + q[:, 1])
    w1, w12 = qd[:, 0], qd[:, 0] + qd[:, 1]
    a1, a12 = qdd[:, 0], qdd[:, 0] + qdd[:, 1]
    v = np.stack([-L1 * s1 * w1 - L2 * s12 * w12, L1 * c1 * w1 + L2 * c12 * w12], 1)
    a = np.stack([-L1 * s1 * a1 - L2 * s12 * a12 - L1 * c1 * w1**2 - L2 * c12 * w12**2,
                  L1 * c1 * a1 + L2 * c12 * a12 - L1 * s1 * w1**2 - L2 * s12 * w12**2], 1)
    return v, a


# ----------------------------------------------------------------------------------------------
# the damping blend (27)-(29)


@pytest.mark.parametrize("z_max", [-0.07, 0.07])
def test_cubic_blend_boundary_conditions(z_max: float) -> None:
    """Γ's meet b(0) = b̲, b(z_max) = b̄ (the paper's two conditions) and b'(0) = b'(z_max) = 0
    (our two). Tolerances: 1e-12 absolute, round-off of a cubic with values ~20."""
    lo, hi = 5.0, 20.0
    g0, g1, g2, g3 = cubic_coefficients(lo, hi, z_max)

    def b(z: float) -> float:
        return g0 + g1 * z + g2 * z**2 + g3 * z**3

    def db(z: float) -> float:
        return g1 + 2 * g2 * z + 3 * g3 * z**2

    assert b(0.0) == lo
    assert b(z_max) == pytest.approx(hi, abs=1e-12)
    assert db(0.0) == 0.0
    assert db(z_max) == pytest.approx(0.0, abs=1e-9)
    z = np.linspace(0.0, z_max, 201)
    vals = np.array([variable_damping(float(x), lo, hi, z_max) for x in z])
    np.testing.assert_allclose(vals, [b(float(x)) for x in z], rtol=0, atol=1e-12)
    assert np.all(np.diff(vals) >= 0)  # monotone from b̲ to b̄
    # outside the blend: b̲ on the far side of the start, b̄ beyond z_max (eq. 28 / 29)
    assert variable_damping(-0.5 * z_max, lo, hi, z_max) == lo
    assert variable_damping(1.5 * z_max, lo, hi, z_max) == hi


# ----------------------------------------------------------------------------------------------
# one free-motion run with a slave that starts away and moving


@pytest.fixture(scope="module")
def free_run():
    """2 s, forward delay = the paper's T(t) (theory timing), backward 0.2 s constant; the blend
    distance is 2 cm so that B sweeps most of [5, 20] N·s/m while the slave moves."""
    data = planar_scenario(duration=2.0, slave_q0=[Q0[0] + 0.3, Q0[1] - 0.4],
                           slave_qd0=[0.5, -1.0], timing="theory",
                           backward={"kind": "constant", "delay": 0.2},
                           controller={"damping": {"kind": "variable", "distance": 0.02}})
    result = run(scenario_from_dict(data))
    assert result.completed
    return result


@pytest.mark.parametrize("side", ["master", "slave"])
def test_inverse_dynamics_gives_the_target_impedance(free_run, side: str) -> None:
    """(21) H z̈ + B ż = F_ext + F_tel holds for the simulated arm (zero interaction force).

    z̈ from MuJoCo's acceleration of each step through closed-form kinematics; residual
    measured ~1e-14 N (the inverse dynamics cancels M, C exactly); tolerance 1e-6 (the issue).
    """
    r = free_run
    v, a = task_kinematics(r[f"{side}.q"], r[f"{side}.qd"], r[f"{side}.qdd"])
    np.testing.assert_allclose(v, r[f"{side}.xd"], rtol=0, atol=1e-12)  # kinematics agree
    B = r[f"{side}.ctrl.B"][:, None]
    rhs = r[f"{side}.ctrl.F_tel"] + r[f"{side}.ctrl.F_ext"]
    assert np.max(np.abs(rhs)) > 1.0  # the coupling really acted (N)
    np.testing.assert_allclose(2.0 * a + B * v, rhs, rtol=0, atol=1e-6)


def test_damping_follows_the_cubic(free_run) -> None:
    """B of both sides is b̃(z_y) of the slave's displacement from its start (1e-12 round-off);
    the master's uses the received slave position."""
    r = free_run
    y = r["slave.x"][:, 1]
    want = [variable_damping(float(v), 5.0, 20.0, -0.02) for v in y - y[0]]
    np.testing.assert_allclose(r["slave.ctrl.B"], want, rtol=0, atol=1e-12)
    y_rx = r["master.received.z"][:, 1]
    want_m = [variable_damping(float(v), 5.0, 20.0, -0.02) for v in y_rx - y_rx[0]]
    np.testing.assert_allclose(r["master.ctrl.B"], want_m, rtol=0, atol=1e-12)
    # the blend was crossed, not just one end of it
    assert min(want) == 5.0 and max(want) > 15.0
    inside = (y - y[0] < 0) & (y - y[0] > -0.02)
    assert np.count_nonzero(inside) > 50


def test_delay_rate_estimate(free_run) -> None:
    """1 − Ṫ from the packet stamps: exactly 1 on the constant backward line; on the paper's
    T(t) = 0.5 sin 0.3t + 0.6 (theory timing, so the held sample is x(t − T(t)) and ds/dt =
    1 − Ṫ) within 0.02 of 1 − 0.15 cos 0.3t once packets flow (t > 1.2 s: first packet at 0.6 s
    plus five filter time constants). 0.02 covers the 0.1 s filter lag (< 0.005) and the tick
    quantization ripple (≤ α = 0.01); a sign slip (1 + Ṫ) would be off by 0.3."""
    r = free_run
    np.testing.assert_array_equal(r["master.ctrl.delay_rate"], 1.0)
    t = r["t"]
    late = t > 1.2
    want = 1.0 - 0.15 * np.cos(0.3 * t[late])
    np.testing.assert_allclose(r["slave.ctrl.delay_rate"][late], want, rtol=0, atol=0.02)


def test_free_motion_error_converges() -> None:
    """Paper delays on both lines, no operator force, slave starting 2 cm away: the task-space
    error decays toward zero (measured 1e-10 m after 20 s). Tolerance: 1e-6 m, 2e4 times below
    the initial error, while a non-converging pair (e.g. no position coupling) stays at cm."""
    data = planar_scenario(duration=20.0, slave_q0=[Q0[0] + 0.1, Q0[1] - 0.1])
    r = run(scenario_from_dict(data))
    assert r.completed
    err = np.linalg.norm(r["master.x"] - r["slave.x"], axis=1)
    assert err[0] > 0.019
    assert np.max(err[-1000:]) < 1e-6
    assert np.max(np.linalg.norm(r["master.xd"][-1000:], axis=1)) < 1e-6  # and at rest


def _steady_drift(tau_op: float, f_env: float) -> tuple[float, Result]:
    """Run the four-channel pair under constant forces along y; return (v_want, result).

    Operator muscle force τ_op on the master's hand (mass 0.1 kg, damping b_op = 1 N·s/m), a
    programmed environment force f_env on the slave's tool (so F_e = −f_env), constant B = 5,
    T = 0.1 s both ways. With exact impedances the pair drifts at the velocity that balances
    (21)-(23) on both sides at ż_m = ż_s = v:

        v (B/K_pm + B/K_ps + 2T + b_op G) = (τ_op − F_e) G,   G = K_fm/K_pm + K_fs/K_ps

    (each line's spring stretches by v·T; b_op v is part of F_op).
    """
    B, T, b_op = 5.0, 0.1, 1.0
    kpm, kps, kfm, kfs = 40.0, 50.0, 0.03, 0.5
    line = {"kind": "constant", "delay": T}
    ext = [{"kind": "constant", "value": f_env, "direction": [0.0, 1.0]}] if f_env else None
    data = planar_scenario(
        duration=7.0, forward=line, backward=line,
        controller={"damping": {"kind": "constant", "value": B}},
        operator={"space": "task", "impedance": {"mass": 0.1, "damping": b_op, "stiffness": 0.0},
                  "force": [{"kind": "constant", "value": -tau_op, "direction": [0.0, -1.0]}]},
        external_force=ext)
    r = run(scenario_from_dict(data))
    assert r.completed
    G = kfm / kpm + kfs / kps
    return (tau_op + f_env) * G / (B / kpm + B / kps + 2 * T + b_op * G), r


def _check_drift(v_want: float, r: Result) -> None:
    # Tolerance 1 % of v: the transient (time constants < 1 s) has died out after 5 s
    # (measured ~1e-4 relative); a sign error in a force channel changes v by > 3x.
    late = r["t"] > 5.0
    assert np.mean(r["master.xd"][late, 1]) == pytest.approx(v_want, rel=0.01)
    assert np.mean(r["slave.xd"][late, 1]) == pytest.approx(v_want, rel=0.01)
    assert np.max(np.abs(r["slave.xd"][late, 0])) < 1e-2 * abs(v_want)  # no sideways drift


def test_operator_force_channel_steady_drift() -> None:
    """F_op channels of (22): operator −1 N along y, free slave (F_e = 0); it drifts ~17 cm
    in 7 s, staying well inside the 0.4 m reach."""
    v_want, r = _steady_drift(-1.0, 0.0)
    _check_drift(v_want, r)


def test_environment_force_channel_steady_drift() -> None:
    """F_e channels of (22): operator −2 N, environment +1 N on the tool (F_e = −1 N)."""
    v_want, r = _steady_drift(-2.0, 1.0)
    np.testing.assert_allclose(r["slave.f"][r["t"] > 5.0, 1], -1.0, atol=1e-9)
    _check_drift(v_want, r)


def test_rejects_a_one_joint_arm() -> None:
    data = planar_scenario(duration=0.01)
    data["master"] = {"arm": "linear_1dof"}
    data["slave"] = {"arm": "linear_1dof"}
    with pytest.raises(TeleopSimError, match="2-joint planar arm"):
        run(scenario_from_dict(data))


def test_rejects_inverted_damping_bounds() -> None:
    data = planar_scenario(duration=0.01,
                           controller={"damping": {"kind": "variable", "lower": 20, "upper": 5}})
    with pytest.raises(TeleopSimError, match="upper"):
        scenario_from_dict(data)


@pytest.mark.parametrize("side", ["master", "slave"])
def test_parallel_hinge_kinematics_equal_pinocchio_frame_calls(side: str, monkeypatch) -> None:
    """The step's fast branch for two hinges about base z (J and J̇ q̇ from Pinocchio's joint
    origins by rigid-body kinematics) gives the same torques, packet and traces as the general
    branch (Pinocchio's getFrameJacobian / getFrameClassicalAcceleration) at 50 random states
    and inboxes. Tolerance 1e-12 relative to the torque scale: the two may differ by the
    rounding of a few products (measured: bit-identical here, Pinocchio uses the same relation
    v_p = v_o + ω × (p − o))."""
    import mujoco
    import pinocchio

    frame_calls = []
    jacobian = pinocchio.getFrameJacobian

    def counted(*args):
        frame_calls.append(1)
        return jacobian(*args)

    monkeypatch.setattr(pinocchio, "getFrameJacobian", counted)

    from teleop_sim.engine.system import System

    sim = System.build(scenario_from_dict(planar_scenario(duration=0.1)))
    ctl = getattr(sim.controllers, side)
    assert ctl._planar is not None and ctl.fast_planar  # the paper's arm: fast branch
    d, m, view = sim.world.data, sim.world.model, ctl.view
    rng = np.random.default_rng(7)
    for k in range(50):
        view.q[:] = rng.uniform(-2.5, 2.5, 2)
        view.qd[:] = rng.uniform(-3.0, 3.0, 2)
        d.xfrc_applied[view.body, :2] = rng.uniform(-5.0, 5.0, 2)
        mujoco.mj_forward(m, d)
        d.time += 1e-3  # a new physics state for the force cache
        inbox = rng.uniform(-1.0, 1.0, ctl.peer.width)
        out = []
        for fast in (True, False):
            ctl.use_kinematics(fast_planar=fast)
            ctl._rate, ctl._prev_tick = 1.0, -1.0
            ctl.step(k, k * 1e-3, inbox)
            out.append(np.concatenate([ctl.tau, ctl.outbox, ctl._rows[k]]))

        scale = max(1.0, float(np.max(np.abs(out[1]))))
        np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-12 * scale)
    assert len(frame_calls) == 50  # the general branch ran once per state, the fast one never


def test_general_branch_for_arms_without_parallel_z_axes() -> None:
    """The Phantom Omni with its elbow locked (base yaw about z, shoulder about −y) takes the
    general branch, and keeps the target impedance (21) for the tip's (x, y): H z̈ + B ż =
    F_tel + F_ext, with z̈ = J q̈ + J̇ q̇ from the Pinocchio model's frame functions at MuJoCo's
    recorded q, q̇, q̈ (residual measured ~6e-15 N; tolerance 1e-6 N as above). Friction is
    set to 0 (the law does not cancel Coulomb friction); the shoulder starts at 0.5 rad, away
    from the pose where x does not depend on the shoulder."""
    from teleop_sim.core.dynamics import ArmDynamics
    from teleop_sim.engine.system import System

    data = planar_scenario(duration=0.5, timing="theory",
                           controller={"damping": {"kind": "constant", "value": 5.0}})
    for side in ("master", "slave"):
        data[side] = {"arm": "omni", "lock": ["elbow"], "params": {"deadzone": 0.0},
                      "q0": [0.0, 0.5]}
    data["slave"]["qd0"] = [0.4, -0.6]
    sim = System.build(scenario_from_dict(data))
    assert sim.controllers.master._planar is None and sim.controllers.slave._planar is None
    r = sim.run()
    assert r.completed
    dyn = ArmDynamics.from_arm("omni", params={"deadzone": 0.0}, lock=["elbow"])
    for side in ("master", "slave"):
        q, qd, qdd = r[f"{side}.q"], r[f"{side}.qd"], r[f"{side}.qdd"]
        zdd = np.array([dyn.planar_jacobian(q[k]) @ qdd[k] + dyn.planar_jdot_qdot(q[k], qd[k])
                        for k in range(len(q))])
        rhs = r[f"{side}.ctrl.F_tel"] + r[f"{side}.ctrl.F_ext"]
        assert np.max(np.abs(rhs)) > 0.05  # the coupling acted (N)
        B = r[f"{side}.ctrl.B"][:, None]
        np.testing.assert_allclose(2.0 * zdd + B * r[f"{side}.xd"], rhs, rtol=0, atol=1e-6)
