"""``kind = "grasped_object"``: a mass-damper-spring held by the slave (Yokokohji eq. 3,
Imaida eq. 4). The only kind with a Python-side runtime (:class:`GraspedObjectRuntime`)."""

from __future__ import annotations

from typing import Literal

import mujoco
import numpy as np
from pydantic import Field

from teleop_sim.core.analysis.twoport import Impedance
from teleop_sim.core.config import ConfigModel
from teleop_sim.core.environments.base import Vec3, _element
from teleop_sim.core.environments.registry import register
from teleop_sim.core.errors import ModelError


class GraspedObject(ConfigModel):
    """Mass-damper-spring rigidly held by the slave: f_s = m_w ẍ + b_w ẋ + c_w (x - x0).

    Yokokohji & Yoshikawa eq. (3) (objects 1-3, Sec. IV), Imaida & Senda eq. (4) (Table 4: "mass
    hold" m_w = 1, "elastic wall" c_w = 100 with m_w = 0). Held both ways: it pulls back too.
    The mass is a point mass welded to the tool body at the tool point; the spring-damper is
    computed in Python each tick from the tool point's position and velocity and applied through
    ``data.xfrc_applied``. It acts in the slave base frame's xy-plane (for the linear_1dof rig
    that is along x; for rotary arms on the tip point in the plane), never along z.
    Defaults: Yokokohji object 2, the object of their Sec. VI-D simulation.
    """

    kind: Literal["grasped_object"] = "grasped_object"
    mass: float = Field(3.0, ge=0, description="object mass m_w [kg]")
    damping: float = Field(1.0, ge=0, description="object viscous coefficient b_w [N·s/m]")
    stiffness: float = Field(50.0, ge=0, description="object stiffness c_w [N/m]")
    natural_position: Vec3 | None = Field(
        None,
        description="spring rest point x0 in the slave base frame [m]; None: the tool point at "
        "reset (the papers' x_s = 0 at the start); only its x and y are used",
    )


def _attach_grasped(
    world: mujoco.MjSpec,
    child: mujoco.MjSpec,
    cfg: GraspedObject,
    *,
    mount: mujoco.MjsFrame,
    tool_body: mujoco.MjsBody,
    prefix: str,
) -> None:
    """Weld the object's body to the tool body (the mount is not used: it moves with the tool)."""
    del mount
    body = _element(child.body, "grasped_object", cfg.kind)
    body.explicitinertial = True
    body.mass = cfg.mass
    body.ipos = [0.0, 0.0, 0.0]  # xfrc_applied acts at the COM: keep it on the tool point
    body.inertia = [0.0, 0.0, 0.0]  # point mass, as in the papers' 1-DOF object model
    world.attach(child, prefix=prefix, frame=tool_body.add_frame())


class GraspedObjectRuntime:
    """Spring-damper of a grasped object: F = -b_w v - c_w (p - x0) on the tool point.

    Yokokohji & Yoshikawa eq. (3) / Imaida & Senda eq. (4) without the m_w ẍ term (that is the
    welded mass, integrated by MuJoCo). p, v are the tool point's position and velocity in the
    slave base frame's xy-plane; F is written, rotated to the world frame, into
    ``data.xfrc_applied`` of the object body (applied at its COM = the tool point; no torque).

    :meth:`apply` reads ``data.xipos`` and ``data.cvel`` (via ``mj_objectVelocity``), so the
    kinematics must be those of the current state: call it after ``mj_step1`` (then
    ``mj_step2``) or after ``mj_forward``. With ``mj_step1 -> apply -> mj_step2`` a 1-DOF rig is
    exactly the semi-implicit Euler discretisation of (m_s + m_w) ẍ = τ - b_w ẋ - c_w (x - x0).
    """

    def __init__(self, config: GraspedObject, body_id: int, base_site_id: int) -> None:
        self.config = config
        self.body_id = body_id
        self.base_site_id = base_site_id
        self._b = float(config.damping)
        self._c = float(config.stiffness)
        self._vel = np.zeros(6)
        self._objvel = mujoco.mj_objectVelocity
        self._objtype = int(mujoco.mjtObj.mjOBJ_BODY)
        self._model: mujoco.MjModel | None = None
        self._xipos: np.ndarray | None = None
        self._xfrc: np.ndarray | None = None
        # base x and y axes in world coordinates (columns 0, 1 of the base's rotation matrix)
        self._ex = (1.0, 0.0, 0.0)
        self._ey = (0.0, 1.0, 0.0)
        # (base x, y of the tool point) - x0 = ex . p + cx, ey . p + cy
        self._cx = 0.0
        self._cy = 0.0
        self.x0 = (0.0, 0.0)
        self.force_local = [0.0, 0.0]  # last applied force in the base xy-plane [N]

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Bind to ``data``, read the base frame and the rest point (from the current qpos)."""
        mujoco.mj_kinematics(model, data)
        self._model = model
        self._xipos = data.xipos[self.body_id]
        self._xfrc = data.xfrc_applied[self.body_id]
        self._xfrc[:] = 0.0
        o = data.site_xpos[self.base_site_id].tolist()
        r = data.site_xmat[self.base_site_id].tolist()  # row-major world-from-base
        self._ex, self._ey = (r[0], r[3], r[6]), (r[1], r[4], r[7])
        ox = -(r[0] * o[0] + r[3] * o[1] + r[6] * o[2])
        oy = -(r[1] * o[0] + r[4] * o[1] + r[7] * o[2])
        if self.config.natural_position is None:
            p = self._xipos.tolist()
            ex, ey = self._ex, self._ey
            self.x0 = (
                ex[0] * p[0] + ex[1] * p[1] + ex[2] * p[2] + ox,
                ey[0] * p[0] + ey[1] * p[1] + ey[2] * p[2] + oy,
            )
        else:
            self.x0 = (self.config.natural_position[0], self.config.natural_position[1])
        self._cx, self._cy = ox - self.x0[0], oy - self.x0[1]
        self.force_local[0] = 0.0
        self.force_local[1] = 0.0

    def apply(self, data: mujoco.MjData) -> None:
        """Write F = -b_w v - c_w (p - x0) (base xy-plane, rotated to world) into xfrc_applied.

        Python floats only (numpy scalar arithmetic is slower); ~1.5 us a call.
        """
        f = self._xfrc
        if f is None:
            raise ModelError("GraspedObjectRuntime.apply() called before reset()")
        self._objvel(self._model, data, self._objtype, self.body_id, self._vel, 0)
        px, py, pz = self._xipos.tolist()
        _, _, _, vx, vy, vz = self._vel.tolist()  # world-oriented linear velocity at the COM
        ax, ay, az = self._ex
        bx, by, bz = self._ey
        b, c = self._b, self._c
        fx = -b * (ax * vx + ay * vy + az * vz) - c * (ax * px + ay * py + az * pz + self._cx)
        fy = -b * (bx * vx + by * vy + bz * vz) - c * (bx * px + by * py + bz * pz + self._cy)
        self.force_local[0] = fx
        self.force_local[1] = fy
        f[0] = ax * fx + bx * fy
        f[1] = ay * fx + by * fy
        f[2] = az * fx + bz * fy


def build_grasped_runtime(
    config: GraspedObject,
    model: mujoco.MjModel,
    *,
    prefix: str = "env/",
    tool_body_name: str,
) -> GraspedObjectRuntime:
    """The spring-damper runtime of ``config`` in the compiled ``model``. Raises
    :class:`ModelError` when the model was not built by ``attach_environment`` with the same
    prefix and tool body.
    """
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{prefix}grasped_object")
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{prefix}base")
    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tool_body_name)
    if body < 0 or base < 0:
        raise ModelError(
            f"model has no body '{prefix}grasped_object' or site '{prefix}base'; expected an "
            f"environment attached with prefix '{prefix}'"
        )
    if tool < 0 or model.body_parentid[body] != tool:
        raise ModelError(f"'{prefix}grasped_object' is not welded to tool body '{tool_body_name}'")
    return GraspedObjectRuntime(config, body, base)


# Paper presets of the grasped object (name -> parameters), for scenarios and tests.
PAPER_OBJECTS: dict[str, GraspedObject] = {
    "yokokohji_object1": GraspedObject(mass=0.5, damping=0.1, stiffness=1.0),
    "yokokohji_object2": GraspedObject(mass=3.0, damping=1.0, stiffness=50.0),
    "yokokohji_object3": GraspedObject(mass=1.0e4, damping=2.0e4, stiffness=4.0e4),
    "imaida_mass_hold": GraspedObject(mass=1.0, damping=0.0, stiffness=0.0),
    "imaida_elastic_wall": GraspedObject(mass=0.0, damping=0.0, stiffness=100.0),
    "imaida_rigid_wall": GraspedObject(mass=0.0, damping=0.0, stiffness=1.0e4),
}


register(GraspedObject, attach=_attach_grasped, runtime=build_grasped_runtime,
         surface=False,
         linear=lambda c, dt: (Impedance(c.mass, c.damping, c.stiffness),
                           f"grasped object m_w s + b_w + c_w/s ({c.mass:g}, {c.damping:g}, "
                           f"{c.stiffness:g})"))
