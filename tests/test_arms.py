"""The arm model library (models/arms, teleop_sim.core.arms): conventions, papers' numbers,
friction.

MuJoCo side only; the Pinocchio side is in test_dynamics.py.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from teleop_sim.core import paths
from teleop_sim.core.arms import (
    TOOL_PREFIX,
    arm_aliases,
    list_arms,
    list_tools,
    load_arm_spec,
)
from teleop_sim.core.errors import ModelError, TeleopSimError

ARMS = ["linear_1dof", "omni", "planar_2dof", "planar_kyoto", "scara"]
PLANAR_ARMS = ["planar_2dof", "planar_kyoto", "scara"]
# (arm, locked joints, tool): every variant the papers use, plus the full arms
VARIANTS = [
    ("linear_1dof", (), None),
    ("planar_2dof", (), None),
    ("scara", (), None),
    ("scara", ("shoulder",), None),  # Yokokohji & Yoshikawa Sec. VII-B: elbow only
    ("planar_kyoto", (), None),
    ("planar_kyoto", ("elbow", "wrist"), None),  # Imaida & Senda Sec. 4: shoulder only
    ("planar_kyoto", ("wrist",), None),  # Sec. 5: 2-DOF peg-in-hole, master
    ("planar_kyoto", ("wrist",), "peg_disk"),  # Sec. 5: slave with the 74 mm peg
    ("omni", (), None),
    ("omni", ("shoulder", "elbow"), None),  # Delgado et al. Sec. 4: base axis only
]


def _variant_id(v: tuple[str, tuple[str, ...], str | None]) -> str:
    name, lock, tool = v
    return "-".join([name, *(f"no_{j}" for j in lock), *([tool] if tool else [])])


def _compile(name: str, **kwargs) -> tuple[mujoco.MjModel, mujoco.MjData]:
    spec, _ = load_arm_spec(name, **kwargs)
    model = spec.compile()
    return model, mujoco.MjData(model)


def _full_mass(model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> np.ndarray:
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    return mass


# -- library, paths, conventions ------------------------------------------------------------


def test_list_arms_and_tools() -> None:
    assert list_arms() == ARMS
    assert list_tools() == ["peg_disk"]


@pytest.mark.parametrize("name", ARMS)
def test_models_are_found_through_paths(name: str) -> None:
    path = paths.arm_file(name)
    assert path == paths.models_dir() / "arms" / name / f"{name}.xml"
    assert path.is_file()
    assert (path.parent / "README.md").is_file()
    assert (path.parent / "params.toml").is_file()
    _, info = load_arm_spec(name)
    assert info.path == path


@pytest.mark.parametrize("variant", VARIANTS, ids=_variant_id)
def test_compiles_and_steps_2s_without_warnings(variant) -> None:
    name, lock, tool = variant
    model, data = _compile(name, lock=lock, tool=tool)
    assert model.opt.timestep == 0.001
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    # seeded torques of a size that moves every arm noticeably (omni's joints are ~1e-3 kg m^2)
    rng = np.random.default_rng(7)
    scale = 0.02 if name == "omni" else 1.0
    amplitude = scale * rng.uniform(0.2, 1.0, model.nu)
    for k in range(2000):
        data.ctrl[:] = amplitude * math.sin(2 * math.pi * 1.3 * k * model.opt.timestep)
        mujoco.mj_step(model, data)
    counts = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning)}
    assert all(n == 0 for n in counts.values()), counts
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert np.max(np.abs(data.qpos)) > 1e-3  # it did move


@pytest.mark.parametrize("name", ARMS)
def test_every_element_is_named_and_conventions_hold(name: str) -> None:
    spec, info = load_arm_spec(name)
    model = spec.compile()
    kinds = {
        "body": (model.nbody, mujoco.mjtObj.mjOBJ_BODY),
        "joint": (model.njnt, mujoco.mjtObj.mjOBJ_JOINT),
        "geom": (model.ngeom, mujoco.mjtObj.mjOBJ_GEOM),
        "site": (model.nsite, mujoco.mjtObj.mjOBJ_SITE),
        "actuator": (model.nu, mujoco.mjtObj.mjOBJ_ACTUATOR),
        "sensor": (model.nsensor, mujoco.mjtObj.mjOBJ_SENSOR),
    }
    for kind, (count, obj) in kinds.items():
        first = 1 if kind == "body" else 0  # body 0 is the world
        for i in range(first, count):
            assert mujoco.mj_id2name(model, obj, i), f"{name}: unnamed {kind} {i}"
    # root body 'base' at identity, directly in the world
    base = model.body("base")
    assert base.parentid[0] == 0
    np.testing.assert_array_equal(base.pos, [0, 0, 0])
    np.testing.assert_array_equal(base.quat, [1, 0, 0, 0])
    assert model.body_jntnum[base.id] == 0
    # one gear-1 motor per joint, named <joint>_motor
    assert model.nu == model.njnt
    for j in range(model.njnt):
        act = model.actuator(f"{model.joint(j).name}_motor")
        assert act.trnid[0] == j
        assert act.gear[0] == 1.0
        assert act.dyntype[0] == mujoco.mjtDyn.mjDYN_NONE
        assert act.biastype[0] == mujoco.mjtBias.mjBIAS_NONE
    assert info.tip_site == "tip"
    model.site("tip")
    assert info.joints == tuple(model.joint(j).name for j in range(model.njnt))
    for cls in ("visual", "collision"):
        assert spec.find_default(cls) is not None
    # visual geoms never collide and carry no mass
    visual = [g for g in range(model.ngeom) if model.geom(g).name.endswith("_visual")]
    assert visual
    for g in visual:
        assert model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0


@pytest.mark.parametrize("name", ARMS)
def test_collision_geoms_collide_only_with_environment(name: str) -> None:
    model, _ = _compile(name)
    collision = [g for g in range(model.ngeom) if model.geom(g).name.endswith("_collision")]
    assert collision
    for g in collision:
        assert model.geom_contype[g] == 1 and model.geom_conaffinity[g] == 0


@pytest.mark.parametrize("name", PLANAR_ARMS)
def test_planar_arms_rotate_about_z(name: str) -> None:
    model, _ = _compile(name)
    for j in range(model.njnt):
        assert model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        np.testing.assert_array_equal(model.jnt_axis[j], [0, 0, 1])


# -- the papers' numbers (MuJoCo's mass matrix) -----------------------------------------------
# The three are exact by construction (the issue asks for 0.5 %); 1e-12 relative leaves room
# only for floating-point rounding of the sums.


def test_scara_equivalent_tip_mass_about_elbow() -> None:
    """Yokokohji & Yoshikawa Sec. VII-C: M̄ = I_elbow / l2² = 6.04 kg with l2 = 0.3 m."""
    model, data = _compile("scara", lock=["shoulder"])
    inertia = _full_mass(model, data, np.zeros(1))[0, 0]
    assert inertia / 0.3**2 == pytest.approx(6.04, rel=1e-12)


def test_planar_kyoto_shoulder_inertia_straight() -> None:
    """Imaida & Senda Sec. 4.1: M = 1.27 kg m² at the shoulder, elbow and wrist fixed straight."""
    model, data = _compile("planar_kyoto", lock=["elbow", "wrist"])
    assert _full_mass(model, data, np.zeros(1))[0, 0] == pytest.approx(1.27, rel=1e-12)
    # the same number with all joints free at q = 0 (locking freezes at 0, the straight pose)
    model, data = _compile("planar_kyoto")
    assert _full_mass(model, data, np.zeros(3))[0, 0] == pytest.approx(1.27, rel=1e-12)


def test_omni_base_axis_inertia_and_damping() -> None:
    """Delgado et al. eq. (23): M = 0.00118, B = 0.0199 on the base axis (m.u. taken as SI)."""
    model, data = _compile("omni", lock=["shoulder", "elbow"])
    assert _full_mass(model, data, np.zeros(1))[0, 0] == pytest.approx(0.00118, rel=1e-12)
    assert model.dof_damping[0] == 0.0199


def test_planar_2dof_initial_tip_position() -> None:
    """Do & Namerikawa Sec. 6: q = (45°, -90°) is x0 = 0.2828 m, y0 = 0 (paper rounds to 0.1 mm)."""
    model, data = _compile("planar_2dof")
    data.qpos[:] = np.radians([45.0, -90.0])
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.site("tip").xpos, [0.2828, 0.0, 0.0], atol=1e-4)
    np.testing.assert_allclose(data.site("tip").xpos[0], 0.4 / math.sqrt(2), rtol=1e-14)


def test_planar_kyoto_reach_is_0_7_m() -> None:
    model, data = _compile("planar_kyoto")
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.site("tip").xpos, [0.7, 0.0, 0.0], rtol=1e-14)
    np.testing.assert_array_equal(model.dof_frictionloss, [0.05, 0.05, 0.05])


# -- the peg tool -------------------------------------------------------------------------------


def test_peg_disk_tool_is_welded_at_the_tip() -> None:
    spec, info = load_arm_spec("planar_kyoto", lock=["wrist"], tool="peg_disk")
    assert info.tool == "peg_disk" and info.tool_body == TOOL_PREFIX + "peg_disk"
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qpos[:] = [0.4, -0.9]
    mujoco.mj_kinematics(model, data)
    peg = model.body(info.tool_body)
    assert model.body_jntnum[peg.id] == 0
    assert model.body(peg.parentid[0]).name == "link3"
    np.testing.assert_allclose(data.site("tool/mount").xpos, data.site("tip").xpos, atol=1e-15)
    geom = model.geom("tool/peg_collision")
    # collision: a sphere of the disk's radius (same section in the task plane z = 0, analytic
    # sphere-box contact; models/tools/peg_disk.xml); the visual stays the 74 mm x 10 mm disk
    assert geom.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE
    assert geom.size[0] == pytest.approx(0.074 / 2)  # Imaida & Senda Sec. 5.1: 74 mm disk
    assert model.geom("tool/peg_visual").type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
    # aluminium disk 74 mm x 10 mm at 2700 kg/m^3 (0.01 % covers the 5-digit mass in the file)
    assert peg.mass[0] == pytest.approx(2700 * math.pi * 0.037**2 * 0.01, rel=1e-4)
    assert model.geom_contype[geom.id] == 1 and model.geom_conaffinity[geom.id] == 0
    # the peg adds m r² + Izz to the shoulder at q = 0
    mass = _full_mass(model, data, np.zeros(2))
    expected = 1.27 + peg.mass[0] * 0.7**2 + model.body_inertia[peg.id][2]
    assert mass[0, 0] == pytest.approx(expected, rel=1e-12)


def test_tool_spec_can_be_attached_again_under_a_prefix() -> None:
    """The site assembly attaches arm specs under 'master/' and 'slave/'."""
    spec, info = load_arm_spec("planar_kyoto", lock=["wrist"], tool="peg_disk")
    world = mujoco.MjSpec()
    world.option.timestep = 0.001  # as the site assembly does; the child's option is dropped
    world.copy_during_attach = True
    world.attach(spec, prefix="slave/", frame=world.worldbody.add_frame())
    model = world.compile()
    assert model.body("slave/" + info.tool_body).mass[0] > 0.1
    mujoco.MjModel.from_xml_string(world.to_xml())


def test_unknown_tool() -> None:
    with pytest.raises(ModelError, match=r"unknown tool 'hammer'.*peg_disk"):
        load_arm_spec("planar_kyoto", tool="hammer")


# -- locking, overrides, aliases, errors ---------------------------------------------------------


def test_locking_deletes_joint_and_its_motor() -> None:
    spec, info = load_arm_spec("omni", lock=["shoulder", "elbow"])
    model = spec.compile()
    assert info.joints == ("base_yaw",) and info.locked == ("shoulder", "elbow")
    assert info.ndof == 1 and model.nv == 1 and model.nu == 1
    assert model.actuator(0).name == "base_yaw_motor"


def test_mass_override_reaches_mujoco() -> None:
    """Do & Namerikawa arm with link 2 mass m: M22 = Izz2 + m lc2² (lc2 = 0.1, Izz2 = 0.01775)."""
    model, data = _compile("planar_2dof", params={"link2_mass": 2.0})
    assert model.body("link2").mass[0] == 2.0
    mass = _full_mass(model, data, np.array([0.3, 0.0]))
    assert mass[1, 1] == pytest.approx(0.01775 + 2.0 * 0.1**2, rel=1e-12)
    assert mass[0, 1] == pytest.approx(0.01775 + 2.0 * 0.1**2 + 2.0 * 0.2 * 0.1, rel=1e-12)


@pytest.mark.parametrize("name", ARMS)
def test_every_alias_reaches_its_targets(name: str) -> None:
    aliases = arm_aliases(name)
    assert aliases, f"{name} has no params.toml aliases"
    for alias, targets in aliases.items():
        value = 0.125  # exactly representable, not any file's default
        model, _ = _compile(name, params={alias: value})
        for target in targets:
            element, attr = target.rsplit(".", 1)
            if attr == "mass":
                assert model.body(element).mass[0] == value, (alias, target)
                continue
            joint = model.joint(element)
            dof = joint.dofadr[0]
            compiled = {
                "damping": model.dof_damping[dof],
                "frictionloss": model.dof_frictionloss[dof],
                "armature": model.dof_armature[dof],
                "stiffness": joint.stiffness[0],
                "springref": model.qpos_spring[joint.qposadr[0]],
            }[attr]
            assert compiled == value, (alias, target)


def test_list_alias_sets_every_joint() -> None:
    model, _ = _compile("omni", params={"deadzone": 0.02})
    np.testing.assert_array_equal(model.dof_frictionloss, [0.02, 0.02, 0.02])
    model, _ = _compile("omni", params={"base_deadzone": 0.02})
    np.testing.assert_array_equal(model.dof_frictionloss, [0.02, 0.01, 0.01])


def test_list_alias_skips_locked_joints() -> None:
    model, _ = _compile("planar_kyoto", lock=["wrist"], params={"friction": 0.07})
    np.testing.assert_array_equal(model.dof_frictionloss, [0.07, 0.07])
    with pytest.raises(ModelError, match="'shoulder_damping' only targets locked joints"):
        load_arm_spec("scara", lock=["shoulder"], params={"shoulder_damping": 1.0})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"name": "puma"}, "unknown arm 'puma'; expected one of linear_1dof"),
        ({"name": "scara", "lock": ["wrist"]}, "cannot lock 'wrist'; joints are shoulder, elbow"),
        ({"name": "scara", "lock": "shoulder"}, "expected a list of joint names"),
        ({"name": "scara", "lock": ["shoulder", "elbow"]}, "leaves no joint"),
        ({"name": "scara", "params": {"stiffnes": 1.0}}, "unknown parameter 'stiffnes'"),
        ({"name": "scara", "params": {"elbow.stifness": 1.0}}, "is not '<body>.mass'"),
        ({"name": "scara", "params": {"link3.mass": 1.0}}, "names no body 'link3'"),
        ({"name": "scara", "params": {"damping": -1.0}}, "expected a value >= 0"),
        ({"name": "scara", "params": {"link2.mass": 0.0}}, "expected a mass > 0"),
        ({"name": "scara", "params": {"damping": float("nan")}}, "expected a finite number"),
        ({"name": "scara", "params": {"damping": "high"}}, "expected a finite number"),
    ],
)
def test_user_errors_are_model_errors(kwargs: dict, match: str) -> None:
    with pytest.raises(ModelError, match=match) as err:
        load_arm_spec(**kwargs)
    assert isinstance(err.value, TeleopSimError)


# -- joint friction: dead zone below the threshold, Coulomb above --------------------------------

FRICTION_CASES = [
    # (arm, lock, params, Coulomb level τ_c, inertia I): Delgado's dead zone (damping removed so
    # only friction acts) and Imaida & Senda's 0.05 N m
    ("omni", ["shoulder", "elbow"], {"base_damping": 0.0}, 0.01, 0.00118),
    ("planar_kyoto", ["elbow", "wrist"], {}, 0.05, 1.27),
]


def _hold_torque(name, lock, params, tau, seconds):
    model, data = _compile(name, lock=lock, params=params)
    data.ctrl[0] = tau
    steps = round(seconds / model.opt.timestep)
    vel = np.empty(steps)
    for k in range(steps):
        mujoco.mj_step(model, data)
        vel[k] = data.qvel[0]
    return data.qpos[0], vel, model.opt.timestep


@pytest.mark.parametrize("case", FRICTION_CASES, ids=lambda c: c[0])
@pytest.mark.parametrize("fraction", [0.5, 0.95])
def test_torque_below_friction_gives_no_motion(case, fraction: float) -> None:
    name, lock, params, tau_c, inertia = case
    q, vel, _ = _hold_torque(name, lock, params, fraction * tau_c, 1.0)
    free = 0.5 * fraction * tau_c / inertia  # angle without friction after 1 s
    # creep tolerance: the soft friction constraint creeps at ~2e-5 rad/s (omni, 0.95 τ_c) with
    # the arms' solref/solimp; 1e-4 rad in 1 s is < 3e-5 of the frictionless motion
    assert abs(q) < 1e-4, (q, free)
    assert abs(vel[-1]) < 1e-4


@pytest.mark.parametrize("case", FRICTION_CASES, ids=lambda c: c[0])
@pytest.mark.parametrize("factor", [1.1, 2.0, 10.0])
def test_torque_above_friction_is_coulomb(case, factor: float) -> None:
    name, lock, params, tau_c, inertia = case
    tau = factor * tau_c
    _, vel, dt = _hold_torque(name, lock, params, tau, 0.3)
    expected = (tau - tau_c) / inertia
    # slope over the sliding phase (after 10 ms, when the friction force has settled at τ_c);
    # Euler integration of a constant acceleration is exact, so 1e-6 relative is rounding only
    t = dt * np.arange(1, len(vel) + 1)
    slope = np.polyfit(t[10:], vel[10:], 1)[0]
    assert slope == pytest.approx(expected, rel=1e-6)
    # and the reverse direction
    _, vel, _ = _hold_torque(name, lock, params, -tau, 0.3)
    assert np.polyfit(t[10:], vel[10:], 1)[0] == pytest.approx(-expected, rel=1e-6)


def test_sliding_arm_stops_and_sticks() -> None:
    """After the push ends, friction decelerates at τ_c / I, then the arm stays put."""
    model, data = _compile("omni", lock=["shoulder", "elbow"], params={"base_damping": 0.0})
    tau_c, inertia, dt = 0.01, 0.00118, model.opt.timestep
    data.ctrl[0] = 0.02
    for _ in range(200):
        mujoco.mj_step(model, data)
    v0 = data.qvel[0]
    t_stop = v0 / (tau_c / inertia)  # 0.2 s
    data.ctrl[0] = 0.0
    vel = []
    for _ in range(600):
        mujoco.mj_step(model, data)
        vel.append(data.qvel[0])
    vel = np.array(vel)
    # within 10 ms of the analytic stop the speed is below 1e-3 of v0 (the constraint's 5 ms
    # time constant rounds off the last few steps)
    k_stop = round(t_stop / dt)
    assert np.all(np.abs(vel[k_stop + 10 :]) < 1e-3 * v0)
    # deceleration before the stop is the Coulomb level
    t = dt * np.arange(1, len(vel) + 1)
    slope = np.polyfit(t[: k_stop - 20], vel[: k_stop - 20], 1)[0]
    assert slope == pytest.approx(-tau_c / inertia, rel=1e-6)
