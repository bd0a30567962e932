"""Named signals carry the physics they claim (sensor timing, frames and signs).

On the 1-DOF rig every signal has a closed form in terms of the others, so each check is exact
up to float rounding (1e-9 N or m: far below any modelling effect, far above round-off).
"""

from __future__ import annotations

import numpy as np

from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.system import run

from .conftest import scenario_dict


def _run(**changes):
    return run(scenario_from_dict(scenario_dict(**changes)))


def test_forces_positions_and_signs_on_the_linear_rig() -> None:
    m_op, b_op, c_op = 0.5, 2.0, 20.0
    m_w, b_w, c_w = 1.5, 0.3, 40.0
    r = _run(
        operator={
            "impedance": {"mass": m_op, "damping": b_op, "stiffness": c_op},
            "force": [{"kind": "step", "value": 2.0, "start": 0.1, "stop": 0.6}],
        },
        slave={
            "environment": {"kind": "grasped_object", "mass": m_w, "damping": b_w, "stiffness": c_w}
        },
        controller={"kind": "pd", "K": 30.0, "D1": 1.0, "D2": 0.5},
    )
    t = r["t"]
    assert t.shape == (1000,) and t[1] - t[0] == 0.001
    xm, vm, am = r["master.q"][:, 0], r["master.qd"][:, 0], r["master.qdd"][:, 0]
    xs, vs, a_s = r["slave.q"][:, 0], r["slave.qd"][:, 0], r["slave.qdd"][:, 0]
    # Imaida eq. (3): f_m = τ_op − m_op ẍ_m − b_op ẋ_m − c_op x_m (force of operator on master)
    tau_op = np.where((t >= 0.1) & (t < 0.6), 2.0, 0.0)
    np.testing.assert_allclose(
        r["master.f"][:, 0], tau_op - m_op * am - b_op * vm - c_op * xm, atol=1e-9
    )
    # Imaida eq. (4): f_s = m_w ẍ_s + b_w ẋ_s + c_w x_s (force of slave on the held object)
    np.testing.assert_allclose(r["slave.f"][:, 0], m_w * a_s + b_w * vs + c_w * xs, atol=1e-9)
    # eqs (1)-(2) with b = 0: τ_m + f_m = m ẍ_m, τ_s − f_s = m ẍ_s (m = 1 kg each)
    np.testing.assert_allclose(r["master.tau"][:, 0] + r["master.f"][:, 0], am, atol=1e-9)
    np.testing.assert_allclose(r["slave.tau"][:, 0] - r["slave.f"][:, 0], a_s, atol=1e-9)
    # planar: no y force, joint-space force equals the x force on a slide along x
    np.testing.assert_allclose(r["slave.f"][:, 1], 0.0, atol=1e-9)
    np.testing.assert_allclose(r["slave.f_joint"][:, 0], r["slave.f"][:, 0], atol=1e-12)
    # tip = carriage + 0.03 m (the tip site's offset in linear_1dof.xml), velocity = q̇
    np.testing.assert_allclose(r["master.x"][:, 0], xm + 0.03, atol=1e-12)
    np.testing.assert_allclose(r["slave.xd"][:, 0], vs, atol=1e-12)
    # the slave received x_m(t − 50 ms) exactly
    np.testing.assert_array_equal(r["slave.received.q"][50:, 0], xm[:-50])
    np.testing.assert_array_equal(r["slave.received.q"][:50, 0], 0.0)
    assert np.max(np.abs(xs)) > 1e-3  # the test moved something


def test_same_scenario_twice_is_bit_identical() -> None:
    a = _run()
    b = _run()
    assert a.arrays.keys() == b.arrays.keys()
    for key in a.arrays:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert a.metrics == b.metrics or all(
        (np.isnan(a.metrics[k]) and np.isnan(b.metrics[k])) or a.metrics[k] == b.metrics[k]
        for k in a.metrics
    )


def test_seed_changes_jitter_but_not_constant_delay() -> None:
    jitter = {
        "forward": {"kind": "jitter", "base": 0.02, "distribution": "uniform", "scale": 0.01},
        "backward": {"kind": "constant", "delay": 0.02},
    }
    a = _run(channel=jitter, scenario={"seed": 1})
    b = _run(channel=jitter, scenario={"seed": 1})
    c = _run(channel=jitter, scenario={"seed": 2})
    np.testing.assert_array_equal(a["channel.fwd_delay"], b["channel.fwd_delay"])
    assert not np.array_equal(a["channel.fwd_delay"], c["channel.fwd_delay"])
    assert not np.array_equal(a["slave.q"], c["slave.q"])
    np.testing.assert_array_equal(a["channel.bwd_delay"], c["channel.bwd_delay"])


def test_joint_space_external_force_on_a_rotary_arm() -> None:
    """``[slave] external_force = { space = "joint" }`` applies τ_e to the joint of a rotary arm.

    Omni base axis, dead zone and viscous damping off, no controller: the tool force sensor must
    read the environment's push mapped back to the joint (f_joint = −τ_e: the sensor gives the
    force the slave exerts on the tool), and the arm must obey I q̈ = τ_e. Exact to 1e-9.
    """
    tau_e = 0.002  # N·m
    side = {"arm": "omni", "lock": ["shoulder", "elbow"],
            "params": {"base_yaw.frictionloss": 0.0, "base_yaw.damping": 0.0}}
    data = scenario_dict(
        scenario={"duration": 0.2},
        master=side,
        slave={**side, "external_force": {"space": "joint",
                                          "force": [{"kind": "constant", "value": tau_e}]}},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0}, "force": []},
    )
    data["controller"] = {"kind": "none"}
    r = run(scenario_from_dict(data))
    from teleop_sim.core.dynamics import ArmDynamics

    dyn = ArmDynamics.from_arm("omni", params=side["params"], lock=side["lock"])
    inertia = float(dyn.mass_matrix(np.zeros(1))[0, 0])
    np.testing.assert_allclose(r["slave.qdd"][:, 0], tau_e / inertia, rtol=1e-9)
    np.testing.assert_allclose(r["slave.f_joint"][:, 0], -tau_e, atol=1e-9)
    assert r["slave.q"][-1, 0] > 0.03  # ½·1.69 rad/s²·(0.2 s)² = 0.034 rad: it moved


def test_joint_space_forces_equal_jacobian_transpose_of_the_tip_force() -> None:
    """``*.f_joint`` (vectorized from recorded joint frames) = J(q)ᵀ f with MuJoCo's own site
    Jacobian at the recorded q, for planar hinge arms and the Omni's non-parallel axes.
    Tolerance 1e-12 N·m: the two are the same product, up to rounding."""
    import mujoco

    from teleop_sim.core.world import SiteBuild, build_world

    for arm, q0 in (("planar_2dof", [0.7, -1.2]), ("omni", [0.3, 0.4, -0.6])):
        side = {"arm": arm, "params": {}, "q0": q0}
        data = scenario_dict(
            scenario={"duration": 0.3},
            master=side, slave=side,
            operator={"space": "task", "impedance": {"mass": 0.2, "damping": 1.0,
                                                     "stiffness": 0.0},
                      "force": [{"kind": "sine", "amplitude": 1.0, "frequency": 2.0},
                                {"kind": "constant", "value": 0.5, "axis": 1}]},
            controller={"kind": "pd", "K": 2.0, "D1": 0.05, "D2": 0.05})
        r = run(scenario_from_dict(data))
        w = build_world(SiteBuild(arm, q0=q0), SiteBuild(arm, q0=q0), timestep=0.001,
                        hand_mass=0.2)
        m, d = w.model, w.data
        jac = np.zeros((3, m.nv))
        for k in (0, 57, 150, 299):
            d.qpos[w.master.qpos_slice] = r["master.q"][k]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, jac, None, w.master.tip_site)
            expected = jac[:, w.master.dof_slice].T @ r["master.f3"][k]
            np.testing.assert_allclose(r["master.f_joint"][k], expected, atol=1e-12,
                                       err_msg=f"{arm} tick {k}")
        assert np.max(np.abs(r["master.f_joint"])) > 1e-3
        np.testing.assert_array_equal(r["master.f3"][:, :2], r["master.f"])


def test_operator_hand_force_is_what_the_hand_body_received() -> None:
    """``operator.hand_force`` is the world force the loop applied to the hand body, on each of
    its three paths: a profile-only operator (forces precomputed, recorded after the run), a
    joint-space passive hand on the linear rig (slide along x: F = (τ, 0, 0)) and a task-space
    scripted operator (packed per tick): τ_op − b ∘ ẋ_m − c ∘ (x_m − rest) from the recorded
    muscle force and master state (1e-12: the same arithmetic)."""
    from tests.test_ctrl_do_namerikawa import Q0

    step = [{"kind": "step", "value": 2.0, "start": 0.1, "stop": 10.0}]
    profile = _run(operator={"impedance": {"mass": 0.2}, "force": step})
    np.testing.assert_array_equal(profile["operator.hand_force"][:, 0],
                                  np.where(profile["t"] >= 0.1, 2.0, 0.0))
    np.testing.assert_array_equal(profile["operator.hand_force"][:, 1:], 0.0)

    joint = _run(operator={"impedance": {"mass": 0.2, "damping": 2.0, "stiffness": 20.0},
                           "force": step})
    q, qd = joint["master.q"][:, 0], joint["master.qd"][:, 0]
    want = joint["operator.muscle"][:, 0] - 2.0 * qd - 20.0 * (q - q[0])
    np.testing.assert_allclose(joint["operator.hand_force"][:, 0], want, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(joint["operator.hand_force"][:, 1:], 0.0)
    assert np.max(np.abs(q - q[0])) > 1e-3  # the passive terms acted

    task = _run(
        master={"arm": "planar_2dof", "params": {}, "q0": Q0},
        slave={"arm": "planar_2dof", "params": {}, "q0": Q0},
        operator={"space": "task", "impedance": {"mass": 0.2, "damping": 3.0},
                  "task": {"phases": [{"name": "push", "target": [0.3, 0.02],
                                       "stiffness": 50.0, "max_force": 2.0}]}})
    applied = task["operator.hand_force"]
    np.testing.assert_allclose(applied[:, :2], task["operator.muscle"] - 3.0 * task["master.xd"],
                               rtol=0, atol=1e-12)
    np.testing.assert_array_equal(applied[:, 2], 0.0)
    assert np.max(np.abs(applied)) > 0.5  # a real push (N)
