"""``--device touch``: 3D Systems Touch / Phantom Omni through OpenHaptics (``pyOpenHaptics``).

Optional: ``pip install "teleop-sim[devices]"`` installs the Python bindings; OpenHaptics
itself (``libHD.so``, the Touch driver) comes from 3D Systems. Never tried on hardware here:
the mapping below follows the SDK's documented units and is tested on a recorded sample built
from them (``tests/data/devices/touch_sample.csv``); the SDK calls follow pyOpenHaptics'
``hd`` module (``get_transform``, ``get_buttons``, ``set_force``; a servo-loop callback run by
``HapticDevice``).

Mapping (OpenHaptics → device frame, :mod:`.base`):

- position: ``HD_CURRENT_TRANSFORM`` is a 4×4 column-major matrix (OpenGL order) in **mm**; its
  translation is elements 12, 13, 14 (``transform[3][0..2]``). OpenHaptics' frame has x to the
  right, y up, z toward the operator, so p_dev = (x, −z, y) / 1000 m;
- velocity: the wrapper has no velocity read, so it is the backward difference of the servo
  loop's positions over its own timestamps, low-passed (first order, :data:`VELOCITY_CUTOFF_HZ`)
  — the derivative a 1 kHz servo loop makes anyway;
- force: ``HD_CURRENT_FORCE`` in N, OpenHaptics frame: f_hd = (f_x, f_z, −f_y) of the device
  frame's f, after saturation to :data:`TOUCH_MAX_FORCE_N`;
- buttons: ``HD_CURRENT_BUTTONS`` bit mask (bit 0 = button 1, bit 1 = button 2), as is.

Specifications (3D Systems Touch): workspace 160 W × 120 H × 70 D mm, peak force 3.3 N,
continuous 0.88 N, 1 kHz servo loop.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np

from teleop_sim.core.devices.base import DeviceError, DeviceInfo, HandleState, saturate

TOUCH_MAX_FORCE_N = 3.3
VELOCITY_CUTOFF_HZ = 50.0
TOUCH_INFO = DeviceInfo(
    name="3D Systems Touch (OpenHaptics)", dof=3, rate_hz=1000.0,
    # device frame: x = OpenHaptics x (160 mm), y = −z (70 mm deep), z = y (120 mm high)
    workspace=((-0.080, 0.080), (-0.035, 0.035), (-0.060, 0.060)),
    max_force=TOUCH_MAX_FORCE_N)


def touch_position(transform: np.ndarray) -> np.ndarray:
    """Device-frame position (3,) m from an OpenHaptics transform (16 values, column-major,
    mm; or a 4×4 array indexed ``[col][row]`` as pyOpenHaptics returns it)."""
    t = np.asarray(transform, dtype=float).reshape(-1)
    x, y, z = t[12], t[13], t[14]
    return np.array([x, -z, y]) / 1000.0


def touch_force(force_device: np.ndarray, limit: float = TOUCH_MAX_FORCE_N) -> np.ndarray:
    """OpenHaptics force (3,) N for a device-frame force, saturated to ``limit`` (norm)."""
    f, _ = saturate(np.asarray(force_device, dtype=float), limit)
    return np.array([f[0], f[2], -f[1]])


class VelocityEstimator:
    """q̇ from positions at timestamps: backward difference, first-order low pass
    (α = 1 − exp(−2π f_c Δt) per sample); zero at the first sample."""

    def __init__(self, cutoff_hz: float = VELOCITY_CUTOFF_HZ) -> None:
        self.cutoff = float(cutoff_hz)
        self.v = np.zeros(3)
        self._p: np.ndarray | None = None
        self._t = math.nan

    def update(self, p: np.ndarray, t: float) -> np.ndarray:
        if self._p is not None and t > self._t:
            dt = t - self._t
            raw = (p - self._p) / dt
            a = 1.0 - math.exp(-2.0 * math.pi * self.cutoff * dt)
            self.v += a * (raw - self.v)
        self._p = np.array(p, dtype=float)
        self._t = t
        return self.v


class TouchDevice:
    """The Touch through pyOpenHaptics: a servo-loop callback reads the handle and writes the
    newest commanded force; :meth:`read` / :meth:`command` exchange them under a lock."""

    def __init__(self, device_name: str = "Default Device") -> None:
        self.info = TOUCH_INFO
        self.device_name = device_name
        self.state = HandleState()
        self._lock = threading.Lock()
        self._force_hd = [0.0, 0.0, 0.0]
        self._vel = VelocityEstimator()
        self._device = None
        self._seq = 0

    def open(self) -> None:
        try:
            import pyOpenHaptics.hd as hd
            from pyOpenHaptics.hd_callback import hd_callback
            from pyOpenHaptics.hd_device import HapticDevice
        except (ImportError, OSError) as exc:
            raise DeviceError(
                "--device touch needs OpenHaptics (libHD, from 3D Systems) and its Python "
                "bindings: pip install \"teleop-sim[devices]\" (pyOpenHaptics); import "
                f"failed: {exc}") from None

        @hd_callback
        def servo():
            p = touch_position(np.asarray(hd.get_transform(), dtype=float))
            now = time.perf_counter()
            with self._lock:
                st = self.state
                st.position[:] = p
                st.velocity[:] = self._vel.update(p, now)
                st.buttons = int(hd.get_buttons())
                st.t = now
                self._seq += 1
                st.seq = self._seq
                force = list(self._force_hd)
            hd.set_force(force)

        try:
            self._device = HapticDevice(callback=servo, device_name=self.device_name,
                                        scheduler_type="async")
        except Exception as exc:  # the SDK raises its own types when no device answers
            raise DeviceError(f"--device touch: the Touch did not open ({exc}); is it "
                              "plugged in and set up (Touch_Setup)?") from None
        if getattr(self._device, "id", None) is None:
            raise DeviceError("--device touch: OpenHaptics found no device named "
                              f"'{self.device_name}'")
        deadline = time.monotonic() + 2.0
        while self.state.seq < 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        if self.state.seq < 0:
            self.close()
            raise DeviceError("--device touch: the servo loop did not start within 2 s")

    def read(self) -> HandleState:
        with self._lock:
            snap = HandleState(self.state.position.copy(), self.state.velocity.copy(),
                               self.state.buttons, self.state.t, self.state.seq)
        return snap

    def command(self, force: np.ndarray, *, t_sim: float = math.nan,
                saturated: bool = False) -> None:
        f = touch_force(force, self.info.max_force)
        with self._lock:
            self._force_hd[:] = f.tolist()

    def close(self) -> None:
        if self._device is None:
            return
        with self._lock:
            self._force_hd[:] = [0.0, 0.0, 0.0]
        time.sleep(0.01)  # one more servo tick displays zero force
        self._device.close()
        self._device = None
