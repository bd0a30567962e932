"""``kind = "yokokohji"``: Yokokohji & Yoshikawa's 1-DOF bilateral control schemes (IEEE T-RA 1994).

Every scheme of the paper is one instance of the **general form (5)-(6)**, 16 gains acting on the
position x, velocity ẋ, acceleration ẍ and force f of both arms::

    τ_m = [K_mpm + K'_mpm d/dt + K''_mpm d²/dt²   K_mfm] [x_m; f_m]
        − [K_mps + K'_mps d/dt + K''_mps d²/dt²   K_mfs] [x_s; f_s]                        (5)
    τ_s = [K_spm + K'_spm d/dt + K''_spm d²/dt²   K_sfm] [x_m; f_m]
        − [K_sps + K'_sps d/dt + K''_sps d²/dt²   K_sfs] [x_s; f_s]                        (6)

with the arms τ_m + f_m = m_m ẍ_m + b_m ẋ_m (1) and τ_s − f_s = m_s ẍ_s + b_s ẋ_s (2): f_m is the
force the operator applies to the master, f_s the force the slave applies to the object. The
``scheme`` table picks how the 16 gains are made (``GainSet`` holds them):

- ``general``: the 16 gains as given (zero by default).
- ``symmetric_position_servo``, ``force_reflection``, ``force_reflecting_servo``: the
  conventional schemes with the gains of Sec. IV-B (400 N/m, 50 N·s/m, K_mfs = 1; K_mfm = 2.5,
  K_mfs = 3.5).
- ``ideal_coupling``: the ideal kinesthetic coupling (65)-(66), gains k1 (1/s), k2 (1/s²),
  k_mf, k_sf. Its P, Q, R, S (Sec. VI-A) fix the signs of (66): the OCR'd text ends (66) with
  "− k_sf (f_ms − f_s) − f_ms", but the slave's dynamics (2) and the basic form (54) (τ_s = ... −
  k_sf (f_s − f_m)/2 + (f_m + f_s)/2) give **+ k_sf (f_ms − f_s) + f_ms**, which is also what the
  paper's Q_s = (k_sf + 1)/2 and S_s = (k_sf − 1)/2 say and what (71) reads with m̂ = b̂ = ĉ =
  λ = 0. We implement the "+" form; with "−" the slave would push the object with −f_ms and
  condition (A), D_Z = 0, fails.
- ``intervening_impedance``: (70)-(71) with the intervening impedance m̂, b̂, ĉ (67)-(68) and λ
  of (69).
- ``experiment``: Sec. VII-C's form τ_m = κM̄ẍ_ms + K_v(ẋ_s − ẋ_m) + K_p(x_s − x_m) − f_ms,
  τ_s = κM̄ẍ_ms + K_v(ẋ_m − ẋ_s) + K_p(x_m − x_s) + f_ms: (70)-(71) with m = M̄, k1 = 2K_v/M̄,
  k2 = 2K_p/M̄, b = 0, λ = 0, k_f = 0, m̂ = 2(1 − κ)M̄: with κ < 1 the operator feels the
  intervening inertia 2(1 − κ)M̄.

x_ms = (x_m + x_s)/2 and f_ms = (f_m + f_s)/2 are formed from the freshest own sample and the
newest received peer sample (the paper assumes no transmission delay).

The model-based schemes use the arm parameters m_m, b_m, m_s, b_s: by default the arms' own
values (Pinocchio model: inertia at q0 and joint damping, divided by lever²), or the ``model``
table's values (to study parameter errors).

**Accelerations** (``acceleration``): ``simulator`` uses the acceleration MuJoCo computed in the
previous physics step (``view.qdd``; for one physics step per tick this equals the backward
difference (q̇_k − q̇_{k−1})/Δt exactly); ``filtered`` differentiates the velocity numerically and
low-passes it (first order, cut-off 19.8 Hz by default — Sec. VII-C; the paper does not give the
filter's order, first order is our reading). That filter's lag is why κ = 0.8 was the practical
limit. Forces come from the sites' force sensors (also one physics step old).

A rotary 1-DOF arm (Sec. VII's elbow joint) uses ``lever`` l (m): x = l·θ, f = f_joint/l, and the
joint torque is l·τ.

Frequency domain: :func:`two_port` gives the scheme's two-port (kernel of (14), delays
e^{−sT1}, e^{−sT2} on the received signals) for given plant parameters.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Annotated, Literal

import mujoco
import numpy as np
from pydantic import Field

from teleop_sim.core.analysis.model import LinearTeleoperator
from teleop_sim.core.analysis.yokokohji import (
    conventional_gains,
    experiment_gains,
    intervening_gains,
    pqrs,
    yokokohji,
)
from teleop_sim.core.config import ConfigModel
from teleop_sim.core.controllers.base import (
    ControllerPair,
    Layout,
    PairContext,
    SiteContext,
    SiteController,
)
from teleop_sim.core.controllers.registry import register
from teleop_sim.core.errors import ConfigError

SIGNALS = (("x", 1), ("xd", 1), ("xdd", 1), ("f", 1))
"""Each side sends its x (m), ẋ (m/s), ẍ (m/s², as it uses it) and f (N)."""

DEFAULT_CUTOFF_HZ = 19.8  # Sec. VII-C: cut-off of the acceleration filter


# ----------------------------------------------------------------------------------------------
# the 16 gains


@dataclass(frozen=True)
class GainSet:
    """The 16 gains of (5)-(6). Primes are ``v`` (velocity, K') and ``a`` (acceleration, K'').

    Units: K (N/m), Kv (N·s/m), Ka (kg), K_f (dimensionless).
    """

    K_mpm: float = 0.0
    Kv_mpm: float = 0.0
    Ka_mpm: float = 0.0
    K_mfm: float = 0.0
    K_mps: float = 0.0
    Kv_mps: float = 0.0
    Ka_mps: float = 0.0
    K_mfs: float = 0.0
    K_spm: float = 0.0
    Kv_spm: float = 0.0
    Ka_spm: float = 0.0
    K_sfm: float = 0.0
    K_sps: float = 0.0
    Kv_sps: float = 0.0
    Ka_sps: float = 0.0
    K_sfs: float = 0.0

    def as_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def master_coefficients(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(own, peer) coefficients of τ_m on (x, ẋ, ẍ, f) of the master and of the slave."""
        own = (self.K_mpm, self.Kv_mpm, self.Ka_mpm, self.K_mfm)
        peer = (-self.K_mps, -self.Kv_mps, -self.Ka_mps, -self.K_mfs)
        return own, peer

    def slave_coefficients(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(own, peer) coefficients of τ_s on (x, ẋ, ẍ, f) of the slave and of the master."""
        own = (-self.K_sps, -self.Kv_sps, -self.Ka_sps, -self.K_sfs)
        peer = (self.K_spm, self.Kv_spm, self.Ka_spm, self.K_sfm)
        return own, peer

    def torques(self, xm: float, vm: float, am: float, fm: float,
                xs: float, vs: float, a_s: float, fs: float) -> tuple[float, float]:
        """(τ_m, τ_s) of (5)-(6) for the given signals (N)."""
        tm = (self.K_mpm * xm + self.Kv_mpm * vm + self.Ka_mpm * am + self.K_mfm * fm
              - self.K_mps * xs - self.Kv_mps * vs - self.Ka_mps * a_s - self.K_mfs * fs)
        ts = (self.K_spm * xm + self.Kv_spm * vm + self.Ka_spm * am + self.K_sfm * fm
              - self.K_sps * xs - self.Kv_sps * vs - self.Ka_sps * a_s - self.K_sfs * fs)
        return tm, ts

    def pqrs(self, s: np.ndarray) -> dict[str, np.ndarray]:
        """P, Q, R, S of (12)-(13) at complex frequencies ``s`` (no delay):
        :func:`teleop_sim.core.analysis.yokokohji.pqrs` of these gains."""
        return pqrs(self.as_dict(), np.asarray(s, dtype=complex))


@dataclass(frozen=True)
class ArmModel:
    """Arm parameters a model-based scheme assumes: masses (kg), viscous coefficients (N·s/m)."""

    m_m: float
    b_m: float
    m_s: float
    b_s: float


def _intervening(model: ArmModel, **kw: float) -> GainSet:
    """:func:`teleop_sim.core.analysis.yokokohji.intervening_gains` of (70)-(71) for ``model``."""
    return GainSet(**intervening_gains(m_m=model.m_m, b_m=model.b_m, m_s=model.m_s,
                                       b_s=model.b_s, **kw))


# ----------------------------------------------------------------------------------------------
# schemes (the [controller.scheme] table)


class _Scheme(ConfigModel):

    def gains(self, model: ArmModel) -> GainSet:  # pragma: no cover - abstract
        raise NotImplementedError


_G = "gain of (5)-(6)"


class GeneralScheme(_Scheme):
    """(5)-(6) with the 16 gains as given; unspecified gains are 0."""

    kind: Literal["general"] = "general"
    K_mpm: float = Field(0.0, description=f"master-position {_G} in τ_m, N/m")
    Kv_mpm: float = Field(0.0, description=f"K'_mpm, master-velocity {_G} in τ_m, N·s/m")
    Ka_mpm: float = Field(0.0, description=f"K''_mpm, master-acceleration {_G} in τ_m, kg")
    K_mfm: float = Field(0.0, description=f"master-force {_G} in τ_m, dimensionless")
    K_mps: float = Field(0.0, description=f"slave-position {_G} in τ_m (subtracted), N/m")
    Kv_mps: float = Field(0.0, description=f"K'_mps, slave-velocity {_G} in τ_m, N·s/m")
    Ka_mps: float = Field(0.0, description=f"K''_mps, slave-acceleration {_G} in τ_m, kg")
    K_mfs: float = Field(0.0, description=f"slave-force {_G} in τ_m (subtracted)")
    K_spm: float = Field(0.0, description=f"master-position {_G} in τ_s, N/m")
    Kv_spm: float = Field(0.0, description=f"K'_spm, master-velocity {_G} in τ_s, N·s/m")
    Ka_spm: float = Field(0.0, description=f"K''_spm, master-acceleration {_G} in τ_s, kg")
    K_sfm: float = Field(0.0, description=f"master-force {_G} in τ_s")
    K_sps: float = Field(0.0, description=f"slave-position {_G} in τ_s (subtracted), N/m")
    Kv_sps: float = Field(0.0, description=f"K'_sps, slave-velocity {_G} in τ_s, N·s/m")
    Ka_sps: float = Field(0.0, description=f"K''_sps, slave-acceleration {_G} in τ_s, kg")
    K_sfs: float = Field(0.0, description=f"slave-force {_G} in τ_s (subtracted)")

    def gains(self, model: ArmModel) -> GainSet:
        return GainSet(**{f.name: getattr(self, f.name) for f in fields(GainSet)})


_DAMPING = ("velocity term: 'grounded' −B ẋ (the gains as printed in Sec. IV-B) or "
            "'relative' B (ẋ_peer − ẋ)")


class SymmetricPositionServo(_Scheme):
    """Sec. IV-B 1): K_mpm = K_mps = −K, K'_mpm = −B, K_spm = K_sps = K, K'_sps = B, i.e.
    τ_m = K(x_s − x_m) − B ẋ_m, τ_s = K(x_m − x_s) − B ẋ_s (``relative``: B(ẋ_s − ẋ_m) ...)."""

    kind: Literal["symmetric_position_servo"] = "symmetric_position_servo"
    K: float = Field(400.0, ge=0, description="position gain K, N/m (paper: 400)")
    B: float = Field(50.0, ge=0, description="velocity gain B, N·s/m (paper: 50)")
    damping: Literal["grounded", "relative"] = Field("grounded", description=_DAMPING)

    def gains(self, model: ArmModel) -> GainSet:
        return GainSet(**conventional_gains("position_servo", K=self.K, B=self.B,
                                            relative=self.damping == "relative"))


class ForceReflection(_Scheme):
    """Sec. IV-B 2): τ_m = −K_mfs f_s, τ_s = K(x_m − x_s) − B ẋ_s (K_mfs = 1)."""

    kind: Literal["force_reflection"] = "force_reflection"
    K: float = Field(400.0, ge=0, description="slave position gain, N/m (paper: 400)")
    B: float = Field(50.0, ge=0, description="slave velocity gain, N·s/m (paper: 50)")
    K_mfs: float = Field(1.0, ge=0, description="reflected-force gain (paper: 1.0)")
    damping: Literal["grounded", "relative"] = Field("grounded", description=_DAMPING)

    def gains(self, model: ArmModel) -> GainSet:
        return GainSet(**conventional_gains("force_reflection", K=self.K, B=self.B,
                                            K_mfs=self.K_mfs,
                                            relative=self.damping == "relative"))


class ForceReflectingServo(_Scheme):
    """Sec. IV-B 3) / VI-D case 1: τ_m = K_mfm f_m − K_mfs f_s, τ_s = K(x_m − x_s) − B ẋ_s.

    The OCR'd "K_sps = K_spm − 400" reads K_sps = K_spm = 400 (Sec. VI-D case 1). K_mfm = 2.5,
    K_mfs = 3.5 is Sec. VII-C's τ_m = −f_s − K_f (f_s − f_m) with K_f = 2.5. ``damping =
    "relative"`` gives Sec. VII-C's slave law K_v (ẋ_m − ẋ_s) instead of the grounded −B ẋ_s.
    Fig. 8 case 1 supports the grounded reading of Sec. IV-B: max |τ_m| = 18.6 N (grounded)
    against the caption's 18.78 N; the relative one gives 14.1 N.
    """

    kind: Literal["force_reflecting_servo"] = "force_reflecting_servo"
    K: float = Field(400.0, ge=0, description="slave position gain, N/m (paper: 400)")
    B: float = Field(50.0, ge=0, description="slave velocity gain, N·s/m (paper: 50)")
    K_mfm: float = Field(2.5, description="master-force gain (paper: 2.5)")
    K_mfs: float = Field(3.5, description="slave-force gain (paper: 3.5)")
    damping: Literal["grounded", "relative"] = Field("grounded", description=_DAMPING)

    def gains(self, model: ArmModel) -> GainSet:
        return GainSet(**conventional_gains("force_reflecting_servo", K=self.K, B=self.B,
                                            K_mfm=self.K_mfm, K_mfs=self.K_mfs,
                                            relative=self.damping == "relative"))


class IdealCoupling(_Scheme):
    """(65)-(66): computed torque toward x_ms plus force control of f_m, f_s at f_ms."""

    kind: Literal["ideal_coupling"] = "ideal_coupling"
    k1: float = Field(8.0, ge=0, description="error damping gain k1 of (61), 1/s (VI-D: 8)")
    k2: float = Field(70.0, ge=0, description="error stiffness gain k2 of (61), 1/s² (VI-D: 70)")
    k_mf: float = Field(0.0, ge=0, description="master force gain k_mf (no effect ideally)")
    k_sf: float = Field(0.0, ge=0, description="slave force gain k_sf (no effect ideally)")

    def gains(self, model: ArmModel) -> GainSet:
        return _intervening(model, k1=self.k1, k2=self.k2, k_mf=self.k_mf, k_sf=self.k_sf)


class InterveningImpedance(_Scheme):
    """(70)-(71): f_m − f_s = m̂ ẍ_ms + b̂ ẋ_ms + ĉ x_ms (68), ë + k1 ė + k2 e = λ f_ms (69)."""

    kind: Literal["intervening_impedance"] = "intervening_impedance"
    k1: float = Field(8.0, ge=0, description="k1 of (69), 1/s (VI-D case 3: 8)")
    k2: float = Field(70.0, ge=0, description="k2 of (69), 1/s² (VI-D case 3: 70)")
    m_hat: float = Field(2.0, ge=0, description="intervening mass m̂, kg (VI-D case 3: 2)")
    b_hat: float = Field(1.0, ge=0, description="intervening viscosity b̂, N·s/m (case 3: 1)")
    c_hat: float = Field(0.0, ge=0, description="intervening stiffness ĉ, N/m (case 3: 0)")
    lam: float = Field(0.21, ge=0, description="λ of (69), 1/kg (VI-D case 3: 0.21)")
    k_mf: float = Field(0.0, ge=0, description="master force gain k_mf")
    k_sf: float = Field(0.0, ge=0, description="slave force gain k_sf")

    def gains(self, model: ArmModel) -> GainSet:
        return _intervening(model, k1=self.k1, k2=self.k2, m_hat=self.m_hat, b_hat=self.b_hat,
                            c_hat=self.c_hat, lam=self.lam, k_mf=self.k_mf, k_sf=self.k_sf)


class ExperimentScheme(_Scheme):
    """Sec. VII-C "proposed type" with the dynamics-compensation coefficient κ.

    Uses M̄ (``M_bar``, default: the master arm's model mass) for both arms and b = 0.
    """

    kind: Literal["experiment"] = "experiment"
    kappa: float = Field(0.8, ge=0, le=1, description="dynamics compensation κ (paper: 0.8)")
    K_v: float = Field(166.7, ge=0, description="velocity gain K_v, N·s/m (paper: 166.7)")
    K_p: float = Field(1333.3, ge=0, description="position gain K_p, N/m (paper: 1333.3)")
    M_bar: float | None = Field(None, gt=0, description="equivalent mass M̄, kg (paper: 6.04); "
                                "default: the master arm's model mass")

    def gains(self, model: ArmModel) -> GainSet:
        mbar = self.M_bar if self.M_bar is not None else model.m_m
        return GainSet(**experiment_gains(M_bar=mbar, kappa=self.kappa, K_v=self.K_v,
                                          K_p=self.K_p))


Scheme = Annotated[
    GeneralScheme | SymmetricPositionServo | ForceReflection | ForceReflectingServo
    | IdealCoupling | InterveningImpedance | ExperimentScheme,
    Field(discriminator="kind"),
]


class SimulatorAcceleration(ConfigModel):
    """ẍ from the simulator: the acceleration of the previous physics step."""

    kind: Literal["simulator"] = "simulator"


class FilteredAcceleration(ConfigModel):
    """ẍ = first-order low-pass of the backward difference (ẋ_k − ẋ_{k−1})/Δt (Sec. VII-C)."""

    kind: Literal["filtered"] = "filtered"
    cutoff: float = Field(DEFAULT_CUTOFF_HZ, gt=0, description="cut-off frequency, Hz")


Acceleration = Annotated[SimulatorAcceleration | FilteredAcceleration,
                         Field(discriminator="kind")]


class ModelOverride(ConfigModel):
    """Arm parameters the model-based schemes assume (default: the arms' own values)."""

    m_m: float | None = Field(None, gt=0, description="master mass m_m, kg")
    b_m: float | None = Field(None, ge=0, description="master viscous coefficient b_m, N·s/m")
    m_s: float | None = Field(None, gt=0, description="slave mass m_s, kg")
    b_s: float | None = Field(None, ge=0, description="slave viscous coefficient b_s, N·s/m")


class YokokohjiParams(ConfigModel):
    """``[controller] kind = "yokokohji"``: a scheme plus signal options."""

    scheme: Scheme = Field(default_factory=IdealCoupling,
                           description="how the 16 gains of (5)-(6) are made (kind = ...)")
    acceleration: Acceleration = Field(default_factory=SimulatorAcceleration,
                                       description="source of ẍ: simulator or filtered")
    model: ModelOverride = Field(default_factory=ModelOverride,
                                 description="arm parameters assumed by model-based schemes")
    lever: float = Field(1.0, gt=0, description="x = lever·q for a rotary joint (m); 1 for a "
                         "slide joint")


# ----------------------------------------------------------------------------------------------
# arm parameters and the frequency-domain view


def arm_model_from_dynamics(ctx: PairContext, lever: float = 1.0) -> ArmModel:
    """m and b of both arms from their own (Pinocchio) models, in the x = lever·q coordinate."""
    out = []
    for side in (ctx.master, ctx.slave):
        dyn = side.dynamics()
        mass = float(dyn.mass_matrix(np.array(side.view.q, dtype=float))[0, 0])
        out.extend([mass / lever**2, float(dyn.damping[0]) / lever**2])
    return ArmModel(*out)


def resolve_model(params: YokokohjiParams, plant: ArmModel) -> ArmModel:
    """The model a scheme uses: ``params.model`` values where given, else the plant's."""
    o = params.model
    return ArmModel(
        o.m_m if o.m_m is not None else plant.m_m,
        o.b_m if o.b_m is not None else plant.b_m,
        o.m_s if o.m_s is not None else plant.m_s,
        o.b_s if o.b_s is not None else plant.b_s,
    )


def two_port(params: YokokohjiParams | Mapping, plant: ArmModel | Mapping, T1: float = 0.0,
             T2: float = 0.0) -> LinearTeleoperator:
    """The scheme's frequency-domain two-port for the given plant and delays.

    ``params``: :class:`YokokohjiParams` or its dict form; ``plant``: :class:`ArmModel` or a dict
    with m_m, b_m, m_s, b_s (kg, N·s/m). Returns a
    :class:`teleop_sim.core.analysis.model.LinearTeleoperator` (``.impedance(w)``, ``.hybrid(w)``,
    ``.two_port(w)`` with exact delays); the model-based schemes use ``params.model`` where given,
    else the plant's own values (an exact model). It is
    :func:`teleop_sim.core.analysis.yokokohji.yokokohji` of the gains the controller runs; with
    ``acceleration = { kind = "filtered" }`` the acceleration terms carry the filter
    (``cutoff``).
    """
    p = params if isinstance(params, YokokohjiParams) else YokokohjiParams.model_validate(params)
    pl = plant if isinstance(plant, ArmModel) else ArmModel(**dict(plant))
    gains = p.scheme.gains(resolve_model(p, pl))
    acc = p.acceleration
    cutoff = acc.cutoff if isinstance(acc, FilteredAcceleration) else None
    return yokokohji(m_m=pl.m_m, b_m=pl.b_m, m_s=pl.m_s, b_s=pl.b_s, T1=T1, T2=T2,
                     label=f"yokokohji {p.scheme.kind}", cutoff=cutoff, **gains.as_dict())


# ----------------------------------------------------------------------------------------------
# site controllers


class _YokokohjiSide(SiteController):
    """One side of (5) or (6): τ = own·(x, ẋ, ẍ, f) + peer·(x̂, ẋ̂, ẍ̂, f̂), in x = lever·q units.

    f is the base's force convention (:attr:`SiteController.force_sign`), which is the paper's:
    f_m the operator's force on the master, f_s the force the slave applies to the object.
    """

    def __init__(self, ctx: SiteContext, layout: Layout, peer: Layout, *, own: tuple,
                 peer_gains: tuple, lever: float,
                 acceleration: SimulatorAcceleration | FilteredAcceleration) -> None:
        super().__init__(ctx, layout, peer)
        if self.n != 1:
            raise ConfigError(f"yokokohji is a 1-DOF scheme; the {ctx.side} arm has {self.n} "
                              "joints (lock the others)")
        self.g = tuple(float(v) for v in own)
        self.h = tuple(float(v) for v in peer_gains)
        self.lever = float(lever)
        self.filtered = isinstance(acceleration, FilteredAcceleration)
        if self.filtered:
            # matched pole of a first-order low-pass with cut-off f_c
            self.alpha = 1.0 - math.exp(-2.0 * math.pi * acceleration.cutoff * ctx.dt)
        self.inv_dt = 1.0 / ctx.dt
        self._idx = tuple(peer[name].start for name, _ in SIGNALS)
        self._out = tuple(layout[name].start for name, _ in SIGNALS)
        view = self.view
        # a slide joint's tip Jacobian is constant: J^T f becomes one dot product
        self._slide = view.joint_types[0] == int(mujoco.mjtJoint.mjJNT_SLIDE)
        self._jcol = view.tip_jacobian()[:, 0].copy() if self._slide else None
        n_ticks = ctx.n_ticks
        self.traces = {"xdd": np.zeros(n_ticks), "f": np.zeros(n_ticks)}
        self._v_prev = 0.0
        self._a = 0.0

    def _force(self) -> float:
        fw = self.view.force_world()
        if self._slide:
            fj = float(self._jcol @ fw)
        else:
            fj = float(self.view.generalized(fw)[0])
        return self.force_sign * fj / self.lever

    def reset(self) -> None:
        super().reset()
        x = self.lever * float(self.view.q[0])
        v = self.lever * float(self.view.qd[0])
        self._v_prev = v
        self._a = 0.0
        self._measured = -1
        o = self.outbox
        o[self._out[0]] = x
        o[self._out[1]] = v
        o[self._out[2]] = 0.0
        o[self._out[3]] = 0.0

    def measure(self, k: int, t: float) -> None:
        """x, ẋ, ẍ (simulator's or filtered) and f of tick k into the outbox: every signal this
        family sends is a measurement, so a zero-delay peer gets all of them same-sample."""
        self._measured = k
        lev = self.lever
        x = lev * float(self.view.q[0])
        v = lev * float(self.view.qd[0])
        if self.filtered:
            self._a += self.alpha * ((v - self._v_prev) * self.inv_dt - self._a)
            a = self._a
        else:
            a = lev * float(self.view.qdd[0])
        self._v_prev = v
        f = self._force()
        self._m = (x, v, a, f)
        o = self.outbox
        j = self._out
        o[j[0]] = x
        o[j[1]] = v
        o[j[2]] = a
        o[j[3]] = f

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        if self._measured != k:
            self.measure(k, t)
        x, v, a, f = self._m
        i = self._idx
        g = self.g
        h = self.h
        tau = (g[0] * x + g[1] * v + g[2] * a + g[3] * f
               + h[0] * float(inbox[i[0]]) + h[1] * float(inbox[i[1]])
               + h[2] * float(inbox[i[2]]) + h[3] * float(inbox[i[3]]))
        self.tau[0] = self.lever * tau
        self.traces["xdd"][k - self.ctx.k0] = a
        self.traces["f"][k - self.ctx.k0] = f


class YokokohjiPair(ControllerPair):
    """The pair plus its frequency-domain view (same gains, same plant)."""

    gains: GainSet
    plant: ArmModel
    params: YokokohjiParams
    T1: float
    T2: float

    def two_port(self, T1: float | None = None, T2: float | None = None) -> LinearTeleoperator:
        """:func:`two_port` of this pair's scheme and plant; delays default to the nominal ones."""
        return two_port(self.params, self.plant, self.T1 if T1 is None else T1,
                        self.T2 if T2 is None else T2)


def _linear(params: YokokohjiParams, plant: tuple[float, float, float, float], T1: float,
            T2: float) -> LinearTeleoperator:
    """The registered linear model: :func:`two_port` on the joint plant (m_m, b_m, m_s, b_s),
    in the x = lever·q coordinate (masses and dampings divided by lever²)."""
    lever2 = float(params.lever) ** 2
    return two_port(params, ArmModel(*(v / lever2 for v in plant)), T1=T1, T2=T2)


@register("yokokohji", YokokohjiParams, linear=_linear)
def build_yokokohji(params: YokokohjiParams, ctx: PairContext) -> ControllerPair:
    """Yokokohji & Yoshikawa 1-DOF schemes: general form (5)-(6), ideal coupling (65)-(66), (70)."""
    for side in (ctx.master, ctx.slave):
        if side.n != 1:
            raise ConfigError(f"yokokohji is a 1-DOF scheme; the {side.side} arm has {side.n} "
                              "joints (lock the others)")
    if ctx.master.dynamics_factory is not None and ctx.slave.dynamics_factory is not None:
        plant = arm_model_from_dynamics(ctx, params.lever)
    else:
        missing = [n for n in ("m_m", "b_m", "m_s", "b_s") if getattr(params.model, n) is None]
        if missing:
            raise ConfigError(f"no arm dynamics available: give model.{', model.'.join(missing)}")
        plant = ArmModel(params.model.m_m, params.model.b_m, params.model.m_s, params.model.b_s)
    gains = params.scheme.gains(resolve_model(params, plant))
    layout = Layout(SIGNALS)
    m_own, m_peer = gains.master_coefficients()
    s_own, s_peer = gains.slave_coefficients()
    master = _YokokohjiSide(ctx.master, layout, layout, own=m_own, peer_gains=m_peer,
                            lever=params.lever, acceleration=params.acceleration)
    slave = _YokokohjiSide(ctx.slave, layout, layout, own=s_own, peer_gains=s_peer,
                           lever=params.lever, acceleration=params.acceleration)
    pair = YokokohjiPair(master, slave)
    pair.gains = gains
    pair.plant = plant
    pair.params = params
    pair.T1 = ctx.T1
    pair.T2 = ctx.T2
    return pair
