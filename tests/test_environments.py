"""Environment library (models/environments, teleop_sim.core.environments): felt stiffness and
damping,
cord, grasped object, hard contact, peg-in-hole geometry, naming and attachment.

Probes are built here (a slide-joint body or linear_1dof through load_arm_spec) around a
minimal stand-in for the site assembly: a ``mount`` frame at the slave base and a ``tool`` body
welded at the arm's ``tip`` site.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterator

import mujoco
import numpy as np
import pytest
from pydantic import TypeAdapter, ValidationError

from teleop_sim.core import environments as env
from teleop_sim.core.arms import list_arms, load_arm_spec
from teleop_sim.core.errors import ConfigError, ModelError
from teleop_sim.core.paths import environment_file

ADAPTER = TypeAdapter(env.EnvironmentConfig)
KINDS = sorted(env.registry.kinds())  # every registered kind (one module each)
SURFACES = sorted(k for k, e in env.registry.kinds().items() if e.surface)
DT = 0.001
SLIDE = mujoco.mjtJoint.mjJNT_SLIDE
OBJ = mujoco.mjtObj


@pytest.fixture
def mj_warnings() -> Iterator[list[str]]:
    """Collect MuJoCo's compile/attach warnings (they would otherwise go to MUJOCO_LOG.TXT)."""
    caught: list[str] = []
    old = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(caught.append)
    yield caught
    mujoco.set_mju_user_warning(old)


def _new_world(timestep: float = DT) -> mujoco.MjSpec:
    world = mujoco.MjSpec()
    world.option.timestep = timestep
    world.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    return world


def arm_world(
    cfg: env.EnvironmentConfig | None,
    arm: str = "linear_1dof",
    *,
    params: dict[str, float] | None = None,
    lock: tuple[str, ...] = (),
    mount_pos: tuple[float, float, float] = (0.0, 0.0, 0.0),
    mount_yaw: float = 0.0,
    prefix: str = "env/",
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """An arm from the library at a mount frame, a massless tool body at its tip, and ``cfg``."""
    world = _new_world()
    quat = [math.cos(mount_yaw / 2), 0.0, 0.0, math.sin(mount_yaw / 2)]
    mount = world.worldbody.add_frame(name="slave/mount", pos=list(mount_pos), quat=quat)
    spec, _ = load_arm_spec(arm, params=params, lock=lock)
    spec.option.timestep = DT
    world.attach(spec, prefix="slave/", frame=mount)
    tip = world.site("slave/tip")
    tool = tip.parent.add_body(name="slave/tool", pos=tip.pos, quat=tip.quat)
    if cfg is not None:
        env.attach_environment(world, cfg, mount=mount, tool_body=tool, prefix=prefix)
    model = world.compile()
    return model, mujoco.MjData(model)


def probe_world(
    cfg: env.EnvironmentConfig,
    *,
    start: tuple[float, float, float],
    axis: tuple[float, float, float],
    mass: float = 1.0,
    damping: float = 0.0,
    geom: tuple[int, list[float]] = (mujoco.mjtGeom.mjGEOM_SPHERE, [0.01, 0.0, 0.0]),
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """A body on one slide joint ``probe`` (motor ``probe_motor``) carrying one arm-side geom."""
    world = _new_world()
    mount = world.worldbody.add_frame(name="mount")
    body = world.worldbody.add_body(name="probe", pos=list(start))
    body.add_joint(name="probe", type=SLIDE, axis=list(axis), damping=[damping, 0.0, 0.0])
    body.mass, body.inertia, body.explicitinertial = mass, [1e-4] * 3, True
    body.add_geom(
        name="probe_collision", type=geom[0], size=geom[1], contype=1, conaffinity=0, density=0
    )
    tool = body.add_body(name="tool")
    world.add_actuator(name="probe_motor", target="probe", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    env.attach_environment(world, cfg, mount=mount, tool_body=tool)
    model = world.compile()
    return model, mujoco.MjData(model)


def settle(model: mujoco.MjModel, data: mujoco.MjData, force: float, seconds: float) -> None:
    data.ctrl[0] = force
    for _ in range(round(seconds / DT)):
        mujoco.mj_step(model, data)


def warning_counts(data: mujoco.MjData) -> dict[str, int]:
    return {
        mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number
    }


# ------------------------------------------------------------------------------------------
# Files: compile, step, naming, defaults
# ------------------------------------------------------------------------------------------


def test_list_environments_is_the_config_union() -> None:
    assert env.list_environments() == KINDS


@pytest.mark.parametrize("kind", KINDS)
def test_file_compiles_steps_2s_without_warnings_and_names_everything(kind, mj_warnings) -> None:
    model = mujoco.MjModel.from_xml_path(str(environment_file(kind)))
    data = mujoco.MjData(model)
    for _ in range(2000):  # 2 s at the file's 1 ms timestep
        mujoco.mj_step(model, data)
    assert model.opt.timestep == DT
    assert warning_counts(data) == {}
    assert mj_warnings == []
    assert np.all(np.isfinite(data.qpos))
    for objtype, count in (
        (OBJ.mjOBJ_BODY, model.nbody),
        (OBJ.mjOBJ_GEOM, model.ngeom),
        (OBJ.mjOBJ_JOINT, model.njnt),
        (OBJ.mjOBJ_SITE, model.nsite),
        (OBJ.mjOBJ_TENDON, model.ntendon),
    ):
        start = 1 if objtype == OBJ.mjOBJ_BODY else 0  # body 0 is the world
        for i in range(start, count):
            assert mujoco.mj_id2name(model, objtype, i), f"{kind}: unnamed {objtype.name} {i}"


def test_environment_geoms_collide_only_with_arm_geoms() -> None:
    for kind in KINDS:
        model = mujoco.MjModel.from_xml_path(str(environment_file(kind)))
        for g in range(model.ngeom):
            ct, ca = int(model.geom_contype[g]), int(model.geom_conaffinity[g])
            assert (ct, ca) in ((0, 0), (0, 1)), f"{kind}: geom {model.geom(g).name} {ct}/{ca}"
            if ca:
                assert model.geom_priority[g] == 1


def _model_after_builder(kind: str) -> mujoco.MjModel:
    """The file with its default config applied by the builder (placement left at the origin)."""
    spec = mujoco.MjSpec.from_file(str(environment_file(kind)))
    cfg = ADAPTER.validate_python({"kind": kind})
    if kind in env._SURFACE_BUILDERS:
        env._SURFACE_BUILDERS[kind](spec, cfg)
        root = spec.body(kind)
        root.pos, root.quat = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]
    return spec.compile()


@pytest.mark.parametrize("kind", SURFACES)
def test_file_numbers_are_the_config_defaults(kind) -> None:
    # The files document the defaults: applying the default config must not change them (up to
    # the 6 significant digits the files' inertias are written with).
    ref = mujoco.MjModel.from_xml_path(str(environment_file(kind)))
    new = _model_after_builder(kind)
    for attr in (
        "geom_size",
        "geom_pos",
        "geom_friction",
        "body_mass",
        "body_inertia",
        "body_ipos",
        "jnt_stiffness",
        "dof_damping",
        "jnt_range",
        "site_pos",
    ):
        np.testing.assert_allclose(
            getattr(new, attr), getattr(ref, attr), rtol=1e-5, atol=1e-12, err_msg=f"{kind}.{attr}"
        )


def test_cord_and_object_files_match_defaults() -> None:
    cord = mujoco.MjModel.from_xml_path(str(environment_file("elastic_cord")))
    c = env.ElasticCord()
    # file writes k = 48 / 0.49 to 8 significant digits
    assert cord.tendon_stiffness[0] == pytest.approx(c.stiffness, rel=1e-7)
    assert tuple(cord.tendon_lengthspring[0]) == (0.0, c.rest_length)
    assert tuple(cord.body("elastic_cord").pos) == c.anchor
    obj = mujoco.MjModel.from_xml_path(str(environment_file("grasped_object")))
    assert obj.body("grasped_object").mass[0] == env.GraspedObject().mass


# ------------------------------------------------------------------------------------------
# Configs
# ------------------------------------------------------------------------------------------


def test_toml_table_validates_through_the_union() -> None:
    text = 'environment = { kind = "elastic_wall", stiffness = 1000.0, position = [0.1, 0, 0] }'
    cfg = ADAPTER.validate_python(tomllib.loads(text)["environment"])
    assert isinstance(cfg, env.ElasticWall)
    assert cfg.stiffness == 1000.0 and cfg.position == (0.1, 0.0, 0.0)
    assert cfg.damping == 0.0  # Imaida Table 4 default b_w


def test_config_errors_say_what_was_wrong() -> None:
    with pytest.raises(ValidationError, match="kind"):
        ADAPTER.validate_python({"kind": "trampoline"})
    with pytest.raises(ValidationError, match="zero length"):
        env.ElasticWall(normal=(0.0, 0.0, 0.0))
    with pytest.raises(ValidationError, match="exceeds thickness"):
        env.Sponge(travel=0.05, thickness=0.03)
    with pytest.raises(ValidationError, match="greater than 0"):
        env.ElasticWall(stiffness=-1.0)
    with pytest.raises(ValidationError, match="extra"):
        env.RigidPlate(stifness=3.0)
    with pytest.raises(ValidationError, match="not inside the wall"):
        env.PegInHole(hole_x=-0.7)
    # 1e6 N/m on a 50 g plate rings at omega*dt = 4.5 at 1 ms: refused, with the fix in the text
    with pytest.raises(ConfigError, match=r"raise mass to >= 1 kg"):
        arm_world(env.ElasticWall(stiffness=1e6, mass=0.05))
    # the default plate is the lightest stable one: 4 kg at omega*dt = 0.5 here
    assert env.plate_mass(env.ElasticWall(stiffness=1e6), 0.001) == pytest.approx(4.0)
    arm_world(env.ElasticWall(stiffness=1e6))


def test_normal_rotation_maps_minus_x_onto_normal() -> None:
    rng = np.random.default_rng(3)
    for n in [(-1, 0, 0), (1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), *rng.normal(size=(10, 3))]:
        n = np.asarray(n, float) / np.linalg.norm(n)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, env.quat_minus_x_to(tuple(n)))
        np.testing.assert_allclose(mat.reshape(3, 3) @ [-1.0, 0.0, 0.0], n, atol=1e-12)
    # planar normals rotate about z only, so walls stay upright
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, env.quat_minus_x_to((0.3, 0.7, 0.0)))
    np.testing.assert_allclose(mat.reshape(3, 3)[:, 2], [0.0, 0.0, 1.0], atol=1e-12)


# ------------------------------------------------------------------------------------------
# Felt stiffness and damping
# ------------------------------------------------------------------------------------------

# (config at linear_1dof's tip face x = 0.03 m, push [N], settle time [s]); forces keep the
# displacement inside each object's travel; settle times are >= 7 decay times 2 m / b.
STATIC_CASES = {
    "elastic_wall": (env.ElasticWall(position=(0.03, 0.0, 0.0), stiffness=2500.0, damping=30.0),
                     10.0, 2.0),
    "sponge": (env.Sponge(position=(0.03, 0.0, 0.0)), 3.0, 3.0),
    "rubber_wall": (env.RubberWall(position=(0.03, 0.0, 0.0), normal=(-1, 0, 0)), 20.0, 3.0),
}


@pytest.mark.parametrize("kind", list(STATIC_CASES))
def test_felt_stiffness_under_a_known_push(kind) -> None:
    cfg, force, seconds = STATIC_CASES[kind]
    model, data = arm_world(cfg)  # linear_1dof, 1 kg, tip face at x = 0.03 touching the face
    settle(model, data, force, seconds)
    x = float(data.qpos[0])
    felt = force / x
    # Requirement: 5 %. Measured 0.003-0.07 % (contact penetration against mm-scale
    # displacements, residual ringing); 1 % still catches a contact gone soft.
    assert felt == pytest.approx(cfg.stiffness, rel=0.01)
    assert abs(data.qvel[0]) < 1e-4  # settled
    # the moving plate/block is visibly displaced by the same amount (penetration < 10 um)
    moving = {"elastic_wall": "plate", "sponge": "block", "rubber_wall": "rubber"}[kind]
    moved = data.body(f"env/{moving}").xpos[0] - cfg.position[0]
    assert moved == pytest.approx(x, abs=1e-5)


# (config, contact preload [m], amplitude [m], frequency [Hz]); amplitudes stay inside the
# travel and below the preload, so the probe never leaves the surface.
DYNAMIC_CASES = {
    "elastic_wall": (env.ElasticWall(stiffness=1000.0, damping=20.0), 0.01, 0.005, 2.0),
    "sponge": (env.Sponge(), 0.008, 0.004, 3.0),
    "rubber_wall": (env.RubberWall(), 0.002, 0.001, 3.0),
}


@pytest.mark.parametrize("kind", list(DYNAMIC_CASES))
def test_felt_stiffness_and_damping_from_a_prescribed_oscillation(kind) -> None:
    cfg, preload, amp, freq = DYNAMIC_CASES[kind]
    # Face at the origin facing -x; a 10 mm sphere driven kinematically along x. The probe is
    # heavy (1e6 kg) so the contact does not accelerate it between our resets of its state: a
    # light teleported probe would make MuJoCo's soft contact look ~4 % softer than it is.
    cfg = cfg.model_copy(update={"position": (0.0, 0.0, 0.0), "normal": (-1.0, 0.0, 0.0)})
    r = 0.01
    model, data = probe_world(cfg, start=(0.0, 0.0, 0.0), axis=(1.0, 0.0, 0.0), mass=1e6)
    joint = "slide" if kind == "elastic_wall" else "compression"
    plate_dof = model.jnt_dofadr[model.joint(f"env/{joint}").id]
    n = round(3 / freq / DT)  # three periods of the base frequency
    t = np.arange(n) * DT
    # two frequencies, so that x, v and a are not collinear in the fit (with one sine a = -w^2 x)
    xs, vs, acc = np.full(n, preload), np.zeros(n), np.zeros(n)  # penetration of the rest face
    for share, w in ((0.6, 2 * math.pi * freq), (0.4, 2 * math.pi * 2.7 * freq)):
        xs += share * amp * np.sin(w * t)
        vs += share * amp * w * np.cos(w * t)
        acc -= share * amp * w * w * np.sin(w * t)
    fs = np.empty(n)
    for k in range(n):
        data.qpos[0] = xs[k] - r  # sphere centre r behind its front point
        data.qvel[0] = vs[k]
        mujoco.mj_step(model, data)  # constraint force of state k, then integration
        fs[k] = data.qfrc_constraint[plate_dof]  # contact force the plate receives along +x
    keep = slice(round(0.5 / freq / DT), n)  # drop the first half period (start-up transient)
    a = np.column_stack([xs[keep], vs[keep], acc[keep], np.ones(keep.stop - keep.start)])
    (k_fit, b_fit, m_fit, f0), *_ = np.linalg.lstsq(a, fs[keep], rcond=None)
    # felt force = k x + b v + m_plate a + offset (contact penetration); m_plate a is < 1 % of
    # the force at these frequencies, so m is a nuisance term of the fit, not checked.
    # Requirement 5 % on k; b within 5 % as well. Measured: k within 0.3 %, b within 1.3 %.
    assert k_fit == pytest.approx(cfg.stiffness, rel=0.05)
    assert b_fit == pytest.approx(cfg.damping, rel=0.05)
    assert abs(f0) < 0.01 * cfg.stiffness * preload
    del m_fit


def test_rubber_wall_default_sits_at_do_namerikawa_contact_point() -> None:
    # planar_2dof at q = (45°, -90°) has its tip at (0.2828, 0); moving in -y it meets the
    # rubber at y = -0.08 m. Probe: a 10 mm sphere at x = 0.2828 sliding along y.
    cfg = env.RubberWall()
    r, force = 0.01, 10.0
    model, data = probe_world(cfg, start=(0.2828, -0.05, 0.0), axis=(0.0, 1.0, 0.0), damping=20.0)
    settle(model, data, -force, 2.0)
    y = -0.05 + data.qpos[0]
    # sphere bottom at the face minus the compression F/k (1 mm); penetration < 10 um
    assert y - r == pytest.approx(-0.08 - force / cfg.stiffness, abs=1e-5)
    spec, _ = load_arm_spec("planar_2dof")
    model2 = spec.compile()
    data2 = mujoco.MjData(model2)
    data2.qpos[:] = [math.radians(45), math.radians(-90)]
    mujoco.mj_kinematics(model2, data2)
    np.testing.assert_allclose(data2.site("tip").xpos[:2], [cfg.position[0], 0.0], atol=1e-4)


def test_rubber_bottoms_out_on_the_aluminium() -> None:
    # Past its travel the layer stops: a 100 N push (10 mm of rubber spring) ends at 4 mm.
    cfg = env.RubberWall(position=(0.03, 0.0, 0.0), normal=(-1, 0, 0))
    model, data = arm_world(cfg, params={"damping": 50.0})
    settle(model, data, 100.0, 1.0)
    # joint-limit stop (solref 2 ms) penetrates < 0.1 mm under 60 N of excess force
    assert data.qpos[0] == pytest.approx(cfg.travel, abs=1e-4)


# ------------------------------------------------------------------------------------------
# Rigid plate
# ------------------------------------------------------------------------------------------


def test_rigid_plate_penetration_is_tiny_and_the_contact_balances_the_push() -> None:
    cfg = env.RigidPlate(position=(0.03, 0.0, 0.0))  # linear_1dof face touches at q = 0
    model, data = arm_world(cfg, params={"damping": 20.0})
    force = 10.0
    settle(model, data, force, 1.0)
    penetration = float(data.qpos[0])
    # Bound: 10 um under 10 N (felt stiffness > 1e6 N/m, 100x Imaida's "rigid" 1e4 N/m wall).
    # Measured 3.4 um for this 1 kg arm (the contact's impedance is soft within its first 10 um,
    # environments.CONTACT_SOLIMP; 0.03 um with the former fully hard 0.99-0.999).
    assert 0.0 < penetration < 1e-5
    total = np.zeros(3)
    f6 = np.zeros(6)
    for i in range(data.ncon):
        mujoco.mj_contactForce(model, data, i, f6)
        frame = data.contact[i].frame.reshape(3, 3)
        total += frame.T @ f6[:3]  # contact frame -> world
    # the plate pushes back on the arm (-x) with the motor's 10 N: static, 1e-6 N
    np.testing.assert_allclose(np.abs(total), [force, 0.0, 0.0], atol=1e-6)
    assert data.qvel[0] == pytest.approx(0.0, abs=1e-6)


# ------------------------------------------------------------------------------------------
# Elastic cord
# ------------------------------------------------------------------------------------------


def test_cord_is_slack_below_rest_length_and_k_stretch_above() -> None:
    # linear_1dof tool point at (0.03 + q, 0, 0); anchor 0.4 m behind it: stretch = q.
    k = 250.0
    cfg = env.ElasticCord(stiffness=k, rest_length=0.4, anchor=(0.03 - 0.4, 0.0, 0.0))
    model, data = arm_world(cfg)
    for q in (-0.2, -0.05, -1e-4, 0.0, 1e-3, 0.01, 0.05, 0.2):
        data.qpos[0], data.qvel[0] = q, 0.0
        mujoco.mj_forward(model, data)
        if q <= 0:
            assert data.qfrc_passive[0] == 0.0  # slack: exactly no force
        else:
            assert -data.qfrc_passive[0] == pytest.approx(k * q, rel=0.02)  # req. 2 %
            assert -data.qfrc_passive[0] == pytest.approx(k * q, rel=1e-9)  # measured: exact
    # dynamic: a 5 N pull settles at 5/k (arm damping 20 N s/m settles it); pushing the other
    # way the arm accelerates freely at F/m
    data = mujoco.MjData(model)
    model2, data2 = arm_world(cfg, params={"damping": 20.0})
    settle(model2, data2, 5.0, 2.0)
    assert data2.qpos[0] == pytest.approx(5.0 / k, rel=1e-4)
    data.ctrl[0] = -5.0
    mujoco.mj_forward(model, data)
    assert data.qacc[0] == pytest.approx(-5.0 / 1.0, rel=1e-12)


def test_cord_gives_48_nm_per_rad_about_the_imaida_shoulder() -> None:
    assert "planar_kyoto" in list_arms()
    model, data = arm_world(env.ElasticCord(), "planar_kyoto", lock=("elbow", "wrist"))
    assert model.nv == 1
    for q in (-0.1, -0.01):
        data.qpos[0] = q
        mujoco.mj_forward(model, data)
        assert data.qfrc_passive[0] == 0.0  # slack for q < 0 (tip moving -y)
    cfg = env.ElasticCord()
    r, (ax, ay, _) = 0.7, cfg.anchor
    for q in (0.005, 0.02, 0.05, 0.2):
        data.qpos[0] = q
        mujoco.mj_forward(model, data)
        torque = -data.qfrc_passive[0]
        # independent geometry: tip r (cos q, sin q), tau = k (L - L0) dL/dq
        dx, dy = r * math.cos(q) - ax, r * math.sin(q) - ay
        length = math.hypot(dx, dy)
        dl_dq = (dx * -r * math.sin(q) + dy * r * math.cos(q)) / length
        assert torque == pytest.approx(cfg.stiffness * (length - cfg.rest_length) * dl_dq, rel=1e-9)
        if q <= 0.05:
            # Imaida Sec. 4.1: 48 N m/rad (req. 2 %); the cord's geometric softening is
            # ~q^2/2: 0.13 % at 0.05 rad
            assert torque / q == pytest.approx(48.0, rel=0.02)
            assert torque / q == pytest.approx(48.0, rel=0.002)


# ------------------------------------------------------------------------------------------
# Grasped object
# ------------------------------------------------------------------------------------------


def _grasped(cfg: env.GraspedObject, **kwargs: object) -> tuple:
    model, data = arm_world(cfg, **kwargs)
    runtime = env.build_environment_runtime(cfg, model, tool_body_name="slave/tool")
    assert isinstance(runtime, env.GraspedObjectRuntime)
    return model, data, runtime


def test_grasped_force_is_minus_b_v_minus_c_dx() -> None:
    cfg = env.PAPER_OBJECTS["yokokohji_object2"]  # m_w 3 kg, b_w 1 N s/m, c_w 50 N/m
    model, data, rt = _grasped(cfg)
    rt.reset(model, data)  # x0 = tool point at q = 0
    body = model.body("env/grasped_object").id
    for q, qd in ((0.02, 0.3), (-0.1, -2.0), (0.0, 0.0)):
        data.qpos[0], data.qvel[0] = q, qd
        mujoco.mj_step1(model, data)
        rt.apply(data)
        expected = -cfg.damping * qd - cfg.stiffness * q
        # x - x0 is formed from xipos (0.03 + q) - 0.03: 1 ulp of 0.03 ~ 7e-18 m of rounding
        assert data.xfrc_applied[body, 0] == pytest.approx(expected, abs=1e-13)
        assert tuple(data.xfrc_applied[body, 1:]) == (0.0,) * 5


def test_grasped_mass_adds_to_the_slave_and_pulls_back() -> None:
    for m_w in (0.0, 0.5, 3.0):
        cfg = env.GraspedObject(mass=m_w, damping=0.0, stiffness=0.0)
        model, data, rt = _grasped(cfg, params={"mass": 2.0})
        rt.reset(model, data)
        data.ctrl[0] = 4.0
        mujoco.mj_step1(model, data)
        rt.apply(data)
        mujoco.mj_step2(model, data)
        assert data.qacc[0] == pytest.approx(4.0 / (2.0 + m_w), rel=1e-12)
    # held both ways: displaced to -5 cm (behind x0) the spring pulls forward, +c 0.05
    cfg = env.GraspedObject(mass=1.0, damping=0.0, stiffness=100.0)
    model, data, rt = _grasped(cfg)
    rt.reset(model, data)
    data.qpos[0] = -0.05
    mujoco.mj_step1(model, data)
    rt.apply(data)
    mujoco.mj_step2(model, data)
    assert data.qacc[0] == pytest.approx(100.0 * 0.05 / 2.0, rel=1e-12)


@pytest.mark.parametrize("yaw", [0.0, 0.5])
def test_grasped_1dof_matches_reference_euler_integrator(yaw) -> None:
    # Yokokohji Sec. VI-D input tau = 5 - 5 cos(4 pi t) on m_s = 1 kg holding object 2; the
    # mount is yawed in the second case (the force is formed in the base frame).
    cfg = env.PAPER_OBJECTS["yokokohji_object2"]
    model, data, rt = _grasped(cfg, mount_pos=(0.3, -0.2, 0.1), mount_yaw=yaw)
    rt.reset(model, data)
    m = 1.0 + cfg.mass
    x = v = 0.0
    worst = peak = 0.0
    for k in range(2000):
        tau = 5.0 - 5.0 * math.cos(4 * math.pi * k * DT)
        data.ctrl[0] = tau
        mujoco.mj_step1(model, data)
        rt.apply(data)
        mujoco.mj_step2(model, data)
        # MuJoCo's Euler = semi-implicit Euler: v += dt a(x, v); x += dt v
        v += DT * (tau - cfg.damping * v - cfg.stiffness * x) / m
        x += DT * v
        worst = max(worst, abs(data.qpos[0] - x))
        peak = max(peak, abs(x))
    assert peak > 0.1  # the object really moved (mean push 5 N on c_w = 50 N/m: 0.1 m)
    # same discretisation, different operation order: rounding only (1e-15 per step, damped)
    assert worst < 1e-12


def test_tool_force_sensor_reads_the_papers_f_s() -> None:
    # A force sensor on the tool (as the site assembly puts there) reads
    # f_s = m_w x'' + b_w x' + c_w x (Yokokohji eq. 3 / Imaida eq. 4): the held mass's inertia
    # plus the Python-side spring-damper, since the sensor subtracts external forces on the
    # subtree. The z component is the object's weight (3 kg g).
    cfg = env.PAPER_OBJECTS["yokokohji_object2"]
    world = _new_world()
    mount = world.worldbody.add_frame(name="slave/mount")
    spec, _ = load_arm_spec("linear_1dof")
    spec.option.timestep = DT
    world.attach(spec, prefix="slave/", frame=mount)
    tip = world.site("slave/tip")
    tool = tip.parent.add_body(name="slave/tool", pos=tip.pos, quat=tip.quat)
    tool.add_site(name="slave/tool_site")
    world.add_sensor(
        name="slave/tool_force",
        type=mujoco.mjtSensor.mjSENS_FORCE,
        objtype=OBJ.mjOBJ_SITE,
        objname="slave/tool_site",
    )
    env.attach_environment(world, cfg, mount=mount, tool_body=tool)
    model = world.compile()
    data = mujoco.MjData(model)
    rt = env.build_environment_runtime(cfg, model, tool_body_name="slave/tool")
    rt.reset(model, data)
    worst = 0.0
    for k in range(1000):
        data.ctrl[0] = 5.0 - 5.0 * math.cos(4 * math.pi * k * DT)
        mujoco.mj_step1(model, data)
        x, v = float(data.qpos[0]), float(data.qvel[0])
        rt.apply(data)
        mujoco.mj_step2(model, data)  # acceleration and sensors of state k
        f_s = cfg.mass * data.qacc[0] + cfg.damping * v + cfg.stiffness * x
        worst = max(worst, abs(data.sensordata[0] - f_s))
    assert worst < 1e-12  # rounding only (measured 2e-15 N)
    assert data.sensordata[2] == pytest.approx(cfg.mass * 9.81, rel=1e-12)


def test_grasped_force_acts_on_the_tip_point_of_a_rotary_arm() -> None:
    cfg = env.GraspedObject(mass=0.7, damping=2.0, stiffness=80.0)
    model, data, rt = _grasped(cfg, arm="planar_2dof")
    q0 = np.array([math.radians(45), math.radians(-90)])
    data.qpos[:] = q0
    rt.reset(model, data)
    tool = model.body("slave/tool").id
    p0 = data.xpos[tool].copy()
    data.qpos[:] = q0 + np.array([0.1, -0.2])
    data.qvel[:] = [0.5, 1.0]
    mujoco.mj_step1(model, data)  # kinematics, velocities and M of this state
    rt.apply(data)
    jac = np.zeros((3, model.nv))
    mujoco.mj_jacBody(model, data, jac, None, tool)  # tool origin = object COM
    p, v = data.xpos[tool], jac @ data.qvel
    expected = -cfg.damping * v - cfg.stiffness * (p - p0)
    expected[2] = 0.0  # in the plane only
    body = model.body("env/grasped_object").id
    np.testing.assert_allclose(data.xfrc_applied[body, :3], expected, atol=1e-12)
    # dynamics: M qacc = J^T F - C qd, and M contains m_w J^T J (point mass at the tip)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    model0, data0 = arm_world(None, "planar_2dof")
    data0.qpos[:] = data.qpos
    mujoco.mj_forward(model0, data0)
    mass0 = np.zeros_like(mass)
    mujoco.mj_fullM(model0, data0, mass0)
    np.testing.assert_allclose(mass - mass0, cfg.mass * jac[:2].T @ jac[:2], atol=1e-12)


def test_runtime_is_none_without_python_side_and_checks_names() -> None:
    model, _ = arm_world(env.ElasticWall())
    assert (
        env.build_environment_runtime(env.ElasticWall(), model, tool_body_name="slave/tool") is None
    )
    assert env.build_environment_runtime(None, model, tool_body_name="slave/tool") is None
    with pytest.raises(ModelError, match="grasped_object"):
        env.build_environment_runtime(env.GraspedObject(), model, tool_body_name="slave/tool")
    model, _ = arm_world(env.GraspedObject())
    with pytest.raises(ModelError, match="not welded"):
        env.build_environment_runtime(env.GraspedObject(), model, tool_body_name="slave/carriage")


# ------------------------------------------------------------------------------------------
# Peg in hole
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("x", "expected_y"),
    [
        (0.0, 0.45),  # on the wall: the disk's front stops at the surface
        (-0.3, 0.50),  # centred on the hole: it slides to the bottom, 0.05 m deep
        # 2 mm off centre the disk hangs on the hole's right corner (x = -0.263): its centre
        # stops where the corner is r away, sqrt(r^2 - (r - e)^2) below the surface
        (-0.298, None),
    ],
)
def test_peg_disk_meets_the_wall_the_hole_and_its_corner(x, expected_y) -> None:
    cfg = env.PegInHole()
    r = 0.037  # the 74 mm aluminium disk of Imaida Sec. 5.1
    model, data = probe_world(
        cfg,
        start=(x, 0.3, 0.0),
        axis=(0.0, 1.0, 0.0),
        damping=20.0,
        geom=(mujoco.mjtGeom.mjGEOM_CYLINDER, [r, 0.005, 0.0]),
    )
    settle(model, data, 5.0, 1.5)
    centre = 0.3 + data.qpos[0]
    if expected_y is None:
        dx = cfg.hole_x + cfg.opening / 2 - x  # corner to disk centre, 35.25 mm < r
        expected_centre = cfg.surface_y - math.sqrt(r**2 - dx**2)
    else:
        expected_centre = expected_y - r
    # contact penetration plus convex-collision tolerance: measured <= 2 um; bound 50 um
    assert centre == pytest.approx(expected_centre, abs=5e-5)


def test_peg_in_hole_boxes_leave_a_74mm_gap_at_minus_0_3() -> None:
    cfg = env.PegInHole()
    boxes = env.peg_in_hole_boxes(cfg)
    (half_l, centre_l), (half_r, centre_r) = boxes["wall_left"], boxes["wall_right"]
    left_edge, right_edge = centre_l[0] + half_l[0], centre_r[0] - half_r[0]
    # opening = the paper's 74 mm plus the 0.5 mm clearance; exact to rounding (1e-15 m)
    assert right_edge - left_edge == pytest.approx(0.074 + cfg.clearance, abs=1e-15)
    assert cfg.clearance == 0.0005
    assert (left_edge + right_edge) / 2 == pytest.approx(-0.3, abs=1e-15)
    half_b, centre_b = boxes["hole_bottom"]
    assert centre_b[1] - half_b[1] - 0.45 == pytest.approx(0.05, abs=1e-15)  # depth >= 30 mm
    assert centre_l[1] - half_l[1] == pytest.approx(0.45, abs=1e-15)  # the surface


# ------------------------------------------------------------------------------------------
# Attaching into an assembled world
# ------------------------------------------------------------------------------------------

ARM_FOR = {
    "rubber_wall": "planar_2dof",
    "elastic_cord": "planar_kyoto",
    "peg_in_hole": "planar_kyoto",
}


@pytest.mark.parametrize("kind", KINDS)
def test_attach_with_prefix_compiles_reloads_and_steps(kind, mj_warnings) -> None:
    cfg = ADAPTER.validate_python({"kind": kind})
    arm = ARM_FOR.get(kind, "linear_1dof")
    lock = (
        ("elbow", "wrist")
        if kind == "elastic_cord"
        else ("wrist",)
        if arm == "planar_kyoto"
        else ()
    )
    world = _new_world()
    mount = world.worldbody.add_frame(name="slave/mount", pos=[0.0, 2.5, 0.0])
    spec, _ = load_arm_spec(arm, lock=lock)
    world.attach(spec, prefix="slave/", frame=mount)
    tip = world.site("slave/tip")
    tool = tip.parent.add_body(name="slave/tool", pos=tip.pos)
    env.attach_environment(world, cfg, mount=mount, tool_body=tool, prefix="slave/env/")
    model = world.compile()
    names = [
        mujoco.mj_id2name(model, t, i)
        for t, n in (
            (OBJ.mjOBJ_BODY, model.nbody),
            (OBJ.mjOBJ_GEOM, model.ngeom),
            (OBJ.mjOBJ_SITE, model.nsite),
            (OBJ.mjOBJ_JOINT, model.njnt),
            (OBJ.mjOBJ_TENDON, model.ntendon),
        )
        for i in range(1 if t == OBJ.mjOBJ_BODY else 0, n)
    ]
    assert all(names), "an element of the assembled world is unnamed"
    # every element of the file arrived under the prefix (the cord's stand-in tool excepted:
    # the cord ends on the real tool body instead), plus the mount marker
    file_model = mujoco.MjModel.from_xml_path(str(environment_file(kind)))
    stub = {"tool_stub", "stub_slide", "stub_visual"}
    expected = {
        f"slave/env/{mujoco.mj_id2name(file_model, t, i)}"
        for t, n in (
            (OBJ.mjOBJ_BODY, file_model.nbody),
            (OBJ.mjOBJ_GEOM, file_model.ngeom),
            (OBJ.mjOBJ_SITE, file_model.nsite),
            (OBJ.mjOBJ_JOINT, file_model.njnt),
            (OBJ.mjOBJ_TENDON, file_model.ntendon),
        )
        for i in range(1 if t == OBJ.mjOBJ_BODY else 0, n)
        if mujoco.mj_id2name(file_model, t, i) not in stub
    } | {"slave/env/base"}
    assert {n for n in names if n.startswith("slave/env/")} == expected
    # round trip through XML (DESIGN.md: clashing prefixes would not reload)
    reloaded = mujoco.MjModel.from_xml_string(world.to_xml())
    assert (reloaded.nbody, reloaded.ngeom, reloaded.ntendon) == (
        model.nbody,
        model.ngeom,
        model.ntendon,
    )
    data = mujoco.MjData(model)
    runtime = env.build_environment_runtime(
        cfg, model, prefix="slave/env/", tool_body_name="slave/tool"
    )
    if runtime is not None:
        runtime.reset(model, data)
    for _ in range(500):
        mujoco.mj_step1(model, data)
        if runtime is not None:
            runtime.apply(data)
        mujoco.mj_step2(model, data)
    assert warning_counts(data) == {}
    assert mj_warnings == []  # no attach conflicts (options matched to the world)


def test_all_kinds_in_one_world_do_not_clash(mj_warnings) -> None:
    world = _new_world(0.0005)  # a timestep unlike the files' (their <option> must not leak)
    mount = world.worldbody.add_frame(name="mount")
    spec, _ = load_arm_spec("linear_1dof")
    spec.option.timestep = 0.0005
    world.attach(spec, prefix="slave/", frame=mount)
    tip = world.site("slave/tip")
    tool = tip.parent.add_body(name="slave/tool", pos=tip.pos)
    for kind in KINDS:
        env.attach_environment(
            world,
            ADAPTER.validate_python({"kind": kind}),
            mount=mount,
            tool_body=tool,
            prefix=f"{kind}/",
        )
    model = world.compile()
    assert model.opt.timestep == 0.0005
    for kind in KINDS:
        assert mujoco.mj_name2id(model, OBJ.mjOBJ_SITE, f"{kind}/base") >= 0
    assert mj_warnings == []


def test_the_union_the_dispatch_and_the_lists_are_the_registry() -> None:
    """One module per kind registers config, build and runtime: the scenario's union, the
    initial-state check's kinds without a surface and the surface builders are read from it."""
    import typing

    from teleop_sim.engine.initial_state import NO_SURFACE

    kinds = env.registry.kinds()
    union = typing.get_args(typing.get_args(env.EnvironmentConfig)[0])
    assert set(union) == {k.config for k in kinds.values()}
    assert set(NO_SURFACE) == {"grasped_object", "elastic_cord"}
    assert set(NO_SURFACE) == {k for k, e in kinds.items() if not e.surface}
    assert set(env._SURFACE_BUILDERS) == {k for k, e in kinds.items() if e.surface}
    assert {k for k, e in kinds.items() if e.runtime} == {"grasped_object"}
    for kind, entry in kinds.items():  # each kind lives in its own module, named after it
        assert entry.config.__module__ == f"teleop_sim.core.environments.{kind}"
