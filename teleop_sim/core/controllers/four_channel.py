"""``kind = "four_channel"``: Delgado et al.'s generic four-channel scheme (Sensors 2016, seed 003).

Per joint (the same constants on every joint; master and slave need equal joint counts), with
plants P_m x_m = f_m, P_s x_s = f_s (eq. 1; P = M s² + B s for the Omni, eq. 24) and

    f_m = f_h − f_mc,   f_mc = C_m x_m + C_2 f_sd + C_4 x_sd − C_6 f_h                   (5)
    f_s = f_e + f_sc,   f_sc = −C_s x_s + C_3 f_md + C_1 x_md + C_5 f_e                  (6)

where ``_d`` marks a signal received over the channel. Positions are measured from a reference
pose, x = q − q_ref (``reference``): by default each side's initial pose, so a run starts at
rest in the scheme's equilibrium whatever q0 is (on a multi-joint arm, absolute joint angles
would pull both arms towards q = 0 — for planar_2dof the stretched, singular pose);
``reference = "zero"`` gives the absolute coordinates of Delgado's linear models (Fig. 9 starts
from an offset and returns to 0), or an explicit pose per side.

Sign conventions are the paper's, not the runtime's: f_h is the force the operator applies to
the master (= −``force_world`` of the master hand sensor) and f_e the force the *environment
applies to the slave* (= −``force_world`` of the slave tool sensor, i.e. minus the runtime's
f_s). The motor commands are τ_m = −f_mc and τ_s = f_sc.

``exchange = "plant"`` (default, eqs 5-6 and A2): each side sends (x, ẋ, f) with f its plant
force f_m = f_h − f_mc or f_s = f_e + f_sc. ``exchange = "external"`` (Appendix B, eq. B1): the
classical 4C that sends the external forces f_h, f_e instead.

C_m, C_s, C_1, C_4 act on positions and may be PD transfer functions C(s) = kp + kv·s (a table
``{ kp = ..., kv = ... }``; a bare number is kp); kv·s is evaluated with the measured joint
velocity q̇ at tick k (own side) or the received q̇ (other side), never by differencing. C_2,
C_3, C_5, C_6 act on forces and are constants. Forces f_h, f_e are the hand/tool force sensors
mapped to the joint (Jᵀf), i.e. the previous physics step's interaction force, as a sampled
sensor reads it. No accelerations are used.

Presets (Table 1 and eq. 25, constants from :func:`teleop_sim.core.analysis.delgado.
delgado_scheme_gains`; C_m = C_s = K, C_5 = C_6 = K')::

    preset      C1   C2      C3   C4      zero-delay poles for P = 0.001 s² + 0.02 s, K = 0.1
    PE          K    0       0    −K      0, −20, −10 ± 10i
    FP          0    0       1    −K      −18.7 ± 5i, −1.3 ± 5i
    PF          K    −1      0    0       −18.7 ± 5i, −1.3 ± 5i
    3C-i        K    −1      0    −K      0, −20, −10, −10
    3C-ii       K    0       1    −K      0, −20, −10, −10
    gamma-4C    K    −1/γ    1    −K/γ    −10 (×4), for any γ > 1
    custom      0    0       0    0       (give C1 ... C6 explicitly)

Any C_i given explicitly overrides the preset's value.

With C_2·C_3 ≠ 0 the transmitted forces also form a loop through the channel, f_m → f_s → f_m,
with gain −C_2·C_3 per round trip (1/γ for γ-4C). In continuous time without delay it is an
algebraic loop (hence Δ_Λ's factor 1 − 1/γ and the ill-posedness at γ = 1, Remark 3); with any
delay — and at zero delay the remote part of the sent plant force still crosses in one tick
(:mod:`teleop_sim.core.channel.exchange`) — it is a neutral-type mode decaying by 1/γ per round
trip, which
is why γ must exceed 1 here too (on the planar 2-DOF arms against a rubber wall, γ = 1.07 rings
for seconds; γ = 2 and Delgado's experimental 12 settle).

``space = "task"`` (planar 2-DOF arms): eqs (5)-(6) per task axis with x = z − z(q_0) the tip
measured from its start (so the local terms C_m x_m, C_s x_s pull towards the starting tip, not
the base origin), f_h, f_e the tip force sensors in world x, y, and the force mapped as τ = Jᵀ F
(:mod:`teleop_sim.core.controllers.task_space`). At rest (plant forces 0): f_h = C_m x_m + C_4 x_s −
C_6 f_h and −f_e = −C_s x_s + C_1 x_m + C_5 f_e, tested for γ-4C against a wall.

Traces: ``f_ext`` (the measured f_h or f_e) and ``tau_cmd`` (−f_mc or f_sc before the dead-zone
compensation), per joint.

Dead-zone pre-compensation (eq. 22): the Omni's input dead zone f_ef = DZ(f_i; D_pos, D_neg) is
undone by writing f_i = DZ(f; −D_pos, −D_neg), i.e. τ + D_pos for τ > 0, τ − D_neg for τ < 0
and 0 for τ = 0, to the motor. The transmitted plant force uses the uncompensated value (the
force the compensation is meant to produce). The omni arm models the dead zone as joint
Coulomb friction (``frictionloss``), which equals the dead zone while the joint moves in the
direction of the force; elsewhere the compensation only approximates the linear plant.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from pydantic import Field, PrivateAttr, model_validator

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.controllers.base import (
    ControllerPair,
    JointForce,
    Layout,
    PairContext,
    SiteContext,
    SiteController,
)
from teleop_sim.core.controllers.registry import register
from teleop_sim.core.controllers.task_space import SpaceOptions, task_space_pair
from teleop_sim.core.errors import ConfigError

if TYPE_CHECKING:  # the analysis package imports matplotlib: loaded only when a two-port is built
    from teleop_sim.core.analysis.model import LinearTeleoperator

Preset = Literal["PE", "FP", "PF", "3C-i", "3C-ii", "gamma-4C", "custom"]
POSITION_GAINS = ("C_m", "C_s", "C1", "C4")
FORCE_GAINS = ("C2", "C3", "C5", "C6")


class PDGain(ConfigModel):
    """C(s) = kp + kv·s acting on a position."""

    kp: float = Field(0.0, description="proportional part (force per m or rad)")
    kv: float = Field(0.0, description="derivative part (force per m/s or rad/s)")


class DeadZone(ConfigModel):
    """Input dead-zone widths of eq. (22), in actuator units (N·m or N; machine units in the
    paper), and the sides whose motor commands are pre-compensated."""

    pos: float = Field(ge=0, description="D_pos: dead-zone width for positive commands")
    neg: float | None = Field(None, ge=0, description="D_neg (default: D_pos)")
    side: Literal["both", "master", "slave"] = Field("both", description="compensated sides")


class ReferencePose(ConfigModel):
    """An explicit reference pose per side (rad or m per joint)."""

    master: list[float] = Field(description="master joint coordinates the local terms act about")
    slave: list[float] = Field(description="slave joint coordinates the local terms act about")


class FourChannelParams(SpaceOptions):
    """Delgado et al. 4C: a preset (Table 1, eq. 25) plus optional per-controller overrides."""

    preset: Preset = Field("gamma-4C", description="scheme of Table 1 / eq. 25")
    K: float = Field(0.1, gt=0, description="local gain C_m = C_s = K (force per m or rad); "
                     "Table 1: 0.1")
    gamma: float | None = Field(None, description="γ > 1 of the γ-4C scheme (Table 1: 1.07, "
                                "experiments: 12); only for preset gamma-4C")
    K_prime: float = Field(0.0, description="force feed-through C_5 = C_6 = K' (Table 1: 0)")
    C_m: float | PDGain | None = Field(None, description="master local controller (overrides K)")
    C_s: float | PDGain | None = Field(None, description="slave local controller (overrides K)")
    C1: float | PDGain | None = Field(None, description="slave: gain on received x_m")
    C4: float | PDGain | None = Field(None, description="master: gain on received x_s")
    C2: float | None = Field(None, description="master: gain on received slave force")
    C3: float | None = Field(None, description="slave: gain on received master force")
    C5: float | None = Field(None, description="slave: feed-through of f_e")
    C6: float | None = Field(None, description="master: feed-through of f_h")
    exchange: Literal["plant", "external"] = Field(
        "plant", description="'plant': send f_m, f_s (eqs 5-6); 'external': send f_h, f_e "
        "(classical 4C, eq. B1)")
    deadzone: DeadZone | None = Field(None, description="eq. 22 pre-compensation")
    reference: Literal["initial", "zero"] | ReferencePose = Field(
        "initial", description="pose the positions x = q − q_ref are measured from: 'initial' "
        "(each side's q0, default), 'zero' (absolute joint coordinates, as in Delgado's linear "
        "models), or { master = [...], slave = [...] }")

    _gains: dict[str, tuple[float, float]] = PrivateAttr(default_factory=dict)

    @model_validator(mode="after")
    def _resolve(self) -> FourChannelParams:
        if self.space == "task" and self.deadzone is not None:
            raise ValueError("deadzone pre-compensates joint actuators; it cannot be combined "
                             "with space = 'task'")
        if self.preset == "custom":
            if self.gamma is not None:
                raise ValueError("gamma is a parameter of preset 'gamma-4C' only")
            base = {"C1": 0.0, "C2": 0.0, "C3": 0.0, "C4": 0.0, "C5": self.K_prime,
                    "C6": self.K_prime, "C_m": self.K, "C_s": self.K}
        else:
            from teleop_sim.core.analysis.delgado import delgado_scheme_gains

            if self.preset == "gamma-4C" and self.gamma is None:
                raise ValueError("preset 'gamma-4C' needs gamma > 1 (Table 1 uses 1.07)")
            base = delgado_scheme_gains(self.preset, K=self.K, gamma=self.gamma,
                                        K_prime=self.K_prime)
        gains: dict[str, tuple[float, float]] = {}
        for name in POSITION_GAINS + FORCE_GAINS:
            value = getattr(self, name)
            if value is None:
                gains[name] = (float(base[name]), 0.0)
            elif isinstance(value, PDGain):
                gains[name] = (value.kp, value.kv)
            else:
                gains[name] = (float(value), 0.0)
        self._gains = gains
        return self

    @property
    def gains(self) -> dict[str, tuple[float, float]]:
        """Resolved (kp, kv) of every controller C_m, C_s, C1 ... C6 (kv = 0 for forces)."""
        return dict(self._gains)


def deadzone_compensate(tau: float, d_pos: float, d_neg: float) -> float:
    """Inverse dead zone DZ(τ; −D_pos, −D_neg) of eq. (22) (scalar)."""
    if tau > 0.0:
        return tau + d_pos
    if tau < 0.0:
        return tau - d_neg
    return 0.0


class _Side(SiteController):
    """One side of eqs (5)/(6). ``master`` selects the equation; gains are per-joint floats."""

    def __init__(self, ctx: SiteContext, layout: Layout, peer: Layout,
                 params: FourChannelParams, master: bool) -> None:
        super().__init__(ctx, layout, peer)
        g = params.gains
        self.is_master = master
        if master:
            # f_mc = C_m x + C_2 f_d + C_4 x_d − C_6 f_h;  τ = −f_mc
            (lp, lv), (rp, rv) = g["C_m"], g["C4"]
            self.lp, self.lv = -lp, -lv
            self.rp, self.rv = -rp, -rv
            self.cf = -g["C2"][0]
            self.cx = g["C6"][0]
        else:
            # f_sc = −C_s x + C_3 f_d + C_1 x_d + C_5 f_e;  τ = f_sc
            (lp, lv), (rp, rv) = g["C_s"], g["C1"]
            self.lp, self.lv = -lp, -lv
            self.rp, self.rv = rp, rv
            self.cf = g["C3"][0]
            self.cx = g["C5"][0]
        self.send_plant = params.exchange == "plant"
        ref = params.reference
        self._ref_kind = ref if isinstance(ref, str) else "pose"
        if isinstance(ref, ReferencePose):
            pose = ref.master if master else ref.slave
            if len(pose) != self.n:
                raise ConfigError(f"four_channel reference.{'master' if master else 'slave'} "
                                  f"has {len(pose)} values; expected {self.n} (one per joint)")
            self.q_ref = np.array(pose, dtype=float)
        else:
            self.q_ref = np.zeros(self.n)
        dz = params.deadzone
        side = "master" if master else "slave"
        self.dz = dz is not None and dz.side in ("both", side)
        self.d_pos = dz.pos if dz is not None else 0.0
        self.d_neg = (dz.neg if dz.neg is not None else dz.pos) if dz is not None else 0.0
        # where x, ẋ, f start in the received and in the sent packet (each n wide)
        self._in = (peer["x"].start, peer["xd"].start, peer["f"].start)
        self._out = (layout["x"].start, layout["xd"].start, layout["f"].start)
        # Delgado's f_h and f_e both push *on* the arm: the base's convention (operator on
        # master) on the master, its negative on the slave (environment on slave) — i.e. minus
        # the force the arm exerts on its hand/tool, −force_world, on both sides
        self._f1 = JointForce(self.view, -1.0) if self.n == 1 else None
        self.add_traces("f_ext", "tau_cmd")
        # (rows, n) views of the trace buffers, written joint by joint (one joint: (rows, 1))
        rows = self.ctx.n_ticks
        self._tr_f = self.traces["f_ext"].reshape(rows, -1)
        self._tr_u = self.traces["tau_cmd"].reshape(rows, -1)

    def _external(self) -> list[float]:
        """f_h (master) or f_e (slave) per joint (the cheap one-joint reader, else Jᵀ of
        −force_world)."""
        if self._f1 is not None:
            return [self._f1()]
        return self.view.generalized(-self.view.force_world()).tolist()

    def reset(self) -> None:
        super().reset()
        if self._ref_kind == "initial":
            self.q_ref[:] = self.view.q  # the pose the run starts from
        self._q_ref = self.q_ref.tolist()
        self._x = [0.0] * self.n  # x = q − q_ref of the last measure, per joint
        self._v = [0.0] * self.n
        self._fe = [0.0] * self.n
        # the first packets carry only the local part of the force (the remote terms need a
        # packet). For γ-4C that is exactly the self-consistent rest value at q0 (the remote
        # terms cancel: f_m = −K x_m(0)); for FP/3C-ii it lacks K x_s(0), a one-off pulse.
        self._r = [0.0] * self.n  # remote terms of the last command, per joint
        self._measured = -1
        self.measure(-1, 0.0)

    def measure(self, k: int, t: float) -> None:
        """x_k, ẋ_k and the force sensor's f_h (or f_e) into the outbox.

        The plant force sent is f_ext,k + the local terms (C_m x, C_6 f_h or C_s x, C_5 f_e of
        tick k) + the remote terms of the command computed at tick k−1: everything this side
        forms from its own tick-k measurements is current, only the part that needs the
        received packet is one tick old. (Sending f_ext,k + the whole command of tick k−1
        instead would break the cancellation of the position terms inside γ-4C's force loop,
        C_2·C_s x_s against C_4 x_s, and split its quadruple pole by ~1.8 /s at 0.1 ms.)
        """
        self._measured = k
        ox, ov, of = self._out
        out = self.outbox
        xs, vs, fes = self.view.q.tolist(), self.view.qd.tolist(), self._external()
        # the law on per-joint Python floats, for any joint count (as in pd)
        for j in range(self.n):
            x = xs[j] - self._q_ref[j]
            v, fe = vs[j], fes[j]
            loc = self.lp * x + self.lv * v + self.cx * fe
            self._x[j] = x
            out[ox + j] = x
            out[ov + j] = v
            # before the first step there is no remote part (reset's packet: fe + loc exactly)
            plant = fe + loc + self._r[j] if k > 0 else fe + loc
            out[of + j] = plant if self.send_plant else fe
        self._v, self._fe = vs, fes

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        if self._measured != k:
            self.measure(k, t)
        ix, iv, if_ = self._in
        of = self._out[2]
        rx = inbox.tolist()
        row = k - self.ctx.k0
        for j in range(self.n):
            x, v, fe = self._x[j], self._v[j], self._fe[j]
            xr, vr, fr = rx[ix + j], rx[iv + j], rx[if_ + j]
            # eqs (5)/(6) summed in one fixed order; the remote part is kept for measure()
            u = (self.lp * x + self.lv * v + self.rp * xr + self.rv * vr + self.cf * fr
                 + self.cx * fe)
            self._r[j] = self.rp * xr + self.rv * vr + self.cf * fr
            self.tau[j] = deadzone_compensate(u, self.d_pos, self.d_neg) if self.dz else u
            self.outbox[of + j] = fe + u if self.send_plant else fe
            self._tr_f[row, j] = fe
            self._tr_u[row, j] = u


def _linear(params: FourChannelParams, plant: tuple[float, float, float, float], T1: float,
            T2: float) -> LinearTeleoperator:
    """The registered linear model: :func:`two_port` on the plant (m_m, b_m, m_s, b_s)."""
    return two_port(params, Plant(*plant), T1=T1, T2=T2)


@register("four_channel", FourChannelParams, linear=_linear)
def build_four_channel(params: FourChannelParams, ctx: PairContext) -> ControllerPair:
    """Delgado et al. generic 4C (eqs 5-6): PE, FP, PF, 3C-i, 3C-ii, γ-4C (Table 1, eq. 25)."""
    if params.space == "task":
        return task_space_pair(lambda c: _build_joint(params, c), ctx, params.compensation)
    return _build_joint(params, ctx)


def _build_joint(params: FourChannelParams, ctx: PairContext) -> ControllerPair:
    if ctx.master.n != ctx.slave.n:
        raise ConfigError(f"four_channel needs arms with equal joint counts; master has "
                          f"{ctx.master.n}, slave {ctx.slave.n}")
    n = ctx.master.n
    lm = Layout([("x", n), ("xd", n), ("f", n)])
    ls = Layout([("x", n), ("xd", n), ("f", n)])
    return ControllerPair(_Side(ctx.master, lm, ls, params, True),
                          _Side(ctx.slave, ls, lm, params, False))


# ------------------------------------------------------------------------------------------
# frequency-domain view


@dataclass(frozen=True)
class Plant:
    """P = M s² + B s of each side (eq. 24), SI or the paper's machine units."""

    M_m: float
    B_m: float
    M_s: float | None = None
    B_s: float | None = None


def two_port(params: FourChannelParams, plant: Plant, T1: float = 0.0,
             T2: float = 0.0) -> LinearTeleoperator:
    """The 4C two-port with exact delays e^{−sT1}, e^{−sT2} (T in s):
    :func:`teleop_sim.core.analysis.delgado.delgado_4c` with this family's constants, the
    velocity parts of its PD controllers C(s) = kp + kv·s, and its exchange. Port convention of
    :mod:`teleop_sim.core.analysis.twoport`: [I1, I2, V1, V2] = [ẋ_m, −ẋ_s, f_h, −f_e] (V2 is
    the force on the environment, minus Delgado's f_e)."""
    from teleop_sim.core.analysis.delgado import delgado_4c

    g = params.gains
    return delgado_4c(**{name: kp for name, (kp, _) in g.items()},
                      kv={name: kv for name, (_, kv) in g.items()
                          if name in POSITION_GAINS and kv != 0.0},
                      exchange=params.exchange, M_m=plant.M_m, B_m=plant.B_m,
                      M_s=plant.M_s, B_s=plant.B_s, T1=T1, T2=T2, gamma=params.gamma,
                      scheme=params.preset, label=f"{params.preset} ({params.exchange} forces)")


def characteristic_polynomial(params: FourChannelParams, plant: Plant) -> np.ndarray:
    """Zero-delay Δ_Λ(s) (eq. 11 for 'plant', eq. B5 for 'external'), ascending coefficients:
    :func:`teleop_sim.core.analysis.delgado.delgado_characteristic_polynomial` of
    :func:`two_port`."""
    from teleop_sim.core.analysis.delgado import delgado_characteristic_polynomial

    return delgado_characteristic_polynomial(two_port(params, plant))
