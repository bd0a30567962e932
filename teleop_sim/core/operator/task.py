"""Task operator: a modelled human who works through scripted phases (``[operator.task]``).

Each phase commands a muscle force (N, or N·m in joint space; components in the operator's
space)::

    f = force + sat( K ∘ (target - x_ref) + B ∘ (velocity - ẋ_m), max_force )

``force`` is a constant vector, ``K`` (``stiffness``) and ``B`` (``damping``) are the operator's
own per-component gains, ``x_ref`` is the hand (``track = "master"``) or the slave as the operator
sees it (``track = "slave"``, needs ``vision = true``), ``velocity`` a desired hand velocity
(default 0, so B acts as extra damping) and ``sat`` scales the spring-damper part down to the
Euclidean norm ``max_force``. With ``relative = true`` the target is an offset from x_ref at
phase entry. This is how Imaida & Senda Sec. 5 describe the operator: "push the wall in +y,
trace the wall toward -x, and insert the peg": press with a force on one axis while moving on
the other.

A phase ends when any of its ``until`` guards fires: ``signal`` (``t``: k·dt, time since the start,
``phase_t``: time in this phase, ``master.x``, ``master.xd``, ``master.f``: force felt at the
master hand, ``slave.x``: only with ``vision = true``), ``component`` (index, or ``"norm"``),
``op`` (``>``, ``>=``, ``<``, ``<=``), ``value`` (SI units of the signal) and an optional
``dwell`` (s) for which the condition must hold without a break. The guard's ``next`` names
the following phase (default: the next one in the list; guards may jump back, e.g. to cycle).
At most one transition per tick; the new phase's law applies from that same tick. A phase with
``done = true`` is final: ``Operator.done`` turns true and ``done_time`` is recorded (Imaida's
"task completion time").

What the operator perceives is all it uses (Imaida Sec. 5: cases 1-2 see the slave, cases 3-4
sit behind a screen and work "with only force information"). ``slave_view`` maps the slave
position the loop reports into the operator's own coordinates, x_seen = scale ∘ x_s + offset
(Imaida's arms move mirror-symmetrically, so x_s and x_m point opposite ways in x).

Example (Imaida case 3, no vision, task space, hypothetical gains; the y axis points into the
wall and the hole is at smaller x)::

    [operator.task]
    vision = false
    [[operator.task.phases]]
    name = "reach_wall"
    force = [0.0, 3.0]
    damping = 10.0
    until = [{ signal = "master.f", component = 1, op = "<", value = -2.0, dwell = 0.05 }]
    [[operator.task.phases]]
    name = "trace_wall"               # keep pressing +y, slide toward -x at 5 cm/s
    force = [0.0, 3.0]
    velocity = [-0.05, 0.0]
    damping = [60.0, 0.0]
    max_force = 6.0
    until = [{ signal = "master.f", component = 1, op = ">", value = -0.5, dwell = 0.05 }]
    [[operator.task.phases]]
    name = "insert"                   # felt force dropped: the peg is over the gap
    force = [0.0, 3.0]
    damping = [60.0, 0.0]
    until = [{ signal = "master.x", component = 1, op = ">", value = 0.08 }]
    [[operator.task.phases]]
    name = "done"
    done = true
    damping = 20.0

With vision (cases 1-2) a phase can steer the seen slave to the hole instead:
``track = "slave", target = [-0.3, 0.5], stiffness = [200.0, 0.0]``. Yokokohji & Yoshikawa
Sec. VII task 1 (reach the lit LED; LEDs lit one by one periodically) is a cycle of phases with
``track = "slave"`` targets and ``until = [{ signal = "phase_t", op = ">=", value = 3.0 }]``,
the last one with ``next`` = the first.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.errors import ConfigError

Signal = Literal["t", "phase_t", "master.x", "master.xd", "master.f", "slave.x"]
Comparison = Literal[">", ">=", "<", "<="]


class GuardConfig(ConfigModel):
    """A condition on a perceived signal that ends the phase."""

    signal: Signal = Field(description="perceived signal (SI units of the operator's space)")
    component: int | Literal["norm"] = Field(
        default=0, description="vector component index, or 'norm' (ignored for t, phase_t)"
    )
    op: Comparison = Field(description="comparison signal <op> value")
    value: float = Field(allow_inf_nan=False, description="threshold (units of the signal)")
    dwell: float = Field(
        default=0.0, ge=0.0, allow_inf_nan=False, description="must hold this long (s)"
    )
    next: str | None = Field(
        default=None, description="phase to enter; default: the next phase in the list"
    )

    @model_validator(mode="after")
    def _check(self) -> GuardConfig:
        if isinstance(self.component, int) and self.component < 0:
            raise ValueError(f"component = {self.component}; expected an index >= 0 or 'norm'")
        return self


Gain = float | list[float]


def _nonneg_gain(value: Gain, name: str) -> Gain:
    values = value if isinstance(value, list) else [value]
    if not all(math.isfinite(v) and v >= 0.0 for v in values):
        raise ValueError(f"{name} = {value}; expected finite values >= 0")
    return value


class PhaseConfig(ConfigModel):
    """One scripted phase: a muscle-force law and the guards that end it."""

    name: str = Field(min_length=1, description="phase name (event logs, guard targets)")
    force: list[float] | None = Field(
        default=None, description="constant muscle force (N, or N·m), one per component"
    )
    target: list[float] | None = Field(
        default=None, description="spring target of x_ref (m, or rad), one per component"
    )
    relative: bool = Field(
        default=False, description="target is an offset from x_ref at phase entry"
    )
    track: Literal["master", "slave"] = Field(
        default="master", description="x_ref: the hand, or the seen slave (needs vision)"
    )
    stiffness: Gain = Field(default=0.0, description="operator's K (N/m, or N·m/rad)")
    velocity: list[float] | None = Field(
        default=None, description="desired hand velocity (m/s, or rad/s); default 0"
    )
    damping: Gain = Field(default=0.0, description="operator's B (N·s/m, or N·m·s/rad)")
    max_force: float = Field(
        default=math.inf, gt=0.0, description="saturation of the K/B part, norm (N, or N·m)"
    )
    until: list[GuardConfig] = Field(default_factory=list, description="any one ends the phase")
    done: bool = Field(default=False, description="final phase: the task is complete")

    @model_validator(mode="after")
    def _check(self) -> PhaseConfig:
        _nonneg_gain(self.stiffness, "stiffness")
        _nonneg_gain(self.damping, "damping")
        for name in ("force", "target", "velocity"):
            vec = getattr(self, name)
            if vec is not None and not all(math.isfinite(v) for v in vec):
                raise ValueError(f"{name} = {vec}; expected finite values")
        if math.isnan(self.max_force):
            raise ValueError("max_force is NaN; expected a force > 0 (inf: no saturation)")
        if self.done and self.until:
            raise ValueError(f"phase '{self.name}' is done = true, so it takes no until guards")
        stiff = self.stiffness if isinstance(self.stiffness, list) else [self.stiffness]
        if self.target is None and any(s > 0 for s in stiff):
            raise ValueError(f"phase '{self.name}': stiffness > 0 needs a target")
        return self


class SlaveViewConfig(ConfigModel):
    """x_seen = scale ∘ x_slave + offset: the slave in the operator's coordinates."""

    scale: list[float] | None = Field(default=None, description="per component (-); default 1")
    offset: list[float] | None = Field(
        default=None, description="per component (m, or rad); default 0"
    )


class TaskConfig(ConfigModel):
    """``[operator.task]``: scripted phases (see :mod:`teleop_sim.core.operator.task`)."""

    vision: bool = Field(default=False, description="the operator sees the slave side")
    slave_view: SlaveViewConfig = Field(
        default_factory=SlaveViewConfig, description="how the seen slave maps to hand coords"
    )
    phases: list[PhaseConfig] = Field(min_length=1, description="phases, entered in order")

    @model_validator(mode="after")
    def _check(self) -> TaskConfig:
        names = [p.name for p in self.phases]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise ValueError(f"phase names must be unique; repeated: {dupes}")
        index = {n: i for i, n in enumerate(names)}
        edges: list[list[int]] = []
        for i, phase in enumerate(self.phases):
            if not self.vision and phase.track == "slave":
                raise ValueError(
                    f"phase '{phase.name}' tracks the slave but vision = false; the operator "
                    "cannot see the slave (set vision = true or track = 'master')"
                )
            out: list[int] = []
            for guard in phase.until:
                if guard.signal == "slave.x" and not self.vision:
                    raise ValueError(
                        f"phase '{phase.name}': a guard on slave.x needs vision = true; without "
                        "vision the operator perceives only t, phase_t and master.x/xd/f"
                    )
                if guard.next is None:
                    if i + 1 >= len(self.phases):
                        raise ValueError(
                            f"phase '{phase.name}' is the last one; its guards need `next`"
                        )
                    out.append(i + 1)
                elif guard.next not in index:
                    raise ValueError(
                        f"phase '{phase.name}': guard next = '{guard.next}' names no phase; "
                        f"phases are {names}"
                    )
                else:
                    out.append(index[guard.next])
            edges.append(out)
        seen = {0}
        stack = [0]
        while stack:
            for j in edges[stack.pop()]:
                if j not in seen:
                    seen.add(j)
                    stack.append(j)
        unreachable = [names[i] for i in range(len(names)) if i not in seen]
        if unreachable:
            raise ValueError(
                f"phases {unreachable} can never be entered (no guard leads to them); add "
                "`until` guards to the phases before them"
            )
        return self


_SOURCES = {"t": 0, "phase_t": 1, "master.x": 2, "master.xd": 3, "master.f": 4, "slave.x": 5}
_OPS = {">": 0, ">=": 1, "<": 2, "<=": 3}
_TICK_TOL = 1e-9


@dataclass(slots=True)
class _Guard:
    """A guard compiled for the per-tick check (slots: cheaper attribute reads)."""

    source: int  # index in _SOURCES
    component: int  # -1: norm
    op: int  # index in _OPS
    threshold: float  # the guard's value with the tick tolerance folded in (see __init__)
    dwell_ticks: int
    target: int
    count: int = 0


@dataclass(slots=True)
class _Phase:
    """A phase compiled for the per-tick law: vectors as tuples of Python floats, (dim,)."""

    name: str
    force: tuple[float, ...]  # zeros when the phase has no force
    target: tuple[float, ...] | None
    relative: bool
    track_slave: bool
    stiffness: tuple[float, ...]
    velocity: tuple[float, ...]
    damping: tuple[float, ...]
    max_force: float
    saturates: bool  # max_force is finite
    guards: tuple[_Guard, ...]
    done: bool
    has_law: bool  # any stiffness or damping > 0: else the force is the constant ``force``


def _vector(value: list[float] | None, dim: int, default: float, what: str) -> np.ndarray:
    if value is None:
        return np.full(dim, default)
    if len(value) != dim:
        raise ConfigError(f"{what} has {len(value)} components; expected {dim}")
    return np.asarray(value, dtype=float)


def _gain(value: Gain, dim: int, what: str) -> np.ndarray:
    if isinstance(value, list):
        return _vector(value, dim, 0.0, what)
    return np.full(dim, float(value))


def _floats(vec: np.ndarray) -> tuple[float, ...]:
    return tuple(vec.tolist())


class TaskRunner:
    """Runtime state of a :class:`TaskConfig` for a ``dim``-component operator.

    :meth:`step` is called once per tick with the perception; it advances the phase and
    writes the task's muscle force (shape (dim,)) into its ``out`` argument (:meth:`forces`
    returns it as Python floats instead).

    Everything per tick runs on Python floats: for the 1-3 components of an operator that is
    several times cheaper than numpy on tiny arrays (~1 µs per ufunc call), and this runs 1000
    times per simulated second. Each read of a perception vector is one ``.tolist()``.
    """

    def __init__(self, config: TaskConfig, *, dim: int, dt: float) -> None:
        self.config = config
        self.dim = dim
        self.dt = dt
        view = config.slave_view
        scale = _vector(view.scale, dim, 1.0, "operator.task.slave_view.scale")
        offset = _vector(view.offset, dim, 0.0, "operator.task.slave_view.offset")
        self._view_scale = _floats(scale)
        self._view_offset = _floats(offset)
        # 1·x + 0 is x (up to the sign of a zero), so the default view skips the arithmetic
        self._view_identity = bool(np.all(scale == 1.0) and np.all(offset == 0.0))
        index = {p.name: i for i, p in enumerate(config.phases)}
        self._phases: list[_Phase] = []
        for i, p in enumerate(config.phases):
            where = f"operator.task phase '{p.name}'"
            guards = []
            for g in p.until:
                comp = -1 if g.component == "norm" else int(g.component)
                if g.signal not in ("t", "phase_t") and comp >= dim:
                    raise ConfigError(
                        f"{where}: guard on {g.signal} component {comp}; expected < {dim}"
                    )
                target = i + 1 if g.next is None else index[g.next]
                dwell = max(0, math.ceil(g.dwell / dt - _TICK_TOL))
                source, op = _SOURCES[g.signal], _OPS[g.op]
                # Time thresholds are compared in ticks with a tolerance, so `t >= 5` fires
                # exactly at tick 5000 of a 1 ms loop despite k·dt rounding: > and <= compare
                # with value + tol, >= and < with value - tol.
                tol = _TICK_TOL * dt if source <= 1 else 0.0
                threshold = g.value + tol if op in (0, 3) else g.value - tol
                guards.append(_Guard(source, comp, op, threshold, dwell, target))
            force = _vector(p.force, dim, 0.0, f"{where} force")
            goal = None if p.target is None else _vector(p.target, dim, 0.0, f"{where} target")
            stiffness = _gain(p.stiffness, dim, f"{where} stiffness")
            damping = _gain(p.damping, dim, f"{where} damping")
            self._phases.append(
                _Phase(
                    name=p.name,
                    force=_floats(force),
                    target=None if goal is None else _floats(goal),
                    relative=p.relative,
                    track_slave=p.track == "slave",
                    stiffness=_floats(stiffness),
                    velocity=_floats(_vector(p.velocity, dim, 0.0, f"{where} velocity")),
                    damping=_floats(damping),
                    max_force=p.max_force,
                    saturates=math.isfinite(p.max_force),
                    guards=tuple(guards),
                    done=p.done,
                    has_law=bool(np.any(stiffness > 0) or np.any(damping > 0)),
                )
            )
        self._goal: tuple[float, ...] | list[float] = ()
        self._dims = range(dim)
        self._law = [0.0] * dim
        self._force = [0.0] * dim
        self.reset()

    def reset(self) -> None:
        """Back to the first phase at tick 0."""
        self.index = 0
        self._current = self._phases[0]
        self.entry_tick = 0
        self.done = False
        self.done_time = math.nan
        self.events: list[tuple[float, str]] = [(0.0, self._phases[0].name)]
        self._need_anchor = True
        for phase in self._phases:
            for g in phase.guards:
                g.count = 0
        self._enter_checks(0)

    @property
    def phase(self) -> str:
        """Name of the current phase."""
        return self._current.name

    def _enter_checks(self, k: int) -> None:
        if self._current.done and not self.done:
            self.done = True
            self.done_time = k * self.dt

    def _slave_seen(self, perception) -> list[float]:
        """x_seen = scale ∘ x_s + offset (dim,), as Python floats."""
        slave_x = perception.slave_x
        if slave_x is None:
            raise RuntimeError(
                "task operator has vision but the loop passed perception.slave_x = None"
            )
        if self._view_identity:
            return slave_x.tolist()
        return [s * x + o for s, x, o in zip(self._view_scale, slave_x.tolist(),
                                             self._view_offset, strict=True)]

    def _signal(self, g: _Guard, k: int, perception) -> float:
        src = g.source
        if src == 0:
            return k * self.dt
        if src == 1:
            return (k - self.entry_tick) * self.dt
        if src == 2:
            vec = perception.master_x.tolist()
        elif src == 3:
            vec = perception.master_xd.tolist()
        elif src == 4:
            vec = perception.master_f.tolist()
        else:
            vec = self._slave_seen(perception)
        if g.component < 0:
            return math.sqrt(sum([v * v for v in vec]))
        return vec[g.component]

    def _advance(self, k: int, perception) -> None:
        # runs every tick: the time signals (the common guards) and the comparison are inlined
        # rather than one method call per guard
        for g in self._current.guards:
            src = g.source
            if src == 0:
                x = k * self.dt
            elif src == 1:
                x = (k - self.entry_tick) * self.dt
            else:
                x = self._signal(g, k, perception)
            op, threshold = g.op, g.threshold
            if op == 0:
                holds = x > threshold
            elif op == 1:
                holds = x >= threshold
            elif op == 2:
                holds = x < threshold
            else:
                holds = x <= threshold
            if holds:
                g.count += 1
                if g.count > g.dwell_ticks:
                    self._enter(g.target, k)
                    return
            else:
                g.count = 0

    def _enter(self, index: int, k: int) -> None:
        self.index = index
        self._current = phase = self._phases[index]
        self.entry_tick = k
        self._need_anchor = True
        for g in phase.guards:
            g.count = 0
        self.events.append((k * self.dt, phase.name))
        self._enter_checks(k)

    def forces(self, k: int, perception) -> Sequence[float]:
        """Advance the phase at tick k; the task muscle force (dim,) as Python floats.

        The result is only valid until the next call (a reused list, or the phase's tuple).
        Indexed loops over ``range(dim)`` into preallocated lists: cheaper than comprehensions
        over zip() of 2-3 components, which this runs every tick.
        """
        if self._current.guards:
            self._advance(k, perception)
        phase = self._current
        if not phase.has_law:
            return phase.force
        damping, velocity = phase.damping, phase.velocity
        xd = perception.master_xd.tolist()
        law = self._law
        target = phase.target
        if target is None:
            for i in self._dims:
                law[i] = damping[i] * (velocity[i] - xd[i])
        else:
            if phase.track_slave:
                ref = self._slave_seen(perception)
            else:
                ref = perception.master_x.tolist()
            if not phase.relative:
                goal = target
            elif self._need_anchor:
                # the anchor is x_ref at the phase's first tick: the goal is fixed from then on
                goal = self._goal = [a + g for a, g in zip(ref, target, strict=True)]
                self._need_anchor = False
            else:
                goal = self._goal
            stiffness = phase.stiffness
            for i in self._dims:
                law[i] = stiffness[i] * (goal[i] - ref[i]) + damping[i] * (velocity[i] - xd[i])
        if phase.saturates:
            squares = 0.0
            for u in law:
                squares += u * u
            norm = math.sqrt(squares)
            if norm > phase.max_force:
                scale = phase.max_force / norm
                for i in self._dims:
                    law[i] *= scale
        force, out = phase.force, self._force
        for i in self._dims:
            out[i] = force[i] + law[i]
        return out

    def step(self, k: int, perception, out: np.ndarray) -> None:
        """Advance the phase at tick k and write the task muscle force into ``out`` (dim,)."""
        out[:] = self.forces(k, perception)
