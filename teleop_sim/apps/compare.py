"""Compare finished runs: overlay figures and one metrics table (``teleop-sim compare``).

Runs are read only through :func:`teleop_sim.engine.run_dir.read_run_dir`. Each run gets a label
from its scenario (``[scenario] name``; a folder name is appended when two runs share a name) and a
colour; master signals are solid, slave signals dashed.

Figures (PNG, :data:`SIZES` inches at :data:`teleop_sim.apps.plotting.DPI`):

- ``compare_positions.png`` — 1-DOF runs: joint positions q_m, q_s (m or rad); otherwise tip x
  and y in each arm's base frame (m);
- ``compare_forces.png`` — 1-DOF: joint-space forces Jᵀf of the operator on the master and of
  the slave on the environment (N or N·m); otherwise the tip forces in world x and y (N);
- ``compare_errors.png`` — position error e = s·x_m(t − T1) − x_s(t) and force error
  e_f = f_m(t) − κ_f f_s(t − T2) (signed for 1-DOF runs, the norm ‖e‖ of the tip vectors
  otherwise), with each run's nominal T1, T2 and scales s, κ_f from its metrics
  (``T1_nominal`` ...; 0 s and 1 for runs written before those metrics existed) — the same
  signals as the ``*_position_error`` and ``force_tracking_rms`` metrics;
- ``compare_energy.png`` — two-port energy E(t) (passivity observer) and the operator's energy
  per run; a third panel with the wave channel's energy and TDPA's W_m + W_s when a run has
  them (:func:`teleop_sim.engine.metrics.energy_signals`).

Table (:func:`metrics_table`): one dict per run — ``run`` (label), ``scenario``, ``folder``,
``controller``, ``completed``, ``diverged``, ``sim_time_s``, then every metric of any run
(missing or null: NaN). ``metrics.csv`` holds it one row per run; ``metrics.md`` holds the same
values transposed (one row per metric, one column per run), which reads better with ~30
metrics.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from teleop_sim.apps.plotting import DPI, _panel, _style_axes
from teleop_sim.core.errors import TeleopSimError
from teleop_sim.engine.metrics import energy_signals, force_error, position_error
from teleop_sim.engine.run_dir import RunData, read_run_dir

SIZES = {
    "compare_positions": (9.0, 6.0),
    "compare_forces": (9.0, 6.0),
    "compare_errors": (9.0, 6.0),
    "compare_energy": (9.0, 7.0),
}
BASE_COLUMNS = ("run", "scenario", "folder", "controller", "completed", "diverged", "sim_time_s")
_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown",
            "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


class CompareError(TeleopSimError):
    """The runs cannot be compared (too few, unreadable)."""


def read_runs(run_dirs: Sequence[str | Path]) -> list[RunData]:
    """Read each folder; labels made unique (``name``, then ``name (folder)``, then ``#i``)."""
    if not run_dirs:
        raise CompareError("compare needs at least one RUN_DIR (a folder written by "
                           "`teleop-sim run`)")
    runs = [read_run_dir(d) for d in run_dirs]
    names = [r.name for r in runs]
    labels = list(names)
    for i, r in enumerate(runs):
        if names.count(r.name) > 1:
            labels[i] = f"{r.name} ({Path(r.folder or '').name})"
    for i, lab in enumerate(list(labels)):
        if labels.count(lab) > 1:
            labels[i] = f"{lab} #{i + 1}"
    for r, lab in zip(runs, labels, strict=True):
        r.label = lab
    return runs


def _label(run: RunData) -> str:
    return run.label or run.name


def _legend(run: RunData) -> str:
    kind = run.controller_kind
    return f"{_label(run)} [{kind}]" if kind else _label(run)


# ---------------------------------------------------------------------------------------------
# table


def metrics_table(runs: Sequence[RunData]) -> list[dict[str, Any]]:
    """One dict per run: :data:`BASE_COLUMNS` then every metric of any run (NaN if missing)."""
    names: list[str] = []
    for r in runs:
        for k in r.metrics:
            if k not in names and k not in BASE_COLUMNS:  # run info wins over the 0/1 metric
                names.append(k)
    rows = []
    for r in runs:
        s = r.summary
        row: dict[str, Any] = {
            "run": _label(r), "scenario": r.name, "folder": str(r.folder or ""),
            "controller": r.controller_kind, "completed": s.get("completed"),
            "diverged": s.get("diverged"), "sim_time_s": s.get("sim_time_s"),
        }
        m = r.metrics
        for k in names:
            v = m.get(k, math.nan)
            row[k] = float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v
        rows.append(row)
    return rows


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def table_csv(rows: Sequence[dict[str, Any]]) -> str:
    """CSV text, one row per run; floats with ``repr`` (exact), NaN/None empty."""
    buf = io.StringIO()
    cols = list(rows[0]) if rows else list(BASE_COLUMNS)
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return buf.getvalue()


def _md(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return {True: "yes", False: "no", None: "—"}[v]
    if isinstance(v, float):
        return "—" if math.isnan(v) else f"{v:.4g}"
    return str(v).replace("|", "\\|")


def table_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Markdown table, transposed: one row per column of ``rows``, one column per run (4
    significant digits; — where a run has no value)."""
    if not rows:
        return ""
    head = "| | " + " | ".join(_md(r["run"]) for r in rows) + " |"
    lines = [head, "|---|" + "---|" * len(rows)]
    for c in rows[0]:
        if c in ("run", "folder"):
            continue
        lines.append(f"| `{c}` | " + " | ".join(_md(r.get(c)) for r in rows) + " |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# figures


def _one_dof(runs: Sequence[RunData]) -> bool:
    return all(r.has("master.q") and r.col("master.q").shape[1] == 1 for r in runs)


def _styles(i: int) -> tuple[dict[str, Any], dict[str, Any]]:
    c = _COLOURS[i % len(_COLOURS)]
    return ({"color": c, "linestyle": "-", "linewidth": 1.2},
            {"color": c, "linestyle": "--", "linewidth": 1.2})


def _finish(fig: Figure, axes: Sequence[Any], title: str) -> Figure:
    for ax in axes:
        _style_axes(ax)
    axes[-1].set_xlabel("time (s)")
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, fontsize=8, loc="outside lower center",
                   ncol=min(3, len(handles)))
    fig.suptitle(title, fontsize=11)
    return fig


def _new(kind: str) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=SIZES[kind], dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _pair_panels(runs: Sequence[RunData], fig: Figure, master: str, slave: str,
                 ylabel: str, what: str, one: bool) -> list[Any]:
    """Master (solid) and slave (dashed) of every run: one panel (1-DOF) or x / y panels."""
    cols = [0] if one else [0, 1]
    axes = list(np.atleast_1d(fig.subplots(len(cols), 1, sharex=True, squeeze=False)[:, 0]))
    for i, r in enumerate(runs):
        sm, ss = _styles(i)
        for ax, c in zip(axes, cols, strict=True):
            if r.has(master):
                ax.plot(r.t, r.col(master)[:, c], label=f"{_legend(r)} master", **sm)
            if r.has(slave):
                ax.plot(r.t, r.col(slave)[:, c], label=f"{_legend(r)} slave", **ss)
    for ax, c, letter in zip(axes, cols, "ab", strict=False):
        coord = "" if one else " " + "xy"[c]
        ax.set_ylabel(f"{ylabel}{coord}")
        _panel(ax, letter, f"{what}{coord} (master solid, slave dashed)")
    return axes


def figure_positions(runs: Sequence[RunData]) -> Figure:
    fig = _new("compare_positions")
    one = _one_dof(runs)
    if one:
        axes = _pair_panels(runs, fig, "master.q", "slave.q", "q (m or rad)",
                            "joint position", True)
    else:
        axes = _pair_panels(runs, fig, "master.x", "slave.x", "tip (m)", "tip position", False)
    return _finish(fig, axes, "positions")


def figure_forces(runs: Sequence[RunData]) -> Figure:
    fig = _new("compare_forces")
    one = _one_dof(runs)
    if one:
        axes = _pair_panels(runs, fig, "master.f_joint", "slave.f_joint", "force (N or N·m)",
                            "operator force on master / slave force on environment", True)
    else:
        axes = _pair_panels(runs, fig, "master.f", "slave.f", "force (N)",
                            "operator force on master / slave force on environment", False)
    return _finish(fig, axes, "forces")


def error_signals(run: RunData, one: bool) -> dict[str, np.ndarray]:
    """Position and force error of a run (signed (N,) for 1-DOF, else the tip-vector norm)."""
    m = run.metrics
    dt = run.dt

    def num(key: str, default: float) -> float:
        v = m.get(key, default)
        return default if not isinstance(v, (int, float)) or math.isnan(v) else float(v)

    n1, n2 = round(num("T1_nominal", 0.0) / dt), round(num("T2_nominal", 0.0) / dt)
    s, kf = num("position_scale", 1.0), num("force_scale", 1.0)
    out: dict[str, np.ndarray] = {}
    pos, frc = ("master.q", "slave.q"), ("master.f_joint", "slave.f_joint")
    if not one:
        pos, frc = ("master.x", "slave.x"), ("master.f", "slave.f")
    if run.has(*pos):
        e = position_error(run.col(pos[0]), run.col(pos[1]), n1, s)
        out["position"] = e[:, 0] if one else np.linalg.norm(e, axis=1)
    if run.has(*frc):
        e = force_error(run.col(frc[0]), run.col(frc[1]), n2, kf)
        out["force"] = e[:, 0] if one else np.linalg.norm(e, axis=1)
    return out


def figure_errors(runs: Sequence[RunData]) -> Figure:
    fig = _new("compare_errors")
    one = _one_dof(runs)
    ax_p, ax_f = fig.subplots(2, 1, sharex=True)
    for i, r in enumerate(runs):
        style, _ = _styles(i)
        e = error_signals(r, one)
        if "position" in e:
            ax_p.plot(r.t, e["position"], label=_legend(r), **style)
        if "force" in e:
            ax_f.plot(r.t, e["force"], **style)
    if one:
        ax_p.set_ylabel("e (m or rad)")
        ax_f.set_ylabel("$e_f$ (N or N·m)")
        _panel(ax_p, "a", "position error $s\\,q_m(t-T_1) - q_s(t)$")
        _panel(ax_f, "b", "force error $f_m(t) - \\kappa_f f_s(t-T_2)$")
    else:
        ax_p.set_ylabel("‖e‖ (m)")
        ax_f.set_ylabel("‖$e_f$‖ (N)")
        _panel(ax_p, "a", "tip position error ‖$s\\,x_m(t-T_1) - x_s(t)$‖")
        _panel(ax_f, "b", "tip force error ‖$f_m(t) - \\kappa_f f_s(t-T_2)$‖")
    return _finish(fig, [ax_p, ax_f], "tracking errors (nominal delays T1, T2 of each run)")


def figure_energy(runs: Sequence[RunData]) -> Figure:
    fig = _new("compare_energy")
    energies = [energy_signals(r.arrays, r.dt) for r in runs]
    internal = any(("wave_channel" in e or "tdpa_W_master" in e) for e in energies)
    axes = list(np.atleast_1d(fig.subplots(3 if internal else 2, 1, sharex=True,
                                           squeeze=False)[:, 0]))
    for i, (r, e) in enumerate(zip(runs, energies, strict=True)):
        style, dashed = _styles(i)
        if "two_port" in e:
            axes[0].plot(r.t, e["two_port"], label=_legend(r), **style)
            axes[1].plot(r.t, e["operator"], **style)
        if internal and "wave_channel" in e:
            axes[2].plot(r.t, e["wave_channel"], **style)
        if internal and "tdpa_W_master" in e:
            axes[2].plot(r.t, e["tdpa_W_master"] + e.get("tdpa_W_slave", 0.0), **dashed)
    for ax in axes:
        ax.axhline(0.0, color="0.4", linewidth=0.6)
        ax.set_ylabel("energy (J)")
    _panel(axes[0], "a", "two-port energy $E = E_{op} - E_{env}$ (passive: ≥ 0)")
    _panel(axes[1], "b", "operator energy into the master $E_{op}$")
    if internal:
        _panel(axes[2], "c", "wave channel energy (solid), TDPA $W_m + W_s$ (dashed)")
    return _finish(fig, axes, "energy")


def make_figures(runs: Sequence[RunData]) -> dict[str, Figure]:
    figs = {"compare_positions": figure_positions(runs), "compare_forces": figure_forces(runs),
            "compare_errors": figure_errors(runs)}
    if any("two_port" in energy_signals(r.arrays, r.dt) for r in runs):
        figs["compare_energy"] = figure_energy(runs)
    return figs


# ---------------------------------------------------------------------------------------------
# the command's function


def compare_runs(run_dirs: Sequence[str | Path], out_dir: str | Path | None = None,
                 ) -> list[dict[str, Any]]:
    """The metrics table of the runs in ``run_dirs`` (list of dicts, :func:`metrics_table`).

    With ``out_dir``: also writes ``metrics.csv``, ``metrics.md`` and the figures there
    (module docstring). Figures are built only when they are written.
    """
    runs = read_runs(run_dirs)
    rows = metrics_table(runs)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.csv").write_text(table_csv(rows))
        (out / "metrics.md").write_text(table_markdown(rows))
        for stem, fig in make_figures(runs).items():
            fig.savefig(out / f"{stem}.png", dpi=DPI)
    return rows


def written_files(out_dir: str | Path) -> list[Path]:
    """The files :func:`compare_runs` writes into ``out_dir`` that exist there."""
    out = Path(out_dir)
    names = ["metrics.csv", "metrics.md", *(f"{s}.png" for s in SIZES)]
    return [out / n for n in names if (out / n).is_file()]
