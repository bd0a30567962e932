"""Task-space couplings: any joint-space family run on the tips of two planar 2-DOF arms.

``[controller] space = "task"`` (families ``pd``, ``wave_variables``, ``four_channel``,
``tdpa``; ``"joint"`` stays the default) runs the family's law unchanged on the tip coordinates
instead of the joints. Each side becomes a point in its base plane:

    x = z(q) − z(q_0),   ẋ = J(q) q̇,   f_ext = the tip force sensor (world x, y)   (all (2,))

(z the tip position in the arm's base frame, m; q_0 the side's initial joints, so both sides
start at x = 0 like the papers' 1-DOF rigs — a master/slave offset at the start is registered,
not pulled together). The family computes a task force F (N, (2,)) from x, ẋ, f_ext and what it
received, exactly as it computes joint torques from q, q̇ (its gains become N/m, N·s/m), and the
adapter maps F to the joints through the Jacobian transpose::

    τ = Jᵀ(q) F                                              compensation = "none" (default)
    τ = Jᵀ(q) F + C(q, q̇) q̇ + g(q) + D q̇ − M(q) J⁻¹ J̇ q̇       compensation = "bias"

With ``"bias"`` the arm dynamics M q̈ + C q̇ + g + D q̇ = τ + Jᵀ f_env become, with z̈ = J q̈ + J̇ q̇,

    Λ(q) z̈ = F + f_env,     Λ(q) = (J M⁻¹ Jᵀ)⁻¹                                     (kg, 2×2)

a pure (configuration-dependent) tip inertia without velocity terms (joint Coulomb friction is
not cancelled; a hand mass m_h welded at the master tip adds m_h I). Linearised about q_0 —
small motions, Λ ≈ Λ(q_0) — the tip is a linear 2-axis mass, so with isotropic gains (one value
for both axes) and both arms at the same configuration the coupled system splits along the
eigenvectors of Λ(q_0) into two 1-DOF problems of masses λ_1, λ_2: there the family's 1-DOF
two-port (``two_port`` of :mod:`.pd`, :mod:`.wave`, :mod:`.four_channel`) applies per axis
(:func:`task_inertia` gives Λ and its eigen-decomposition). With ``"none"`` the Coriolis and
centrifugal terms stay (Λ(q) z̈ + μ(q, q̇) = F + f_env): passive, negligible at low speed.

M, C q̇ + g, J and J̇ q̇ come from the arm's own Pinocchio model (``ctx.dynamics()``), with the
same kinematics as Do & Namerikawa's task-space impedance control (:mod:`.do_namerikawa`):
one ``computeAllTerms`` pass, and for two parallel z hinges J and J̇ q̇ from the joint origins by
rigid-body kinematics (:func:`planar_hinge_terms`), otherwise Pinocchio's frame Jacobian and
classical acceleration.

Singularities: Jᵀ F is defined everywhere, but at a singular J (the stretched or folded arm,
det J = l1 l2 sin q2 = 0) the tip cannot move, or be pushed, along the lost direction: the
rendered stiffness there is that of the joints, and ẋ has rank 1. J⁻¹ is used only by
``"bias"``; below |det J| = ``SINGULAR_DET`` it is replaced by the damped least-squares inverse
Jᵀ (J Jᵀ + λ² I)⁻¹ (λ = ``DLS_DAMPING``), as in :mod:`.do_namerikawa`, which bounds the
compensating torque instead of letting it blow up.

TDPA in task space (``kind = "tdpa"``, ``space = "task"``): the passivity observer sees the
port power −F·ẋ (equal to −τ·q̇, since τ = Jᵀ F and ẋ = J q̇) and its controller damps the tip,
F ← F − β ẋ. The wrapped family then runs in its joint form on the tip coordinates (give
``space`` on the tdpa table, not in ``inner``). Alternatively ``inner = { space = "task", ... }``
with TDPA in joint space observes the same power and damps the joints.

Traces (``<side>.ctrl.<name>``, besides the family's own): ``F_task`` ((N, 2), N), the task force
before the mapping, and ``x_task``, ``xd_task`` ((N, 2), m and m/s), the coordinates the
family read.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import mujoco
import numpy as np
import pinocchio as pin
from pydantic import Field, model_validator

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.controllers.base import (
    ControllerPair,
    PairContext,
    SiteContext,
    SiteController,
    wrapping_pair,
)
from teleop_sim.core.errors import ConfigError

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
# Below this |det J| (m², ~1e-4 of the planar_2dof arm's value at q2 = −90°) the J⁻¹ of the
# bias compensation switches to a damped least-squares inverse (same numbers as fr4c).
SINGULAR_DET = 1e-6
DLS_DAMPING = 1e-3  # m, damping of that least-squares inverse

_HINGE = int(mujoco.mjtJoint.mjJNT_HINGE)
Space = Literal["joint", "task"]


class SpaceOptions(ConfigModel):
    """The ``space`` / ``compensation`` keys shared by the families that run in task space."""

    space: Space = Field("joint", description="'joint' (default) or 'task': the law acts on the "
                         "tip (x, y) of planar 2-DOF arms, τ = Jᵀ F")
    compensation: Literal["none", "bias"] = Field(
        "none", description="task space only: 'bias' also cancels C q̇ + g + D q̇ − M J⁻¹ J̇ q̇, "
        "so the tip obeys Λ(q) z̈ = F + f_env")

    @model_validator(mode="after")
    def _compensation_needs_task(self) -> SpaceOptions:
        if self.compensation != "none" and self.space != "task":
            raise ValueError(f"compensation = '{self.compensation}' applies to space = 'task' "
                             "only (found space = 'joint')")
        return self


def parallel_z_hinges(model: pin.Model, fid: int) -> tuple[tuple[float, float],
                                                            tuple[float, float]] | None:
    """((s1, s2), (o1x, o1y)) when both joints are hinges about ±z of the base, else None.

    s_i = ±1 is the sign of joint i's axis along base z and (o1x, o1y) the base-frame point on
    joint 1's axis (fixed: joint 1 hangs on the base). The tip frame must ride on joint 2, whose
    parent is joint 1. Checked on the joint Jacobians at three configurations: angular rows
    (0, 0, s_i) in every one.
    """
    if model.njoints != 3 or model.parents[2] != 1 or model.frames[fid].parentJoint != 2:
        return None
    data = model.createData()
    signs = None
    for q in ([0.0, 0.0], [0.7, -1.1], [-2.3, 2.9]):
        jac = pin.computeJointJacobians(model, data, np.array(q))
        omega = jac[3:6]
        if not np.allclose(omega[:2], 0.0, rtol=0, atol=1e-12) or not np.allclose(
                np.abs(omega[2]), 1.0, rtol=0, atol=1e-12):
            return None
        s = tuple(float(np.sign(v)) for v in omega[2])
        if signs is not None and s != signs:
            return None
        signs = s
    o1 = data.oMi[1].translation
    return (signs[0], signs[1]), (float(o1[0]), float(o1[1]))


def planar_hinge_terms(s1: float, s2: float, o1x: float, o1y: float, o2x: float, o2y: float,
                       zx: float, zy: float, v0: float, v1: float) -> tuple[float, ...]:
    """J, ż and J̇ q̇ of a tip on two parallel z hinges (Python floats, m and s).

    Rigid-body kinematics with ω_i = s_i q̇_i, o_i on joint i's axis, p = (zx, zy) the tip::

        J e_i = s_i ẑ × (p − o_i),   J̇ q̇ = Σ_i ω_i ẑ × (ż − v_oi),
        v_o1 = 0,   v_o2 = ω_1 ẑ × (o2 − o1),   ẑ × (x, y) = (−y, x)

    Returns (j00, j01, j10, j11, żx, ży, (J̇q̇)x, (J̇q̇)y). Equal to Pinocchio's frame Jacobian and
    classical acceleration at q̈ = 0 (tested in tests/test_ctrl_do_namerikawa.py).
    """
    j00, j10 = s1 * (o1y - zy), s1 * (zx - o1x)
    j01, j11 = s2 * (o2y - zy), s2 * (zx - o2x)
    vx = j00 * v0 + j01 * v1
    vy = j10 * v0 + j11 * v1
    w1, w2 = s1 * v0, s2 * v1
    ax = -w1 * vy - w2 * (vy - w1 * (o2x - o1x))
    ay = w1 * vx + w2 * (vx + w1 * (o2y - o1y))
    return j00, j01, j10, j11, vx, vy, ax, ay


def solve_jacobian(j00: float, j01: float, j10: float, j11: float, rx: float,
                   ry: float) -> tuple[float, float]:
    """J⁻¹ r for a 2×2 J; damped least squares Jᵀ (J Jᵀ + λ² I)⁻¹ r when |det J| is below
    ``SINGULAR_DET`` (see the module docstring)."""
    det = j00 * j11 - j01 * j10
    if det > SINGULAR_DET or det < -SINGULAR_DET:
        return (j11 * rx - j01 * ry) / det, (-j10 * rx + j00 * ry) / det
    lam2 = DLS_DAMPING**2
    g00 = j00 * j00 + j01 * j01 + lam2
    g01 = j00 * j10 + j01 * j11
    g11 = j10 * j10 + j11 * j11 + lam2
    gd = g00 * g11 - g01 * g01
    wx = (g11 * rx - g01 * ry) / gd
    wy = (-g01 * rx + g00 * ry) / gd
    return j00 * wx + j10 * wy, j01 * wx + j11 * wy


class TaskKinematics:
    """Tip position, velocity, J, J̇ q̇, M and C q̇ + g of one planar 2-DOF arm (Pinocchio).

    :meth:`update` reads the arm's current q, q̇ (views of MjData) and fills the attributes
    ``z`` (x, y of the tip in the base frame, m), ``zd`` (m/s), ``J`` ((j00, j01), (j10, j11)),
    ``jdqd`` (m/s²), ``M`` (kg·m², upper triangle valid) and ``nle`` (N·m).
    """

    def __init__(self, ctx: SiteContext, q: np.ndarray, qd: np.ndarray) -> None:
        dyn: Any = ctx.dynamics()
        self.model = dyn.model
        self.data = dyn.model.createData()
        self.fid = dyn.tip_frame_id
        self.damping = tuple(float(v) for v in dyn.damping)
        self.q, self.qd = q, qd
        self._tip = self.data.oMf[self.fid].translation  # live view (updateFramePlacements)
        self._planar = parallel_z_hinges(self.model, self.fid)
        self._o2 = self.data.oMi[2].translation if self._planar is not None else None
        self.z = (0.0, 0.0)
        self.zd = (0.0, 0.0)
        self.J = ((0.0, 0.0), (0.0, 0.0))
        self.jdqd = (0.0, 0.0)
        self.M = ((0.0, 0.0), (0.0, 0.0))
        self.nle = (0.0, 0.0)

    def update(self) -> None:
        model, data = self.model, self.data
        v0, v1 = self.qd.tolist()
        pin.computeAllTerms(model, data, self.q, self.qd)
        pin.updateFramePlacements(model, data)
        zx, zy, _ = self._tip.tolist()
        if self._planar is not None:
            (s1, s2), (o1x, o1y) = self._planar
            o2x, o2y, _ = self._o2.tolist()  # type: ignore[union-attr]
            j00, j01, j10, j11, vx, vy, ax, ay = planar_hinge_terms(
                s1, s2, o1x, o1y, o2x, o2y, zx, zy, v0, v1)
        else:
            ax, ay, _ = pin.getFrameClassicalAcceleration(model, data, self.fid,
                                                          _LWA).linear.tolist()
            (j00, j01), (j10, j11), *_ = pin.getFrameJacobian(model, data, self.fid,
                                                              _LWA).tolist()
            vx = j00 * v0 + j01 * v1
            vy = j10 * v0 + j11 * v1
        self.z = (zx, zy)
        self.zd = (vx, vy)
        self.J = ((j00, j01), (j10, j11))
        self.jdqd = (ax, ay)
        self.M = tuple(tuple(r) for r in data.M.tolist())
        self.nle = tuple(data.nle.tolist())


def task_inertia(dyn: Any, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Λ, eigenvalues, eigenvectors) of the tip inertia Λ(q) = (J M⁻¹ Jᵀ)⁻¹ (kg, (2, 2)).

    ``dyn`` an :class:`teleop_sim.core.dynamics.ArmDynamics` of a planar 2-DOF arm, q (2,) rad.
    The eigenvectors (columns) are the task axes along which the linearised task-space coupling
    splits into 1-DOF problems (module docstring).
    """
    jac = dyn.planar_jacobian(np.asarray(q, dtype=float))
    mass = dyn.mass_matrix(np.asarray(q, dtype=float))
    lam = np.linalg.inv(jac @ np.linalg.solve(mass, jac.T))
    lam = 0.5 * (lam + lam.T)
    w, v = np.linalg.eigh(lam)
    return lam, w, v


class TaskView:
    """What a family sees of its arm in task space: a 2-"joint" point at the tip.

    ``q``, ``qd`` (m, m/s) are the tip coordinates x = z − z(q_0) and ẋ = J q̇, refreshed in
    place every tick by :class:`TaskSpaceSide`; ``ctrl`` is the task force F (N) the family
    writes; ``force_world()`` is the arm's tip force sensor (world, N, (3,));
    ``generalized(f)`` maps a world force to these coordinates, i.e. returns its (x, y).
    """

    def __init__(self, view: Any) -> None:
        self.arm = view
        self.n = 2
        self.q = np.zeros(2)
        self.qd = np.zeros(2)
        self.ctrl = np.zeros(2)
        self.force_world = view.force_world
        self.force_buffer = view.force_buffer
        self.joint_types = [-1, -1]  # neither hinge nor slide: a point in the plane

    def generalized(self, force_world: np.ndarray) -> np.ndarray:
        return np.array(force_world[:2], dtype=float)

    def __getattr__(self, name: str) -> Any:
        raise AttributeError(f"'{name}' is not available to a controller in task space "
                             "(space = 'task' gives the tip position, velocity and force only)")


class TaskSpaceSide(SiteController):
    """Runs a family's site controller on a :class:`TaskView` and maps its force, τ = Jᵀ F
    (+ the bias compensation; module docstring)."""

    def __init__(self, ctx: SiteContext, task_view: TaskView, inner: SiteController,
                 compensation: str) -> None:
        super().__init__(ctx, inner.layout, inner.peer)
        self.inner = inner
        self.tview = task_view
        self.kin = TaskKinematics(ctx, ctx.view.q, ctx.view.qd)
        self.bias = compensation == "bias"
        self.outbox = inner.outbox  # the loop and the channel read the family's own packet
        self.traces = inner.traces
        for name in ("F_task", "x_task", "xd_task"):
            if name in self.traces:
                raise ConfigError(f"trace '{name}' of the wrapped family clashes with the "
                                  "task-space adapter's")
            self.traces[name] = np.zeros((ctx.n_ticks, 2))
        self._tr = (self.traces["F_task"], self.traces["x_task"], self.traces["xd_task"])
        self.z0 = (0.0, 0.0)

    def _read(self) -> None:
        kin = self.kin
        kin.update()
        zx, zy = kin.z
        tv = self.tview
        tv.q[0] = zx - self.z0[0]
        tv.q[1] = zy - self.z0[1]
        tv.qd[0], tv.qd[1] = kin.zd

    def _map(self) -> None:
        kin = self.kin
        fx, fy = self.tview.ctrl.tolist()
        (j00, j01), (j10, j11) = kin.J
        t0 = j00 * fx + j10 * fy
        t1 = j01 * fx + j11 * fy
        if self.bias:
            ax, ay = kin.jdqd
            a0, a1 = solve_jacobian(j00, j01, j10, j11, -ax, -ay)
            (m00, m01), (_, m11) = kin.M  # upper triangle (the one crba fills)
            n0, n1 = kin.nle
            v0, v1 = self.view.qd.tolist()
            d0, d1 = kin.damping
            t0 += m00 * a0 + m01 * a1 + n0 + d0 * v0
            t1 += m01 * a0 + m11 * a1 + n1 + d1 * v1
        self.tau[0] = t0
        self.tau[1] = t1

    def reset(self) -> None:
        super().reset()
        self.kin.update()
        self.z0 = self.kin.z
        self._read()
        self.inner.reset()
        self._map()

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        self._read()
        self.inner.step(k, t, inbox)
        self._map()
        f, x, xd = self._tr
        row = k - self.ctx.k0  # this tick's row in the trace buffers
        f[row] = self.tview.ctrl
        x[row] = self.tview.q
        xd[row] = self.tview.qd


def task_contexts(ctx: PairContext) -> tuple[PairContext, TaskView, TaskView]:
    """The pair's contexts with each side's view replaced by a :class:`TaskView`."""
    for side in (ctx.master, ctx.slave):
        if side.n != 2 or any(jt != _HINGE for jt in side.view.joint_types):
            raise ConfigError(f"space = 'task' needs planar 2-DOF arms with two hinges; the "
                              f"{side.side} arm has {side.n} joint(s)")
    views = (TaskView(ctx.master.view), TaskView(ctx.slave.view))
    sides = [SiteContext(c.side, v, c.dt, c.n_ticks, c.dynamics_factory,  # type: ignore[arg-type]
                         clock=c.clock)  # the same trace-row clock as the outer side
             for c, v in zip((ctx.master, ctx.slave), views, strict=True)]
    return PairContext(sides[0], sides[1], ctx.T1, ctx.T2), views[0], views[1]


def task_space_pair(build_joint: Callable[[PairContext], ControllerPair], ctx: PairContext,
                    compensation: str) -> ControllerPair:
    """Build a family in its joint form on task-space views and wrap both sides (τ = Jᵀ F)."""
    tctx, tv_m, tv_s = task_contexts(ctx)
    # the family's own reset() runs inside TaskSpaceSide.reset (after the tip is read)
    inner = build_joint(tctx)
    master = TaskSpaceSide(ctx.master, tv_m, inner.master, compensation)
    slave = TaskSpaceSide(ctx.slave, tv_s, inner.slave, compensation)
    return wrapping_pair(inner, master, slave)
