"""The operator block: muscle force (profiles and/or task script) behind a passive hand impedance.

Imaida & Senda eq. (3) model the operator as τ_op = m_op ẍ_m + b_op ẋ_m + c_op x_m + f_m: the
muscle force τ_op drives the hand (mass m_op, damping b_op, stiffness c_op about a rest point)
and what remains, f_m, pushes the master. The hand mass is a body in the master site's MuJoCo
model (the site assembly reads ``impedance.mass``), so this block returns the force the loop
applies to that hand body::

    f_hand = τ_op(t) - b_op ∘ ẋ_m - c_op ∘ (x_m - rest)

In joint space forces are joint torques (N·m; N for slide joints) and the impedance is rotary
(kg·m², N·m·s/rad, N·m/rad); in task space they are the planar tip force (N; components x, y in
the master base frame) with kg, N·s/m, N/m.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.errors import ConfigError
from teleop_sim.core.operator.profiles import ForceProfileConfig, profile_values
from teleop_sim.core.operator.task import TaskConfig, TaskRunner

Gain = float | list[float]


def _check_gain(value: Gain, name: str) -> Gain:
    values = value if isinstance(value, list) else [value]
    if not values or not all(math.isfinite(v) and v >= 0.0 for v in values):
        raise ValueError(f"{name} = {value}; expected finite values >= 0")
    return value


class HandImpedanceConfig(ConfigModel):
    """Passive hand: mass on the hand body, damping and stiffness about ``rest``."""

    mass: Gain = Field(default=0.0, description="hand mass m_op (kg): a body at the master tip")
    damping: Gain = Field(default=0.0, description="b_op (N·s/m, or N·m·s/rad)")
    stiffness: Gain = Field(default=0.0, description="c_op (N/m, or N·m/rad)")
    rest: list[float] | None = Field(
        default=None, description="rest point (m, or rad); default: the initial hand position"
    )

    @field_validator("mass", "damping", "stiffness")
    @classmethod
    def _nonneg(cls, value: Gain, info) -> Gain:
        return _check_gain(value, info.field_name)

    @field_validator("rest")
    @classmethod
    def _finite_rest(cls, value: list[float] | None) -> list[float] | None:
        if value is not None and not all(math.isfinite(v) for v in value):
            raise ValueError(f"rest = {value}; expected finite values")
        return value


class OperatorConfig(ConfigModel):
    """``[operator]``: space, passive impedance, programmed forces (summed) and optional task."""

    space: Literal["joint", "task"] = Field(
        default="joint", description="joint torques, or planar tip force (x, y; master base)"
    )
    impedance: HandImpedanceConfig = Field(
        default_factory=HandImpedanceConfig, description="passive hand impedance"
    )
    force: list[ForceProfileConfig] = Field(
        default_factory=list, description="muscle-force profiles, summed"
    )
    task: TaskConfig | None = Field(
        default=None, description="scripted task operator; its force adds to the profiles"
    )


@dataclass
class Perception:
    """What the operator can sense at a tick (arrays owned and filled by the loop).

    All in the operator's space, shape (dim,): ``master_x`` hand/master position (m or rad),
    ``master_xd`` its velocity, ``master_f`` the force the master exerts on the hand (what the
    operator feels; N or N·m), ``slave_x`` the slave position in the same coordinates, or None
    when the scenario grants no vision.
    """

    t: float
    master_x: np.ndarray
    master_xd: np.ndarray
    master_f: np.ndarray
    slave_x: np.ndarray | None = None

    @classmethod
    def zeros(cls, dim: int, *, vision: bool = False) -> Perception:
        """A perception with zero arrays (the loop then fills them in place)."""
        return cls(
            0.0, np.zeros(dim), np.zeros(dim), np.zeros(dim), np.zeros(dim) if vision else None
        )


def _per_component(value: Gain, dim: int, what: str) -> np.ndarray:
    if isinstance(value, list):
        if len(value) != dim:
            raise ConfigError(f"{what} has {len(value)} components; expected {dim}")
        return np.asarray(value, dtype=float)
    return np.full(dim, float(value))


class Operator:
    """The operator of one run: call :meth:`reset`, then :meth:`force` once per tick.

    ``muscle`` (n_ticks, dim) holds τ_op of ticks ``k0 .. k0 + n_ticks − 1`` (a table of
    ``n_ticks`` rows, not the run's length): the profiles precomputed for those ticks, plus the
    task force as the task runs. :meth:`begin_chunk` moves the table to the next ticks, so a run
    may be longer than the table. ``phase`` / ``done`` / ``done_time`` / ``events`` /
    ``phase_index`` report the task ("" / False / NaN / [] / -1 without one).
    """

    def __init__(
        self,
        config: OperatorConfig,
        *,
        dim: int,
        dt: float,
        n_ticks: int,
        base_dir: Path | None = None,
    ) -> None:
        if int(dim) != dim or dim < 1:
            raise ConfigError(f"operator: dim = {dim!r}; expected an integer >= 1")
        if not (math.isfinite(dt) and dt > 0):
            raise ConfigError(f"operator: dt = {dt!r}; expected a time step > 0 (s)")
        if int(n_ticks) != n_ticks or n_ticks < 1:
            raise ConfigError(f"operator: n_ticks = {n_ticks!r}; expected an integer >= 1")
        if config.space == "task" and dim != 2:
            raise ConfigError(f"operator: space = 'task' is a planar tip force (2), got dim={dim}")
        self.config = config
        self.dim = int(dim)
        self.dt = float(dt)
        self.n_ticks = int(n_ticks)
        imp = config.impedance
        self.hand_mass = _per_component(imp.mass, self.dim, "operator.impedance.mass")
        self._damping = _per_component(imp.damping, self.dim, "operator.impedance.damping")
        self._stiffness = _per_component(imp.stiffness, self.dim, "operator.impedance.stiffness")
        self._rest_cfg = (
            None
            if imp.rest is None
            else _per_component(imp.rest, self.dim, "operator.impedance.rest")
        )
        self._base_dir = base_dir
        self.k0 = 0
        self._profiles = np.zeros((self.n_ticks, self.dim))
        self.muscle = np.zeros((self.n_ticks, self.dim))
        self._task = None if config.task is None else TaskRunner(config.task, dim=self.dim, dt=dt)
        self.phase_index = np.full(self.n_ticks, -1, dtype=np.int16)
        self.rest = np.zeros(self.dim)
        self._out = np.zeros(self.dim)
        self._passive = bool(np.any(self._damping) or np.any(self._stiffness))
        self._has_profiles = False
        self._dims = range(self.dim)
        self._damping_l = self._damping.tolist()
        self._stiffness_l = self._stiffness.tolist()
        self._vals = [0.0] * self.dim
        self.reset(np.zeros(self.dim))

    def reset(self, rest_position: np.ndarray) -> None:
        """Start of a run. ``rest_position`` (dim,): initial hand position, the default rest."""
        rest = np.asarray(rest_position, dtype=float).reshape(-1)
        if rest.shape != (self.dim,):
            raise ConfigError(
                f"operator: rest position has shape {rest.shape}; expected ({self.dim},)"
            )
        self.rest[:] = rest if self._rest_cfg is None else self._rest_cfg
        self._rest_l = self.rest.tolist()
        if self._task is not None:
            self._task.reset()
        self.begin_chunk(0)

    def begin_chunk(self, k0: int) -> None:
        """Point the table at ticks ``k0 .. k0 + n_ticks − 1``: the profiles τ_op(t_k) of those
        ticks (a function of time only, so computed here for all of them at once)."""
        self.k0 = int(k0)
        times = (np.arange(self.n_ticks) + self.k0) * self.dt
        self._profiles = profile_values(self.config.force, times, self.dim, self._base_dir)
        self.muscle[:] = self._profiles
        self.phase_index.fill(-1)
        # without profiles τ_op is the task force alone (0 + f is f up to the sign of a zero)
        self._has_profiles = bool(np.any(self._profiles))

    @property
    def phase(self) -> str:
        """Current task phase name ("" without a task)."""
        return "" if self._task is None else self._task.phase

    @property
    def done(self) -> bool:
        """The task has entered a ``done`` phase (False without a task)."""
        return False if self._task is None else self._task.done

    @property
    def done_time(self) -> float:
        """Time (s) the task entered its ``done`` phase; NaN if not (yet)."""
        return math.nan if self._task is None else self._task.done_time

    @property
    def events(self) -> list[tuple[float, str]]:
        """(time (s), phase name) of every phase entry, starting with (0, first phase)."""
        return [] if self._task is None else list(self._task.events)

    @property
    def phase_names(self) -> list[str]:
        """Names indexed by ``phase_index`` values."""
        return [] if self.config.task is None else [p.name for p in self.config.task.phases]

    def force(self, k: int, perception: Perception) -> np.ndarray:
        """Force (dim,) on the hand at tick k: τ_op - b_op ∘ ẋ_m - c_op ∘ (x_m - rest).

        Returns the same buffer every tick (valid until the next call); :meth:`force_values`
        gives the same numbers as Python floats.
        """
        out = self._out
        vals = self.force_values(k, perception)
        for i in self._dims:
            out[i] = vals[i]
        return out

    def force_values(self, k: int, perception: Perception) -> Sequence[float]:
        """:meth:`force` as dim Python floats (valid until the next call), for the loop.

        Computed on Python floats: for 1-3 components that is cheaper than numpy ufuncs on
        tiny arrays, and this runs every tick; the task force goes into its row of ``muscle``.
        """
        task = self._task
        row = k - self.k0
        if task is not None:
            muscle = task.forces(k, perception)
            if self._has_profiles:
                muscle = [p + f for p, f in zip(self._profiles[row].tolist(), muscle,
                                                strict=True)]
            self.muscle[row] = muscle
            self.phase_index[row] = task.index
        else:
            muscle = self.muscle[row].tolist()
        if not self._passive:
            return muscle
        x, xd = perception.master_x.tolist(), perception.master_xd.tolist()
        damping, stiffness, rest = self._damping_l, self._stiffness_l, self._rest_l
        vals = self._vals  # a loop into a kept list: ~2x cheaper than a comprehension here
        for i in self._dims:
            vals[i] = muscle[i] - damping[i] * xd[i] - stiffness[i] * (x[i] - rest[i])
        return vals
