"""``kind = "impedance_loopback"``: Cho & Park's master/slave impedance controllers with force
loop-back (KSME Int. J. 2004, seed 001).

1-DOF per side; the master may be rotary and the slave linear (Table 2: k_p in m/rad, k_f in m).
Plants (eqs 1-2), x in rad or m, f in N·m or N::

    m_m ẍ_m + b_m ẋ_m = u_m + f_h          f_h: force the operator applies to the master
    m_s ẍ_s + b_s ẋ_s = u_s − f_e          f_e: force the slave applies to its environment

Desired impedances (eqs 4, 6) with the delayed signals x_m^d = x_m(t − T1), f_h^d = f_h(t − T1),
f_e^d = f_e(t − T2), f_e^dd = f_e(t − T1 − T2)::

    m̄_m ẍ_m + b̄_m ẋ_m + k̄_m x_m = f_h − k_f f_e^d
    m̄_s (ẍ_s − k_p ẍ_m^d) + b̄_s (ẋ_s − k_p ẋ_m^d) + k̄_s (x_s − k_p x_m^d) = −f_e

Control laws (5) and (7): their coefficients are
:func:`teleop_sim.core.analysis.cho_park.cho_park_law` (written there once, with the equations; the
two-port :func:`two_port` is built from the same coefficients).

Reading of the OCR'd eq. (7): its f_e coefficient prints as (m̄_m − m_s)/m̄_m and its first
term as (b_s − (m/m̄_s) b̄_s). Eliminating ẍ_s from (2) and (6), with ẍ_m^d taken from (4)
delayed by T1, gives (m̄_s − m_s)/m̄_s = 1 − r_s and m = m_s; that is also the only reading for
which the paper's own h22 = s/(m̄_s s² + b̄_s s + k̄_s) (eq. 9) holds, so it is used here.

Force loop-back: the slave sends f_e, the master echoes the f_e^d it received, and the slave
receives f_e^dd = f_e(t − T1 − T2) without knowing either delay. The slave's eq. (7) also needs
f_h^d, so the master sends (x_m, ẋ_m, f_h, f_e^d) and the slave (x_s, ẋ_s, f_e).

Sensors: x, ẋ are the joint's q, q̇ at tick k; f_h and f_e are the hand/tool force sensors
(:meth:`~teleop_sim.core.world.ArmView.force_world` mapped to the joint by Jᵀ), i.e. the force of
the previous physics step, as a sampled force sensor reads it. The plant parameters m, b in
(5), (7) default to the arm's own model (Pinocchio M(q0) including armature, and the joint's
viscous damping), excluding the hand and any grasped object (those sit beyond the sensors).
A large r_m = m_m/m̄_m multiplies the one-step-old f_h by (r_m − 1): with a heavy hand on the
master, (r_m − 1) m_hand/(m_m + m_hand) < 1 is needed for that sampled feedback to be stable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field

from teleop_sim.core.analysis.cho_park import (
    TABLE2_COMMON,
    TABLE2_STABLE,
    TABLE2_UNSTABLE,
    ChoParkLaw,
    cho_park,
    cho_park_law,
)
from teleop_sim.core.analysis.model import LinearTeleoperator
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
from teleop_sim.core.errors import ConfigError


class DesiredImpedance(ConfigModel):
    """Target impedance m̄ ẍ + b̄ ẋ + k̄ x of one side (eqs 4, 6)."""

    mass: float = Field(gt=0, description="m̄ (kg, or kg·m² for a rotary master)")
    damping: float = Field(ge=0, description="b̄ (N·s/m, or N·m·s/rad)")
    stiffness: float = Field(ge=0, description="k̄ (N/m, or N·m/rad)")


class PlantModel(ConfigModel):
    """Plant m ẍ + b ẋ of eqs 1-2 as the controller models it."""

    mass: float = Field(gt=0, description="m (kg, or kg·m²)")
    damping: float = Field(0.0, ge=0, description="b (N·s/m, or N·m·s/rad)")


class ChoParkParams(ConfigModel):
    """Cho & Park impedance controllers (eqs 5, 7) with scale factors k_p, k_f (eq. 3)."""

    master_impedance: DesiredImpedance = Field(
        description="desired master impedance m̄_m, b̄_m, k̄_m (Table 2: 0.02 kg·m², "
        "0.05 N·m·s, 0.04 N·m)")
    slave_impedance: DesiredImpedance = Field(
        description="desired slave impedance m̄_s, b̄_s, k̄_s (Table 2 stable set: 0.09 kg, "
        "5.5 N·s/m, 45 N/m; unstable set: 0.09, 3.73, 80)")
    k_p: float = Field(1.0, gt=0, description="position scale x_s = k_p x_m (m/rad for a rotary "
                       "master and linear slave; Table 2: 0.1)")
    k_f: float = Field(1.0, gt=0, description="force scale f_h = k_f f_e (m, i.e. N·m per N, for "
                       "a rotary master; Table 2: 0.05)")
    plant_master: PlantModel | None = Field(
        None, description="master plant m_m, b_m used in eq. 5; default: the arm's own model")
    plant_slave: PlantModel | None = Field(
        None, description="slave plant m_s, b_s used in eq. 7; default: the arm's own model")


def _impedance(values: dict[str, float], side: str) -> dict[str, float]:
    return {"mass": values[f"mbar_{side}"], "damping": values[f"bbar_{side}"],
            "stiffness": values[f"kbar_{side}"]}


#: Cho & Park Table 2 as ``[controller]`` tables: ``TABLE2["stable"]`` / ``TABLE2["unstable"]``
#: (:data:`teleop_sim.core.analysis.cho_park.TABLE2_COMMON`, ``TABLE2_STABLE``, ``TABLE2_UNSTABLE``
#: in this family's keys; T_max = 1.5 s).
TABLE2 = {
    name: {"kind": "impedance_loopback", "k_p": TABLE2_COMMON["k_p"],
           "k_f": TABLE2_COMMON["k_f"], "master_impedance": _impedance(TABLE2_COMMON, "m"),
           "slave_impedance": _impedance(slave, "s")}
    for name, slave in (("stable", TABLE2_STABLE), ("unstable", TABLE2_UNSTABLE))
}


def law(params: ChoParkParams, master: PlantModel, slave: PlantModel) -> ChoParkLaw:
    """The coefficients of (5), (7) for these parameters and plant models."""
    mi, si = params.master_impedance, params.slave_impedance
    return cho_park_law(mbar_m=mi.mass, bbar_m=mi.damping, kbar_m=mi.stiffness,
                        mbar_s=si.mass, bbar_s=si.damping, kbar_s=si.stiffness,
                        k_p=params.k_p, k_f=params.k_f, m_m=master.mass, b_m=master.damping,
                        m_s=slave.mass, b_s=slave.damping)


@dataclass(frozen=True)
class Plant1DOF:
    """Real plant parameters of both sides for the two-port (eqs 1-2)."""

    master_mass: float
    master_damping: float
    slave_mass: float
    slave_damping: float


def identify_plant(ctx: SiteContext) -> PlantModel:
    """m = M(q0) (Pinocchio, with armature) and b = the joint's viscous damping of a 1-DOF arm."""
    if ctx.n != 1:
        raise ConfigError(f"impedance_loopback: the {ctx.side} arm has {ctx.n} joints "
                          f"({', '.join(ctx.view.info.joints)}); Cho & Park's controllers are "
                          "1-DOF: lock the other joints (e.g. lock = [\"shoulder\", \"elbow\"])")
    dyn = ctx.dynamics()
    mass = float(dyn.mass_matrix(np.array(ctx.view.q, dtype=float))[0, 0])  # type: ignore[attr-defined]
    damping = float(dyn.damping[0])  # type: ignore[attr-defined]
    return PlantModel(mass=mass, damping=damping)


class ChoParkMaster(SiteController):
    """Eq. (5). Sends x_m, ẋ_m, f_h and echoes the received f_e^d (the loop-back)."""

    def __init__(self, ctx: SiteContext, layout: Layout, peer: Layout, c: ChoParkLaw) -> None:
        super().__init__(ctx, layout, peer)
        self.c_v, self.c_fh, self.c_fe, self.c_x = c.m_v, c.m_fh, c.m_fe, c.m_x
        self.f_h = JointForce(self.view, self.force_sign)  # f_h: operator on master
        self._in_fe = peer["f_e"].start
        self._o = [layout[n].start for n in ("x", "xd", "f_h", "f_e_echo")]
        self.add_traces("f_h", per_joint=False)

    def reset(self) -> None:
        super().reset()
        o = self._o
        self.outbox[o[0]] = self.view.q[0]
        self.outbox[o[1]] = self.view.qd[0]
        self.outbox[o[2]] = self.f_h()
        self.outbox[o[3]] = 0.0

    def measure(self, k: int, t: float) -> None:
        """x_m, ẋ_m, f_h of tick k; the echo keeps the f_e^d received at tick k−1."""
        o, out = self._o, self.outbox
        out[o[0]] = self.view.q[0]
        out[o[1]] = self.view.qd[0]
        out[o[2]] = self.f_h()

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        x = float(self.view.q[0])
        v = float(self.view.qd[0])
        f_h = self.f_h()
        f_e_d = float(inbox[self._in_fe])
        self.tau[0] = self.c_v * v + self.c_fh * f_h - self.c_fe * f_e_d - self.c_x * x
        o, out = self._o, self.outbox
        out[o[0]] = x
        out[o[1]] = v
        out[o[2]] = f_h
        out[o[3]] = f_e_d
        self.traces["f_h"][k - self.ctx.k0] = f_h


class ChoParkSlave(SiteController):
    """Eq. (7) with f_e^dd taken from the master's echo. Sends x_s, ẋ_s, f_e."""

    def __init__(self, ctx: SiteContext, layout: Layout, peer: Layout, c: ChoParkLaw) -> None:
        super().__init__(ctx, layout, peer)
        self.c_v, self.c_x, self.c_fh = c.s_v, c.s_x, c.s_fh
        self.c_vm, self.c_xm, self.c_fe, self.c_fedd = c.s_vm, c.s_xm, c.s_fe, c.s_fedd
        self.f_e = JointForce(self.view, self.force_sign)  # f_e: slave on environment
        self._i = [peer[n].start for n in ("x", "xd", "f_h", "f_e_echo")]
        self._o = [layout[n].start for n in ("x", "xd", "f_e")]
        self.add_traces("f_e_dd", "f_e", per_joint=False)

    def reset(self) -> None:
        super().reset()
        o = self._o
        self.outbox[o[0]] = self.view.q[0]
        self.outbox[o[1]] = self.view.qd[0]
        self.outbox[o[2]] = self.f_e()

    def measure(self, k: int, t: float) -> None:
        """x_s, ẋ_s, f_e of tick k (all measurements)."""
        o, out = self._o, self.outbox
        out[o[0]] = self.view.q[0]
        out[o[1]] = self.view.qd[0]
        out[o[2]] = self.f_e()

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        x = float(self.view.q[0])
        v = float(self.view.qd[0])
        f_e = self.f_e()
        i = self._i
        xm = float(inbox[i[0]])
        vm = float(inbox[i[1]])
        fh = float(inbox[i[2]])
        fe_dd = float(inbox[i[3]])
        self.tau[0] = (self.c_v * v - self.c_x * x + self.c_fh * fh + self.c_vm * vm
                       + self.c_xm * xm + self.c_fe * f_e - self.c_fedd * fe_dd)
        o, out = self._o, self.outbox
        out[o[0]] = x
        out[o[1]] = v
        out[o[2]] = f_e
        self.traces["f_e_dd"][k - self.ctx.k0] = fe_dd
        self.traces["f_e"][k - self.ctx.k0] = f_e


LAYOUT_MASTER = Layout([("x", 1), ("xd", 1), ("f_h", 1), ("f_e_echo", 1)])
LAYOUT_SLAVE = Layout([("x", 1), ("xd", 1), ("f_e", 1)])


def _linear(params: ChoParkParams, plant: tuple[float, float, float, float], T1: float,
            T2: float) -> LinearTeleoperator:
    """The registered linear model: :func:`two_port` on the plant (m_m, b_m, m_s, b_s)."""
    return two_port(params, Plant1DOF(*plant), T1=T1, T2=T2)


@register("impedance_loopback", ChoParkParams, linear=_linear)
def build_cho_park(params: ChoParkParams, ctx: PairContext) -> ControllerPair:
    """Cho & Park: master/slave impedance control with force loop-back, eqs 5 and 7."""
    pm = params.plant_master or identify_plant(ctx.master)
    ps = params.plant_slave or identify_plant(ctx.slave)
    for side in (ctx.master, ctx.slave):
        if side.n != 1:
            raise ConfigError(f"impedance_loopback: the {side.side} arm has {side.n} joints; "
                              "expected 1 (lock the others)")
    c = law(params, pm, ps)
    master = ChoParkMaster(ctx.master, LAYOUT_MASTER, LAYOUT_SLAVE, c)
    slave = ChoParkSlave(ctx.slave, LAYOUT_SLAVE, LAYOUT_MASTER, c)
    # eq. 3: x_s = k_p x_m, f_h = k_f f_e
    pair = ControllerPair(master, slave, position_scale=params.k_p, force_scale=params.k_f)
    pair.plants = (pm, ps)  # type: ignore[attr-defined]
    return pair


# ------------------------------------------------------------------------------------------
# frequency-domain view


def two_port(params: ChoParkParams, plant: Plant1DOF | None = None, T1: float = 0.0,
             T2: float = 0.0) -> LinearTeleoperator:
    """The two-port of controllers (5), (7) on the real plant ``plant`` with delays T1, T2 (s).

    :func:`teleop_sim.core.analysis.cho_park.cho_park` of these parameters (port convention [I1, I2,
    V1, V2] = [ẋ_m, −ẋ_s, f_h, f_e]; Cho & Park's f_e is already the force on the environment),
    built from the same coefficients (:func:`~teleop_sim.core.analysis.cho_park.cho_park_law`) the
    controllers run. The controller's plant models (``plant_master``/``plant_slave``, default:
    the real plant) are the model values inside (5) and (7); when they equal ``plant`` this is
    the paper's hybrid matrix (9): h11 = m̄_m s + b̄_m + k̄_m/s, h12 = k_f e^{−sT2},
    h21 = −k_p e^{−sT1}, h22 = s/(m̄_s s² + b̄_s s + k̄_s). Without ``plant`` the model cancels
    exactly (eq. 9).
    """
    mi, si = params.master_impedance, params.slave_impedance
    kw: dict[str, float] = {}
    if plant is not None:
        cm = params.plant_master or PlantModel(mass=plant.master_mass,
                                               damping=plant.master_damping)
        cs = params.plant_slave or PlantModel(mass=plant.slave_mass,
                                              damping=plant.slave_damping)
        kw = dict(m_m=plant.master_mass, b_m=plant.master_damping, m_s=plant.slave_mass,
                  b_s=plant.slave_damping, m_m_model=cm.mass, b_m_model=cm.damping,
                  m_s_model=cs.mass, b_s_model=cs.damping)
    return cho_park(mbar_m=mi.mass, bbar_m=mi.damping, kbar_m=mi.stiffness,
                    mbar_s=si.mass, bbar_s=si.damping, kbar_s=si.stiffness,
                    k_p=params.k_p, k_f=params.k_f, T1=T1, T2=T2, **kw)
