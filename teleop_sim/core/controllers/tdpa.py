"""``kind = "tdpa"``: time-domain passivity approach around any controller family.

The wrapped scheme (``inner = { kind = "...", ... }``, validated by that family's own schema)
runs unchanged; a passivity observer (PO) and passivity controller (PC) on each side keep the
network formed by the two controllers and the channel passive. Hannaford & Ryu (IEEE TRA 2002)
introduced PO/PC for one port; for a delayed two-port this follows the distributed energy split
of Ryu, Artigas & Preusche ("A passive bilateral control scheme for a teleoperator with
time-varying communication delay", Mechatronics 2010):

- port power, positive *into* the network: P = −τ·q̇ at tick k (τ the controller's joint torque
  on its arm, q̇ the measured joint velocity; a sum over joints for multi-DOF arms);
- each side accumulates its input and output energy, Δt = control period::

      E_in(k)  = Σ_{j<=k} max(P_j, 0) Δt          E_out(k) = Σ_{j<=k} max(−P_j, 0) Δt

  and sends E_in with every packet (a monotone signal, so a held or late packet only
  understates it);
- PO: W(k) = E_in^other(received) − E_out(k), the energy this side has delivered to its arm
  beyond what has entered the network at the other side. Σ E_in ≥ Σ E_out follows from
  W_master ≥ 0 and W_slave ≥ 0, i.e. the network (controllers + channel) is passive;
- PC: when this tick's output o = max(−P, 0) Δt would exceed the remaining budget
  B = E_in^other − E_out(k−1), a variable damper τ ← τ − β q̇ with
  β = (o − max(B, 0)) / (Δt ‖q̇‖²) cuts the output to max(B, 0) (Ryu's impedance-type PC).

The observed energies are the sampled ones (τ_k q̇_k Δt): the PC makes the observer's W ≥ 0 up
to rounding whenever ‖q̇‖ ≥ ``min_velocity``; below it (or when β hits ``max_damping``) the PC
leaves the tick alone and W may dip by at most ~|τ| min_velocity Δt. The split is conservative:
energy a side stores and returns to its own arm (e.g. a local spring) also draws on the other
side's input, so TDPA adds damping the delay alone would not need.

``space = "task"`` (planar 2-DOF arms): the observer and controller act on the tips — port
power −F·ẋ (= −τ·q̇ since τ = Jᵀ F, ẋ = J q̇) and PC damping F ← F − β ẋ (β in N·s/m) — around
the inner family run in its joint form on the tip coordinates
(:mod:`teleop_sim.core.controllers.task_space`). ``inner = { space = "task", ... }`` instead keeps
the observer and the damping in joint space around a task-space inner scheme.

Traces (both sides, besides the inner scheme's own): ``tdpa_W`` (J), ``tdpa_beta``
(N·s/m or N·m·s/rad), ``tdpa_E_in``, ``tdpa_E_out`` (J).
"""

from __future__ import annotations

import operator
from typing import Any, Literal

import numpy as np
from pydantic import Field, PrivateAttr, ValidationError, field_validator, model_validator

from teleop_sim.core.controllers.base import (
    ControllerPair,
    Layout,
    PairContext,
    SiteController,
    wrapping_pair,
)
from teleop_sim.core.controllers.registry import family, register
from teleop_sim.core.controllers.task_space import SpaceOptions, task_space_pair

ENERGY = "tdpa_E_in"


def _inner_model(inner: dict[str, Any]) -> Any:
    """The wrapped family's validated params; ValueError naming inner.<key> otherwise."""
    kind = inner.get("kind")
    if kind is None:
        raise ValueError("inner needs a 'kind' (the wrapped controller family)")
    if kind == "tdpa":
        raise ValueError("inner.kind = 'tdpa': TDPA cannot wrap itself")
    fam = family(kind)  # ValueError listing the known kinds
    rest = {k: v for k, v in inner.items() if k != "kind"}
    try:
        return fam.params.model_validate(rest)
    except ValidationError as exc:
        lines = []
        for err in exc.errors():
            loc = ".".join(str(p) for p in err.get("loc", ()))
            msg = err.get("msg", "").removeprefix("Value error, ")
            etype = err.get("type")
            if etype == "extra_forbidden":
                lines.append(f"unknown key 'inner.{loc}' for kind '{kind}' (expected one of: "
                             f"{', '.join(sorted(fam.params.model_fields))})")
            elif etype == "missing":
                lines.append(f"key 'inner.{loc}' is missing (required by kind '{kind}')")
            elif loc:
                lines.append(f"key 'inner.{loc}': found {err.get('input')!r}; expected: {msg}")
            else:
                lines.append(f"{kind}: {msg}")
        raise ValueError("; ".join(lines)) from None


class TDPAParams(SpaceOptions):
    """The wrapped scheme and the passivity controllers' options."""

    inner: dict[str, Any] = Field(description="the wrapped controller table, e.g. "
                                  "{ kind = \"pd\", K = 10, D1 = 0.5 }")
    sides: Literal["both", "master", "slave"] = Field(
        "both", description="sides with an active passivity controller (observers run always)")
    min_velocity: float = Field(1e-6, gt=0, description="no PC damping below this ‖q̇‖ "
                                "(m/s or rad/s), where β would be unbounded")
    max_damping: float | None = Field(None, gt=0, description="cap on β (N·s/m or N·m·s/rad); "
                                      "None: uncapped, passivity up to rounding")

    _inner_params: Any = PrivateAttr(default=None)

    @field_validator("inner")
    @classmethod
    def _check_inner(cls, inner: dict[str, Any]) -> dict[str, Any]:
        _inner_model(inner)
        return inner

    @model_validator(mode="after")
    def _keep_inner(self) -> TDPAParams:
        self._inner_params = _inner_model(self.inner)
        if self.space == "task" and getattr(self._inner_params, "space", "joint") == "task":
            raise ValueError("space = 'task' is given twice (on tdpa and in inner): give it on "
                             "tdpa for a task-space passivity controller, or in inner only "
                             "for a joint-space one")
        return self

    @property
    def inner_params(self) -> Any:
        """The wrapped family's validated parameter model."""
        return self._inner_params


class TDPASide(SiteController):
    """Runs the inner site controller, then its passivity observer and controller."""

    def __init__(self, inner: SiteController, peer_inner_width: int, params: TDPAParams,
                 active: bool, peer_layout: Layout) -> None:
        layout = Layout([*inner.layout.fields, (ENERGY, 1)])
        super().__init__(inner.ctx, layout, peer_layout)
        self.inner = inner
        self.w_in = peer_inner_width
        self.w_out = inner.layout.width
        self._e_peer = peer_layout[ENERGY].start
        self._e_self = layout[ENERGY].start
        self.active = active
        self.dt = inner.ctx.dt
        self.min_v2 = params.min_velocity**2
        self.max_beta = params.max_damping if params.max_damping is not None else np.inf
        self.E_in = 0.0
        self.E_out = 0.0
        self.traces = dict(inner.traces)
        n = inner.ctx.n_ticks  # rows of a trace buffer (a chunk of ticks)
        for name in ("tdpa_W", "tdpa_beta", "tdpa_E_in", "tdpa_E_out"):
            self.traces[name] = np.zeros(n)
        self._tr = [self.traces[n] for n in ("tdpa_W", "tdpa_beta", "tdpa_E_in", "tdpa_E_out")]
        # the power τ·q̇ and |q̇|² of base.values' floats or arrays
        self._dot = operator.mul if self.n == 1 else _dot_joints

    def reset(self) -> None:
        super().reset()
        self.inner.reset()
        self.E_in = 0.0
        self.E_out = 0.0
        self.outbox[: self.w_out] = self.inner.outbox
        self.outbox[self._e_self] = 0.0

    def measure(self, k: int, t: float) -> None:
        """The inner family's measurements; the energy sent stays the tick k−1 value."""
        self.inner.measure(k, t)
        self.outbox[: self.w_out] = self.inner.outbox

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        inner = self.inner
        inner.step(k, t, inbox[: self.w_in])
        dt = self.dt
        tau = self.values(inner.tau)
        v = self.values(self.view.qd)
        power = -self._dot(tau, v)
        v2 = self._dot(v, v)
        e_peer = float(inbox[self._e_peer])
        beta = 0.0
        out = -power * dt if power < 0.0 else 0.0
        budget = e_peer - self.E_out
        if self.active and out > 0.0:
            allowed = budget if budget > 0.0 else 0.0
            if out > allowed and v2 >= self.min_v2:
                beta = (out - allowed) / (dt * v2)
                if beta > self.max_beta:
                    beta = self.max_beta
                power += beta * v2
                out = -power * dt if power < 0.0 else 0.0
        self.tau[:] = tau - beta * v if beta > 0.0 else tau
        if power > 0.0:
            self.E_in += power * dt
        self.E_out += out
        self.outbox[: self.w_out] = inner.outbox
        self.outbox[self._e_self] = self.E_in
        tr = self._tr
        tr[0][k - self.ctx.k0] = e_peer - self.E_out
        tr[1][k - self.ctx.k0] = beta
        tr[2][k - self.ctx.k0] = self.E_in
        tr[3][k - self.ctx.k0] = self.E_out


def _dot_joints(a: np.ndarray, b: np.ndarray) -> float:
    """a · b of two (n,) joint vectors."""
    return float(a @ b)


@register("tdpa", TDPAParams, linear_refusal=(
    "TDPA is nonlinear: its passivity controller switches a variable damper on and off with "
    "the sign of the observed energy (β ≥ 0 depends on the state), so it has no "
    "transfer-function two-port and no frequency-domain verdict. It is passive by "
    "construction in the time domain: check `two_port_energy_min` and `teleop-sim plot`'s "
    "energy figure of a run, and analyze its inner scheme alone by replacing [controller] "
    "with the inner table"))
def build_tdpa(params: TDPAParams, ctx: PairContext) -> ControllerPair:
    """Time-domain passivity observer + controller (Ryu et al.) around any inner scheme."""
    if params.space == "task":
        return task_space_pair(lambda c: _build_joint(params, c), ctx, params.compensation)
    return _build_joint(params, ctx)


def _build_joint(params: TDPAParams, ctx: PairContext) -> ControllerPair:
    fam = family(params.inner["kind"])
    inner = fam.factory(params.inner_params, ctx)
    lm = Layout([*inner.master.layout.fields, (ENERGY, 1)])
    ls = Layout([*inner.slave.layout.fields, (ENERGY, 1)])
    master = TDPASide(inner.master, inner.slave.layout.width, params,
                      params.sides in ("both", "master"), ls)
    slave = TDPASide(inner.slave, inner.master.layout.width, params,
                     params.sides in ("both", "slave"), lm)
    return wrapping_pair(inner, master, slave)
