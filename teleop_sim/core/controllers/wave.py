"""``kind = "wave_variables"``: wave-variable (scattering) coupling with wave impedance b.

Anderson & Spong (IEEE TAC 1989) showed that a delayed force-velocity channel is passive for any
constant delay once it transmits scattering (wave) variables; Niemeyer & Slotine (1991, 1997)
wrote it as the wave transform with wave impedance b (N·s/m, or N·m·s/rad), per joint::

    u = (b ẋ + F) / sqrt(2b)      (forward wave, master → slave)
    v = (b ẋ − F) / sqrt(2b)      (backward wave, slave → master)

Master (velocity in, force out): with the received v_m = v_s(t − T2)::

    F_m = b ẋ_m − sqrt(2b) v_m,    u_m = sqrt(2b) ẋ_m − v_m,    τ_m = −F_m − B_m ẋ_m

Slave (wave in, velocity command out): with the received u_s = u_m(t − T1), a PD coupling
F_s = B_s (ẋ_sd − ẋ_s) + K_s (x_sd − x_s) drives the slave towards the decoded command ẋ_sd and
its integral x_sd; F_s and ẋ_sd depend on each other through the transform
ẋ_sd = (sqrt(2b) u_s − F_s)/b, so they are solved together::

    F_s = [B_s (sqrt(2b) u_s / b − ẋ_s) + K_s (x_sd − x_s)] / (1 + B_s/b)
    ẋ_sd = (sqrt(2b) u_s − F_s) / b,    v_s = u_s − sqrt(2/b) F_s,    τ_s = F_s

and x_sd advances by Δt·ẋ_sd after the tick. Power balance per tick (an identity of the
transform): F_m ẋ_m = (u_m² − v_m²)/2 enters the channel at the master and F_s ẋ_sd =
(u_s² − v_s²)/2 leaves it at the slave, so the energy inside the channel is Σ over the waves in
flight of (u² + v²)/2·Δt ≥ 0 for any constant delays: the channel generates no energy. With
time-varying delays it does (not compensated here).

The master's velocity is its measured q̇ at tick k; no force sensor is used.

**Drift compensation** (``drift = "wave_integral"``; default ``"none"``). With the plain
transform the slave integrates every wave sample as often as the channel delivers it: a lost
packet repeats the previous sample, a reordered one is skipped, a growing delay stretches the
samples, a shrinking one drops them — so x_sd wanders away from x_m, by an amount that grows
each cycle when the delay varies in step with the motion (tested: ×3 over 3× the cycles).
Niemeyer & Slotine ("Telemanipulation with time delays", IJRR 23(9), 2004) transmit the wave
integrals instead; here each side sends, besides the wave, its running integral

    U_m(k) = Σ_{j<=k} u_m(j) Δt,        V_s(k) = Σ_{j<=k} v_s(j) Δt

and decodes the received wave as the increment of the newest integral it holds,
u_s(k) = (U_rx(k) − U_rx(k−1)) / Δt (zero while the held packet does not change, the whole
missed integral when a newer one arrives), and likewise v_m from V. Then
x_sd(k) = x_sd(0) + (sqrt(2b) U_rx(k) − Σ F_s Δt) / b exactly, whatever was lost, reordered or
delayed, and at rest (ẋ = 0, F_m = F_s = 0, every integral received) the transform's identities
U_m = sqrt(2b) x_m − V_m, V_s = U_s − sqrt(2/b) Σ F_s Δt give x_sd − x_sd(0) = x_m − x_m(0):
no drift (tested to 1e-6 m under jitter and 20 % loss, where the plain transform keeps
~1e-4 m). With a lossless constant delay both modes are the same (to rounding). The price:
a catch-up increment after a gap of m ticks carries energy up to m times what was sent over
the gap (Cauchy–Schwarz on (Σ u Δt)² / Δt), so the channel is passive only while every packet
arrives in order; Niemeyer & Slotine bound that with an energy-limited reconstruction, which is
not implemented here — wrap the scheme in ``tdpa`` for a passivity guarantee.
``space = "task"`` (planar 2-DOF arms): one wave pair per task axis on the tip velocity ẋ = J q̇,
F mapped as τ = Jᵀ F (:mod:`teleop_sim.core.controllers.task_space`); b, K_s, B_s, B_m in N·s/m and
N/m. Static contact transmits F_s = F_m, i.e. f_env = F_op, with x_sd − x_s = F_op / K_s (tested).

Traces: master ``u``, ``v``, ``F``, ``power`` (F_m ẋ_m); slave ``u``, ``v``, ``F``, ``xd_des``,
``x_des``, ``power`` (F_s ẋ_sd); with ``wave_integral`` ``u`` / ``v`` are the decoded waves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from pydantic import Field

from teleop_sim.core.analysis.model import LinearTeleoperator
from teleop_sim.core.analysis.wave import wave_teleoperator
from teleop_sim.core.controllers.base import (
    ControllerPair,
    Layout,
    PairContext,
    SiteContext,
    SiteController,
)
from teleop_sim.core.controllers.registry import register
from teleop_sim.core.controllers.task_space import SpaceOptions, task_space_pair
from teleop_sim.core.errors import ConfigError


class WaveParams(SpaceOptions):
    """Wave impedance and the slave's local PD (the same values on every joint)."""

    b: float = Field(gt=0, description="wave impedance b (N·s/m, or N·m·s/rad)")
    K_s: float = Field(ge=0, description="slave PD stiffness on x_sd − x_s (N/m or N·m/rad)")
    B_s: float = Field(gt=0, description="slave PD damping on ẋ_sd − ẋ_s (N·s/m or N·m·s/rad)")
    B_m: float = Field(0.0, ge=0, description="master local damping (N·s/m or N·m·s/rad)")
    drift: Literal["none", "wave_integral"] = Field(
        "none", description="position drift compensation: 'wave_integral' sends the running "
        "integrals U, V of the waves and decodes their increments (Niemeyer & Slotine 2004)")


def _wave_from_integral(total: np.ndarray, last: np.ndarray, dt: float) -> np.ndarray:
    """The wave of this tick, (W_k − W_last)/Δt, from the newest received running integral
    W = Σ w Δt (``drift = "wave_integral"``, Niemeyer & Slotine 2004); ``last`` (the integral
    decoded before, updated in place) makes a lost or late packet's share arrive with the next."""
    wave = (total - last) / dt
    last[:] = total
    return wave


class WaveMaster(SiteController):
    """Master transform: sends u_m, displays F_m (see module docstring)."""

    def __init__(self, ctx: SiteContext, layout: Layout, peer: Layout, p: WaveParams) -> None:
        super().__init__(ctx, layout, peer)
        self.b = p.b
        self.r = math.sqrt(2.0 * p.b)
        self.B_m = p.B_m
        self._v = peer["v"]
        self._u = layout["u"]
        self.add_traces("u", "v", "F", "power")
        self.dt = ctx.dt
        self.integral = p.drift == "wave_integral"
        if self.integral:
            self._V, self._U = peer["V"], layout["U"]
        self.U: Any = 0.0  # Σ u Δt sent so far (base.values: a float or (n,))
        self.V_prev = np.zeros(self.n)  # the last received Σ v Δt

    def reset(self) -> None:
        super().reset()
        # the slave at rest sends v = 0 until its first packet arrives
        self.outbox[self._u] = self.r * self.view.qd
        self.U = self.values(np.zeros(self.n))
        self.V_prev[:] = 0.0
        if self.integral:
            self.outbox[self._U] = 0.0

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        # one law for any joint count: floats on one joint, (n,) arrays otherwise (base.values)
        xd = self.values(self.view.qd)
        if self.integral:
            v = self.values(_wave_from_integral(inbox[self._V], self.V_prev, self.dt))
        else:
            v = self.values(inbox[self._v])
        F = self.b * xd - self.r * v
        u = self.r * xd - v
        self.tau[:] = -F - self.B_m * xd
        self.outbox[self._u] = u
        if self.integral:
            self.U = self.U + u * self.dt
            self.outbox[self._U] = self.U
        row, tr = k - self.ctx.k0, self.traces
        tr["u"][row] = u
        tr["v"][row] = v
        tr["F"][row] = F
        tr["power"][row] = F * xd


class WaveSlave(SiteController):
    """Slave transform with the PD coupling solved together with the decoded velocity."""

    def __init__(self, ctx: SiteContext, layout: Layout, peer: Layout, p: WaveParams) -> None:
        super().__init__(ctx, layout, peer)
        self.b = p.b
        self.r = math.sqrt(2.0 * p.b)
        self.K = p.K_s
        self.B = p.B_s
        self.den = 1.0 + p.B_s / p.b
        self.dt = ctx.dt
        self._u = peer["u"]
        self._v = layout["v"]
        self.x_des: Any = 0.0  # the slave's desired position (base.values: a float or (n,))
        self.add_traces("u", "v", "F", "xd_des", "x_des", "power")
        self.integral = p.drift == "wave_integral"
        if self.integral:
            self._U, self._V = peer["U"], layout["V"]
        self.V: Any = 0.0  # Σ v Δt sent so far (base.values: a float or (n,))
        self.U_prev = np.zeros(self.n)  # the last received Σ u Δt

    def reset(self) -> None:
        super().reset()
        self.x_des = self.values(self.view.q.copy())
        self.outbox[self._v] = 0.0
        self.V = self.values(np.zeros(self.n))
        self.U_prev[:] = 0.0
        if self.integral:
            self.outbox[self._V] = 0.0

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        # one law for any joint count: floats on one joint, (n,) arrays otherwise (base.values)
        x = self.values(self.view.q)
        xd = self.values(self.view.qd)
        if self.integral:
            u = self.values(_wave_from_integral(inbox[self._U], self.U_prev, self.dt))
        else:
            u = self.values(inbox[self._u])
        xs = self.x_des
        F = (self.B * (self.r * u / self.b - xd) + self.K * (xs - x)) / self.den
        w = (self.r * u - F) / self.b
        v = u - 2.0 * F / self.r
        self.tau[:] = F
        self.outbox[self._v] = v
        if self.integral:
            self.V = self.V + v * self.dt
            self.outbox[self._V] = self.V
        row, tr = k - self.ctx.k0, self.traces
        tr["u"][row] = u
        tr["v"][row] = v
        tr["F"][row] = F
        tr["xd_des"][row] = w
        tr["x_des"][row] = xs
        tr["power"][row] = F * w
        self.x_des = xs + self.dt * w


def _linear(params: WaveParams, plant: tuple[float, float, float, float], T1: float,
            T2: float) -> LinearTeleoperator:
    """The registered linear model: :func:`two_port` on the plant (m_m, b_m, m_s, b_s)."""
    return two_port(params, Plant(*plant), T1=T1, T2=T2)


@register("wave_variables", WaveParams, linear=_linear)
def build_wave(params: WaveParams, ctx: PairContext) -> ControllerPair:
    """Wave variables (Anderson–Spong scattering, Niemeyer–Slotine transform) with impedance b."""
    if params.space == "task":
        return task_space_pair(lambda c: _build_joint(params, c), ctx, params.compensation)
    return _build_joint(params, ctx)


def _build_joint(params: WaveParams, ctx: PairContext) -> ControllerPair:
    if ctx.master.n != ctx.slave.n:
        raise ConfigError(f"wave_variables needs arms with equal joint counts; master has "
                          f"{ctx.master.n}, slave {ctx.slave.n}")
    n = ctx.master.n
    integral = params.drift == "wave_integral"
    lm = Layout([("u", n), ("U", n)] if integral else [("u", n)])
    ls = Layout([("v", n), ("V", n)] if integral else [("v", n)])
    return ControllerPair(WaveMaster(ctx.master, lm, ls, params),
                          WaveSlave(ctx.slave, ls, lm, params))


# ------------------------------------------------------------------------------------------
# frequency-domain view


@dataclass(frozen=True)
class Plant:
    """Mass-damper plants m ẍ + b ẋ of both sides (kg, N·s/m or rotary units)."""

    m_m: float
    b_m: float
    m_s: float
    b_s: float


def two_port(params: WaveParams, plant: Plant, T1: float = 0.0,
             T2: float = 0.0) -> LinearTeleoperator:
    """Two-port of this family (joint space, 1-DOF) on mass-damper plants, exact delays (s):
    :func:`teleop_sim.core.analysis.wave.wave_teleoperator`, the closed form of the wave transform
    with this family's b, K_s, B_s, B_m (variables [I1, I2, V1, V2] = [ẋ_m, −ẋ_s, f_h, f_env])."""
    if params.space != "joint":
        raise ConfigError("the wave-variable two-port is the joint-space 1-DOF one; "
                          f"found space = '{params.space}'")
    return wave_teleoperator(b=params.b, K_s=params.K_s, B_s=params.B_s, B_m=params.B_m,
                             m_m=plant.m_m, b_m=plant.b_m, m_s=plant.m_s, b_s=plant.b_s,
                             T1=T1, T2=T2)
