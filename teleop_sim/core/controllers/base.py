"""The site-controller protocol every controller family implements.

A family (``[controller] kind = "..."``) builds a :class:`ControllerPair` — one
:class:`SiteController` per site. A site controller sees only what its side really has: its own
arm's sensors (an :class:`~teleop_sim.core.world.ArmView`: q, q', q'' of the last step, tip pose,
interaction force) and the newest packet that has *arrived* over the channel (``inbox``, a flat
float array laid out by the other side's :class:`Layout`). It declares what it sends (its
``outbox`` layout). Force loop-back (Cho & Park) is then just the master echoing a received
signal.

**Measured forces, one sign convention.** A family reads the interaction force at its arm's tip
as the force flowing from the operator to the environment through the arm, the papers' f_m,
f_h (Imaida, Yokokohji, Cho & Park) and f_s, f_e (Imaida, Yokokohji, Cho & Park) and the record's
``master.f`` / ``slave.f``:

- master: the force the **operator applies to the master** (f_m = f_h);
- slave: the force the **slave applies to the environment** (f_s = f_e).

So an ideal coupling is f_m = κ_f f_s. The sensor view ``ArmView.force_world()`` gives the force
the arm exerts on its hand/tool body (world axes, N), so the convention is
:attr:`SiteController.force_sign` × that: −1 on the master, +1 on the slave
(:meth:`SiteController.tip_force`; :class:`JointForce` for the cheap 1-DOF Jᵀf per tick). A
family whose paper counts a force the other way round (Delgado's four-channel f_e is the
environment's force *on* the slave) negates it explicitly, in one place, and says so.

**Declared scales.** A :class:`ControllerPair` declares its ``position_scale`` s (ideally
x_s = s·x_m) and ``force_scale`` κ_f (ideally f_m = κ_f·f_s); the error metrics read them
(``result.info``). Both default to 1.

Per control tick k (t = k·dt) the loop calls ``master.step(k, t, inbox_from_slave)`` and
``slave.step(k, t, inbox_from_master)`` (on a zero-delay link preceded by the sender's
``measure(k, t)``, whose outbox is exchanged before either side steps:
:mod:`teleop_sim.core.channel.exchange`);
each writes its joint torques into ``self.tau`` (n,) and the signals it sends into ``self.outbox``.
Before the first tick the loop calls ``reset()``, which must fill ``outbox`` with the initial values
(the other side holds them until the first packet arrives: the theory's x(t) = x(0) for t < 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from teleop_sim.core.world import ArmView


class Layout:
    """Names and sizes of signals in a flat packet payload: ``Layout([("q", 2), ("qd", 2)])``."""

    def __init__(self, fields: Sequence[tuple[str, int]]) -> None:
        self.fields = tuple((str(n), int(s)) for n, s in fields)
        self.slices: dict[str, slice] = {}
        start = 0
        for name, size in self.fields:
            if name in self.slices:
                raise ValueError(f"duplicate signal '{name}' in layout")
            self.slices[name] = slice(start, start + size)
            start += size
        self.width = start

    def __getitem__(self, name: str) -> slice:
        return self.slices[name]

    def names(self) -> list[str]:
        return [n for n, _ in self.fields]


@dataclass
class ChunkClock:
    """The tick of row 0 of the current chunk of trace rows; one per run, shared by every
    context of it (moved by the engine at each chunk)."""

    k0: int = 0


@dataclass
class SiteContext:
    """What a site controller may use: its own arm and the run's clock.

    ``n_ticks`` is the number of rows of a trace buffer (a chunk of ticks, not the run's
    length: a run may go on for as long as its caller steps it); ``k0`` is the tick of row 0 of
    the current chunk (``clock.k0``, moved by the engine; contexts derived from this one must
    share its ``clock``), so tick k's trace row is ``k - ctx.k0``.

    ``dynamics`` builds (lazily, once) the Pinocchio model of this side's arm file after locking
    and overrides (:class:`teleop_sim.core.dynamics.ArmDynamics`).
    """

    side: str  # "master" or "slave"
    view: ArmView
    dt: float
    n_ticks: int
    dynamics_factory: Callable[[], object] | None = None
    _dynamics: object | None = field(default=None, repr=False)
    clock: ChunkClock = field(default_factory=ChunkClock)

    @property
    def k0(self) -> int:
        """Tick of row 0 of the trace buffers (tick k writes row ``k - k0``)."""
        return self.clock.k0

    @property
    def n(self) -> int:
        return self.view.n

    def dynamics(self) -> object:
        if self._dynamics is None:
            if self.dynamics_factory is None:
                raise RuntimeError(f"no dynamics model available for the {self.side}")
            self._dynamics = self.dynamics_factory()
        return self._dynamics


@dataclass
class PairContext:
    """Both sides' contexts plus the channel's nominal delays (s), for families that need them.

    ``T1`` (master → slave) and ``T2`` (slave → master) are the nominal constant delays of the
    scenario (the mean/offset for time-varying profiles); a controller that depends on the delay
    is documented as such (Do & Namerikawa's delay-rate gain scaling reads the delay signal).
    """

    master: SiteContext
    slave: SiteContext
    T1: float
    T2: float


class SiteController:
    """Base class: holds ``tau`` (n,), ``outbox`` (layout width,) and optional traces.

    ``tau`` is a view of this arm's ``MjData.ctrl`` entries: write it in place
    (``self.tau[:] = ...`` / ``self.tau[0] = ...``), never rebind it.

    ``traces`` maps a signal name to a preallocated (n_ticks,) or (n_ticks, m) array the
    controller fills at row ``k - self.ctx.k0`` at tick k (e.g. variable damping,
    passivity-observer energy); the engine streams each chunk of rows into the record as
    ``<side>.ctrl.<name>`` and zeroes the buffers for the next chunk.

    The one-joint fast path lives here, in :meth:`values`: a family writes each law once, on
    the values :meth:`values` gives (a Python float on a one-joint side, the (n,) array
    otherwise), with elementwise arithmetic only; its writes (``tau[:] = ...``, outbox slices,
    trace rows) take either. Elementwise float64 arithmetic rounds the same in Python and
    numpy, so both give the same bits.
    """

    layout: Layout = Layout([])

    def __init__(self, ctx: SiteContext, layout: Layout, peer_layout: Layout) -> None:
        self.ctx = ctx
        self.view = ctx.view
        self.n = ctx.view.n
        self.layout = layout
        self.peer = peer_layout
        # a view of MjData.ctrl: writing tau is commanding the motors (no copy in the loop)
        self.tau = ctx.view.ctrl
        # the module docstring's force convention: operator on master, slave on environment
        self.force_sign = -1.0 if ctx.side == "master" else 1.0
        self.outbox = np.zeros(layout.width)
        self.traces: dict[str, np.ndarray] = {}

    def values(self, a: np.ndarray) -> Any:
        """``a`` (n,) as this side computes with it: ``float(a[0])`` on a one-joint side (numpy
        arithmetic on a 1-element array costs several times a Python float operation, and the
        papers' 1-DOF rigs are most of the shipped cases), else ``a`` itself (not a copy)."""
        return float(a[0]) if self.n == 1 else a

    def tip_force(self) -> np.ndarray:
        """The interaction force at the tip (3,), world axes, N, in the module docstring's
        convention (operator on master, slave on environment); a new array."""
        return self.force_sign * self.view.force_world()

    def add_traces(self, *names: str, per_joint: bool = True) -> None:
        """Preallocate ``traces[name]``: (n_ticks,) for one joint or ``per_joint=False``, else
        (n_ticks, n)."""
        ticks = self.ctx.n_ticks
        shape = (ticks,) if self.n == 1 or not per_joint else (ticks, self.n)
        for name in names:
            self.traces[name] = np.zeros(shape)

    def reset(self) -> None:
        """Prepare for tick 0 and fill ``outbox`` with the initial values."""
        self.tau[:] = 0.0

    def measure(self, k: int, t: float) -> None:
        """Read this side's sensors at the start of tick k into ``outbox``, before any control.

        On a zero-delay link the loop calls it and sends the outbox *before* either side's
        :meth:`step` (same-sample exchange, :mod:`teleop_sim.core.channel.exchange`): a family
        writes its measured signals here (q_k, q̇_k, the force sensor's reading, accelerations) and
        leaves the signals it computes from its inbox at their tick k−1 values. :meth:`step` must
        not depend on the loop having called it (on delayed links the loop does not). The default
        writes nothing: the packet is then the tick k−1 outbox, as on a delayed link.
        """

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass
class ControllerPair:
    """The two site controllers of a family and the scales it declares.

    ``position_scale`` s: ideally x_s = s·x_m (Imaida's scaled PD 1/n, Cho & Park's k_p);
    ``force_scale`` κ_f: ideally f_m = κ_f·f_s (Imaida's k, Cho & Park's k_f), forces in the
    module docstring's convention. The error metrics (e = s·x_m(t − T1) − x_s,
    f_m − κ_f f_s(t − T2)) read these declared values.
    """

    master: SiteController
    slave: SiteController
    position_scale: float = 1.0
    force_scale: float = 1.0


def wrapping_pair(inner: ControllerPair, master: SiteController,
                  slave: SiteController) -> ControllerPair:
    """A pair of sides that wrap ``inner``'s sides (TDPA, task space, sensor models): the
    declared position and force scales carry over from the wrapped pair."""
    return ControllerPair(master, slave, inner.position_scale, inner.force_scale)


# ----------------------------------------------------------------------------------------------
# parameters given per joint


class ParamError(ValueError):
    """A controller parameter that does not fit: ``key`` names it inside ``[controller]``, with
    the joint's index for a per-joint entry (``K_m[1]``); the message starts with that key, so a
    schema check (a pydantic validator) and a build-time check (the arm's joint count) report
    the same key (``controller.K_m[1]``)."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key} {message}")
        self.key = key


def joint_values(name: str, value: float | Sequence[float], n: int | None = None, *,
                 minimum: float | None = 0.0, strict: bool = False,
                 axes: str = "joints") -> list[float]:
    """A gain given once for every joint or as one value per joint, checked entry by entry.

    Returns the per-joint values (n of them when ``n`` is given: a single value is repeated).
    Raises :class:`ParamError` naming the entry (``K_m[1] must be >= 0``) for a non-finite value
    or one below ``minimum`` (``strict``: at or below), and naming the gain when it has neither
    one value nor n (``axes`` says what the n values are for: the arm's joints, or task axes).
    """
    listed = isinstance(value, (list, tuple))
    vals = [float(v) for v in value] if listed else [float(value)]  # type: ignore[union-attr]
    for i, v in enumerate(vals):
        key = f"{name}[{i}]" if listed else name
        if not math.isfinite(v):
            raise ParamError(key, "must be a finite number")
        if minimum is not None and (v <= minimum if strict else v < minimum):
            raise ParamError(key, f"must be {'>' if strict else '>='} {minimum:g}")
    if n is not None and len(vals) != n:
        if len(vals) != 1:
            raise ParamError(name, f"= {list(vals)} has {len(vals)} values; there are {n} "
                                   f"{axes}: give one value for all or {n}")
        vals = vals * n
    return vals


# ----------------------------------------------------------------------------------------------
# the cheap Jᵀf reader of a 1-DOF arm


class JointForce:
    """``sign`` × Jᵀ f of a 1-DOF arm's tip-force sensor (N or N·m) as a float, cheap per tick.

    ``sign`` = :attr:`SiteController.force_sign` reads the force in the convention of the module
    docstring (−1 on the master, +1 on the slave; ``force_world`` is the arm's force on its
    hand/tool). For a slide joint J and the sensor site's orientation are constant, so the map
    is precomputed (three float products per tick); for a hinge Jᵀ is recomputed. A sensed view
    (:mod:`teleop_sim.core.sensors`) is read through its own ``force_world``.
    """

    def __init__(self, view, sign: float) -> None:
        self.view = view
        self.sign = sign
        # a sensed view (teleop_sim.core.sensors) has its own force: read it, not MjData's sensor
        self.slide = (view.joint_types[0] == int(mujoco.mjtJoint.mjJNT_SLIDE)
                      and not getattr(view, "sensed", False))
        # slide arm: the Jacobian and the sensor site's orientation are constant, so
        # sign·Jᵀ R f_local = g · f_local with g precomputed (3 float products per tick)
        col = view.tip_jacobian()[:, 0] * sign
        rot = view.data.site_xmat[view.sensor_site].reshape(3, 3)
        self.g = [float(x) for x in rot.T @ col]
        self.sensordata = view.data.sensordata
        self.adr = view.force_adr

    def __call__(self) -> float:
        if self.slide:
            s, a, g = self.sensordata, self.adr, self.g
            return g[0] * float(s[a]) + g[1] * float(s[a + 1]) + g[2] * float(s[a + 2])
        return self.sign * float(self.view.generalized(self.view.force_world())[0])
