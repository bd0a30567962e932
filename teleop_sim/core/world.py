"""Site assembly: one MuJoCo world holding the master site and the slave site.

The master site is the master arm plus the operator's hand; the slave site is the slave arm plus
its tool plus the environment. Both live in one ``MjModel`` (one ``mj_step`` a tick, one viewer
scene) but never touch: the slave's base sits ``SLAVE_OFFSET`` away from the master's, arm geoms
collide only with environment geoms (see :mod:`teleop_sim.core.arms`), and the environment is
attached
to the slave's base frame only.

Layout of the composed model (names are prefixed):

- ``master/...`` the master arm; body ``master/hand`` welded at the master ``tip`` site, its mass
  the operator's hand mass (Imaida eq. 3, m_op); sensor ``master/hand_force`` (force the master
  exerts on the hand, site frame) and ``master/tip_vel`` (tip linear velocity, world frame).
- ``slave/...`` the slave arm; body ``slave/tool`` welded at the slave ``tip`` site carrying
  a collision sphere (``TOOL_RADIUS``), or the arm's ``tool`` (``models/tools``); sensor
  ``slave/tool_force`` (force the slave exerts on the tool and everything attached to it,
  i.e. on the environment: f_s of Imaida eq. 2) and ``slave/tip_vel``.
- ``env/...`` the environment (:mod:`teleop_sim.core.environments`), in the slave's base frame.

Joints, dofs and actuators of each arm are contiguous (master first), so a side's state is a
slice ``d.qpos[a:b]`` — a numpy view that stays valid for the whole run.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from teleop_sim.core.arms import ArmInfo, load_arm_spec
from teleop_sim.core.errors import ModelError

#: Position of the slave arm's base in the world (m). Far enough that the largest arm (0.7 m
#: reach) and its environment never reach the master site.
SLAVE_OFFSET = np.array([0.0, 2.5, 0.0])

#: m, collision sphere of the default tool. Chosen: a fingertip-sized probe that protrudes past
#: the arms' link capsules (planar_2dof's are 0.015 m), so contacts land on the tool and its
#: force sensor measures them.
TOOL_RADIUS = 0.02


@dataclass(frozen=True)
class SiteBuild:
    """What to build for one side: arm name, parameter overrides, locked joints, initial state."""

    arm: str
    params: Mapping[str, float] = field(default_factory=dict)
    lock: Sequence[str] = ()
    q0: Sequence[float] | None = None
    qd0: Sequence[float] | None = None
    tool: str | None = None


class ArmView:
    """Named view of one arm inside the composed world.

    ``q``, ``qd``, ``qdd`` and ``ctrl`` are numpy views into ``MjData`` (no copies, always current):
    after ``mj_step1`` they hold tick k's state; ``qdd`` holds the acceleration of the last
    physics step. Tip quantities are in the arm's **base frame** (the world frame shifted by the
    base position; bases are never rotated), planar (x, y) components.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, prefix: str, info: ArmInfo,
                 base: np.ndarray, sensor_site: str, force_sensor: str, body: str) -> None:
        self.prefix = prefix
        self.info = info
        self.model = model
        self.data = data
        self.base = np.asarray(base, dtype=float)
        jids = [model.joint(prefix + j).id for j in info.joints]
        qadr = [int(model.jnt_qposadr[j]) for j in jids]
        vadr = [int(model.jnt_dofadr[j]) for j in jids]
        aids = [model.actuator(prefix + j + "_motor").id for j in info.joints]
        for seq, what in ((qadr, "qpos"), (vadr, "dof"), (aids, "actuator")):
            if seq != list(range(seq[0], seq[0] + len(seq))):
                raise ModelError(f"{prefix}: {what} addresses {seq} are not contiguous")
        self.n = len(jids)
        self.qpos_slice = slice(qadr[0], qadr[0] + self.n)
        self.dof_slice = slice(vadr[0], vadr[0] + self.n)
        self.ctrl_slice = slice(aids[0], aids[0] + self.n)
        self.joint_types = [int(model.jnt_type[j]) for j in jids]
        self.q = data.qpos[self.qpos_slice]
        self.qd = data.qvel[self.dof_slice]
        self.qdd = data.qacc[self.dof_slice]
        self.ctrl = data.ctrl[self.ctrl_slice]
        self.tip_site = model.site(prefix + info.tip_site).id
        self.sensor_site = model.site(sensor_site).id
        self.body = model.body(body).id
        fs = model.sensor(force_sensor)
        self.force_adr = int(model.sensor_adr[fs.id])
        vs = model.sensor(prefix + "tip_vel")
        self.vel_adr = int(model.sensor_adr[vs.id])
        joints = [prefix + j for j in info.joints]
        self.rec_q = sensor_slice(model, [f"rec/q/{j}" for j in joints])
        self.rec_qd = sensor_slice(model, [f"rec/qd/{j}" for j in joints])
        self.rec_tau = sensor_slice(model, [f"rec/tau/{j}_motor" for j in joints])
        self.rec_tip = sensor_slice(model, [f"rec/tip/{prefix}"])
        self.rec_quat = sensor_slice(model, [f"rec/quat/{sensor_site}"])
        # per joint: (world anchor slice, world axis slice, is a hinge)
        self.rec_joint_frames = [
            (sensor_slice(model, [f"rec/janchor/{j}"]), sensor_slice(model, [f"rec/jaxis/{j}"]),
             model.jnt_type[model.joint(j).id] == mujoco.mjtJoint.mjJNT_HINGE)
            for j in joints
        ]
        self._jac = np.zeros((3, model.nv))
        self._jac_local = np.zeros((3, self.n))
        # The interaction force in world axes is the linear part of cfrc_int of the sensor's
        # body (MuJoCo's force sensor is that force rotated into the site frame); a view of it
        # costs nothing per tick, where rotating the sensor reading back would cost a matrix
        # product per read.
        sensor_body = int(model.site_bodyid[self.sensor_site])
        self._force_world = data.cfrc_int[sensor_body, 3:6]

    # --- tip kinematics (valid after mj_step1 / mj_forward of the current state) -------------
    def tip_position(self) -> np.ndarray:
        """Tip position (3,) in the base frame, m."""
        return self.data.site_xpos[self.tip_site] - self.base

    def tip_velocity(self) -> np.ndarray:
        """Tip linear velocity (3,) in world (= base) orientation, m/s (from the tip_vel sensor)."""
        return self.data.sensordata[self.vel_adr:self.vel_adr + 3].copy()

    def tip_jacobian(self) -> np.ndarray:
        """Linear tip Jacobian (3, n) with respect to this arm's joints."""
        mujoco.mj_jacSite(self.model, self.data, self._jac, None, self.tip_site)
        self._jac_local[:] = self._jac[:, self.dof_slice]
        return self._jac_local

    # --- interaction force (valid after mj_step2: computed in the acceleration stage) --------
    def force_world(self) -> np.ndarray:
        """Force (3,) the arm exerts on its hand/tool body, world frame, N.

        A view of ``MjData.cfrc_int[body, 3:6]``: the linear part of the body's interaction
        force with its parent (the arm's last link), which MuJoCo's force sensor on the body's
        site reads rotated into the site frame (equal to rotating that reading back to ~1e-15 N;
        tested). MuJoCo computes it in the acceleration stage (``mj_rnePostConstraint``, run
        because the world has force sensors), so after ``mj_step1`` it still holds the last
        physics step's force, like the sensor. Valid for the whole run (MjData never moves).
        """
        return self._force_world

    def force_buffer(self) -> np.ndarray:
        """The (3,) array :meth:`force_world` returns (for views that follow it)."""
        return self._force_world

    def generalized(self, force_world: np.ndarray) -> np.ndarray:
        """Map a world force at the tip to joint space: J^T f, (n,)."""
        return self.tip_jacobian().T @ force_world

    def task_to_body_force(self, tau: np.ndarray) -> np.ndarray:
        """World force F (3,) at the tip whose generalized force J^T F equals ``tau`` (n,).

        F = J (J^T J)^-1 tau: the minimum-norm force producing the joint torques, used to apply a
        joint-space operator force through the hand body so the hand's force sensor sees it.
        """
        jac = self.tip_jacobian()
        gram = jac.T @ jac
        return jac @ np.linalg.solve(gram, tau)


@dataclass
class World:
    """The compiled world and its named views."""

    model: mujoco.MjModel
    data: mujoco.MjData
    spec: mujoco.MjSpec
    master: ArmView
    slave: ArmView
    master_info: ArmInfo
    slave_info: ArmInfo
    master_spec: mujoco.MjSpec = field(repr=False)
    slave_spec: mujoco.MjSpec = field(repr=False)
    environment: object | None = None

    def reset(self, master: SiteBuild, slave: SiteBuild) -> None:
        """Reset MjData to the initial state given by ``q0``/``qd0`` (zeros by default)."""
        mujoco.mj_resetData(self.model, self.data)
        for view, build in ((self.master, master), (self.slave, slave)):
            for arr, values, what in ((view.q, build.q0, "q0"), (view.qd, build.qd0, "qd0")):
                if values is None:
                    continue
                if len(values) != view.n:
                    raise ModelError(
                        f"{view.prefix}{what}: found {len(values)} values, expected {view.n} "
                        f"(joints {', '.join(view.info.joints)})"
                    )
                arr[:] = values
        if self.environment is not None:
            self.environment.reset(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)


def _add_hand_or_tool(spec: mujoco.MjSpec, prefix: str, name: str, mass: float,
                      collision: bool, info: ArmInfo) -> tuple[str, str, mujoco.MjsBody]:
    """Weld a body at the arm's tip site; put a force sensor and a tip velocity sensor on it.

    When the arm carries a tool (:func:`teleop_sim.core.arms.load_arm_spec` ``tool=``), the tool's
    root body is the sensing body instead: the sensor sits on its ``mount`` site and measures
    everything acting on the tool (contact, held objects) plus the tool's own inertia.
    """
    tip = spec.site(prefix + "tip")
    if tip is None:
        raise ModelError(f"arm under '{prefix}' has no site 'tip'")
    sensor_name = prefix + name + "_force"
    spec.add_sensor(name=prefix + "tip_vel", type=mujoco.mjtSensor.mjSENS_FRAMELINVEL,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=prefix + "tip")
    if info.tool_body is not None:
        from teleop_sim.core.arms import TOOL_PREFIX

        body = spec.body(prefix + info.tool_body)
        site_name = prefix + TOOL_PREFIX + "mount"
        if body is None or spec.site(site_name) is None:
            raise ModelError(f"tool '{info.tool}' needs a root body and a site 'mount'")
        spec.add_sensor(name=sensor_name, type=mujoco.mjtSensor.mjSENS_FORCE,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site_name)
        return site_name, sensor_name, body
    parent = tip.parent
    body = parent.add_body(name=prefix + name, pos=tip.pos, quat=tip.quat)
    # An explicit inertial at the body origin in every case: MjsBody's unset ipos compiles to
    # its pos, and xfrc_applied acts at the COM, so the operator's (or environment's) force
    # would act past the tip and add an unmeasured moment on rotary arms.
    body.mass = max(mass, 0.0)
    body.inertia = [1e-6, 1e-6, 1e-6] if mass > 0 else [0.0, 0.0, 0.0]
    body.ipos = [0.0, 0.0, 0.0]
    body.explicitinertial = True
    site_name = prefix + name + "_site"
    body.add_site(name=site_name, size=[0.004, 0, 0])
    if collision:
        body.add_geom(name=prefix + name + "_collision", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                      size=[TOOL_RADIUS, 0, 0], contype=1, conaffinity=0, group=3,
                      density=0, rgba=[0.9, 0.6, 0.1, 1])
    spec.add_sensor(name=sensor_name, type=mujoco.mjtSensor.mjSENS_FORCE,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site_name)
    return site_name, sensor_name, body


def _add_record_sensors(spec: mujoco.MjSpec, sensor_sites: list[str]) -> None:
    """Sensors that make ``d.sensordata`` a complete per-tick record (one copy a tick).

    ``rec/q/<joint>``, ``rec/qd/<joint>`` (position/velocity stage: computed in ``mj_step1`` at
    the tick's state), ``rec/tau/<actuator>`` (acceleration stage), ``rec/tip/<side>`` (tip
    position, world), ``rec/quat/<site>`` (orientation of the force-sensor sites, to rotate
    their site-frame forces to the world after the run) and, on a site ``rec/joint/<joint>``
    added on each joint (z axis along the joint axis), ``rec/janchor/<joint>`` and
    ``rec/jaxis/<joint>`` (the joint's anchor and axis in the world, for Jᵀf after the run).
    """
    joints = [j for j in spec.joints
              if j.type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)]
    for kind, stype in (("q", mujoco.mjtSensor.mjSENS_JOINTPOS),
                        ("qd", mujoco.mjtSensor.mjSENS_JOINTVEL)):
        for joint in joints:  # all q first, then all q̇: each arm's block is contiguous
            spec.add_sensor(name=f"rec/{kind}/{joint.name}", type=stype,
                            objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=joint.name)
    for act in spec.actuators:
        spec.add_sensor(name=f"rec/tau/{act.name}", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                        objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=act.name)
    for side in ("master/", "slave/"):
        if spec.site(side + "tip") is None:
            continue  # a site compiled alone (teleop_sim.engine.site): its own arm only
        spec.add_sensor(name=f"rec/tip/{side}", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=side + "tip")
    for site in sensor_sites:
        spec.add_sensor(name=f"rec/quat/{site}", type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site)
    # each joint's anchor and axis in the world: a site on the joint (its z axis along the
    # joint axis) read by framepos / framezaxis gives Jᵀf for every recorded tick after the run,
    # vectorized and with no rotation to undo (teleop_sim.engine.result._generalized)
    for joint in joints:
        axis = np.asarray(joint.axis, dtype=float)
        quat = np.zeros(4)
        mujoco.mju_quatZ2Vec(quat, axis / np.linalg.norm(axis))
        joint.parent.add_site(name=f"rec/joint/{joint.name}", pos=joint.pos, quat=quat)
    for kind, stype in (("janchor", mujoco.mjtSensor.mjSENS_FRAMEPOS),
                        ("jaxis", mujoco.mjtSensor.mjSENS_FRAMEZAXIS)):
        for joint in joints:
            spec.add_sensor(name=f"rec/{kind}/{joint.name}", type=stype,
                            objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"rec/joint/{joint.name}")


def sensor_slice(model: mujoco.MjModel, names: list[str]) -> slice:
    """Contiguous ``sensordata`` slice covering the named sensors (in order)."""
    adrs = [int(model.sensor_adr[model.sensor(n).id]) for n in names]
    dims = [int(model.sensor_dim[model.sensor(n).id]) for n in names]
    for a, b, da in zip(adrs, adrs[1:], dims, strict=False):
        if b != a + da:
            raise ModelError(f"sensors {names} are not contiguous in sensordata")
    return slice(adrs[0], adrs[-1] + dims[-1])


def build_world(master: SiteBuild, slave: SiteBuild, *, timestep: float,
                hand_mass: float = 0.0, environment: object | None = None) -> World:
    """Compose and compile the two-site world.

    ``hand_mass`` (kg) is the operator hand's mass welded at the master tip; ``environment`` is an
    environment config (:mod:`teleop_sim.core.environments`) attached in the slave's base frame.
    Raises :class:`ModelError` for unknown arms, joints, parameters or a model that does not
    compile.
    """
    world = mujoco.MjSpec()
    world.modelname = "teleop_world"
    world.option.timestep = timestep
    world.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    world.copy_during_attach = True
    specs = {}
    infos = {}
    for prefix, build, pos in (("master/", master, np.zeros(3)), ("slave/", slave, SLAVE_OFFSET)):
        arm_spec, info = load_arm_spec(build.arm, build.params, build.lock, tool=build.tool)
        arm_spec.option.timestep = timestep
        arm_spec.option.integrator = world.option.integrator
        frame = world.worldbody.add_frame(name=prefix + "mount", pos=pos)
        world.attach(arm_spec, prefix=prefix, frame=frame)
        specs[prefix] = arm_spec
        infos[prefix] = info
    m_site, m_sensor, hand_body = _add_hand_or_tool(world, "master/", "hand", hand_mass,
                                                    collision=False, info=infos["master/"])
    s_site, s_sensor, tool_body = _add_hand_or_tool(world, "slave/", "tool", 0.0,
                                                    collision=True, info=infos["slave/"])
    if environment is not None:
        from teleop_sim.core.environments import attach_environment

        mount = world.worldbody.add_frame(name="env/mount", pos=SLAVE_OFFSET)
        attach_environment(world, environment, mount=mount, tool_body=tool_body, prefix="env/",
                           arm_spec=specs["slave/"])
    _add_record_sensors(world, [m_site, s_site])
    try:
        model = world.compile()
    except ValueError as exc:  # MuJoCo reports compile errors as ValueError
        raise ModelError(f"the assembled world does not compile: {exc}") from exc
    data = mujoco.MjData(model)
    master_view = ArmView(model, data, "master/", infos["master/"], np.zeros(3), m_site,
                          m_sensor, hand_body.name)
    slave_view = ArmView(model, data, "slave/", infos["slave/"], SLAVE_OFFSET, s_site,
                         s_sensor, tool_body.name)
    env_runtime = None
    if environment is not None:
        from teleop_sim.core.environments import build_environment_runtime

        env_runtime = build_environment_runtime(environment, model, prefix="env/",
                                                tool_body_name=tool_body.name)
    w = World(model=model, data=data, spec=world, master=master_view, slave=slave_view,
              master_info=infos["master/"], slave_info=infos["slave/"],
              master_spec=specs["master/"], slave_spec=specs["slave/"],
              environment=env_runtime)
    w.reset(master, slave)
    return w
