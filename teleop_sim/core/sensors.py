"""Sensor models: what a site controller reads of its own arm (``[sensors]``, off by default).

Without a ``[sensors]`` table a controller reads the simulator's exact values (q, q̇ of the tick,
the interaction force of the last physics step). With one, each side's controller reads its
arm through a :class:`SensedView` instead — one seam, applied before the family is built, so
every family (joint or task space) sees the same measured signals; the operator model, the
environment, the record (``master.q``, ``slave.f`` ...) and the metrics keep the true values.
What the controller read is recorded as ``<side>.ctrl.sensor_q``, ``sensor_qd``, ``sensor_f``.

Force sensor (``[sensors.<side>.force]``), per world axis, tick k, Δt the control period::

    y_k = y_{k−1} + α (f_k − y_{k−1}),   α = 1 − exp(−2π f_c Δt)   (first-order low-pass, f_c =
                                                                      ``bandwidth`` Hz; exact
                                                                      for f held over the tick)
    f̃_k = r · round((y_k + σ n_k) / r)                           (n_k ~ N(0, 1), seeded; r =
                                                                      ``resolution`` N)

(no low-pass without ``bandwidth``, no rounding with r = 0). The filter models the sensor's and
its acquisition's bandwidth, the noise is the output noise a datasheet quotes, the rounding the
converter's step. Real sensors imitated, e.g. an ATI Nano17 (SI-25-0.25 calibration, ±25 N in
x, y) with ATI's 16-bit acquisition: ``resolution = 0.00625`` (1/160 N, ATI's figure), and
``noise`` of the same order (ATI's resolution figure is what the noise allows; our choice
σ = 1/160 N); its transducer resonates at kHz (≈7 kHz in x, y), so ``bandwidth`` is the
acquisition's low-pass (ATI's DAQ/Net F/T filters are user-set). Figures as ATI publishes them
for that calibration; check the calibration sheet of the unit you imitate.

Encoder (``[sensors.<side>.encoder]``): each joint's position is quantised,

    q̃_k = Δq · round(q_k / Δq),   Δq = 2π / ``counts`` (hinges) or ``resolution`` (m, slides)

and, with ``velocity = "difference"`` (default), the velocity is the backward difference of the
quantised position, optionally low-passed like the force (``velocity_cutoff`` Hz), as a
controller without a tachometer computes it: q̇̃_k = (q̃_k − q̃_{k−1}) / Δt (q̃_{−1} = q̃_0, so
q̇̃_0 = 0). ``velocity = "true"`` keeps the simulator's q̇. Imitated: an incremental encoder with
500 lines read in quadrature gives ``counts = 2000`` (3.14 mrad); the Phantom Omni's encoders
give ≈ 0.055 mm at the tip (450 dpi, SensAble's figure).

Randomness: one generator per side, seeded from the scenario's ``seed`` (independent streams
for master and slave and from the channel's), drawn in blocks of ``BLOCK`` ticks: same seed →
bit-identical runs, memory independent of the run length.

The Jacobians a controller uses to map forces (``generalized``) and Pinocchio's terms in the
model-based families are evaluated at the sensed q where the family computes them from
``view.q``; ``ArmView`` methods that read MjData directly (``tip_jacobian``) use the true state.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import mujoco
import numpy as np
from pydantic import Field, model_validator

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.controllers.base import ControllerPair, SiteController, wrapping_pair
from teleop_sim.core.errors import ConfigError

BLOCK = 1024  # ticks of noise drawn at once: one generator call per block, not per draw
_SEED_TAG = 0x5E45  # separates the sensors' streams from the channel's


class ForceSensor(ConfigModel):
    """Model of a side's tip force sensor (all three world axes)."""

    noise: float = Field(0.0, ge=0, description="output noise std per axis, N (white, seeded)")
    resolution: float = Field(0.0, ge=0, description="quantisation step, N (0: none)")
    bandwidth: float | None = Field(None, gt=0, description="first-order low-pass cutoff, Hz "
                                    "(None: none)")


class Encoder(ConfigModel):
    """Model of a side's joint encoders."""

    counts: int | None = Field(None, gt=0, description="counts per revolution of the hinges")
    resolution: float | None = Field(None, gt=0, description="step per count of slide joints, "
                                     "m (or of hinges, rad, instead of counts)")
    velocity: Literal["difference", "true"] = Field(
        "difference", description="q̇ read by the controller: backward difference of the "
        "quantised q, or the simulator's q̇")
    velocity_cutoff: float | None = Field(None, gt=0, description="low-pass of the differenced "
                                          "velocity, Hz (None: none)")

    @model_validator(mode="after")
    def _step_given(self) -> Encoder:
        if self.counts is None and self.resolution is None:
            raise ValueError("an encoder needs counts (per revolution, hinges) or resolution "
                             "(per count: m for slides, rad for hinges)")
        if self.velocity == "true" and self.velocity_cutoff is not None:
            raise ValueError("velocity_cutoff filters the differenced velocity; it needs "
                             "velocity = 'difference'")
        return self


class SideSensors(ConfigModel):
    """``[sensors.master]`` / ``[sensors.slave]``."""

    force: ForceSensor | None = None
    encoder: Encoder | None = None


class SensorsConfig(ConfigModel):
    """``[sensors]``: what each side's controller measures. Absent: exact values."""

    master: SideSensors = Field(default_factory=SideSensors)
    slave: SideSensors = Field(default_factory=SideSensors)

    @property
    def active(self) -> bool:
        return any(s.force is not None or s.encoder is not None
                   for s in (self.master, self.slave))


def lowpass_alpha(cutoff: float | None, dt: float) -> float:
    """α of y += α (x − y): 1 − exp(−2π f_c Δt) (1 without a cutoff)."""
    return 1.0 if cutoff is None else 1.0 - math.exp(-2.0 * math.pi * cutoff * dt)


def quantise(x: np.ndarray, step: float | np.ndarray) -> np.ndarray:
    """step · round(x / step) (round half to even, numpy's), elementwise."""
    return np.round(x / step) * step


class SensedView:
    """An :class:`~teleop_sim.core.world.ArmView` whose ``q``, ``qd`` and ``force_world()`` are the
    sensor models' outputs (own arrays, refreshed in place by :meth:`update`); every other
    attribute is the arm's own."""

    sensed = True

    def __init__(self, view: Any, cfg: SideSensors, dt: float, seed: int, side: int) -> None:
        name = ("master", "slave")[side]
        self.arm = view
        self.cfg = cfg
        self.dt = dt
        self.q = np.array(view.q, dtype=float)
        self.qd = np.array(view.qd, dtype=float)
        self._f = np.array(view.force_world(), dtype=float)
        self._seed = (int(seed), _SEED_TAG, side)
        enc = cfg.encoder
        if enc is not None:
            hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
            steps = []
            for jt in view.joint_types:
                if jt == hinge and enc.counts is not None:
                    steps.append(2.0 * math.pi / enc.counts)
                elif enc.resolution is not None:
                    steps.append(enc.resolution)
                else:
                    raise ConfigError(f"key 'sensors.{name}.encoder': the {name} arm has a "
                                      "slide joint, which needs resolution (m per count); "
                                      "counts apply to hinges")
            self._qstep = np.array(steps)
            self._alpha_v = lowpass_alpha(enc.velocity_cutoff, dt)
        force = cfg.force
        self._alpha_f = lowpass_alpha(force.bandwidth if force else None, dt)
        self.reset()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.arm, name)

    def reset(self) -> None:
        self._rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence(self._seed)))
        self._noise = np.zeros((BLOCK, 3))
        self._next = BLOCK
        self._y = np.array(self.arm.force_world(), dtype=float)  # the filter starts settled
        enc = self.cfg.encoder
        if enc is not None:
            self._qprev = quantise(np.asarray(self.arm.q, dtype=float), self._qstep)
            self._v = np.zeros_like(self._qprev)
        self._read(first=True)

    def force_world(self) -> np.ndarray:
        return self._f

    def force_buffer(self) -> np.ndarray:
        return self._f

    def update(self) -> None:
        """Read the arm's current state through the models (once per tick, before the
        controller)."""
        self._read(first=False)

    def _read(self, first: bool) -> None:
        arm, cfg = self.arm, self.cfg
        enc = cfg.encoder
        if enc is None:
            self.q[:] = arm.q
            self.qd[:] = arm.qd
        else:
            qs = quantise(np.asarray(arm.q, dtype=float), self._qstep)
            self.q[:] = qs
            if enc.velocity == "true":
                self.qd[:] = arm.qd
            else:
                v = np.zeros_like(qs) if first else (qs - self._qprev) / self.dt
                self._v += self._alpha_v * (v - self._v)
                self.qd[:] = self._v
            self._qprev = qs
        force = cfg.force
        if force is None:
            self._f[:] = arm.force_world()
            return
        if not first:
            self._y += self._alpha_f * (np.asarray(arm.force_world()) - self._y)
        f = self._y.copy()
        if force.noise > 0.0:
            if self._next == BLOCK:
                self._noise = self._rng.standard_normal((BLOCK, 3))
                self._next = 0
            f += force.noise * self._noise[self._next]
            self._next += 1
        if force.resolution > 0.0:
            f = quantise(f, force.resolution)
        self._f[:] = f


class SensedSide(SiteController):
    """Refreshes a :class:`SensedView` before its family's site controller runs."""

    def __init__(self, inner: SiteController, view: SensedView) -> None:
        super().__init__(inner.ctx, inner.layout, inner.peer)
        self.inner = inner
        self.sview = view
        self.outbox = inner.outbox
        self.traces = inner.traces
        n, ticks = view.arm.n, inner.ctx.n_ticks
        for name, width in (("sensor_q", n), ("sensor_qd", n), ("sensor_f", 3)):
            if name in self.traces:
                raise ValueError(f"trace '{name}' of the family clashes with the sensors'")
            self.traces[name] = np.zeros((ticks, width) if width > 1 else ticks)
        self._tr = (self.traces["sensor_q"], self.traces["sensor_qd"], self.traces["sensor_f"])
        self._updated = -1  # tick whose sensors were last read (measure or step)

    def reset(self) -> None:
        self.sview.reset()
        self._updated = -1
        self.inner.reset()

    def measure(self, k: int, t: float) -> None:
        """Zero-delay links (:mod:`teleop_sim.core.channel.exchange`): the sensors are read once per
        tick, here, and the family's measurements go out before either side steps."""
        self.sview.update()
        self._updated = k
        self.inner.measure(k, t)

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        sv = self.sview
        if self._updated != k:  # not yet read this tick (a delayed link: no measure call)
            sv.update()
        self.inner.step(k, t, inbox)
        q, qd, f = self._tr
        row = k - self.ctx.k0  # this tick's row in the trace buffers
        q[row] = sv.q if q.ndim == 2 else sv.q[0]
        qd[row] = sv.qd if qd.ndim == 2 else sv.qd[0]
        f[row] = sv._f


def sensed_views(cfg: SensorsConfig, master: Any, slave: Any, dt: float,
                 seed: int) -> tuple[Any, Any]:
    """The views the controllers get: the arms themselves, or :class:`SensedView` s where the
    side has a sensor model."""
    out = []
    for i, (view, side) in enumerate(((master, cfg.master), (slave, cfg.slave))):
        active = side.force is not None or side.encoder is not None
        out.append(SensedView(view, side, dt, seed, i) if active else view)
    return out[0], out[1]


def wrap_pair(pair: ControllerPair, master_view: Any, slave_view: Any) -> ControllerPair:
    """Put :class:`SensedSide` around the sides that read a :class:`SensedView` (no-op when
    none does); the pair's declared scales carry over."""
    sides = []
    for ctl, view in ((pair.master, master_view), (pair.slave, slave_view)):
        sides.append(SensedSide(ctl, view) if isinstance(view, SensedView) else ctl)
    if sides[0] is pair.master and sides[1] is pair.slave:
        return pair
    return wrapping_pair(pair, sides[0], sides[1])
