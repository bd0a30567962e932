"""The device interface: what a handle at the master is, and how it is read and commanded.

A *device* is whatever holds the handle a person moves: a UDP peer
(:mod:`teleop_sim.core.devices.udp`), a vendor SDK (:mod:`.touch`, :mod:`.forcedimension`), or
the viewer's mouse perturbation (``teleop_sim.apps.viewer``). Every one is used the same way:

- ``info`` (:class:`DeviceInfo`): degrees of freedom, update rate, workspace, maximum force;
- ``open()`` / ``close()``;
- ``read()`` → :class:`HandleState`: handle position (m) and velocity (m/s), buttons;
- ``command(force)``: the force (N) the device displays to the hand.

Units and frame are the same for every device (each adapter maps its vendor's units and axes
into them): SI (m, m/s, N), the **device frame** x to the operator's right, y away from the
operator, z up. The virtual coupling (:mod:`.coupling`) ties the handle's x, y to the master's
hand in the master's base plane.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from teleop_sim.core.errors import TeleopSimError


class DeviceError(TeleopSimError):
    """A device cannot be opened or used: missing SDK, no device, no answer (exit 2)."""


@dataclass(frozen=True)
class DeviceInfo:
    """What a device is. ``workspace`` is the box ((x_min, x_max), (y_min, y_max), (z_min,
    z_max)) the handle can reach (m, device frame; ±inf when unknown); ``max_force`` the
    largest force it can display (N, the norm; inf when unknown: the coupling's own limit then
    applies); ``rate_hz`` its nominal update rate (NaN when unknown)."""

    name: str
    dof: int = 3
    rate_hz: float = math.nan
    workspace: tuple[tuple[float, float], ...] = ((-math.inf, math.inf),) * 3
    max_force: float = math.inf


@dataclass
class HandleState:
    """One reading of the handle: ``position`` (3,) m and ``velocity`` (3,) m/s in the device
    frame, ``buttons`` a bit mask (bit i = button i pressed), ``t`` the device's timestamp of
    the reading (s, its own clock; NaN when it has none), ``seq`` its sequence number (−1 before
    the first reading)."""

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    buttons: int = 0
    t: float = math.nan
    seq: int = -1


@runtime_checkable
class Device(Protocol):
    """A handle at the master (see the module doc)."""

    info: DeviceInfo

    def open(self) -> None:
        """Connect; raises :class:`~teleop_sim.core.errors.TeleopSimError` with a clear message
        when the device (or its SDK) is missing."""

    def close(self) -> None:
        """Release the device (zero force first). Safe to call twice."""

    def read(self) -> HandleState:
        """The newest handle reading (the same object may be returned and updated in place)."""

    def command(self, force: np.ndarray, *, t_sim: float = math.nan,
                saturated: bool = False) -> None:
        """Display ``force`` (3,) N in the device frame (already saturated by the caller);
        ``t_sim`` the simulation time of the tick (s) and ``saturated`` whether the coupling
        clipped it, for devices that report them (UDP)."""


def saturate(force: np.ndarray, limit: float) -> tuple[np.ndarray, bool]:
    """``force`` scaled down to norm ``limit`` if larger (direction kept); (force, clipped)."""
    norm = float(np.linalg.norm(force))
    if not math.isfinite(limit) or norm <= limit:
        return force, False
    if not math.isfinite(norm):
        return np.zeros_like(force), True
    return force * (limit / norm), True
