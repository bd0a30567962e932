"""Pinocchio dynamics of the arms (teleop_sim.core.dynamics) against MuJoCo and the papers.

Tolerance 1e-9 throughout (the issue's): both engines evaluate the same compiled numbers with
exact recursive algorithms, so the measured agreement is ~1e-15; 1e-9 leaves room for rounding
in sums of ~10 terms of size up to ~10 without hiding a wrong parameter (the smallest inertia
in the library, omni's 1e-6 kg m², would show as a 1e-6 error).
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from teleop_sim.core.arms import list_arms, load_arm_spec
from teleop_sim.core.dynamics import ArmDynamics, build_pinocchio_model
from teleop_sim.core.errors import ModelError

TOL = 1e-9
N_STATES = 20
VARIANTS = [
    ("linear_1dof", (), None),
    ("planar_2dof", (), None),
    ("planar_2dof", ("elbow",), None),
    ("scara", (), None),
    ("scara", ("shoulder",), None),
    ("planar_kyoto", (), None),
    ("planar_kyoto", ("elbow", "wrist"), None),
    ("planar_kyoto", ("wrist",), None),
    ("planar_kyoto", ("wrist",), "peg_disk"),
    ("planar_kyoto", (), "peg_disk"),
    ("omni", (), None),
    ("omni", ("shoulder", "elbow"), None),
    ("omni", ("base_yaw",), None),
]

# Do & Namerikawa Sec. 6, identified parameters (kg m²) and link lengths (m)
M1, M2, R = 0.366, 0.0291, 0.0227


def paper_mass(q: np.ndarray) -> np.ndarray:
    c2 = math.cos(q[1])
    return np.array([[M1 + 2 * R * c2, M2 + R * c2], [M2 + R * c2, M2]])


def paper_coriolis(q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    # The OCR of Sec. 6 writes "R_{i1}" in the first row; M has only the one coupling parameter
    # R_i, and C built from M's Christoffel symbols (h = -R sin q2) gives R_i in every entry:
    # C = [[h q̇2, h (q̇1 + q̇2)], [-h q̇1, 0]], i.e. the paper's form with R_{i1} read as R_i.
    s2 = math.sin(q[1])
    return np.array([[-R * s2 * qd[1], -R * s2 * (qd[0] + qd[1])], [R * s2 * qd[0], 0.0]])


def _variant_id(v) -> str:
    name, lock, tool = v
    return "-".join([name, *(f"no_{j}" for j in lock), *([tool] if tool else [])])


def _states(n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-math.pi, math.pi, n), rng.uniform(-4.0, 4.0, n)) for _ in range(N_STATES)]


class _MuJoCoArm:
    """Reference quantities from MuJoCo for one compiled arm spec."""

    def __init__(self, spec: mujoco.MjSpec) -> None:
        self.m = spec.compile()
        self.d = mujoco.MjData(self.m)
        self.tip = self.m.site("tip").id

    def set(self, q: np.ndarray, qd: np.ndarray) -> None:
        self.d.qpos[:] = q
        self.d.qvel[:] = qd
        mujoco.mj_forward(self.m, self.d)

    def mass(self) -> np.ndarray:
        out = np.zeros((self.m.nv, self.m.nv))
        mujoco.mj_fullM(self.m, self.d, out)
        return out

    def jac(self) -> np.ndarray:
        jacp = np.zeros((3, self.m.nv))
        mujoco.mj_jacSite(self.m, self.d, jacp, None, self.tip)
        return jacp

    def jdot_qdot(self) -> np.ndarray:
        jdot = np.zeros((3, self.m.nv))
        body = self.m.site_bodyid[self.tip]
        mujoco.mj_jacDot(self.m, self.d, jdot, None, self.d.site_xpos[self.tip], body)
        return jdot @ self.d.qvel


# -- Do & Namerikawa's identified matrices --------------------------------------------------


def test_planar_2dof_mass_matrix_equals_paper_in_both_engines() -> None:
    spec, info = load_arm_spec("planar_2dof")
    dyn = ArmDynamics.from_spec(spec, info)
    ref = _MuJoCoArm(spec)
    for q, qd in _states(2, seed=1):
        ref.set(q, qd)
        np.testing.assert_allclose(ref.mass(), paper_mass(q), rtol=0, atol=TOL)
        np.testing.assert_allclose(dyn.mass_matrix(q), paper_mass(q), rtol=0, atol=TOL)


def test_planar_2dof_coriolis_equals_paper() -> None:
    spec, info = load_arm_spec("planar_2dof")
    dyn = ArmDynamics.from_spec(spec, info)
    ref = _MuJoCoArm(spec)
    for q, qd in _states(2, seed=2):
        expected = paper_coriolis(q, qd)
        np.testing.assert_allclose(dyn.coriolis_matrix(q, qd), expected, rtol=0, atol=TOL)
        # MuJoCo's bias force is C q̇ (planar arm about +z: g = 0)
        ref.set(q, qd)
        np.testing.assert_allclose(ref.d.qfrc_bias, expected @ qd, rtol=0, atol=TOL)
        np.testing.assert_allclose(dyn.gravity(q), 0.0, atol=TOL)


def test_planar_2dof_paper_start_pose() -> None:
    """Sec. 6: q = (45°, -90°) is (x0, y0) = (0.2828, 0.0) m (paper rounds to 0.1 mm)."""
    dyn = ArmDynamics.from_arm("planar_2dof")
    np.testing.assert_allclose(
        dyn.planar_position(np.radians([45.0, -90.0])), [0.2828, 0.0], atol=1e-4
    )


# -- Pinocchio vs MuJoCo for every arm and locked variant -----------------------------------


@pytest.mark.parametrize("variant", VARIANTS, ids=_variant_id)
def test_pinocchio_matches_mujoco(variant) -> None:
    name, lock, tool = variant
    spec, info = load_arm_spec(name, lock=lock, tool=tool)
    dyn = ArmDynamics.from_spec(spec, info)
    ref = _MuJoCoArm(spec)
    assert dyn.nq == dyn.nv == ref.m.nv == info.ndof
    assert dyn.joint_names == info.joints
    for q, qd in _states(dyn.nv, seed=3):
        ref.set(q, qd)
        np.testing.assert_allclose(dyn.mass_matrix(q), ref.mass(), rtol=0, atol=TOL)
        np.testing.assert_allclose(dyn.bias(q, qd), ref.d.qfrc_bias, rtol=0, atol=TOL)
        np.testing.assert_allclose(dyn.tip_position(q), ref.d.site_xpos[ref.tip], atol=TOL)
        np.testing.assert_allclose(
            dyn.tip_rotation(q), ref.d.site_xmat[ref.tip].reshape(3, 3), atol=TOL
        )
        jac = dyn.tip_jacobian(q)
        assert jac.shape == (3, dyn.nv)
        np.testing.assert_allclose(jac, ref.jac(), rtol=0, atol=TOL)
        np.testing.assert_allclose(dyn.planar_jacobian(q), ref.jac()[:2], rtol=0, atol=TOL)
        np.testing.assert_allclose(dyn.tip_jdot_qdot(q, qd), ref.jdot_qdot(), rtol=0, atol=TOL)
        np.testing.assert_allclose(dyn.tip_velocity(q, qd), ref.jac() @ qd, rtol=0, atol=TOL)
        # g(q): MuJoCo's bias force at zero velocity
        ref.set(q, np.zeros(dyn.nv))
        np.testing.assert_allclose(dyn.gravity(q), ref.d.qfrc_bias, rtol=0, atol=TOL)


@pytest.mark.parametrize("variant", VARIANTS, ids=_variant_id)
def test_coriolis_matrix_is_consistent(variant) -> None:
    """C q̇ + g = bias, and Ṁ = C + Cᵀ (the Christoffel form, which passivity proofs use)."""
    name, lock, tool = variant
    dyn = ArmDynamics.from_arm(name, lock=lock, tool=tool)
    h = 1e-6
    for q, qd in _states(dyn.nv, seed=4)[:5]:
        c = dyn.coriolis_matrix(q, qd)
        np.testing.assert_allclose(c @ qd + dyn.gravity(q), dyn.bias(q, qd), rtol=0, atol=TOL)
        mdot = (dyn.mass_matrix(q + h * qd) - dyn.mass_matrix(q - h * qd)) / (2 * h)
        # central difference: error ~ h² |M'''| |q̇|³ ~ 1e-12 · 64 · 1, plus rounding 1e-16/h
        np.testing.assert_allclose(mdot, c + c.T, rtol=0, atol=1e-8)


@pytest.mark.parametrize("variant", VARIANTS, ids=_variant_id)
def test_forward_and_inverse_dynamics_match_mujoco(variant) -> None:
    """MuJoCo's q̈ for motor torques τ, without damping and friction (not part of M, C, g)."""
    name, lock, tool = variant
    spec, info = load_arm_spec(name, lock=lock, tool=tool)
    for joint in spec.joints:
        joint.damping = np.zeros_like(joint.damping)
        joint.frictionloss = 0.0
    dyn = ArmDynamics.from_spec(spec, info)
    ref = _MuJoCoArm(spec)
    rng = np.random.default_rng(5)
    for q, qd in _states(dyn.nv, seed=5)[:10]:
        tau = rng.uniform(-1.0, 1.0, dyn.nv)
        ref.d.ctrl[:] = tau
        ref.set(q, qd)
        qdd = dyn.forward_dynamics(q, qd, tau)
        # relative: omni's q̈ reaches ~1e3 rad/s² (inertia ~1e-4 kg m²)
        np.testing.assert_allclose(qdd, ref.d.qacc, rtol=1e-9, atol=TOL)
        np.testing.assert_allclose(dyn.inverse_dynamics(q, qd, qdd), tau, rtol=0, atol=TOL)


@pytest.mark.parametrize("name", list_arms())
def test_builder_agrees_with_pinocchio_mjcf_parser(name: str) -> None:
    """Independent check of build_pinocchio_model: pin's own MJCF parser on the arm file.

    The shipped files' numbers have <= 6 significant digits, so to_xml() loses nothing here.
    """
    spec, info = load_arm_spec(name)
    dyn = ArmDynamics.from_spec(spec, info)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{name}.xml"
        path.write_text(spec.to_xml())
        parsed = pin.buildModelFromMJCF(str(path))
    data = parsed.createData()
    assert parsed.nv == dyn.nv
    for q, qd in _states(dyn.nv, seed=6)[:5]:
        np.testing.assert_allclose(pin.crba(parsed, data, q), dyn.mass_matrix(q), atol=TOL)
        np.testing.assert_allclose(
            pin.nonLinearEffects(parsed, data, q, qd), dyn.bias(q, qd), atol=TOL
        )


def test_to_xml_rounding_would_break_the_parser_route() -> None:
    """Why the model is copied from the compiled spec: to_xml() keeps 6 significant digits."""
    spec, info = load_arm_spec("planar_2dof", params={"link2.mass": 1 / 3})
    assert 'mass="0.333333"' in spec.to_xml()
    dyn = ArmDynamics.from_spec(spec, info)
    # M22 = Izz2 + m lc2² exactly with m = 1/3
    assert dyn.mass_matrix(np.zeros(2))[1, 1] == pytest.approx(0.01775 + 0.01 / 3, rel=1e-15)


# -- the papers' inertias through Pinocchio ---------------------------------------------------
# exact by construction; the issue's tolerance is 0.5 %, 1e-12 relative is rounding only


def test_scara_equivalent_mass() -> None:
    dyn = ArmDynamics.from_arm("scara", lock=["shoulder"])
    assert dyn.mass_matrix(np.zeros(1))[0, 0] / 0.3**2 == pytest.approx(6.04, rel=1e-12)
    # in task space: the mass felt at the tip along its direction of motion u = J / |J| is
    # (uᵀ J M⁻¹ Jᵀ u)⁻¹ = M / |J|² = M / l2², the same 6.04 kg
    q = np.array([0.7])
    jac = dyn.planar_jacobian(q)[:, 0]
    u = jac / np.linalg.norm(jac)
    felt = 1.0 / ((u @ jac) ** 2 / dyn.mass_matrix(q)[0, 0])
    assert felt == pytest.approx(6.04, rel=1e-12)


def test_planar_kyoto_shoulder_inertia() -> None:
    dyn = ArmDynamics.from_arm("planar_kyoto", lock=["elbow", "wrist"])
    assert dyn.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(1.27, rel=1e-12)
    np.testing.assert_array_equal(dyn.frictionloss, [0.05])


def test_omni_base_inertia_damping_and_deadzone() -> None:
    dyn = ArmDynamics.from_arm("omni", lock=["shoulder", "elbow"], params={"deadzone": 0.03})
    assert dyn.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(0.00118, rel=1e-12)
    np.testing.assert_array_equal(dyn.damping, [0.0199])
    np.testing.assert_array_equal(dyn.frictionloss, [0.03])


def test_omni_gravity_analytic() -> None:
    """Shoulder/elbow gravity of the L-shaped Omni at q = 0 (upper arm +x, forearm down).

    Upper arm 0.04 kg with its CoM 0.0675 m out, forearm 0.035 kg hanging 0.135 m out: the
    shoulder holds both (positive shoulder lifts), the elbow's forearm hangs straight (0).
    """
    dyn = ArmDynamics.from_arm("omni")
    g = 9.81
    expected = [0.0, g * (0.04 * 0.0675 + 0.035 * 0.135), 0.0]
    np.testing.assert_allclose(dyn.gravity(np.zeros(3)), expected, rtol=0, atol=1e-12)
    weightless = ArmDynamics.from_arm("omni", gravity=(0.0, 0.0, 0.0))
    np.testing.assert_array_equal(weightless.gravity(np.array([0.3, 0.2, -0.4])), 0.0)


# -- overrides, locking, tool reach Pinocchio ---------------------------------------------------


def test_mass_override_reaches_pinocchio_and_mujoco() -> None:
    params = {"link2_mass": 2.0}
    spec, info = load_arm_spec("planar_2dof", params=params)
    dyn = ArmDynamics.from_spec(spec, info)
    ref = _MuJoCoArm(spec)
    # standard 2-link formula with the file's lc2 = 0.1, Izz2 = 0.01775, l1 = 0.2
    m2_new = 0.01775 + 2.0 * 0.1**2
    r_new = 2.0 * 0.2 * 0.1
    m1_new = M1 + (2.0 - 1.135) * (0.2**2 + 0.1**2)
    for q, qd in _states(2, seed=7)[:5]:
        c2 = math.cos(q[1])
        expected = np.array(
            [[m1_new + 2 * r_new * c2, m2_new + r_new * c2], [m2_new + r_new * c2, m2_new]]
        )
        ref.set(q, qd)
        np.testing.assert_allclose(dyn.mass_matrix(q), expected, rtol=0, atol=TOL)
        np.testing.assert_allclose(ref.mass(), expected, rtol=0, atol=TOL)


def test_armature_override_reaches_pinocchio() -> None:
    base = ArmDynamics.from_arm("omni", lock=["shoulder", "elbow"])
    heavier = ArmDynamics.from_arm(
        "omni", lock=["shoulder", "elbow"], params={"base_armature": 1e-3}
    )
    q = np.zeros(1)
    assert heavier.mass_matrix(q)[0, 0] - base.mass_matrix(q)[0, 0] == pytest.approx(
        1e-3, rel=1e-12
    )
    np.testing.assert_array_equal(heavier.armature, [1e-3])


def test_locking_reaches_pinocchio() -> None:
    full = ArmDynamics.from_arm("scara")
    elbow_only = ArmDynamics.from_arm("scara", lock=["shoulder"])
    assert elbow_only.nv == 1 and elbow_only.joint_names == ("elbow",)
    # the locked arm is the full arm with q1 = 0: its M is the full M's elbow entry
    for q2 in (-1.0, 0.0, 2.5):
        q = np.array([q2])
        assert elbow_only.mass_matrix(q)[0, 0] == pytest.approx(
            full.mass_matrix(np.array([0.0, q2]))[1, 1], rel=1e-14
        )
        np.testing.assert_allclose(
            elbow_only.tip_position(q), full.tip_position(np.array([0.0, q2])), atol=1e-15
        )


def test_peg_tool_inertia_reaches_pinocchio() -> None:
    dyn = ArmDynamics.from_arm("planar_kyoto", lock=["elbow", "wrist"], tool="peg_disk")
    spec, _ = load_arm_spec("planar_kyoto", tool="peg_disk")
    peg = spec.compile().body("tool/peg_disk")
    expected = 1.27 + peg.mass[0] * 0.7**2 + peg.inertia[2]
    assert dyn.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(expected, rel=1e-12)


# -- shapes and the 1-DOF rig -----------------------------------------------------------------


def test_one_dof_slide_rig() -> None:
    """linear_1dof: M = mass, tip moves along x, J = [[1], [0]], J̇q̇ = 0."""
    dyn = ArmDynamics.from_arm("linear_1dof", params={"mass": 2.5})
    q, qd = np.array([0.1]), np.array([0.7])
    np.testing.assert_array_equal(dyn.mass_matrix(q), [[2.5]])
    np.testing.assert_array_equal(dyn.planar_jacobian(q), [[1.0], [0.0]])
    np.testing.assert_allclose(dyn.tip_position(q), [0.13, 0.0, 0.0], atol=1e-15)
    np.testing.assert_array_equal(dyn.tip_jdot_qdot(q, qd), [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(dyn.bias(q, qd), [0.0])


def test_returned_arrays_are_fresh_copies() -> None:
    dyn = ArmDynamics.from_arm("planar_2dof")
    a = dyn.mass_matrix(np.array([0.0, 0.0]))
    dyn.mass_matrix(np.array([0.0, 1.0]))
    assert a[0, 0] == pytest.approx(M1 + 2 * R, rel=1e-14)


def test_from_spec_leaves_the_spec_usable() -> None:
    spec, info = load_arm_spec("planar_kyoto", tool="peg_disk")
    before = spec.to_xml()
    ArmDynamics.from_spec(spec, info)
    assert spec.to_xml() == before
    spec.compile()


def test_builder_errors() -> None:
    spec = mujoco.MjSpec.from_string(
        "<mujoco><worldbody><body name='arm'><joint type='ball'/>"
        "<geom size='0.1'/></body></worldbody></mujoco>"
    )
    with pytest.raises(ModelError, match="no root body 'base'"):
        build_pinocchio_model(spec.compile())
    spec = mujoco.MjSpec.from_string(
        "<mujoco><worldbody><body name='base'><body name='l'><joint type='ball'/>"
        "<geom size='0.1'/></body></body></worldbody></mujoco>"
    )
    with pytest.raises(ModelError, match="hinge and slide joints only"):
        build_pinocchio_model(spec.compile())
    spec = mujoco.MjSpec.from_string(
        "<mujoco><compiler angle='radian'/><worldbody><body name='base'><body name='l'>"
        "<joint ref='0.3'/>"
        "<geom size='0.1'/></body></body></worldbody></mujoco>"
    )
    with pytest.raises(ModelError, match=r"reference position 0\.3; expected 0"):
        build_pinocchio_model(spec.compile())


def test_unaligned_axes_and_joint_anchor() -> None:
    """A hinge with an off-origin anchor and a tilted axis, and a slide, vs MuJoCo."""
    spec = mujoco.MjSpec.from_string(
        """<mujoco><worldbody><body name='base'>
        <body name='a' pos='0.1 0.2 0' quat='0.9 0.1 0.3 0.2'>
          <joint name='j1' type='hinge' axis='0.3 -0.5 0.8' pos='0.05 0 0.02' armature='0.01'/>
          <inertial pos='0.1 0.02 0' mass='1.3' fullinertia='0.02 0.03 0.04 0.001 0.002 0.003'/>
          <body name='b' pos='0.3 0 0'>
            <joint name='j2' type='slide' axis='0 1 1'/>
            <joint name='j3' type='hinge' axis='0 -1 0' pos='0 0.1 0'/>
            <inertial pos='0 0.05 0.1' mass='0.7' diaginertia='0.01 0.02 0.025'/>
            <body name='fixed' pos='0.1 0 0.1' euler='0.3 0.2 0.1'>
              <inertial pos='0.02 0 0' mass='0.2' diaginertia='0.001 0.002 0.0025'/>
              <site name='tip' pos='0.05 0.01 0'/>
            </body>
          </body>
        </body></body></worldbody></mujoco>"""
    )
    mj = spec.compile()
    model = build_pinocchio_model(mj)
    data = model.createData()
    d = mujoco.MjData(mj)
    fid = model.getFrameId("tip")
    for q, qd in _states(3, seed=8)[:5]:
        d.qpos[:] = q
        d.qvel[:] = qd
        mujoco.mj_forward(mj, d)
        mass = np.zeros((3, 3))
        mujoco.mj_fullM(mj, d, mass)
        np.testing.assert_allclose(pin.crba(model, data, q), mass, atol=TOL)
        np.testing.assert_allclose(pin.nonLinearEffects(model, data, q, qd), d.qfrc_bias, atol=TOL)
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(data.oMf[fid].translation, d.site("tip").xpos, atol=TOL)
