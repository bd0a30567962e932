"""One sweep point: what a worker receives (:class:`PointTask`), how it runs
(:func:`run_point`, which never raises) and the row it gives back.

Shared by :mod:`teleop_sim.apps.sweep` (the grid and the results) and
:mod:`teleop_sim.apps.sweep_backends` (where points run).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from teleop_sim.core.errors import TeleopSimError
from teleop_sim.core.sweep_verdict import VerdictConfig, evaluate

METRIC_PREFIX = "metrics."


@dataclass(frozen=True)
class PointTask:
    """Everything a worker needs for one point (picklable; the raw TOML travels with it so a
    remote Dask worker needs no copy of the scenario file — only of files it references)."""

    index: int
    values: tuple[tuple[str, Any], ...]
    overrides: tuple[str, ...]
    raw: dict[str, Any]
    file: str
    verdict: VerdictConfig = field(default_factory=VerdictConfig)


def run_point(task: PointTask) -> dict[str, Any]:
    """Load, build and run one point; never raises (a failure becomes an ``error`` row)."""
    from teleop_sim.core.scenario import apply_overrides, scenario_from_dict
    from teleop_sim.engine.system import System

    t0 = time.perf_counter()
    row: dict[str, Any] = {"index": task.index, **dict(task.values)}
    try:
        # the same three steps as load_scenario(path, overrides), from the shipped raw dict
        data = apply_overrides(task.raw, task.overrides, file=task.file)
        scenario = scenario_from_dict(data, file=task.file, path=Path(task.file))
        result = System.build(scenario).run()
        stable, g, note = evaluate(task.verdict, result)
    except TeleopSimError as exc:
        return error_row(row, str(exc), t0)
    except Exception as exc:  # a bug in one point must not stop the sweep; it is recorded
        return error_row(row, f"{type(exc).__name__}: {exc}", t0)
    row.update(
        status="diverged" if result.diverged else "ok",
        stable=stable,
        growth_ratio=g,
        verdict_note=note,
        diverged=bool(result.diverged),
        completed=bool(result.completed),
        sim_time_s=float(result.sim_time_s),
        wall_time_s=time.perf_counter() - t0,
        loop_time_s=float(result.wall_time_s),
        message=result.diverged_reason,
    )
    for name, value in result.metrics.items():
        row[METRIC_PREFIX + name] = float(value)
    return row


def error_row(row: dict[str, Any], message: str, t0: float) -> dict[str, Any]:
    """``row`` marked as a failed point (``status = error``) with ``message``; ``t0`` is the
    point's start (``time.perf_counter()``, s)."""
    row.update(status="error", stable=None, growth_ratio=None, verdict_note="", diverged=None,
               completed=False,
               sim_time_s=None, wall_time_s=time.perf_counter() - t0, loop_time_s=None,
               message=message)
    return row
