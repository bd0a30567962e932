"""The outcome of one run, as pure data: named signals, run info, events.

A :class:`Result` holds the named signals (see the table in :mod:`teleop_sim.engine.record`), how
the run ended, the figures evaluation needs (``info``: Δt, nominal delays, the pair's scales,
the task's completion time) and — once :func:`teleop_sim.engine.evaluate.evaluate` has been applied
(``system.run()``, ``teleop_sim.run`` and the CLI do) — its ``metrics`` and ``expectations``.
Nothing is computed when a Result is made.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class Result:
    """The outcome of one run (pure data; see the module doc).

    ``arrays`` maps signal names to arrays (in memory) or to lazily read datasets of a
    streamed record (:func:`teleop_sim.load_run`): ``result["slave.q"]`` is an array either way.
    """

    scenario: Any
    arrays: Mapping[str, Any]
    completed: bool
    diverged: bool
    diverged_reason: str
    sim_time_s: float
    wall_time_s: float
    events: list[dict]
    info: dict[str, float] = field(default_factory=dict)
    metrics: dict[str, float] = field(default_factory=dict)
    expectations: list[dict] = field(default_factory=list)
    geometry: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    world: Any = field(default=None, repr=False)
    interrupted: bool = False  # stopped by SIGINT/SIGTERM: the ticks done, not the whole run

    @property
    def name(self) -> str:
        return self.scenario.name if self.scenario is not None else str(self.info.get("name", ""))

    def __getitem__(self, key: str) -> np.ndarray:
        return np.asarray(self.arrays[key])

    @property
    def passed(self) -> bool:
        """All non-deviation expectations passed."""
        return all(e["passed"] or e.get("known_deviation") for e in self.expectations)

    # ----------------------------------------------------------------------------------------
    def summary(self) -> dict[str, Any]:
        """The content of ``metrics.json``."""
        return {
            "scenario": self.name,
            "completed": self.completed,
            "diverged": self.diverged,
            "diverged_reason": self.diverged_reason,
            "interrupted": self.interrupted,
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "metrics": {k: _json_number(v) for k, v in self.metrics.items()},
            "expectations": self.expectations,
            "events": self.events,
        }

    def save(self, directory: str | Path) -> Path:
        """Write ``metrics.json``, ``record.h5`` and ``scenario.toml`` into ``directory``.

        A run streamed into ``directory/record.h5`` (``teleop-sim run``) already wrote its
        record; an in-memory result writes it here (:mod:`teleop_sim.engine.store`). Each file goes
        through a temporary file and a rename: never a half-written file that looks complete
        (the CLI also stages the whole folder, :mod:`teleop_sim.engine.outputs`).
        """
        from teleop_sim.core.scenario import dump_toml
        from teleop_sim.engine.outputs import write_atomic
        from teleop_sim.engine.store import RECORD_FILE, H5Sink

        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        target = out / RECORD_FILE
        streamed = getattr(self.arrays, "path", None)
        if streamed is None or Path(streamed).resolve() != target.resolve():
            n = int(np.asarray(self.arrays["t"]).shape[0]) if "t" in self.arrays else 0
            tmp = out / ".record.partial.h5"
            try:
                sink = H5Sink(tmp, chunk_ticks=max(1, min(n, 8192)),
                              attrs={"scenario": self.name, **self.info})
                sink.append({k: np.asarray(v) for k, v in self.arrays.items()},
                            {k: np.asarray(v) for k, v in self.geometry.items()})
                g = np.asarray(self.geometry["t"]).shape[0] if "t" in self.geometry else 0
                sink.close(geometry_rows=g, attrs={"ticks": n})
                os.replace(tmp, target)
            finally:
                tmp.unlink(missing_ok=True)
        write_atomic(out / "scenario.toml", dump_toml(self.scenario.raw))
        write_atomic(out / "metrics.json", json.dumps(self.summary(), indent=2) + "\n")
        return out


def _json_number(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, float, np.floating, np.integer)):
        f = float(v)
        return f if math.isfinite(f) else None
    return v


def load_run(directory: str | Path):
    """A finished run's folder (``record.h5``, ``metrics.json``, ``scenario.toml``) as a
    :class:`~teleop_sim.engine.result.Result` whose signals are read lazily from ``record.h5``."""
    from teleop_sim.core.errors import TeleopSimError
    from teleop_sim.core.scenario import load_scenario
    from teleop_sim.engine.run_dir import read_run_dir
    from teleop_sim.engine.store import LazySignals

    run = read_run_dir(directory)  # checks record.h5 and metrics.json, with clear errors
    folder, path = run.folder, run.arrays.path
    import h5py

    with h5py.File(path, "r") as f:
        attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in f.attrs.items()}
    summary = run.summary
    try:
        scenario = load_scenario(folder / "scenario.toml")
    except (TeleopSimError, OSError):
        scenario = None  # e.g. a trace file that lived beside the original scenario
    info = {k: float(attrs[k]) for k in ("dt", "T1", "T2", "position_scale", "force_scale",
                                         "completion_time") if k in attrs}
    metrics = {k: (np.nan if v is None else v) for k, v in summary.get("metrics", {}).items()}
    ticks = int(attrs.get("ticks", 0))
    return Result(scenario=scenario, arrays=run.arrays,
                  completed=bool(summary.get("completed", False)),
                  diverged=bool(summary.get("diverged", False)),
                  diverged_reason=summary.get("diverged_reason", ""),
                  sim_time_s=float(summary.get("sim_time_s", ticks * info.get("dt", 0.0))),
                  wall_time_s=float(summary.get("wall_time_s", 0.0)),
                  events=list(summary.get("events", [])), info=info, metrics=metrics,
                  expectations=list(summary.get("expectations", [])),
                  geometry=LazySignals(path, "geometry"))
