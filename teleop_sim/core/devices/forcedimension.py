"""``--device forcedimension``: Force Dimension omega / sigma / delta and the Novint Falcon
through the Force Dimension SDK (``forcedimension_core``).

Optional: ``pip install "teleop-sim[devices]"`` installs the bindings; the SDK (``libdhd``)
comes from Force Dimension. Never tried on hardware here: the mapping below follows the SDK's
documented units and is tested on a recorded sample built from them
(``tests/data/devices/forcedimension_sample.csv``); the calls follow the bindings' ``dhd``
module (``open``, ``getPosition``, ``getLinearVelocity``, ``getButtonMask``, ``setForce``,
``close``, ``errorGetLastStr``; they mirror the C API ``dhdGetPosition`` …).

Mapping (SDK → device frame, :mod:`.base`):

- position (m) and velocity (m/s): the SDK's frame has x toward the operator, y to the
  operator's right, z up, so p_dev = (y, −x, z) and likewise the velocity;
- force (N): f_sdk = (−f_y, f_x, f_z) of the device frame's f, saturated to the device's
  maximum (``dhd.getMaxForce()`` when the SDK gives it, else :data:`FALLBACK_MAX_FORCE_N`);
- buttons: ``dhdGetButtonMask`` as is.

Nominal maxima: omega.3 12 N, sigma.7 20 N, Novint Falcon about 9 N.
"""

from __future__ import annotations

import math

import numpy as np

from teleop_sim.core.devices.base import DeviceError, DeviceInfo, HandleState, saturate

FALLBACK_MAX_FORCE_N = 9.0  # the weakest device the SDK drives (Novint Falcon)


def fd_position(p_sdk: np.ndarray) -> np.ndarray:
    """Device-frame vector (3,) from an SDK position or velocity (m or m/s)."""
    p = np.asarray(p_sdk, dtype=float)
    return np.array([p[1], -p[0], p[2]])


def fd_force(force_device: np.ndarray, limit: float) -> np.ndarray:
    """SDK force (3,) N for a device-frame force, saturated to ``limit`` (norm)."""
    f, _ = saturate(np.asarray(force_device, dtype=float), limit)
    return np.array([-f[1], f[0], f[2]])


class ForceDimensionDevice:
    """A Force Dimension SDK device, read and commanded from the live loop's tick."""

    def __init__(self) -> None:
        self.info = DeviceInfo(name="Force Dimension SDK device", dof=3, rate_hz=math.nan,
                               max_force=FALLBACK_MAX_FORCE_N)
        self.state = HandleState()
        self._dhd = None
        self._id = -1
        self._pos = [0.0, 0.0, 0.0]
        self._vel = [0.0, 0.0, 0.0]

    def open(self) -> None:
        try:
            from forcedimension_core import dhd
        except (ImportError, OSError) as exc:
            raise DeviceError(
                "--device forcedimension needs the Force Dimension SDK (libdhd) and its Python "
                "bindings: pip install \"teleop-sim[devices]\" (forcedimension_core); import "
                f"failed: {exc}") from None
        device_id = dhd.open()
        if device_id == -1:
            raise DeviceError("--device forcedimension: no device opened: "
                              f"{dhd.errorGetLastStr()}")
        self._dhd, self._id = dhd, device_id
        name = dhd.getSystemName(ID=device_id) if hasattr(dhd, "getSystemName") else None
        fmax = FALLBACK_MAX_FORCE_N
        if hasattr(dhd, "getMaxForce"):
            value = dhd.getMaxForce(ID=device_id)
            if value is not None and value > 0:
                fmax = float(value)
        self.info = DeviceInfo(name=str(name or "Force Dimension SDK device"), dof=3,
                               rate_hz=math.nan, max_force=fmax)

    def read(self) -> HandleState:
        dhd = self._dhd
        if dhd is None:
            raise DeviceError("--device forcedimension: read before open")
        if dhd.getPosition(out=self._pos, ID=self._id) == -1 or \
                dhd.getLinearVelocity(out=self._vel, ID=self._id) == -1:
            raise DeviceError(f"--device forcedimension: {dhd.errorGetLastStr()}")
        st = self.state
        st.position[:] = fd_position(self._pos)
        st.velocity[:] = fd_position(self._vel)
        st.buttons = int(dhd.getButtonMask(ID=self._id))
        st.seq += 1
        return st

    def command(self, force: np.ndarray, *, t_sim: float = math.nan,
                saturated: bool = False) -> None:
        if self._dhd is None:
            return
        f = fd_force(force, self.info.max_force)
        self._dhd.setForce(f.tolist(), ID=self._id)

    def close(self) -> None:
        if self._dhd is None:
            return
        try:
            self._dhd.setForce([0.0, 0.0, 0.0], ID=self._id)
        finally:
            self._dhd.close(ID=self._id)
            self._dhd = None
