"""Site assembly: one world, two isolated sites, named views, sensor frames."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from teleop_sim.core.world import SiteBuild, build_world

ARMS = ["linear_1dof", "planar_2dof", "scara", "planar_kyoto", "omni"]


@pytest.mark.parametrize("arm", ARMS)
def test_every_element_of_the_world_is_named(arm: str) -> None:
    w = build_world(SiteBuild(arm), SiteBuild(arm), timestep=0.001, hand_mass=0.2)
    m = w.model
    for objtype, count in (
        (mujoco.mjtObj.mjOBJ_JOINT, m.njnt),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, m.nu),
        (mujoco.mjtObj.mjOBJ_SENSOR, m.nsensor),
        (mujoco.mjtObj.mjOBJ_SITE, m.nsite),
    ):
        names = [mujoco.mj_id2name(m, objtype, i) for i in range(count)]
        assert all(names), (objtype, names)
        assert len(set(names)) == len(names)
    bodies = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(1, m.nbody)]
    assert all(bodies), bodies


@pytest.mark.parametrize("arm", ARMS)
def test_driving_the_master_never_changes_the_slave(arm: str) -> None:
    """Isolation: the slave's trajectory is bit-identical whether the master is driven or not.

    Both arms start at the same pose, so if any contact or coupling existed between the sites
    it would show up as a difference in the slave's state. Arms without joint friction are
    bit-identical. Arms with ``frictionloss`` have friction constraints, and MuJoCo solves all
    constraints of the model as one problem whose iterations stop at a tolerance: the master's
    constraints then perturb the slave's solution at round-off level (2e-13 measured). 1e-10 is
    the bound: a physical coupling (a contact, a shared body) would be orders larger.
    """

    def slave_trajectory(drive: bool) -> np.ndarray:
        w = build_world(SiteBuild(arm), SiteBuild(arm), timestep=0.001, hand_mass=0.2)
        m, d = w.model, w.data
        out = []
        for k in range(1500):
            if drive:
                w.master.ctrl[:] = 2.0 * np.sin(0.01 * k + np.arange(w.master.n))
                d.xfrc_applied[w.master.body, :3] = [3.0, -2.0, 0.0]
            w.slave.ctrl[:] = 0.1
            mujoco.mj_step(m, d)
            out.append(np.concatenate([w.slave.q, w.slave.qd]))
        return np.array(out)

    driven, idle = slave_trajectory(True), slave_trajectory(False)
    np.testing.assert_allclose(driven, idle, rtol=0, atol=1e-10)


def test_views_are_live_and_tip_quantities_are_consistent() -> None:
    w = build_world(
        SiteBuild("planar_2dof", q0=[0.7, -1.2], qd0=[0.3, -0.5]),
        SiteBuild("planar_2dof", q0=[0.2, 0.4]),
        timestep=0.001,
    )
    m, d = w.model, w.data
    assert list(w.master.q) == [0.7, -1.2] and list(w.slave.q) == [0.2, 0.4]
    mujoco.mj_forward(m, d)
    # tip position in the base frame from the arm's own geometry: l1 = l2 = 0.2 m
    q1, q2 = 0.7, -1.2
    expected = [0.2 * np.cos(q1) + 0.2 * np.cos(q1 + q2), 0.2 * np.sin(q1) + 0.2 * np.sin(q1 + q2)]
    np.testing.assert_allclose(w.master.tip_position()[:2], expected, atol=1e-12)
    # the slave's base is offset in the world, its base-frame tip is not
    q1, q2 = 0.2, 0.4
    expected = [0.2 * np.cos(q1) + 0.2 * np.cos(q1 + q2), 0.2 * np.sin(q1) + 0.2 * np.sin(q1 + q2)]
    np.testing.assert_allclose(w.slave.tip_position()[:2], expected, atol=1e-12)
    # tip velocity sensor equals J q̇
    np.testing.assert_allclose(
        w.master.tip_velocity(), w.master.tip_jacobian() @ [0.3, -0.5], atol=1e-12
    )
    # views follow MjData
    d.qpos[w.master.qpos_slice] = [0.1, 0.2]
    assert list(w.master.q) == [0.1, 0.2]


def test_joint_space_force_maps_through_the_hand() -> None:
    """task_to_body_force: the world force F at the hand with JᵀF = τ (minimum norm)."""
    w = build_world(
        SiteBuild("planar_2dof", q0=[0.7, -1.2]), SiteBuild("planar_2dof"), timestep=0.001
    )
    mujoco.mj_forward(w.model, w.data)
    tau = np.array([0.3, -0.1])
    force = w.master.task_to_body_force(tau)
    np.testing.assert_allclose(w.master.tip_jacobian().T @ force, tau, atol=1e-12)


def test_locking_makes_a_one_dof_rig() -> None:
    w = build_world(
        SiteBuild("planar_kyoto", lock=["elbow", "wrist"]),
        SiteBuild("planar_kyoto", lock=["elbow", "wrist"]),
        timestep=0.001,
    )
    assert w.master.n == 1 and w.slave.n == 1
    assert w.master.info.joints == ("shoulder",)


def test_force_world_is_the_force_sensor_rotated_to_world() -> None:
    """force_world() (a view of cfrc_int) equals the site force sensor's reading rotated by the
    site's orientation, on both sides, while the arms are driven and the hand pushed (so the
    force is not just gravity). Tolerance 1e-12 N: the rotation's round-off on forces of ~10 N
    (measured ~2e-15)."""
    w = build_world(SiteBuild("planar_2dof"), SiteBuild("planar_2dof"), timestep=0.001,
                    hand_mass=0.2)
    m, d = w.model, w.data
    checked = 0
    for k in range(500):
        w.master.ctrl[:] = [np.sin(0.02 * k), -0.5]
        w.slave.ctrl[:] = [0.3, np.cos(0.03 * k)]
        d.xfrc_applied[w.master.body, :3] = [3.0 * np.sin(0.01 * k), -2.0, 1.0]
        d.xfrc_applied[w.slave.body, :3] = [-1.5, 2.0 * np.cos(0.02 * k), 0.0]
        mujoco.mj_step(m, d)
        for view in (w.master, w.slave):
            local = d.sensordata[view.force_adr:view.force_adr + 3]
            rotated = d.site_xmat[view.sensor_site].reshape(3, 3) @ local
            np.testing.assert_allclose(view.force_world(), rotated, rtol=0, atol=1e-12)
            checked += float(np.linalg.norm(rotated)) > 1.0
    assert checked > 950  # hand and tool pushed: forces of newtons, not round-off
