"""Parameter sweeps: the cartesian grid of ``--set`` overrides, one full run per point.

A grid axis is ``KEY=V1,V2,...`` (each value a TOML value, as in ``--set``) or
``KEY=START:STOP:N`` (N values from START to STOP inclusive, evenly spaced; integers when START,
STOP and the step are integers, else floats rounded to 12 significant digits so that
``0:0.6:13`` gives 0.05, not 0.05000000000000001). Points are the cartesian product, the first
axis varying slowest; each point is the scenario with the fixed overrides and then the point's
overrides applied, exactly as ``teleop-sim run SCENARIO --set ...`` would load it.

Every point yields one flat row (:data:`BASE_COLUMNS`, then one ``metrics.<name>`` column per
metric of :mod:`teleop_sim.engine.metrics`; :mod:`teleop_sim.apps.sweep_point`). A point that
fails (bad value, exception) or diverges is recorded as such with its message and never stops
the sweep; Ctrl-C keeps the finished rows (``SweepResult.interrupted``).

Stability verdict of a point (``stable``, ``growth_ratio``, ``verdict_note``): configurable per
sweep (:mod:`teleop_sim.core.sweep_verdict`: a ``[sweep.verdict]`` table in the scenario or
``verdict=`` here). By default, with v_k = (q̇_m, q̇_s) at tick k (all joints of both arms, m/s or
rad/s) and A(W) = sqrt(mean_{k∈W} ‖v_k‖²) the RMS speed over a window W of ticks, the growth
ratio is G = A(last quarter) / A(second quarter) of the run (G = 0 when the second quarter is at
rest). ``stable`` is True iff the run did not diverge and G < ``threshold`` (default 1: the
motion decays). The default verdict is meant for a free response: the excitation must end within
the first quarter of the run; otherwise configure the windows (failure modes in
:mod:`teleop_sim.core.sweep_verdict`).

Backends (:mod:`teleop_sim.apps.sweep_backends`): in-process for ``jobs=1``, else a process pool
(fork context), or a Dask cluster (``dask="tcp://host:8786"``, ``"local"``, or a
``distributed.Client``).
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from teleop_sim.apps.sweep_point import METRIC_PREFIX, PointTask
from teleop_sim.core.errors import ConfigError
from teleop_sim.core.sweep_verdict import VerdictConfig, make_verdict

BASE_COLUMNS = ("index", "status", "stable", "growth_ratio", "verdict_note", "diverged",
                "completed", "sim_time_s", "wall_time_s", "loop_time_s", "message")
"""Columns of every row besides the grid keys and ``metrics.*``. ``status`` is ``ok``,
``diverged`` or ``error``; ``verdict_note`` what decided the verdict (``G = 1.2 >= 1``,
``max ‖slave.f‖ = ... >= ...``, ``diverged``); ``wall_time_s`` is the whole point (load, build,
run, metrics; s), ``loop_time_s`` the tick loop alone; ``message`` the divergence reason or the
error."""

RowCallback = Callable[[dict[str, Any], int, int], None]
"""``callback(row, n_done, n_total)``, called in the parent process as each point finishes."""


# --------------------------------------------------------------------------------------------
# grid parsing


@dataclass(frozen=True)
class GridAxis:
    """One axis: a dotted scenario key and its values (Python values of TOML types)."""

    key: str
    values: tuple[Any, ...]


def _split_top(text: str, sep: str) -> list[str]:
    """Split at ``sep`` outside brackets, braces and quotes (values may be TOML arrays)."""
    parts, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        elif ch == sep and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return [p.strip() for p in parts]


def _toml_scalar(text: str) -> Any:
    from teleop_sim.core.scenario import parse_override

    return parse_override(f"v={text}")[1]


def _number(text: str) -> int | float | None:
    value = _toml_scalar(text)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return value


def _tidy(x: float) -> float:
    """linspace noise off: 0.30000000000000004 → 0.3 (12 significant digits)."""
    return float(f"{x:.12g}")


def parse_grid(text: str) -> GridAxis:
    """Parse ``KEY=V1,V2,...`` or ``KEY=START:STOP:N`` into a :class:`GridAxis`."""
    if "=" not in text:
        raise ConfigError(f"grid '{text}': expected KEY=V1,V2,... or KEY=START:STOP:N, "
                          "e.g. controller.D1=0:0.6:13")
    key, _, spec = text.partition("=")
    key, spec = key.strip(), spec.strip()
    if not key or any(not part for part in key.split(".")):
        raise ConfigError(f"grid '{text}': the key '{key}' is not a dotted key")
    if not spec:
        raise ConfigError(f"grid '{text}': no values after '='")
    pieces = _split_top(spec, ":")
    if len(pieces) == 3 and "," not in spec:
        start, stop, count = (_number(p) for p in pieces)
        if start is None or stop is None or not isinstance(count, int) or count < 1:
            raise ConfigError(f"grid '{text}': found START:STOP:N = {spec!r}; expected two "
                              "numbers and an integer N >= 1, e.g. 0:0.6:13")
        return GridAxis(key, _linspace(start, stop, count))
    values = []
    for piece in _split_top(spec, ","):
        if not piece:
            raise ConfigError(f"grid '{text}': empty value in {spec!r}")
        values.append(_toml_scalar(piece))
    return GridAxis(key, tuple(values))


def _linspace(start: float, stop: float, count: int) -> tuple[Any, ...]:
    if count == 1:
        return (start,)
    if isinstance(start, int) and isinstance(stop, int) and (stop - start) % (count - 1) == 0:
        step = (stop - start) // (count - 1)
        return tuple(start + i * step for i in range(count))
    return tuple(_tidy(float(x)) for x in np.linspace(float(start), float(stop), count))


def toml_value(value: Any) -> str:
    """A Python value of a TOML type written as a TOML literal (the right side of ``--set``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)  # shortest repr round-trips exactly and is valid TOML
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, Mapping):
        return "{ " + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}"
                                for k, v in value.items()) + " }"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise ConfigError(f"grid value {value!r} ({type(value).__name__}) cannot be written as TOML")


def as_axes(grid: Mapping[str, Sequence[Any]] | Sequence[str | GridAxis]) -> list[GridAxis]:
    """Accept ``{"controller.K": [5, 10]}``, ``["controller.K=5,10"]`` or GridAxis objects."""
    if isinstance(grid, Mapping):
        axes = [GridAxis(str(k), tuple(v) if isinstance(v, (list, tuple)) else (v,))
                for k, v in grid.items()]
    else:
        axes = [a if isinstance(a, GridAxis) else parse_grid(a) for a in grid]
    if not axes:
        raise ConfigError("a sweep needs at least one grid axis (--grid KEY=V1,V2,...)")
    keys = [a.key for a in axes]
    for a in axes:
        if not a.values:
            raise ConfigError(f"grid axis '{a.key}' has no values")
        if keys.count(a.key) > 1:
            raise ConfigError(f"grid key '{a.key}' is given twice; expected each key once")
    return axes


# --------------------------------------------------------------------------------------------
# the sweep


@dataclass
class SweepResult:
    """Rows of a sweep (sorted by point index) and how they were produced."""

    scenario: str
    file: str
    axes: list[GridAxis]
    fixed: tuple[str, ...]
    rows: list[dict[str, Any]]
    n_points: int
    backend: str
    jobs: int
    wall_time_s: float
    interrupted: bool = False
    growth_threshold: float = 1.0
    verdict: VerdictConfig = field(default_factory=VerdictConfig)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def keys(self) -> list[str]:
        return [a.key for a in self.axes]

    def columns(self) -> list[str]:
        """Index, grid keys, :data:`BASE_COLUMNS`, then every metric seen (sorted)."""
        metrics = sorted({k for r in self.rows for k in r if k.startswith(METRIC_PREFIX)})
        return ["index", *self.keys, *BASE_COLUMNS[1:], *metrics]

    def counts(self) -> dict[str, int]:
        out = {"points": self.n_points, "done": len(self.rows), "ok": 0, "diverged": 0,
               "error": 0, "stable": 0, "unstable": 0}
        for r in self.rows:
            out[r["status"]] += 1
            if r["stable"] is True:
                out["stable"] += 1
            elif r["stable"] is False:
                out["unstable"] += 1
        return out

    def to_csv(self, path: str | Path | None = None) -> str:
        """CSV text (written to ``path`` if given): one row per finished point.

        Booleans as true/false, missing as empty, floats with ``repr`` (exact round trip).
        """
        buf = io.StringIO()
        cols = self.columns()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(cols)
        for r in self.rows:
            writer.writerow([_csv_cell(r.get(c)) for c in cols])
        text = buf.getvalue()
        if path is not None:
            Path(path).write_text(text)
        return text

    def summary(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "file": self.file,
            "grid": {a.key: list(a.values) for a in self.axes},
            "fixed": list(self.fixed),
            "backend": self.backend,
            "jobs": self.jobs,
            "wall_time_s": self.wall_time_s,
            "interrupted": self.interrupted,
            "growth_threshold": self.growth_threshold,
            "verdict": {**self.verdict.model_dump(), "description": self.verdict.describe()},
            "counts": self.counts(),
            **self.extra,
        }

    def to_json(self, path: str | Path | None = None) -> str:
        """JSON text (written to ``path`` if given): :meth:`summary` plus ``rows``.

        Non-finite numbers (NaN metrics, an infinite growth ratio) are written as null.
        """
        doc = {**self.summary(), "columns": self.columns(), "rows": self.rows}
        text = json.dumps(_json_safe(doc), indent=2) + "\n"
        if path is not None:
            Path(path).write_text(text)
        return text

    def value_grid(self, column: str) -> np.ndarray:
        """A 2-D sweep's column as an array (len(axis 0), len(axis 1)); NaN where missing."""
        if len(self.axes) != 2:
            raise ConfigError(f"value_grid needs a 2-D grid; this sweep has {len(self.axes)} axes")
        n0, n1 = len(self.axes[0].values), len(self.axes[1].values)
        out = np.full((n0, n1), np.nan)
        for r in self.rows:
            v = r.get(column)
            if v is None or isinstance(v, str):
                continue
            out[r["index"] // n1, r["index"] % n1] = float(v)
        return out


def _csv_cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, dict, tuple)):
        return json.dumps(v)
    return str(v)


def _json_safe(v: Any) -> Any:
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, Mapping):
        return {str(k): _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    return v


def default_jobs() -> int:
    """CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def make_tasks(path: str | Path, axes: Sequence[GridAxis], fixed: Sequence[str] = (),
               growth_threshold: float | None = None,
               verdict: VerdictConfig | Mapping[str, Any] | None = None,
               ) -> tuple[Any, list[PointTask]]:
    """Validate the base scenario (+ fixed overrides) and build one task per grid point.

    The verdict is the scenario's ``[sweep.verdict]`` with ``verdict`` (a VerdictConfig replaces
    it, a mapping changes its keys) and ``growth_threshold`` applied; the resolved one is
    ``tasks[i].verdict``. Returns (the validated base Scenario, tasks). Bad base input or a
    verdict window beyond the run raises before anything runs; a bad grid value only fails its
    own points.
    """
    from teleop_sim.core.scenario import load_scenario, read_toml, resolve_scenario_path

    fixed = tuple(fixed)
    fixed_keys = {f.partition("=")[0].strip() for f in fixed}
    for a in axes:
        if a.key in fixed_keys:
            raise ConfigError(f"key '{a.key}' is both a grid axis and a fixed --set; "
                              "expected it in one of them")
    if growth_threshold is not None and not (isinstance(growth_threshold, (int, float))
                                             and growth_threshold > 0):
        raise ConfigError(f"growth_threshold = {growth_threshold!r}; expected a number > 0")
    base = load_scenario(path, fixed)
    if isinstance(verdict, VerdictConfig):
        resolved = make_verdict(verdict, None, growth_threshold)
    else:
        resolved = make_verdict(base.sweep.verdict, verdict, growth_threshold)
    resolved.check_duration(base.scenario.duration)
    p = resolve_scenario_path(path)
    raw = read_toml(p)
    tasks = []
    for index, combo in enumerate(itertools.product(*(a.values for a in axes))):
        values = tuple((a.key, v) for a, v in zip(axes, combo, strict=True))
        overrides = fixed + tuple(f"{k}={toml_value(v)}" for k, v in values)
        tasks.append(PointTask(index, values, overrides, raw, str(p), resolved))
    return base, tasks


def run_sweep(
    path: str | Path,
    grid: Mapping[str, Sequence[Any]] | Sequence[str | GridAxis],
    fixed: Sequence[str] = (),
    jobs: int | None = None,
    dask: Any = None,
    *,
    growth_threshold: float | None = None,
    verdict: VerdictConfig | Mapping[str, Any] | None = None,
    on_row: RowCallback | None = None,
) -> SweepResult:
    """Run every point of the grid and collect one row per point.

    ``path``: scenario file or shipped name. ``grid``: ``{key: values}`` or ``KEY=...`` strings.
    ``fixed``: ``--set`` overrides for every point. ``jobs``: workers (default: the CPUs this
    process may use; 1 runs in this process). ``dask``: None (local), an address
    ``tcp://host:8786``, ``"local"`` (a LocalCluster of ``jobs`` worker processes) or a
    ``distributed.Client``. ``verdict``: the stability verdict (a
    :class:`~teleop_sim.core.sweep_verdict.VerdictConfig`, or a mapping of changes to the scenario's
    ``[sweep.verdict]``); ``growth_threshold`` overrides its threshold.
    ``on_row(row, n_done, n_total)`` is called as points finish; if it
    (or the user) raises KeyboardInterrupt the sweep stops and the finished rows are returned
    with ``interrupted = True``.
    """
    from teleop_sim.apps import sweep_backends

    axes = as_axes(grid)
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise ConfigError(f"jobs = {jobs}; expected an integer >= 1")
    base, tasks = make_tasks(path, axes, fixed, growth_threshold, verdict)
    resolved = tasks[0].verdict if tasks else make_verdict(base.sweep.verdict)
    rows: dict[int, dict[str, Any]] = {}

    def collect(row: dict[str, Any]) -> None:
        rows[row["index"]] = row
        if on_row is not None:
            on_row(row, len(rows), len(tasks))

    t0 = time.perf_counter()
    interrupted = False
    try:
        backend = sweep_backends.execute(tasks, collect, jobs=jobs, dask=dask)
    except KeyboardInterrupt:
        interrupted = True
        backend = sweep_backends.describe(jobs, dask)
    return SweepResult(
        scenario=base.name, file=str(base.path), axes=list(axes), fixed=tuple(fixed),
        rows=[rows[i] for i in sorted(rows)], n_points=len(tasks), backend=backend, jobs=jobs,
        wall_time_s=time.perf_counter() - t0, interrupted=interrupted,
        growth_threshold=float(resolved.threshold), verdict=resolved,
    )


def iter_metric_names(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """Metric names present in rows (without the ``metrics.`` prefix), sorted."""
    return sorted({k[len(METRIC_PREFIX):] for r in rows for k in r if k.startswith(METRIC_PREFIX)})
