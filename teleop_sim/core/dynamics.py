"""Model-based terms of one arm (Pinocchio): M(q), C(q, q̇), g(q), tip kinematics.

The rigid-body model of an arm is built from the arm's own spec as returned by
:func:`teleop_sim.core.arms.load_arm_spec` (after locking, tool and parameter overrides), never
from a
composed site scene. The dynamics are in the standard form (e.g. Do & Namerikawa eq. (1),
Yokokohji & Yoshikawa eq. (1) for n = 1)::

    M(q) q̈ + C(q, q̇) q̇ + g(q) = τ + Jᵀ(q) f_ext          (shapes: q, q̇, τ (n,); M, C (n, n))

Joint damping, frictionloss and stiffness are *not* in these terms: MuJoCo applies them as passive
or constraint forces, and MuJoCo's ``qfrc_bias`` is exactly ``C q̇ + g``. Their values are exposed
(:attr:`ArmDynamics.damping`, :attr:`ArmDynamics.frictionloss`) for controllers that compensate
them (e.g. Delgado et al.'s dead-zone pre-compensation, eq. (22)).

How the Pinocchio model is made: the spec is compiled by MuJoCo and the kinematic tree below the
root body ``base`` is copied into a ``pin.Model`` joint by joint, with MuJoCo's compiled numbers
(body offsets, axes, inertias in their principal frames, armature). This replaces
``pin.buildModelFromMJCF(spec.to_xml())``: ``MjSpec.to_xml()`` writes numbers with 6 significant
digits (a mass of 1/3 comes back as 0.333333), and writes a welded tool as a ``<frame>``, which
the Pinocchio MJCF parser drops. Copying the compiled model keeps the two engines equal to
rounding (~1e-15). Pinocchio's world frame is the arm's ``base`` frame: positions, Jacobians and
gravity are expressed in it; a site assembly that mounts the arm elsewhere applies the mount
transform itself.

Cost: each query is one or two Pinocchio calls on preallocated ``pin.Data``: 0.6-1.4 µs per
call measured on ``planar_2dof``. Each returns a fresh array that the caller may keep. Arguments
are float64 numpy arrays of shape (n,) (a contiguous view such as ``data.qpos[a:b]`` is fine).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np
import pinocchio as pin

from teleop_sim.core.arms import ArmInfo, load_arm_spec
from teleop_sim.core.errors import ModelError

ROOT_BODY = "base"
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_AXIS_JOINTS = {
    mujoco.mjtJoint.mjJNT_HINGE: (pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ),
    mujoco.mjtJoint.mjJNT_SLIDE: (pin.JointModelPX, pin.JointModelPY, pin.JointModelPZ),
}
_UNALIGNED_JOINTS = {
    mujoco.mjtJoint.mjJNT_HINGE: pin.JointModelRevoluteUnaligned,
    mujoco.mjtJoint.mjJNT_SLIDE: pin.JointModelPrismaticUnaligned,
}


def _se3(pos: np.ndarray, quat: np.ndarray) -> pin.SE3:
    """Pose from a MuJoCo position and (w, x, y, z) quaternion."""
    rot = np.empty(9)
    mujoco.mju_quat2Mat(rot, np.asarray(quat, dtype=float))
    return pin.SE3(rot.reshape(3, 3), np.array(pos, dtype=float))


def _joint_model(mj: mujoco.MjModel, jnt: int) -> pin.JointModel:
    jtype = mujoco.mjtJoint(int(mj.jnt_type[jnt]))
    if jtype not in _AXIS_JOINTS:
        raise ModelError(
            f"joint '{mj.joint(jnt).name}' is a {jtype.name}; the dynamics support hinge and "
            "slide joints only"
        )
    axis = np.array(mj.jnt_axis[jnt], dtype=float)
    for i in range(3):
        if axis[i] == 1.0 and axis[(i + 1) % 3] == 0.0 and axis[(i + 2) % 3] == 0.0:
            return _AXIS_JOINTS[jtype][i]()
    return _UNALIGNED_JOINTS[jtype](axis)


def build_pinocchio_model(
    mj: mujoco.MjModel,
    root_body: str = ROOT_BODY,
    gravity: Sequence[float] | None = None,
) -> pin.Model:
    """Copy the kinematic tree below ``root_body`` of a compiled MuJoCo model into Pinocchio.

    MuJoCo poses a body as ``X = X_parent · X_offset · Π_k T(p_k) R(a_k, q_k) T(-p_k)`` (hinge
    k about axis a_k through anchor p_k, both in the body frame; a slide is ``T(a_k q_k)``), so
    each MuJoCo joint becomes one Pinocchio joint placed at ``T(p_k)``, and the body (inertia,
    sites, child bodies) hangs ``T(-p_k)`` below its last joint. Jointless child bodies (a welded
    tool) add their inertia to the parent's joint. Sites and bodies become frames of the same
    name. ``gravity`` (m/s², (3,), world frame) defaults to ``mj.opt.gravity``; it is rotated into
    the root body's frame. Joint reference positions must be 0 (``qpos0``), the arm convention.
    """
    root = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, root_body)
    if root < 0:
        raise ModelError(f"model has no root body '{root_body}' (arm convention)")
    data = mujoco.MjData(mj)
    mujoco.mj_kinematics(mj, data)
    g_world = np.array(mj.opt.gravity if gravity is None else gravity, dtype=float)
    if g_world.shape != (3,):
        raise ModelError(f"gravity = {gravity!r}; expected 3 numbers (m/s^2)")
    if mj.body_jntnum[root] != 0:
        raise ModelError(f"root body '{root_body}' has a joint; expected a fixed base")
    root_rot = data.xmat[root].reshape(3, 3)

    model = pin.Model()
    model.name = root_body
    model.gravity = pin.Motion(root_rot.T @ g_world, np.zeros(3))
    # body id -> (pinocchio joint id, placement of the body frame in that joint's frame)
    attach: dict[int, tuple[int, pin.SE3]] = {root: (0, pin.SE3.Identity())}
    armature: list[float] = []
    damping: list[float] = []
    friction: list[float] = []
    for body in range(root + 1, mj.nbody):
        parent = int(mj.body_parentid[body])
        if parent not in attach:
            continue  # another tree of worldbody (not part of this arm)
        jid, parent_in_joint = attach[parent]
        placement = parent_in_joint * _se3(mj.body_pos[body], mj.body_quat[body])
        name = mj.body(body).name
        for jnt in range(mj.body_jntadr[body], mj.body_jntadr[body] + mj.body_jntnum[body]):
            jname = mj.joint(jnt).name
            jmodel = _joint_model(mj, jnt)
            qadr = int(mj.jnt_qposadr[jnt])
            if mj.qpos0[qadr] != 0.0:
                raise ModelError(
                    f"joint '{jname}' has reference position {mj.qpos0[qadr]}; expected 0"
                )
            anchor = pin.SE3(np.eye(3), np.array(mj.jnt_pos[jnt], dtype=float))
            jid = model.addJoint(jid, jmodel, placement * anchor, jname)
            if model.idx_qs[jid] != qadr or model.idx_vs[jid] != mj.jnt_dofadr[jnt]:
                raise ModelError(f"joint '{jname}': MuJoCo and Pinocchio joint order differ")
            dof = int(mj.jnt_dofadr[jnt])
            armature.append(float(mj.dof_armature[dof]))
            damping.append(float(mj.dof_damping[dof]))
            friction.append(float(mj.dof_frictionloss[dof]))
            placement = anchor.inverse()
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, mj.body_iquat[body])
        rot = rot.reshape(3, 3)
        inertia = pin.Inertia(
            float(mj.body_mass[body]),
            np.array(mj.body_ipos[body], dtype=float),
            rot @ np.diag(mj.body_inertia[body]) @ rot.T,
        )
        model.appendBodyToJoint(jid, inertia, placement)
        model.addBodyFrame(name, jid, placement, 0)
        attach[body] = (jid, placement)
    for site in range(mj.nsite):
        body = int(mj.site_bodyid[site])
        if body not in attach:
            continue
        jid, body_in_joint = attach[body]
        frame = pin.Frame(
            mj.site(site).name,
            jid,
            0,
            body_in_joint * _se3(mj.site_pos[site], mj.site_quat[site]),
            pin.FrameType.OP_FRAME,
        )
        model.addFrame(frame, False)
    if model.nv == 0:
        raise ModelError(f"the tree below '{root_body}' has no joint")
    model.armature = np.array(armature)
    model.damping = np.array(damping)
    model.friction = np.array(friction)
    return model


class ArmDynamics:
    """M, C, g, tip position/Jacobian/J̇q̇ of one arm, from its Pinocchio model.

    All joint-space arrays are ordered like ``info.joints`` (= MuJoCo's qpos/qvel of the arm);
    Cartesian quantities are in the arm's ``base`` frame (m, m/s, m/s²). For hinge and slide arms
    ``nq == nv == n``.
    """

    def __init__(self, model: pin.Model, info: ArmInfo) -> None:
        self.model = model
        self.data = model.createData()
        self.info = info
        if not model.existFrame(info.tip_site):
            raise ModelError(f"arm '{info.name}' has no site '{info.tip_site}' (its tip)")
        self.tip_frame_id: int = model.getFrameId(info.tip_site)
        self.nq: int = model.nq
        self.nv: int = model.nv
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        self.armature = np.array(model.armature, dtype=float)
        """Rotor inertia added to the diagonal of M (kg·m² or kg), (n,)."""
        self.damping = np.array(model.damping, dtype=float)
        """Joint viscous coefficients (N·m·s/rad or N·s/m), (n,); not part of :meth:`bias`."""
        self.frictionloss = np.array(model.friction, dtype=float)
        """Joint Coulomb friction levels (N·m or N), (n,); not part of :meth:`bias`."""
        self._zero = np.zeros(self.nv)
        for array in (self.armature, self.damping, self.frictionloss):
            array.flags.writeable = False

    @classmethod
    def from_arm(
        cls,
        name: str,
        params: Mapping[str, float] | None = None,
        lock: Sequence[str] = (),
        tool: str | None = None,
        gravity: Sequence[float] | None = None,
    ) -> ArmDynamics:
        """Dynamics of arm ``name`` as :func:`teleop_sim.core.arms.load_arm_spec` loads it."""
        spec, info = load_arm_spec(name, params=params, lock=lock, tool=tool)
        return cls.from_spec(spec, info, gravity=gravity)

    @classmethod
    def from_spec(
        cls, spec: mujoco.MjSpec, info: ArmInfo, gravity: Sequence[float] | None = None
    ) -> ArmDynamics:
        """Dynamics of an (uncompiled) arm spec; the spec itself is not modified.

        ``gravity`` (m/s², world = base frame) defaults to the spec's ``<option gravity>``.
        """
        try:
            mj = spec.copy().compile()
        except ValueError as err:
            raise ModelError(f"arm '{info.name}' does not compile: {err}") from err
        model = build_pinocchio_model(mj, ROOT_BODY, gravity)
        model.name = info.name
        return cls(model, info)

    # -- joint space -------------------------------------------------------------------------

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) including armature, (n, n), symmetric."""
        return pin.crba(self.model, self.data, q).copy()

    def bias(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, q̇) q̇ + g(q), (n,); equals MuJoCo's ``qfrc_bias``."""
        return pin.nonLinearEffects(self.model, self.data, q, qd).copy()

    def coriolis_matrix(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """C(q, q̇), (n, n), the Christoffel-symbol form (Ṁ − 2C skew-symmetric).

        For the 2-link planar arm this is Do & Namerikawa's C of Sec. 6,
        ``[[-R s2 q̇2, -R s2 (q̇1 + q̇2)], [R s2 q̇1, 0]]`` with s2 = sin q2.
        """
        return pin.computeCoriolisMatrix(self.model, self.data, q, qd).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity g(q), (n,) (N·m or N)."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def inverse_dynamics(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """τ = M(q) q̈ + C(q, q̇) q̇ + g(q), (n,): the computed-torque law's core (RNEA)."""
        return pin.rnea(self.model, self.data, q, qd, qdd).copy()

    def forward_dynamics(self, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """q̈ = M⁻¹ (τ − C q̇ − g), (n,) (ABA), without damping or friction."""
        return pin.aba(self.model, self.data, q, qd, tau).copy()

    # -- tip kinematics ----------------------------------------------------------------------

    def tip_position(self, q: np.ndarray) -> np.ndarray:
        """Position of the ``tip`` site in the base frame, (3,) (m)."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.tip_frame_id).translation.copy()

    def tip_rotation(self, q: np.ndarray) -> np.ndarray:
        """Orientation of the ``tip`` site in the base frame, (3, 3)."""
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.tip_frame_id).rotation.copy()

    def tip_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Linear Jacobian of the tip point, ṗ = J q̇, in the base frame, (3, n)."""
        jac = pin.computeFrameJacobian(self.model, self.data, q, self.tip_frame_id, _LWA)
        # nv = 1 comes back with shape (6,)
        return jac.reshape(6, self.nv)[:3].copy()

    def tip_velocity(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """Tip velocity J(q) q̇ in the base frame, (3,) (m/s)."""
        pin.forwardKinematics(self.model, self.data, q, qd)
        return pin.getFrameVelocity(self.model, self.data, self.tip_frame_id, _LWA).linear.copy()

    def tip_jdot_qdot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """J̇(q, q̇) q̇ of the tip point in the base frame, (3,) (m/s²).

        The classical acceleration of the tip at q̈ = 0, so p̈ = J q̈ + J̇ q̇: Do & Namerikawa
        eq. (15) (their OCR'd "J̇ q̇²" is this product), used by the impedance law (16)-(18).
        """
        pin.forwardKinematics(self.model, self.data, q, qd, self._zero)
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, self.tip_frame_id, _LWA)
        return acc.linear.copy()

    def planar_position(self, q: np.ndarray) -> np.ndarray:
        """Tip (x, y) in the base frame, (2,) (m)."""
        return self.tip_position(q)[:2]

    def planar_jacobian(self, q: np.ndarray) -> np.ndarray:
        """x and y rows of the tip Jacobian, (2, n)."""
        return self.tip_jacobian(q)[:2]

    def planar_jdot_qdot(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """x and y of J̇ q̇, (2,) (m/s²)."""
        return self.tip_jdot_qdot(q, qd)[:2]

    def __repr__(self) -> str:
        return (
            f"ArmDynamics({self.info.name!r}, joints={self.joint_names}, "
            f"locked={self.info.locked}, tool={self.info.tool!r})"
        )
