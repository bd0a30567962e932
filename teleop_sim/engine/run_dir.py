"""Read a finished run's folder: the one place that knows the on-disk run format.

``plot`` and ``compare`` read run folders only through :func:`read_run_dir`, so a new record
format is adapted here and nowhere else. A run folder ``OUT/<scenario>/`` holds (README
"Outputs"):

- ``record.h5`` (required): the named signals, one row per control tick, streamed while the
  run went (:mod:`teleop_sim.engine.store`; read lazily: a figure reads only the signals it draws);
- ``metrics.json`` (optional): run info, ``metrics`` {name: value or null}, expectations;
- ``scenario.toml`` (optional): the scenario as resolved after ``--set`` overrides.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from teleop_sim.core.errors import TeleopSimError


class RunDirError(TeleopSimError):
    """A run folder cannot be read (missing or malformed record.h5 / metrics.json)."""


@dataclass
class RunData:
    """What figures and tables need from a run folder.

    ``arrays``: named signals (README "Outputs"); ``summary``: the content of metrics.json
    (empty if absent); ``scenario_raw``: scenario.toml as a dict (None if absent or
    unreadable); ``joint_units``: per master joint "m" (slide) or "rad" (hinge), None if unknown.
    """

    name: str
    arrays: dict[str, np.ndarray]
    summary: dict[str, Any] = field(default_factory=dict)
    joint_units: list[str] | None = None
    scenario_raw: dict[str, Any] | None = None
    folder: Path | None = None
    label: str | None = None  # legend text set by a comparison (default: name)

    @property
    def t(self) -> np.ndarray:
        return self.arrays["t"]

    @property
    def dt(self) -> float:
        """Control period (s): t[1] − t[0], else the scenario's, else 1 ms."""
        t = self.t
        if len(t) > 1:
            return float(t[1] - t[0])
        sc = (self.scenario_raw or {}).get("scenario", {})
        return float(sc.get("control_period", 1e-3))

    @property
    def metrics(self) -> dict[str, float]:
        """metrics.json's metrics with null read back as NaN."""
        raw = self.summary.get("metrics") or {}
        return {k: (math.nan if v is None else v) for k, v in raw.items()}

    @property
    def controller_kind(self) -> str:
        return str(((self.scenario_raw or {}).get("controller") or {}).get("kind", ""))

    def has(self, *names: str) -> bool:
        return all(n in self.arrays for n in names)

    def col(self, name: str) -> np.ndarray:
        """Signal as (N, k)."""
        a = np.asarray(self.arrays[name], dtype=float)
        return a.reshape(len(a), -1)


def read_run_dir(run_dir: str | Path) -> RunData:
    """Read ``record.h5`` (required), ``metrics.json`` and ``scenario.toml`` (optional).

    Raises :class:`RunDirError` naming the file and what was expected.
    """
    from teleop_sim.engine.store import RECORD_FILE, LazySignals

    folder = Path(run_dir)
    npz = folder / RECORD_FILE
    if not npz.is_file():
        raise RunDirError(f"{folder}: no {RECORD_FILE} found; expected a run folder written by "
                          "`teleop-sim run` (OUT/<scenario>/)")
    try:
        arrays = LazySignals(npz)
    except (OSError, ValueError) as exc:
        raise RunDirError(f"{npz}: cannot be read as an HDF5 record ({exc})") from None
    if "t" not in arrays:
        raise RunDirError(f"{npz}: has no time array 't'; found {sorted(arrays)[:8]}")
    summary: dict[str, Any] = {}
    metrics = folder / "metrics.json"
    if metrics.is_file():
        try:
            summary = json.loads(metrics.read_text())
        except json.JSONDecodeError as exc:
            raise RunDirError(f"{metrics}: not valid JSON ({exc})") from None
        if not isinstance(summary, dict):
            raise RunDirError(f"{metrics}: expected a JSON object, found "
                              f"{type(summary).__name__}")
    raw = _scenario_raw(folder / "scenario.toml")
    name = str(summary.get("scenario") or folder.name)
    return RunData(name=name, arrays=arrays, summary=summary, joint_units=_joint_units(raw),
                   scenario_raw=raw, folder=folder)


def _scenario_raw(path: Path) -> dict[str, Any] | None:
    if not path.is_file():
        return None
    try:
        from teleop_sim.core.scenario import read_toml

        return read_toml(path)
    except Exception:  # a figure must not fail on a scenario file this version cannot read
        return None


def _joint_units(raw: dict[str, Any] | None) -> list[str] | None:
    """Units of the master's joints from the run's scenario (None if it cannot be told)."""
    if raw is None:
        return None
    try:
        import mujoco

        from teleop_sim.core.arms import load_arm_spec

        master = raw.get("master", {})
        spec, _ = load_arm_spec(master["arm"], lock=master.get("lock", []))
        slide = mujoco.mjtJoint.mjJNT_SLIDE
        return ["m" if j.type == slide else "rad" for j in spec.joints]
    except Exception:  # a plot must not fail on a scenario this version cannot load
        return None
