"""Force profiles: programmed muscle forces (operator) and environment forces (slave).

Every profile is evaluated at its local time τ = t - start and is zero outside the window
``start <= t < stop`` (times within 1e-9 s of a window edge count as on it, so a step at 10 s
switches exactly at tick 10 000 of a 1 ms loop). A scalar profile acts on component ``axis``
(default 0) or along the unit vector of ``direction``; ``table`` / ``csv`` may instead give one
column per component. A list of profiles is summed.

- ``constant``: value.
- ``step``: value on [start, stop) — a step, or a pulse with a finite ``stop`` (Imaida Sec. 3.2:
  1 N from 10 s to 20 s; Delgado Sec. 5: f_e from 10 s to 18 s).
- ``sine``: offset + amplitude·sin(ω τ + phase) (Delgado Sec. 5's sine reference force).
- ``raised_cosine``: amplitude·(1 - cos ω τ) (Yokokohji & Yoshikawa Sec. VI-D).
- ``ramp_step``: value·min(τ / rise, 1).
- ``table``: piecewise linear through ``points`` rows [τ, v] or [τ, v_0, ..., v_{dim-1}].
- ``csv``: the same from a CSV file with columns τ, v... (header optional); values times
  ``scale``.

Frequencies: ``angular_frequency`` ω (rad/s) or ``frequency`` (Hz), exactly one. Yokokohji's
τ_op = 5 - 5 cos 4πt is ``{ kind = "raised_cosine", amplitude = 5.0, frequency = 2.0 }``.
Tables hold their end values outside their time range (inside the window).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from teleop_sim.core.channel.tables import check_increasing, read_numeric_csv, resolve_data_file
from teleop_sim.core.config import ConfigModel
from teleop_sim.core.errors import ConfigError

WINDOW_TOL = 1e-9
"""Tolerance (s) on window edges, far below any control period, far above k·dt rounding."""


class _Profile(ConfigModel):
    axis: int | None = Field(
        default=None, ge=0, description="component the scalar value acts on (default 0)"
    )
    direction: list[float] | None = Field(
        default=None, description="act along this vector, normalized (length = dimension)"
    )
    start: float = Field(default=0.0, allow_inf_nan=False, description="window start (s)")
    stop: float = Field(default=math.inf, description="window end (s), exclusive; inf = never")

    @model_validator(mode="after")
    def _check_common(self) -> _Profile:
        if math.isnan(self.stop) or self.stop <= self.start:
            raise ValueError(f"stop = {self.stop} must be > start = {self.start} (s)")
        if self.axis is not None and self.direction is not None:
            raise ValueError("give at most one of axis and direction")
        if self.direction is not None:
            vec = np.asarray(self.direction, dtype=float)
            if vec.size == 0 or not np.all(np.isfinite(vec)) or not np.any(vec):
                raise ValueError(f"direction = {self.direction}; expected a finite non-zero vector")
        return self

    def local_values(self, tau: np.ndarray, base_dir: Path | None) -> np.ndarray:
        """Profile at local times τ (s, shape (n,)) → shape (n,) or (n, m) for vector tables."""
        raise NotImplementedError


class _Frequency(ConfigModel):
    angular_frequency: float | None = Field(
        default=None, ge=0.0, allow_inf_nan=False, description="ω (rad/s)"
    )
    frequency: float | None = Field(
        default=None, ge=0.0, allow_inf_nan=False, description="ω/2π (Hz), instead of ω"
    )

    @model_validator(mode="after")
    def _one_frequency(self) -> _Frequency:
        if (self.angular_frequency is None) == (self.frequency is None):
            raise ValueError(
                "give exactly one of angular_frequency (rad/s) and frequency (Hz); found "
                f"angular_frequency={self.angular_frequency}, frequency={self.frequency}"
            )
        return self

    @property
    def omega(self) -> float:
        """ω (rad/s)."""
        if self.angular_frequency is not None:
            return self.angular_frequency
        return 2.0 * math.pi * float(self.frequency)  # type: ignore[arg-type]


class ConstantForce(_Profile):
    """f = value."""

    kind: Literal["constant"] = "constant"
    value: float = Field(allow_inf_nan=False, description="force (N, or N·m in joint space)")

    def local_values(self, tau: np.ndarray, base_dir: Path | None) -> np.ndarray:
        return np.full(tau.shape, self.value)


class StepForce(_Profile):
    """f = value on [start, stop): a step, or a pulse when ``stop`` is finite."""

    kind: Literal["step"] = "step"
    value: float = Field(allow_inf_nan=False, description="force (N, or N·m)")
    start: float = Field(allow_inf_nan=False, description="switch-on time (s)")

    def local_values(self, tau: np.ndarray, base_dir: Path | None) -> np.ndarray:
        return np.full(tau.shape, self.value)


class SineForce(_Profile, _Frequency):
    """f = offset + amplitude·sin(ω τ + phase)."""

    kind: Literal["sine"] = "sine"
    amplitude: float = Field(allow_inf_nan=False, description="amplitude (N, or N·m)")
    phase: float = Field(default=0.0, allow_inf_nan=False, description="phase at τ = 0 (rad)")
    offset: float = Field(default=0.0, allow_inf_nan=False, description="mean (N, or N·m)")

    def local_values(self, tau: np.ndarray, base_dir: Path | None) -> np.ndarray:
        return self.offset + self.amplitude * np.sin(self.omega * tau + self.phase)


class RaisedCosineForce(_Profile, _Frequency):
    """f = amplitude·(1 - cos ω τ) (Yokokohji & Yoshikawa Sec. VI-D: 5 - 5 cos 4πt N)."""

    kind: Literal["raised_cosine"] = "raised_cosine"
    amplitude: float = Field(allow_inf_nan=False, description="half the peak (N, or N·m)")

    def local_values(self, tau: np.ndarray, base_dir: Path | None) -> np.ndarray:
        return self.amplitude * (1.0 - np.cos(self.omega * tau))


class RampStepForce(_Profile):
    """f = value·min(τ / rise, 1): a step with a linear rise."""

    kind: Literal["ramp_step"] = "ramp_step"
    value: float = Field(allow_inf_nan=False, description="final force (N, or N·m)")
    rise: float = Field(gt=0.0, allow_inf_nan=False, description="rise time (s)")

    def local_values(self, tau: np.ndarray, base_dir: Path | None) -> np.ndarray:
        return self.value * np.clip(tau / self.rise, 0.0, 1.0)


def _interp_table(table: np.ndarray, tau: np.ndarray, scale: float) -> np.ndarray:
    times = table[:, 0]
    cols = [scale * np.interp(tau, times, table[:, i]) for i in range(1, table.shape[1])]
    return cols[0] if len(cols) == 1 else np.stack(cols, axis=1)


class TableForce(_Profile):
    """Piecewise-linear through ``points`` rows [τ, v] or [τ, v_0, ..., v_{dim-1}]."""

    kind: Literal["table"] = "table"
    points: list[list[float]] = Field(
        min_length=1, description="rows [local time (s), value(s) (N, or N·m)]"
    )

    @model_validator(mode="after")
    def _check_points(self) -> TableForce:
        widths = {len(row) for row in self.points}
        if len(widths) != 1 or min(widths) < 2:
            raise ValueError(
                f"points rows must all have the same length >= 2 ([t, v, ...]); found {widths}"
            )
        table = np.asarray(self.points, dtype=float)
        if not np.all(np.isfinite(table)):
            raise ValueError("points must be finite")
        check_increasing(table[:, 0], what="table profile")
        return self

    def local_values(self, tau: np.ndarray, base_dir: Path | None) -> np.ndarray:
        return _interp_table(np.asarray(self.points, dtype=float), tau, 1.0)


class CsvForce(_Profile):
    """Piecewise-linear through the rows (τ, v...) of a CSV file (header optional)."""

    kind: Literal["csv"] = "csv"
    file: str = Field(description="CSV file, relative to the scenario file's folder")
    scale: float = Field(default=1.0, allow_inf_nan=False, description="factor on values (-)")

    def local_values(self, tau: np.ndarray, base_dir: Path | None) -> np.ndarray:
        what = f"csv force profile '{self.file}'"
        path = resolve_data_file(self.file, base_dir, what=what)
        return _interp_table(_csv_table(path, what), tau, self.scale)


_CSV_TABLES: dict[tuple[str, int, int], np.ndarray] = {}
"""Parsed CSV profiles by (path, size, mtime): a run evaluates its profiles once per chunk of
ticks, and parsing a long table each time (a recorded live session: 29 MB for 10 minutes at
1 kHz, ~5 s to parse) would dominate the run. A changed file has another key."""
_CSV_CACHE_SIZE = 4


def _csv_table(path: Path, what: str) -> np.ndarray:
    """The checked table of a CSV profile, parsed once per file version (read-only array)."""
    try:
        st = path.stat()
        key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    except OSError:
        key = None  # read_numeric_csv reports what is wrong with the path
    table = _CSV_TABLES.get(key) if key is not None else None
    if table is None:
        table = read_numeric_csv(path, what=what, min_columns=2)
        check_increasing(table[:, 0], what=what)
        table.setflags(write=False)
        if key is not None:
            while len(_CSV_TABLES) >= _CSV_CACHE_SIZE:
                _CSV_TABLES.pop(next(iter(_CSV_TABLES)))
            _CSV_TABLES[key] = table
    return table


ForceProfileConfig = Annotated[
    ConstantForce
    | StepForce
    | SineForce
    | RaisedCosineForce
    | RampStepForce
    | TableForce
    | CsvForce,
    Field(discriminator="kind"),
]


def profile_values(
    profiles: list[ForceProfileConfig] | tuple[ForceProfileConfig, ...],
    t: np.ndarray,
    dim: int,
    base_dir: Path | None = None,
) -> np.ndarray:
    """Sum of ``profiles`` at times ``t`` (s, shape (n,)) → forces of shape (n, dim).

    Raises :class:`ConfigError` for an axis or direction that does not fit ``dim``, a vector
    table whose width is not ``dim``, or a missing / malformed CSV file.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    out = np.zeros((t.size, dim))
    for i, prof in enumerate(profiles):
        where = f"force profile #{i} ({prof.kind})"
        active = (t >= prof.start - WINDOW_TOL) & (t < prof.stop - WINDOW_TOL)
        values = np.asarray(prof.local_values(t - prof.start, base_dir), dtype=float)
        if values.ndim == 2:
            if values.shape[1] != dim:
                raise ConfigError(
                    f"{where}: {values.shape[1]} value columns; expected 1 or {dim} (one per "
                    "component)"
                )
            if prof.axis is not None or prof.direction is not None:
                raise ConfigError(f"{where}: a vector table takes no axis or direction")
            out += np.where(active[:, None], values, 0.0)
            continue
        scalar = np.where(active, values, 0.0)
        if prof.direction is not None:
            vec = np.asarray(prof.direction, dtype=float)
            if vec.size != dim:
                raise ConfigError(f"{where}: direction has {vec.size} components; expected {dim}")
            out += scalar[:, None] * (vec / np.linalg.norm(vec))[None, :]
        else:
            axis = 0 if prof.axis is None else prof.axis
            if axis >= dim:
                raise ConfigError(f"{where}: axis = {axis}; expected 0 <= axis < {dim}")
            out[:, axis] += scalar
    return out


class ExternalForceConfig(ConfigModel):
    """A programmed force on the slave side (Delgado et al. Sec. 5: f_e step 10-18 s)."""

    space: Literal["joint", "task"] = Field(
        default="joint", description="joint torques (N·m / N) or planar tip force (N)"
    )
    force: list[ForceProfileConfig] = Field(default_factory=list, description="profiles, summed")

    def values(self, t: np.ndarray, dim: int, base_dir: Path | None = None) -> np.ndarray:
        """Force at times ``t`` (s, shape (n,)) → shape (n, dim)."""
        return profile_values(self.force, t, dim, base_dir)
