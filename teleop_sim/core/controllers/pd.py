"""``kind = "pd"``: Imaida & Senda's PD bilateral controller with grounded and relative damping.

Joint space, any number of joints (the same gains on every joint, or one value per joint).
With x = q (m or rad), T1 master → slave and T2 slave → master (Imaida & Senda eqs 19-20):

    τ_m = −K_m (x_m(t) − n·x_s(t−T2)) − D2m (ẋ_m(t) − n·ẋ_s(t−T2)) − D1m ẋ_m(t)
    τ_s =  K_s (x_m(t−T1)/n − x_s(t)) + D2s (ẋ_m(t−T1)/n − ẋ_s(t)) − D1s ẋ_s(t)

D2 = 0 is Type A (grounded damping only, eqs 10-11); D2 > 0 is Type B. ``n`` is the position
scaling (ideally x_s = x_m/n) and ``k`` the force scaling (ideally f_m = k·f_s) of Appendix A:
when given, the master gains default to (k/n)× the slave gains (eq. 38), which yields the
impedance matrix (39): z12 = k K_s e^{−sT2}/s, z21 = K_s e^{−sT1}/(n s). With n = k = 1 and no
per-side values all gains are shared (the symmetric system of eqs 17-18 and 22-24).

Units: K in N/m (N·m/rad for rotary joints), D1, D2 in N·s/m (N·m·s/rad).

``space = "task"`` (planar 2-DOF arms): the same law on the tips, x = z − z(q_0) (m), and the
force it computes is applied as τ = Jᵀ F (:mod:`teleop_sim.core.controllers.task_space`, which has
the equations, the optional bias compensation and the singularity handling). Static contact
then transmits the force exactly, f_env = F_op, with x_m − x_s = F_op / K (tested).
Each side sends (q, q̇) of its own arm; the received values are the delayed x(t − T).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, model_validator

from teleop_sim.core.controllers.base import (
    ControllerPair,
    Layout,
    PairContext,
    SiteController,
    joint_values,
)
from teleop_sim.core.controllers.registry import register
from teleop_sim.core.controllers.task_space import SpaceOptions, task_space_pair

Gain = float | list[float]


class PDParams(SpaceOptions):
    """Imaida & Senda PD gains. Shared values, optionally overridden per side (``K_m`` ...)."""

    K: Gain = Field(description="position gain K (N/m or N·m/rad); shared unless K_m/K_s given")
    D1: Gain = Field(0.0, description="grounded damping D1 (N·s/m or N·m·s/rad)")
    D2: Gain = Field(0.0, description="relative damping D2 (0 = Type A, > 0 = Type B)")
    K_m: Gain | None = None
    K_s: Gain | None = None
    D1_m: Gain | None = None
    D1_s: Gain | None = None
    D2_m: Gain | None = None
    D2_s: Gain | None = None
    n: float = Field(1.0, gt=0, description="position scaling, ideal x_s = x_m / n (App. A)")
    k: float = Field(1.0, gt=0, description="force scaling, ideal f_m = k f_s (App. A)")

    @model_validator(mode="after")
    def _nonnegative(self) -> PDParams:
        for name in ("K", "D1", "D2", "K_m", "K_s", "D1_m", "D1_s", "D2_m", "D2_s"):
            value = getattr(self, name)
            if value is not None:
                joint_values(name, value)  # every entry finite and >= 0, named K_m[1]
        return self

    def side_gains(self, n_joints: int) -> dict[str, np.ndarray]:
        """Per-joint gain arrays K_m, K_s, D1m, D1s, D2m, D2s (eq. 38 for the master)."""
        ratio = self.k / self.n

        def arr(name: str) -> np.ndarray:
            return np.asarray(joint_values(name, getattr(self, name), n_joints))

        out = {}
        for name in ("K", "D1", "D2"):
            slave = arr(name + "_s" if getattr(self, name + "_s") is not None else name)
            explicit_master = getattr(self, name + "_m")
            master = arr(name + "_m") if explicit_master is not None else ratio * slave
            out[name + "_m"] = master
            out[name + "_s"] = slave
        return out


class _PDSide(SiteController):
    """One side of eqs 19-20. ``sign`` = −1 on the master (τ_m = −K(...)), the slave uses the
    received master signal scaled by 1/n."""

    def __init__(self, ctx, layout, peer, *, K, D1, D2, peer_scale: float, master: bool) -> None:
        super().__init__(ctx, layout, peer)
        self.K = K
        self.D1 = D1
        self.D2 = D2
        self.peer_scale = peer_scale
        self.is_master = master
        self._pq = peer["q"]
        self._pqd = peer["qd"]
        self._q = layout["q"]
        self._qd = layout["qd"]
        # the law on per-joint Python floats, for any joint count: on the papers' 1-3 joint
        # arms a float loop is cheaper than numpy arithmetic on short vectors
        self._gains = [(float(K[j]), float(D1[j]), float(D2[j])) for j in range(self.n)]
        self._pq0, self._pqd0 = self._pq.start, self._pqd.start

    def reset(self) -> None:
        super().reset()
        self.outbox[self._q] = self.view.q
        self.outbox[self._qd] = self.view.qd

    def measure(self, k: int, t: float) -> None:
        """q_k, q̇_k into the outbox (all this family sends)."""
        self.outbox[self._q] = self.view.q
        self.outbox[self._qd] = self.view.qd

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        q = self.view.q
        qd = self.view.qd
        scale = self.peer_scale
        xs, vs, rx = q.tolist(), qd.tolist(), inbox.tolist()
        pq0, pqd0 = self._pq0, self._pqd0
        tau = self.tau
        j = 0
        for kj, d1j, d2j in self._gains:  # eqs 19-20, joint j
            v = vs[j]
            tau[j] = kj * (scale * rx[pq0 + j] - xs[j]) + d2j * (scale * rx[pqd0 + j] - v) \
                - d1j * v
            j += 1
        self.outbox[self._q] = q
        self.outbox[self._qd] = qd


def _linear(params: PDParams, plant: tuple[float, float, float, float], T1: float,
            T2: float):
    """The registered linear model: :func:`two_port` on the plant (m_m, b_m, m_s, b_s)."""
    m_m, b_m, m_s, b_s = plant
    return two_port(params, m_m=m_m, m_s=m_s, b_m=b_m, b_s=b_s, T1=T1, T2=T2)


@register("pd", PDParams, linear=_linear)
def build_pd(params: PDParams, ctx: PairContext) -> ControllerPair:
    """Imaida & Senda PD: grounded (Type A) or grounded + relative (Type B), eqs 10-11, 19-20."""
    if params.space == "task":
        return task_space_pair(lambda c: _build_joint(params, c), ctx, params.compensation)
    return _build_joint(params, ctx)


def _build_joint(params: PDParams, ctx: PairContext) -> ControllerPair:
    if ctx.master.n != ctx.slave.n:
        raise ValueError(f"pd needs arms with equal joint counts; master has {ctx.master.n}, "
                         f"slave {ctx.slave.n}")
    n_j = ctx.master.n
    g = params.side_gains(n_j)
    lm = Layout([("q", n_j), ("qd", n_j)])
    ls = Layout([("q", n_j), ("qd", n_j)])
    # master: τ_m = −K_m(x_m − n x_s) ... = K_m(n x_s − x_m): same form with peer_scale = n
    master = _PDSide(ctx.master, lm, ls, K=g["K_m"], D1=g["D1_m"], D2=g["D2_m"],
                     peer_scale=params.n, master=True)
    slave = _PDSide(ctx.slave, ls, lm, K=g["K_s"], D1=g["D1_s"], D2=g["D2_s"],
                    peer_scale=1.0 / params.n, master=False)
    # App. A: ideally x_s = x_m / n and f_m = k f_s
    return ControllerPair(master, slave, position_scale=1.0 / params.n, force_scale=params.k)


def two_port(params: PDParams, *, m_m: float, m_s: float, b_m: float = 0.0, b_s: float = 0.0,
             T1: float = 0.0, T2: float = 0.0):
    """The same controller as a frequency-domain two-port (Imaida eq. 21; eq. 39 when scaled).

    Delegates to :func:`teleop_sim.core.analysis.imaida_pd` with this family's per-side gains (the
    master's from eq. 38 when ``k``, ``n`` are given), so simulation and analysis read one
    parameter set. Plant: masses m (kg or kg·m²) and viscous coefficients b of both arms.
    """
    from teleop_sim.core.analysis import imaida_pd

    g = params.side_gains(1)
    return imaida_pd(m_m=m_m, m_s=m_s, b_m=b_m, b_s=b_s,
                     K_m=float(g["K_m"][0]), K_s=float(g["K_s"][0]),
                     D1_m=float(g["D1_m"][0]), D1_s=float(g["D1_s"][0]),
                     D2_m=float(g["D2_m"][0]), D2_s=float(g["D2_s"][0]),
                     T1=T1, T2=T2, n=params.n)
