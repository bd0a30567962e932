"""When a run has blown up: divergence bounds per arm, and the checks beyond q and q̇.

``[limits]`` keys left out of a scenario come from each arm's model: the ``[limits]`` table of
``models/arms/<arm>/params.toml`` (with where the numbers come from), else a default by joint
type — rotary joints 100 rad (16 turns: no arm here winds up that far unless it has blown up)
and 100 rad/s (~950 rpm, beyond any direct-drive arm's motors), slide joints 1000 m and
10⁴ m/s (the textbook 1-DOF rigs travel metres). Each side is held to its own arm's bounds.

Beyond the state bounds, checked at the same 16-tick checks as q and q̇ (each a reason in
``diverged_reason``, exit 3, the ticks before the first offending one kept):

- **absurd contact force**: the slave's interaction force ‖f_s‖ above ``max_contact_force``
  (N; from the arm: orders of magnitude above what its actuators and an operator produce);
- **tool through an object**: a contact between the slave and the environment deeper than
  ``max_penetration`` (m; the hard contacts here penetrate µm, compliant objects are joint
  springs behind them), or an environment joint (the plate of an elastic wall, rubber or
  sponge) pushed beyond its range by more than ``max_penetration``: the object has been
  crushed through.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from teleop_sim.core.paths import models_dir

HINGE_Q, HINGE_QD = 100.0, 100.0  # rad, rad/s
SLIDE_Q, SLIDE_QD = 1e3, 1e4  # m, m/s
DEFAULT_CONTACT_FORCE = 1e5  # N, for an arm whose params.toml gives none
DEFAULT_PENETRATION = 0.005  # m
LIMIT_KEYS = ("max_abs_q", "max_abs_qd", "max_contact_force", "max_penetration")


def arm_limits(arm: str) -> dict[str, float]:
    """The ``[limits]`` table of the arm's ``params.toml`` (may be empty)."""
    path = models_dir() / "arms" / arm / "params.toml"
    if not path.is_file():
        return {}
    with path.open("rb") as fh:
        raw = tomllib.load(fh).get("limits", {})
    return {k: float(v) for k, v in raw.items() if k in LIMIT_KEYS}


@dataclass(frozen=True)
class SideLimits:
    """Resolved bounds of one side (SI units of its joints)."""

    max_abs_q: float
    max_abs_qd: float


@dataclass(frozen=True)
class Limits:
    """Resolved bounds of a run: per side, and the slave's contact bounds."""

    master: SideLimits
    slave: SideLimits
    max_contact_force: float
    max_penetration: float

    # the engine's state check reads one pair of bounds: the tighter of the two arms'
    @property
    def max_abs_q(self) -> float:
        return self.min_q

    @property
    def max_abs_qd(self) -> float:
        return self.min_qd

    @property
    def min_q(self) -> float:
        return min(self.master.max_abs_q, self.slave.max_abs_q)

    @property
    def min_qd(self) -> float:
        return min(self.master.max_abs_qd, self.slave.max_abs_qd)


def _side(cfg: Any, arm: str, view: Any) -> SideLimits:
    from_arm = arm_limits(arm)
    rotary = any(jt != int(mujoco.mjtJoint.mjJNT_SLIDE) for jt in view.joint_types)
    q = cfg.max_abs_q if cfg.max_abs_q is not None else from_arm.get(
        "max_abs_q", HINGE_Q if rotary else SLIDE_Q)
    qd = cfg.max_abs_qd if cfg.max_abs_qd is not None else from_arm.get(
        "max_abs_qd", HINGE_QD if rotary else SLIDE_QD)
    return SideLimits(float(q), float(qd))


def resolve_limits(scenario: Any, world: Any) -> Limits:
    """The run's bounds: the scenario's ``[limits]`` where given, else each arm's defaults."""
    cfg = scenario.limits
    slave_arm = arm_limits(scenario.slave.arm)
    force = cfg.max_contact_force if cfg.max_contact_force is not None else slave_arm.get(
        "max_contact_force", DEFAULT_CONTACT_FORCE)
    pen = cfg.max_penetration if cfg.max_penetration is not None else slave_arm.get(
        "max_penetration", DEFAULT_PENETRATION)
    return Limits(_side(cfg, scenario.master.arm, world.master),
                  _side(cfg, scenario.slave.arm, world.slave), float(force), float(pen))


def state_violation(q: np.ndarray, qd: np.ndarray, lim: SideLimits, side: str) -> str | None:
    """Why one side's (q, q̇) is out of bounds, or None."""
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        return f"non-finite {side} state"
    if np.max(np.abs(q), initial=0.0) > lim.max_abs_q:
        return f"{side} |q| = {np.max(np.abs(q)):.4g} exceeded max_abs_q = {lim.max_abs_q:g}"
    if np.max(np.abs(qd), initial=0.0) > lim.max_abs_qd:
        return (f"{side} |q̇| = {np.max(np.abs(qd)):.4g} exceeded max_abs_qd = "
                f"{lim.max_abs_qd:g}")
    return None


class ContactGuard:
    """The contact checks of one world (built once; ``check`` runs at the 16-tick checks)."""

    def __init__(self, world: Any, limits: Limits) -> None:
        m = world.model
        self.world = world
        self.limits = limits
        self.force2 = limits.max_contact_force ** 2
        self.force = world.slave.force_buffer()  # view of the slave's interaction force
        self.env_joints = []  # (qpos address, lo, hi, name) of limited environment joints
        for j in range(m.njnt):
            name = m.joint(j).name
            if name.startswith("env/") and m.jnt_limited[j]:
                lo, hi = m.jnt_range[j]
                self.env_joints.append((int(m.jnt_qposadr[j]), float(lo), float(hi), name))

    def check(self, d: mujoco.MjData) -> str | None:
        """Why the contact state is absurd, or None (cheap when nothing is in contact)."""
        f = self.force
        f2 = float(f @ f)
        if not math.isfinite(f2) or f2 > self.force2:
            return (f"contact force |f_s| = {math.sqrt(f2):.4g} N exceeded max_contact_force = "
                    f"{self.limits.max_contact_force:g} N")
        pen = self.limits.max_penetration
        for adr, lo, hi, name in self.env_joints:
            x = float(d.qpos[adr])
            if x < lo - pen or x > hi + pen:
                return (f"tool through an object: environment joint '{name}' at {x:.4g} is "
                        f"beyond its range [{lo:g}, {hi:g}] by more than max_penetration = "
                        f"{pen:g} m")
        if d.ncon:
            dist = d.contact.dist[:d.ncon]
            i = int(np.argmin(dist))
            if dist[i] < -pen:
                m = self.world.model
                g1, g2 = (int(g) for g in d.contact.geom[i])
                return (f"tool through an object: contact {m.geom(g1).name} / "
                        f"{m.geom(g2).name} {-dist[i] * 1e3:.3g} mm deep (max_penetration = "
                        f"{pen * 1e3:g} mm)")
        return None

    def first_force_violation(self, sensordata: np.ndarray, force_adr: int, k0: int,
                              k1: int) -> int | None:
        """First tick in k0..k1 whose recorded slave force (sensor frame: the same norm)
        exceeds the bound, or None."""
        f = sensordata[k0:k1 + 1, force_adr:force_adr + 3]
        bad = np.flatnonzero(~(np.einsum("ij,ij->i", f, f) <= self.force2))
        return k0 + int(bad[0]) if bad.size else None
