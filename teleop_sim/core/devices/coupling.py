"""The virtual coupling: a spring-damper between a device's handle and the master's hand.

The handle's position p_h (device frame, m; x, y used) maps to a target in the master's base
plane, x_d = offset + s·p_h (``scale`` s), with velocity ẋ_d = s·ṗ_h. The coupling pulls the
master's hand (its tip, x_m, ẋ_m) toward it with

    F_m = K (x_d − x_m) + B (ẋ_d − ẋ_m)                 (N, planar, master base = world axes)

(``stiffness`` K N/m, ``damping`` B N·s/m). F_m is the operator's force on the master: it goes
into the operator's muscle force τ_op (task space: F_m itself; joint space: Jᵀ F_m), so it is
recorded as ``operator.muscle`` / ``operator.hand_force`` and felt by the master's force sensor
as ``master.f``, like a scripted operator's force. The device displays the reaction,

    F_dev = sat(−κ F_m, F_max)                          (N, device frame x, y; z = 0)

(``force_scale`` κ; sat scales the vector down to the norm F_max = the smaller of the device's
maximum force and ``max_force``). This is the usual virtual coupling of haptic rendering
(Colgate, Stanley & Brown 1995; Adams & Hannaford 1999): the spring makes the displayed
impedance bounded whatever the simulated master does.

``offset`` left out: the handle's first reading maps onto the master's initial tip (the
coupling starts relaxed, no jump).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, field_validator

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.devices.base import HandleState, saturate


class DeviceConfig(ConfigModel):
    """``[device]``: how a live device's handle drives the master (``teleop-sim live``)."""

    stiffness: float = Field(300.0, gt=0, allow_inf_nan=False,
                             description="coupling spring K between handle target and hand, N/m")
    damping: float = Field(10.0, ge=0, allow_inf_nan=False,
                           description="coupling damper B, N·s/m")
    scale: float = Field(1.0, gt=0, allow_inf_nan=False,
                         description="master metres per handle metre (workspace scaling)")
    offset: list[float] | None = Field(
        None, description="master-plane point (x, y; m, master base) of the handle's origin; "
                          "default: the handle's first reading maps onto the initial tip")
    force_scale: float = Field(1.0, gt=0, allow_inf_nan=False,
                               description="device newtons per coupling newton (κ)")
    max_force: float = Field(math.inf, gt=0,
                             description="limit on the displayed force, N (also the device's own)")

    @field_validator("offset")
    @classmethod
    def _offset(cls, value: list[float] | None) -> list[float] | None:
        if value is not None and (len(value) != 2 or not all(math.isfinite(v) for v in value)):
            raise ValueError(f"offset = {value}; expected two finite numbers [x, y] (m)")
        return value


class VirtualCoupling:
    """The spring-damper of :class:`DeviceConfig` (see the module doc); one per session.

    ``device_max_force`` is the device's own limit (N, :class:`~.base.DeviceInfo`). After
    :meth:`force`, ``feedback`` (3,) holds F_dev and ``saturated`` says whether it was clipped.
    """

    def __init__(self, config: DeviceConfig, device_max_force: float = math.inf) -> None:
        self.config = config
        self.K = float(config.stiffness)
        self.B = float(config.damping)
        self.s = float(config.scale)
        self.kappa = float(config.force_scale)
        self.limit = min(float(config.max_force), float(device_max_force))
        self.offset = (None if config.offset is None
                       else np.asarray(config.offset, dtype=float))
        self.force_m = np.zeros(2)
        self.feedback = np.zeros(3)
        self.saturated = False
        self.target = np.zeros(2)

    def anchor(self, handle: HandleState, master_x: np.ndarray) -> None:
        """Fix the offset so that this handle reading maps onto ``master_x`` (2,), unless the
        scenario gave one."""
        if self.offset is None:
            self.offset = np.asarray(master_x[:2], dtype=float) - self.s * handle.position[:2]

    def force(self, handle: HandleState, master_x: np.ndarray,
              master_xd: np.ndarray) -> np.ndarray:
        """F_m (2,) on the master's hand for this handle reading and hand state (m, m/s)."""
        if self.offset is None:
            self.anchor(handle, master_x)
        p, v = handle.position, handle.velocity
        s = self.s
        tx = self.offset[0] + s * p[0]
        ty = self.offset[1] + s * p[1]
        self.target[0], self.target[1] = tx, ty
        fx = self.K * (tx - master_x[0]) + self.B * (s * v[0] - master_xd[0])
        fy = self.K * (ty - master_x[1]) + self.B * (s * v[1] - master_xd[1])
        self.force_m[0], self.force_m[1] = fx, fy
        fb = np.array([-self.kappa * fx, -self.kappa * fy, 0.0])
        self.feedback, self.saturated = saturate(fb, self.limit)
        return self.force_m
