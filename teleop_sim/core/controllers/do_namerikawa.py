"""``kind = "fr4c_impedance"``: Do & Namerikawa's four-channel force-reflecting impedance control.

N. D. Do, T. Namerikawa, "Four-channel force-reflecting teleoperation with impedance control",
Int. J. Advanced Mechatronic Systems 2(5/6), 2010 (seed 002). Planar 2-DOF arms, task space
z = tip (x, y) in the arm's base frame (m), with the arm dynamics (1)
M q̈ + C q̇ = τ + Jᵀ F_op (master), τ − Jᵀ F_e (slave).

**Inverse-dynamics impedance control (13)-(21).** Each side makes its tip obey the target
impedance (21) H z̈ + B ż = F_ext + F_tel (H, B diagonal): with z̈ = J q̈ + J̇ q̇ (15),

    q̈* = J⁻¹ [H⁻¹ (F_ext + F_tel − B ż) − J̇ q̇]                                       (16)
    τ_m = M q̈* + C q̇ + g + D q̇ − Jᵀ F_op,   τ_s = M q̈* + C q̇ + g + D q̇ + Jᵀ F_e     (18)

Our reading of the OCR'd (16)-(18): "H⁻¹ J⁻¹ [...]" and "M H⁻¹ B q̇" are the paper's shorthand
for J⁻¹ H⁻¹ [...] and M J⁻¹ H⁻¹ B J q̇ — equal when H and B are multiples of the identity, as in
the experiments — and "J̇ q̇²" is J̇ q̇. We solve (16) as written above, which is what substituting
(15) into (14) gives for any diagonal H, B. M, C q̇ + g (= Pinocchio's nonLinearEffects), J and
J̇ q̇ come from the arm's own Pinocchio model (``ctx.dynamics()``); D q̇ (the arm's joint viscous
damping, zero for the paper's arm) is cancelled too, so the arm is exactly the target impedance;
Coulomb friction is not compensated (the paper assumes none). The interaction forces are the
sites' force sensors (one physics step old, as a sampled sensor).

**Four-channel force reflection (22)-(24)**, T_m master → slave, T_s slave → master::

    F_ext_m = K_fm (F_op(t) − F_e(t − T_s)),   F_ext_s = K_fs (F_op(t − T_m) − F_e(t))      (22)
    F_tel_m = K_pm (ẑ_s − z_m) + K_dm (dẑ_s/dt − ż_m)                                      (23)
    F_tel_s = K_ps (ẑ_m − z_s) + K_ds (dẑ_m/dt − ż_s)
    K_dm = (1 − Ṫ_s) K̄_dm,   K_ds = (1 − Ṫ_m) K̄_ds                                         (24)

with ẑ(t) = z(t − T(t)) and its derivative (25) dẑ/dt = ż(t − T)·(1 − Ṫ) (the OCR'd "ż(t − T) Ṫ"
is the chain rule with "1 −" lost; the Lyapunov analysis (34) uses exactly dẑ/dt). The OCR'd (24)
pairs K_dm with K̄_ds; we read the bar gains as each side's own (K̄_dm = 30 with K_pm = 40 on the
master, K̄_ds = 35 with K_ps = 50 on the slave, Sec. 6). The delay rate is estimated from the
packets: each side sends its tick index; the receiver's ds/dt = 1 − Ṫ (s = send time of the held
packet) is the tick-index increment per tick, low-passed (``delay_rate.time_constant``). For a
constant delay it is exactly 1. ``delay_rate = { kind = "ignore" }`` uses Ṫ = 0.

**Variable damping (27)-(29).** B = b̃(z_y) I, z_y the slave tip's displacement along ``axis``
from its starting point (the master uses the received slave position and the slave's start as
received at tick 0). With z_max = −distance (environment below, (28)) or +distance (above, (29))
and u = z_y / z_max: b̃ = b̲ for u < 0, b̄ for u > 1 and the cubic Γ3 z³ + Γ2 z² + Γ1 z + Γ0 in
between. The paper gives only b̃(0) = b̲ and b̃(z_max) = b̄; a cubic needs two more conditions and
we take zero slope at both ends (the blend joins the constant pieces C¹):

    Γ0 = b̲,  Γ1 = 0,  Γ2 = 3 (b̄ − b̲) / z_max²,  Γ3 = −2 (b̄ − b̲) / z_max³

Defaults are the paper's Sec. 6: H = 2, K_p = 40 / 50, K̄_d = 30 / 35, K_f = 0.03 / 0.5,
b̲ = 5, b̄ = 20, z_ymax = 0.07 m (environment below the start).

Traces (``<side>.ctrl.<name>``): ``B`` (N·s/m), ``delay_rate`` (1 − Ṫ of the received line),
``F_tel`` and ``F_ext`` ((N, 2), N), ``zdd_target`` ((N, 2), m/s², the z̈ the law commands).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
import pinocchio as pin
from pydantic import Field, model_validator

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.controllers.base import (
    ControllerPair,
    Layout,
    PairContext,
    SiteContext,
    SiteController,
    joint_values,
)
from teleop_sim.core.controllers.registry import register
from teleop_sim.core.controllers.task_space import parallel_z_hinges as _parallel_z_hinges
from teleop_sim.core.controllers.task_space import planar_hinge_terms, solve_jacobian
from teleop_sim.core.errors import ConfigError

Diag = float | list[float]
"""A diagonal gain: one value for both task axes or [x, y]."""

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
# SINGULAR_DET, DLS_DAMPING (task_space): below |det J| = 1e-6 m² (16) switches to a damped
# least-squares inverse instead of blowing up near the stretched singularity.


def _diag(name: str, value: Diag) -> tuple[float, float]:
    """(x, y) of a diagonal gain, each entry finite and >= 0 (errors name ``Kp_m[1]``)."""
    x, y = joint_values(name, value, 2, axes="task axes [x, y]")
    return x, y


# ----------------------------------------------------------------------------------------------
# damping modulation (27)-(29)


def cubic_coefficients(lower: float, upper: float, z_max: float) -> tuple[float, float, float,
                                                                             float]:
    """(Γ0, Γ1, Γ2, Γ3) of the blend: b(0) = lower, b(z_max) = upper, b'(0) = b'(z_max) = 0.

    ``z_max`` is signed (m): negative for an environment below the start (eq. 28).
    """
    if z_max == 0.0:
        raise ConfigError("z_max = 0: the blend needs a non-zero distance (m)")
    d = upper - lower
    return lower, 0.0, 3.0 * d / z_max**2, -2.0 * d / z_max**3


def variable_damping(z: float, lower: float, upper: float, z_max: float) -> float:
    """b̃(z) of (28) (z_max < 0) or (29) (z_max > 0), N·s/m; z in m."""
    u = z / z_max
    if u <= 0.0:
        return lower
    if u >= 1.0:
        return upper
    g0, g1, g2, g3 = cubic_coefficients(lower, upper, z_max)
    return g0 + z * (g1 + z * (g2 + z * g3))


class ConstantDamping(ConfigModel):
    """B constant (N·s/m), the same on both sides."""

    kind: Literal["constant"] = "constant"
    value: float = Field(ge=0, description="target damping B, N·s/m")


class VariableDamping(ConfigModel):
    """B = b̃(z_y) I on both sides (27)-(29)."""

    kind: Literal["variable"] = "variable"
    lower: float = Field(5.0, ge=0, description="b̲, damping in free space, N·s/m (paper: 5)")
    upper: float = Field(20.0, ge=0, description="b̄, damping near/at contact, N·s/m (paper: 20)")
    distance: float = Field(0.07, gt=0, description="|z_ymax|, slave displacement from its "
                            "start where B reaches b̄, m (paper: 0.07)")
    environment: Literal["negative", "positive"] = Field(
        "negative", description="side of the start the environment lies on along the axis: "
        "negative = eq. (28) (paper's case), positive = eq. (29)")
    axis: Literal["x", "y"] = Field("y", description="task axis of z_y (paper: y)")

    @model_validator(mode="after")
    def _bounds(self) -> VariableDamping:
        if self.upper < self.lower:
            raise ValueError(f"upper = {self.upper} < lower = {self.lower}; expected b̄ >= b̲")
        return self

    @property
    def z_max(self) -> float:
        """Signed z_ymax (m)."""
        return -self.distance if self.environment == "negative" else self.distance


Damping = Annotated[ConstantDamping | VariableDamping, Field(discriminator="kind")]


class EstimatedDelayRate(ConfigModel):
    """1 − Ṫ from the received packets' tick stamps, first-order low-passed."""

    kind: Literal["estimate"] = "estimate"
    time_constant: float = Field(0.1, gt=0, description="low-pass time constant, s (ours: "
                                 "0.1 s, fast against the paper's 21 s delay period)")


class IgnoredDelayRate(ConfigModel):
    """Ṫ = 0: plain delayed PD (K_d = K̄_d, dẑ/dt = ż(t − T))."""

    kind: Literal["ignore"] = "ignore"


DelayRate = Annotated[EstimatedDelayRate | IgnoredDelayRate, Field(discriminator="kind")]


class DoNamerikawaParams(ConfigModel):
    """Gains of (14)-(29); diagonal matrices as one value or [x, y]. Defaults: paper Sec. 6."""

    H: Diag = Field(2.0, description="target mass H (both sides unless H_m/H_s), kg")
    H_m: Diag | None = Field(None, description="master target mass H_m, kg")
    H_s: Diag | None = Field(None, description="slave target mass H_s, kg")
    Kp_m: Diag = Field(40.0, description="master position gain K_pm, N/m (paper: 40)")
    Kp_s: Diag = Field(50.0, description="slave position gain K_ps, N/m (paper: 50)")
    Kd_m: Diag = Field(30.0, description="master velocity gain K̄_dm, N·s/m (paper: 30)")
    Kd_s: Diag = Field(35.0, description="slave velocity gain K̄_ds, N·s/m (paper: 35)")
    Kf_m: Diag = Field(0.03, description="master force gain K_fm (paper: 0.03)")
    Kf_s: Diag = Field(0.5, description="slave force gain K_fs (paper: 0.5)")
    damping: Damping = Field(default_factory=VariableDamping,
                             description="target damping B: constant or variable (27)-(29)")
    delay_rate: DelayRate = Field(default_factory=EstimatedDelayRate,
                                  description="how 1 − Ṫ of (24)-(25) is obtained")

    @model_validator(mode="after")
    def _check(self) -> DoNamerikawaParams:
        for name in ("H", "H_m", "H_s", "Kp_m", "Kp_s", "Kd_m", "Kd_s", "Kf_m", "Kf_s"):
            value = getattr(self, name)
            if value is not None:
                _diag(name, value)
        for name in ("H", "H_m", "H_s"):
            value = getattr(self, name)
            if value is not None and min(_diag(name, value)) <= 0:
                raise ValueError(f"{name} = {value}: a target mass must be > 0 (kg)")
        return self

    def side(self, side: str) -> dict[str, tuple[float, float]]:
        """H, K_p, K̄_d, K_f of one side ("master" or "slave") as (x, y) pairs."""
        s = "m" if side == "master" else "s"
        h = getattr(self, f"H_{s}")
        return {
            "H": _diag("H", h if h is not None else self.H),
            "Kp": _diag(f"Kp_{s}", getattr(self, f"Kp_{s}")),
            "Kd": _diag(f"Kd_{s}", getattr(self, f"Kd_{s}")),
            "Kf": _diag(f"Kf_{s}", getattr(self, f"Kf_{s}")),
        }


def _layout(force: str) -> Layout:
    return Layout([("z", 2), ("zd", 2), (force, 2), ("tick", 1)])


class _FR4CSide(SiteController):
    """One side of (16)-(24). ``sigma`` = +1 on the master, −1 on the slave:
    F_ext = σ K_f (F_own − F̂_peer) and τ = M q̈* + C q̇ + g + D q̇ − σ Jᵀ F_own."""

    def __init__(self, ctx: SiteContext, layout: Layout, peer: Layout, params: DoNamerikawaParams,
                 *, master: bool) -> None:
        super().__init__(ctx, layout, peer)
        if self.n != 2:
            raise ConfigError(f"fr4c_impedance needs a 2-joint planar arm; the {ctx.side} arm "
                              f"has {self.n} joints")
        dyn = ctx.dynamics()
        self.model = dyn.model
        self.data = dyn.model.createData()
        self.fid = dyn.tip_frame_id
        self.joint_damping = tuple(float(v) for v in dyn.damping)
        g = params.side(ctx.side)
        self.H = g["H"]
        self.Kp = g["Kp"]
        self.Kd = g["Kd"]
        self.Kf = g["Kf"]
        self.sigma = 1.0 if master else -1.0
        self.is_master = master
        damping = params.damping
        self.variable = isinstance(damping, VariableDamping)
        if self.variable:
            self.b_lo, self.b_hi, self.z_max = damping.lower, damping.upper, damping.z_max
            self.axis = 0 if damping.axis == "x" else 1
            # the blend's coefficients once, not per tick (same numbers as variable_damping)
            self._cubic = cubic_coefficients(self.b_lo, self.b_hi, self.z_max)
        else:
            self.b_const = damping.value
        rate = params.delay_rate
        self.estimate_rate = isinstance(rate, EstimatedDelayRate)
        self.rate_alpha = (1.0 - math.exp(-ctx.dt / rate.time_constant)
                           if self.estimate_rate else 0.0)
        # Per-tick views of the Pinocchio buffers that computeAllTerms fills in place (Eigen
        # members of Data: allocated once by createData, never reallocated).
        self._M = self.data.M
        self._nle = self.data.nle
        # the tip position: a view of data.oMf[fid], refreshed in place by updateFramePlacements
        self._tip_view = self.data.oMf[self.fid].translation
        self._planar = _parallel_z_hinges(self.model, self.fid)
        # step() packs and unpacks packets in _layout's order: z, ż, force, tick
        own_force, peer_force = ("F_op", "F_e") if master else ("F_e", "F_op")
        for lay, force in ((layout, own_force), (peer, peer_force)):
            if lay.fields != _layout(force).fields:
                raise RuntimeError(f"fr4c_impedance: unexpected packet layout {lay.fields}")
        n = ctx.n_ticks
        # one row of 8 per tick (the chunk's rows), written in a single assignment; the traces
        # are column views of it (the record copies them out)
        self._rows = np.zeros((n, 8))
        rows = self._rows
        self.traces = {"B": rows[:, 0], "delay_rate": rows[:, 1], "F_tel": rows[:, 2:4],
                       "F_ext": rows[:, 4:6], "zdd_target": rows[:, 6:8]}
        self.use_kinematics(fast_planar=self._planar is not None)
        self._rate = 1.0
        self._prev_tick = -1.0
        self._start = 0.0

    def use_kinematics(self, *, fast_planar: bool) -> None:
        """Choose how step() gets J and J̇ q̇: ``fast_planar`` from the parallel-hinge
        kinematics (needs ``_planar``: two hinges about base z), else Pinocchio's frame
        functions (any arm)."""
        if fast_planar and self._planar is None:
            raise ValueError("the parallel-hinge kinematics need two hinges about base z")
        self.fast_planar = fast_planar
        # joint 2's origin (a view of Pinocchio's data, refreshed by computeAllTerms)
        self._o2 = self.data.oMi[2].translation if fast_planar else None

    # -- kinematics of the current state ---------------------------------------------------
    def _tip(self) -> tuple[np.ndarray, np.ndarray]:
        q = self.view.q
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.fid).translation, q

    def reset(self) -> None:
        super().reset()
        p, q = self._tip()
        jac = pin.computeFrameJacobian(self.model, self.data, q, self.fid, _LWA)
        zd = jac[:2] @ self.view.qd
        # z, ż, own force 0, tick −1: "no packet sent yet", the receiver does not estimate Ṫ
        # on it
        self.outbox[:] = [*p[:2], *zd, 0.0, 0.0, -1.0]
        self._rate = 1.0
        self._prev_tick = -1.0
        if self.variable and not self.is_master:
            self._start = float(p[self.axis])

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        # Hot path (once per side per tick). One computeAllTerms pass gives M (crba), C q̇ + g
        # (nonLinearEffects), the joint placements, velocities and the q̈ = 0 accelerations, and
        # the joint Jacobians; the tip's position, J̇ q̇ and J are read off it without further
        # passes. The 2x2 algebra runs on Python floats (numpy on 2-vectors costs ~1 µs an op).
        model, data, fid = self.model, self.data, self.fid
        q, qd = self.view.q, self.view.qd
        sg = self.sigma
        kp0, kp1 = self.Kp
        kd0, kd1 = self.Kd
        kf0, kf1 = self.Kf
        h0, h1 = self.H
        d0, d1 = self.joint_damping
        v0, v1 = qd.tolist()
        pin.computeAllTerms(model, data, q, qd)
        # the plural form returns None: the singular one builds a Python SE3 we would discard
        pin.updateFramePlacements(model, data)
        zx, zy, _ = self._tip_view.tolist()
        if self._o2 is not None:
            # both axes along ±z of the base (see _parallel_z_hinges): J and J̇ q̇ follow from
            # Pinocchio's joint-2 origin o2 and tip p by rigid-body kinematics, ω_i = s_i q̇_i:
            #   J e_i = s_i ẑ × (p − o_i),   J̇ q̇ = Σ_i ω_i ẑ × (ż − v_oi),
            #   v_o1 = 0,   v_o2 = ω_1 ẑ × (o2 − o1),   ẑ × (x, y) = (−y, x)
            # Equal to the general branch's frame calls (tested: bit-identical at 50 random
            # states) at a quarter of their cost.
            (s1, s2), (o1x, o1y) = self._planar
            o2x, o2y, _ = self._o2.tolist()
            j00, j01, j10, j11, vx, vy, ax, ay = planar_hinge_terms(
                s1, s2, o1x, o1y, o2x, o2y, zx, zy, v0, v1)
        else:
            # J̇ q̇ = classical acceleration of the tip at q̈ = 0 (computeAllTerms' data.a is at
            # q̈ = 0)
            ax, ay, _ = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).linear.tolist()
            (j00, j01), (j10, j11), *_ = pin.getFrameJacobian(model, data, fid, _LWA).tolist()
            vx = j00 * v0 + j01 * v1
            vy = j10 * v0 + j11 * v1
        # upper triangle of M (the one crba fills)
        (m00, m01), (_, m11) = self._M.tolist()
        n0, n1 = self._nle.tolist()

        fwx, fwy, _ = self.view.force_world().tolist()
        # own force in the base's convention, which is the paper's: F_op = the operator's force
        # on the master = −(force on the hand), F_e = the slave's force on the environment
        fsg = self.force_sign  # = −σ
        fx, fy = fsg * fwx, fsg * fwy

        # the peer's packet: z, ż, its force, its tick stamp (layout checked in __init__)
        zhx, zhy, vhx, vhy, fhx, fhy, stamp = inbox.tolist()
        # delay rate 1 − Ṫ of the line this side receives (24)-(25)
        r = self._rate
        if self.estimate_rate:
            prev = self._prev_tick
            if stamp >= 0.0 and prev >= 0.0:
                r += self.rate_alpha * ((stamp - prev) - r)
                self._rate = r
            self._prev_tick = stamp
        # clipped to [0, 2] (comparisons: min/max calls cost more)
        if r < 0.0:
            r = 0.0
        elif r > 2.0:
            r = 2.0

        # b̃ of (27)-(29) with the cubic's coefficients precomputed (as variable_damping)
        if self.variable:
            if self.is_master:
                # the received slave position, from the slave's start as the first packet
                # tells it
                zb = zhy if self.axis else zhx
                if k == 0:
                    self._start = zb
            else:
                zb = zy if self.axis else zx
            zb -= self._start
            u = zb / self.z_max
            if u <= 0.0:
                b = self.b_lo
            elif u >= 1.0:
                b = self.b_hi
            else:
                g0, g1, g2, g3 = self._cubic
                b = g0 + zb * (g1 + zb * (g2 + zb * g3))
        else:
            b = self.b_const
        # (23)-(24): K_d = (1 − Ṫ) K̄_d acting on dẑ/dt − ż with dẑ/dt = (1 − Ṫ) ż(t − T)
        tel_x = kp0 * (zhx - zx) + r * kd0 * (r * vhx - vx)
        tel_y = kp1 * (zhy - zy) + r * kd1 * (r * vhy - vy)
        # (22): σ K_f (F_own − F̂_peer)
        ext_x = sg * kf0 * (fx - fhx)
        ext_y = sg * kf1 * (fy - fhy)
        # (14)/(21): z̈* = H⁻¹ (F_ext + F_tel − B ż)
        zdd_x = (ext_x + tel_x - b * vx) / h0
        zdd_y = (ext_y + tel_y - b * vy) / h1
        # (16): q̈* = J⁻¹ (z̈* − J̇ q̇)
        rx, ry = zdd_x - ax, zdd_y - ay
        # damped least squares near the stretched singularity (task_space.solve_jacobian)
        a0, a1 = solve_jacobian(j00, j01, j10, j11, rx, ry)
        # (18): τ = M q̈* + C q̇ + g + D q̇ − σ Jᵀ F_own
        self.tau[0] = m00 * a0 + m01 * a1 + n0 + d0 * v0 - sg * (j00 * fx + j10 * fy)
        self.tau[1] = m01 * a0 + m11 * a1 + n1 + d1 * v1 - sg * (j01 * fx + j11 * fy)
        # outbox order z, zd, own force, tick (checked against the layout in __init__)
        self.outbox[:] = (zx, zy, vx, vy, fx, fy, float(k))
        self._rows[k - self.ctx.k0] = (b, r, tel_x, tel_y, ext_x, ext_y, zdd_x, zdd_y)


@register("fr4c_impedance", DoNamerikawaParams, linear_refusal=(
    "fr4c_impedance is a task-space inverse-dynamics law on 2-DOF arms with a "
    "state-dependent (variable) damping: there is no 1-DOF linear two-port"))
def build_fr4c_impedance(params: DoNamerikawaParams, ctx: PairContext) -> ControllerPair:
    """Do & Namerikawa: task-space impedance control, four-channel force reflection (13)-(29)."""
    lm = _layout("F_op")
    ls = _layout("F_e")
    master = _FR4CSide(ctx.master, lm, ls, params, master=True)
    slave = _FR4CSide(ctx.slave, ls, lm, params, master=False)
    return ControllerPair(master, slave)
