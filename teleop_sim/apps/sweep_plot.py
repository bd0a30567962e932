"""Heatmaps of 2-D sweeps, with Imaida & Senda's analytic stability boundary where it applies.

The first grid axis runs along x, the second along y. Cells are centred on the grid values
(edges half-way between neighbours), so uneven grids are drawn to scale.

Metric heatmaps: diverged points are marked with a black × (their metric covers only the ticks
before the divergence; an infinite value leaves the cell blank), failed points with a grey ○.
The colour scale is logarithmic when the finite values span :data:`LOG_DECADES` decades or more
(all positive: log; values ≤ 0 among them: symmetric log, linear within the smallest non-zero
magnitude), so one huge point does not flatten the rest; otherwise linear.

Boundary: for a symmetric 1-DOF PD scenario (``kind = "pd"``, shared gains, n = k = 1,
constant lossless delays T1, T2, the same arm and damping b on both sides) swept over
``controller.D1`` and ``controller.D2``, the curve D1 = D1_min(D2) of Imaida & Senda's
(22)+(24) is drawn (:func:`teleop_sim.core.analysis.imaida.imaida_min_D1`, at T = (T1 + T2)/2 when
T1 ≠ T2: :func:`teleop_sim.core.analysis.imaida.imaida_min_D1_model`):
D1 + b >= sup_ω |D2 cos ωT − (K/ω) sin ωT| − D2. It is sufficient for stability with any passive
operator and environment; a particular
termination (the scenario's) can stay stable below it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from teleop_sim.apps.sweep import METRIC_PREFIX, SweepResult, iter_metric_names
from teleop_sim.core.errors import ConfigError

LOG_DECADES = 2.0
"""A metric map uses a log colour scale when max/min of its finite magnitudes >= 10**this."""

VERDICT = "stability"
"""Pseudo-metric name of the verdict heatmap (stable / not decaying / diverged / error)."""

_CATEGORIES = (  # value, label, colour
    (0, "stable (G < threshold)", "#4daf4a"),
    (1, "not decaying (G >= threshold)", "#ff7f00"),
    (2, "diverged", "#b2182b"),
    (3, "error", "#999999"),
)


def imaida_boundary_params(scenario: Any) -> dict[str, float] | None:
    """K (N/m), T (s), b (N·s/m) if (24) applies to ``scenario`` (see module docstring)."""
    import mujoco

    from teleop_sim.core.arms import load_arm_spec
    from teleop_sim.core.channel.profiles import ConstantDelay

    ctl = scenario.controller
    if ctl.get("kind") != "pd":
        return None
    per_side = ("K_m", "K_s", "D1_m", "D1_s", "D2_m", "D2_s")
    if any(ctl.get(k) is not None for k in per_side) or ctl.get("n", 1.0) != 1.0 \
            or ctl.get("k", 1.0) != 1.0 or not isinstance(ctl.get("K"), (int, float)):
        return None
    fwd, bwd = scenario.channel.forward, scenario.channel.backward
    if not (isinstance(fwd, ConstantDelay) and isinstance(bwd, ConstantDelay)) \
            or fwd.loss is not None or bwd.loss is not None:
        return None
    m, s = scenario.master, scenario.slave
    if m.arm != s.arm or m.params != s.params or m.lock != s.lock:
        return None
    spec, info = load_arm_spec(m.arm, m.params, m.lock)
    if info.ndof != 1:
        return None
    model: mujoco.MjModel = spec.compile()
    # T1 ≠ T2: (24) depends on the delays only through T1 + T2 (imaida_min_D1_model)
    return {"K": float(ctl["K"]), "T": 0.5 * (float(fwd.delay) + float(bwd.delay)),
            "b": float(model.dof_damping[0])}


def imaida_boundary(params: dict[str, float], d2: np.ndarray) -> np.ndarray:
    """D1_min(D2) of (22)+(24) at each D2 (N·s/m), shape like ``d2``."""
    from teleop_sim.core.analysis.imaida import imaida_min_D1

    return np.array([imaida_min_D1(params["K"], params["T"], float(x), params["b"])
                     for x in np.ravel(d2)]).reshape(np.shape(d2))


def _edges(values: np.ndarray) -> np.ndarray:
    if values.size == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = (values[1:] + values[:-1]) / 2.0
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def _axis(values: tuple[Any, ...]) -> tuple[np.ndarray, list[str] | None]:
    """Numeric coordinates of an axis, or index positions plus labels for non-numbers."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        arr = np.array(values, dtype=float)
        if arr.size == 1 or np.all(np.diff(arr) > 0):
            return arr, None
    return np.arange(len(values), dtype=float), [str(v) for v in values]


def verdict_grid(result: SweepResult) -> np.ndarray:
    """Category per cell (see ``_CATEGORIES``), NaN where the point did not finish."""
    n1 = len(result.axes[1].values)
    out = np.full((len(result.axes[0].values), n1), np.nan)
    for r in result.rows:
        if r["status"] == "error":
            cat = 3
        elif r["diverged"]:
            cat = 2
        elif r["stable"] is None:
            cat = 3
        else:
            cat = 0 if r["stable"] else 1
        out[r["index"] // n1, r["index"] % n1] = cat
    return out


def color_norm(z: np.ndarray) -> Any:
    """The colour normalisation of a metric grid: LogNorm, SymLogNorm or None (linear)."""
    from matplotlib.colors import LogNorm, SymLogNorm

    v = z[np.isfinite(z)]
    mag = np.abs(v[v != 0.0])
    if mag.size < 2 or mag.max() < mag.min() * 10.0**LOG_DECADES:
        return None
    if np.all(v > 0):
        return LogNorm(vmin=float(v.min()), vmax=float(v.max()))
    return SymLogNorm(linthresh=float(mag.min()), vmin=float(v.min()), vmax=float(v.max()))


def _mark_points(ax: Any, result: SweepResult, x: np.ndarray, y: np.ndarray) -> list[Any]:
    """× on diverged points, ○ on failed ones; legend handles of what was drawn."""
    n1 = len(result.axes[1].values)
    handles = []
    for status, marker, colour, label in (("diverged", "x", "black", "diverged"),
                                          ("error", "o", "0.5", "error (no value)")):
        idx = [r["index"] for r in result.rows if r["status"] == status]
        if idx:
            (h,) = ax.plot([x[i // n1] for i in idx], [y[i % n1] for i in idx], marker,
                           color=colour, markersize=9, markerfacecolor="none",
                           markeredgewidth=2, linestyle="none", label=label)
            handles.append(h)
    return handles


def plot_heatmap(result: SweepResult, path: str | Path, metric: str | None = None,
                 scenario: Any = None) -> Path:
    """Write a PNG heatmap of ``metric`` (a row column or metric name) or of the verdict.

    ``scenario`` (the base :class:`~teleop_sim.core.scenario.Scenario`) enables the (24) overlay.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    if len(result.axes) != 2:
        raise ConfigError(f"a heatmap needs a 2-D grid; this sweep has {len(result.axes)} axes")
    ax0, ax1 = result.axes
    x, xlabels = _axis(ax0.values)
    y, ylabels = _axis(ax1.values)
    fig, ax = plt.subplots(figsize=(7.0, 6.0))
    fig.subplots_adjust(left=0.11, right=0.97 if metric in (None, VERDICT) else 0.84,
                        top=0.93, bottom=0.24)
    name = metric or VERDICT
    if name == VERDICT:
        z = verdict_grid(result)
        cmap = ListedColormap([c for _, _, c in _CATEGORIES])
        norm = BoundaryNorm([-0.5, 0.5, 1.5, 2.5, 3.5], cmap.N)
        ax.pcolormesh(_edges(x), _edges(y), np.ma.masked_invalid(z.T), cmap=cmap, norm=norm,
                      edgecolors="white", linewidth=0.3)
        present = {int(v) for v in z[np.isfinite(z)].ravel()}
        handles = [Patch(color=c, label=lab) for v, lab, c in _CATEGORIES if v in present]
        title = f"{result.scenario}: stability verdict\n({result.verdict.describe()})"
    else:
        column = _column(result, name)
        z = result.value_grid(column)
        norm = color_norm(z)
        mesh = ax.pcolormesh(_edges(x), _edges(y), np.ma.masked_invalid(z.T), cmap="viridis",
                             norm=norm, edgecolors="white", linewidth=0.3)
        scale = "" if norm is None else (" (log scale)" if type(norm).__name__ == "LogNorm"
                                         else " (symmetric log scale)")
        fig.colorbar(mesh, ax=ax, label=name + scale, fraction=0.05, pad=0.02)
        handles = _mark_points(ax, result, x, y)
        title = f"{result.scenario}: {name}{scale}"
    keys = {ax0.key, ax1.key}
    params = imaida_boundary_params(scenario) if scenario is not None else None
    if params is not None and keys == {"controller.D1", "controller.D2"} \
            and xlabels is None and ylabels is None:
        d1_is_y = ax1.key == "controller.D1"
        d2_axis = x if d1_is_y else y
        d2 = np.linspace(float(d2_axis.min()), float(d2_axis.max()), 201)
        d1 = imaida_boundary(params, d2)
        line_x, line_y = (d2, d1) if d1_is_y else (d1, d2)
        (line,) = ax.plot(line_x, line_y, color="black", linewidth=2.0,
                          label=f"Imaida & Senda (22)+(24): D1_min(D2), K = {params['K']:g}, "
                                f"T = {params['T']:g} s, b = {params['b']:g}")
        handles.append(line)
        ax.set_xlim(_edges(x)[0], _edges(x)[-1])
        ax.set_ylim(_edges(y)[0], _edges(y)[-1])
        fig.text(0.02, 0.015, "(24) is sufficient for stability with any passive operator and "
                 "environment: above the curve every run\nmust be stable. With this particular "
                 "termination the simulation may also stay stable below it.", fontsize=8,
                 va="bottom")
    if xlabels is not None:
        ax.set_xticks(x, xlabels)
    if ylabels is not None:
        ax.set_yticks(y, ylabels)
    ax.set_xlabel(ax0.key)
    ax.set_ylabel(ax1.key)
    ax.set_title(title, fontsize=9)
    if handles:
        fig.legend(handles=handles, fontsize=8, loc="lower center", ncol=2 if len(handles) > 3
                   else 1, bbox_to_anchor=(0.5, 0.06), frameon=False)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def _column(result: SweepResult, name: str) -> str:
    """The row column of a metric name (``rms_position_error``) or a base column."""
    cols = set(result.columns())
    for cand in (name, METRIC_PREFIX + name):
        if cand in cols:
            return cand
    numeric = ["growth_ratio", "wall_time_s", "loop_time_s", *iter_metric_names(result.rows)]
    raise ConfigError(f"--metric {name!r}: no such column; expected '{VERDICT}' or one of "
                      f"{', '.join(numeric)}")
