"""Paper-style figures of a finished run, from ``record.h5`` and ``metrics.json``.

The figures follow the papers' plots (master solid, slave dashed, monochrome-friendly):

- ``time_response.png`` — positions and forces of master and slave vs time (Imaida & Senda
  Figs 7, 8, 11, 22, 23). One joint: the joint coordinate q (m or rad) and the joint-space
  interaction forces Jᵀf (N or N·m) — the operator's force on the master, the slave's force on
  the environment. Several joints: tip x and y in each arm's base frame (m) and the tip forces
  in world x and y (N).
- ``motor_command.png`` — actuator torques τ of master and slave per joint vs time (Imaida &
  Senda Figs 12, 16-19 lower panels).
- ``channel.png`` — one-way delay of each packet per direction (ms; lost packets marked) and
  the age of the newest packet held by each receiver (ms).
- ``energy.png`` — energy flows (J) vs time: the operator's energy into the master, the slave's
  energy into the environment and their difference, the two-port energy E(t) (the passivity
  observer of the whole teleoperator, ≥ 0 when passive); for ``wave_variables`` runs the energy
  stored in the wave channel; for ``tdpa`` runs each side's passivity observer W and the
  passivity controller's added damping β (N·s/m or N·m·s/rad). Definitions:
  :func:`teleop_sim.engine.metrics.energy_signals`.
- ``tip_trajectory.png`` — for task scenarios (two or more joints with planar tip motion): the
  master and slave tip paths in the plane, with circles at times t = 0, Δ, 2Δ … labelled in
  seconds (Imaida & Senda Figs 16-19: "the circles represent the arm tip positions at the time
  of adjacent numbers").

Library code builds :class:`matplotlib.figure.Figure` objects directly (Agg canvas); it never
touches pyplot's global state and never calls ``plt.show()``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from teleop_sim.engine.metrics import energy_signals
from teleop_sim.engine.run_dir import RunData, RunDirError, read_run_dir

__all__ = ["DPI", "SIZES", "PlotError", "RunData", "figure_energy", "load_run", "make_figures",
           "plot_run"]

DPI = 100
SIZES = {  # inches; PNG pixel size = size · DPI (no tight bbox, so the size is exact)
    "time_response": (8.0, 6.0),
    "motor_command": (8.0, 4.5),
    "channel": (8.0, 5.0),
    "tip_trajectory": (7.0, 7.0),
    "energy": (8.0, 6.5),
}
MAX_TIME_MARKERS = 12  # circles on a tip path; Imaida Figs 16-19 show ~10
_STYLE = {"master": {"color": "black", "linestyle": "-", "linewidth": 1.2},
          "slave": {"color": "tab:red", "linestyle": "--", "linewidth": 1.2}}
_MOTION_EPS = 1e-6  # m: a tip coordinate that moves less than this over the run is "fixed"


PlotError = RunDirError
"""A run folder cannot be plotted (missing or malformed files, nothing to plot)."""
load_run = read_run_dir
"""Read a run folder (:func:`teleop_sim.engine.run_dir.read_run_dir`)."""


# ---------------------------------------------------------------------------------------------
def _new_figure(kind: str) -> Figure:
    fig = Figure(figsize=SIZES[kind], dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _title(run: RunData, what: str) -> str:
    s = run.summary
    status = ""
    if s.get("diverged"):
        status = f" — diverged ({s.get('diverged_reason', '')})"
    return f"{run.name}: {what}{status}"


def _panel(ax: Any, letter: str, text: str) -> None:
    ax.set_title(f"({letter}) {text}", fontsize=10, loc="left")


def _style_axes(ax: Any) -> None:
    ax.grid(True, color="0.85", linewidth=0.6)
    ax.tick_params(labelsize=8)


def _plot_pair(ax: Any, t: np.ndarray, master: np.ndarray, slave: np.ndarray,
               labels: tuple[str, str]) -> None:
    ax.plot(t, master, label=labels[0], **_STYLE["master"])
    ax.plot(t, slave, label=labels[1], **_STYLE["slave"])
    ax.legend(fontsize=8, loc="best")
    _style_axes(ax)


def figure_time_response(run: RunData) -> Figure:
    """Positions (top) and forces (bottom) of master and slave vs time."""
    fig = _new_figure("time_response")
    t = run.t
    n = run.col("master.q").shape[1] if run.has("master.q") else 0
    if n == 1:
        axes = fig.subplots(2, 1, sharex=True)
        unit = (run.joint_units or ["m or rad"])[0]
        f_unit = {"m": "N", "rad": "N·m"}.get(unit, "N or N·m")
        _plot_pair(axes[0], t, run.col("master.q")[:, 0], run.col("slave.q")[:, 0],
                   ("master $q_m$", "slave $q_s$"))
        axes[0].set_ylabel(f"position ({unit})")
        _panel(axes[0], "a", "position")
        if run.has("master.f_joint", "slave.f_joint"):
            _plot_pair(axes[1], t, run.col("master.f_joint")[:, 0],
                       run.col("slave.f_joint")[:, 0],
                       ("operator force on master $f_m$", "slave force on environment $f_s$"))
        axes[1].set_ylabel(f"force ({f_unit})")
        _panel(axes[1], "b", "force")
        axes = axes[1:]
    else:
        grid = fig.subplots(2, 2, sharex=True)  # rows: position, force; columns: x, y
        for c, coord in enumerate("xy"):
            if run.has("master.x", "slave.x"):
                _plot_pair(grid[0][c], t, run.col("master.x")[:, c], run.col("slave.x")[:, c],
                           (f"master ${coord}_m$", f"slave ${coord}_s$"))
            grid[0][c].set_ylabel(f"tip {coord} (m)")
            _panel(grid[0][c], "ab"[c], f"tip position {coord}")
            if run.has("master.f", "slave.f"):
                _plot_pair(grid[1][c], t, run.col("master.f")[:, c], run.col("slave.f")[:, c],
                           (f"operator on master $f_{{m{coord}}}$",
                            f"slave on environment $f_{{s{coord}}}$"))
            grid[1][c].set_ylabel(f"force {coord} (N)")
            _panel(grid[1][c], "cd"[c], f"tip force {coord}")
        axes = grid[1]
    for ax in axes[-2:]:
        ax.set_xlabel("time (s)")
    fig.suptitle(_title(run, "time response"), fontsize=11)
    return fig


def figure_motor_command(run: RunData) -> Figure:
    """Actuator torques τ of master (solid) and slave (dashed), one panel per joint."""
    fig = _new_figure("motor_command")
    tau_m, tau_s = run.col("master.tau"), run.col("slave.tau")
    n = min(tau_m.shape[1], tau_s.shape[1])
    axes = np.atleast_1d(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0])
    units = run.joint_units if run.joint_units and len(run.joint_units) == n else None
    for j, ax in enumerate(axes):
        _plot_pair(ax, run.t, tau_m[:, j], tau_s[:, j],
                   (f"master $\\tau_{{m{j + 1}}}$", f"slave $\\tau_{{s{j + 1}}}$"))
        unit = {"m": "N", "rad": "N·m"}[units[j]] if units else "N·m or N"
        ax.set_ylabel(f"τ{j + 1} ({unit})")
        _panel(ax, "abcdefgh"[j], f"motor command, joint {j + 1}")
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(_title(run, "motor command"), fontsize=11)
    return fig


def figure_channel(run: RunData) -> Figure:
    """Per-packet one-way delays (lost packets as crosses) and receiver-side packet ages."""
    fig = _new_figure("channel")
    ax_d, ax_a = fig.subplots(2, 1, sharex=True)
    t = run.t
    for line, label, style in (("fwd", "master → slave", _STYLE["master"]),
                               ("bwd", "slave → master", _STYLE["slave"])):
        delay = run.col(f"channel.{line}_delay")[:, 0] * 1e3
        ax_d.plot(t, delay, label=f"delay {label}", **style)
        if run.has(f"channel.{line}_lost"):
            lost = run.col(f"channel.{line}_lost")[:, 0] > 0.5
            if lost.any():
                ax_d.plot(t[lost], np.zeros(int(lost.sum())), "x", color=style["color"],
                          markersize=3, label=f"lost {label} ({int(lost.sum())})")
        if run.has(f"channel.{line}_age"):
            ax_a.plot(t, run.col(f"channel.{line}_age")[:, 0] * 1e3, label=f"age {label}",
                      **style)
    ax_d.set_ylabel("delay (ms)")
    _panel(ax_d, "a", "one-way delay of the packet sent at t")
    ax_a.set_ylabel("age (ms)")
    ax_a.set_xlabel("time (s)")
    _panel(ax_a, "b", "age of the newest packet held by the receiver")
    for ax in (ax_d, ax_a):
        if ax.lines:
            ax.legend(fontsize=8, loc="best")
        _style_axes(ax)
    fig.suptitle(_title(run, "communication channel"), fontsize=11)
    return fig


def is_task_run(run: RunData) -> bool:
    """Two or more joints and a tip that moves in both plane directions."""
    if not run.has("master.q", "master.x", "slave.x") or run.col("master.q").shape[1] < 2:
        return False
    for side in ("master.x", "slave.x"):
        x = run.col(side)[:, :2]
        finite = x[np.all(np.isfinite(x), axis=1)]
        if len(finite) and np.all(np.ptp(finite, axis=0) > _MOTION_EPS):
            return True
    return False


def marker_step(duration: float, max_markers: int = MAX_TIME_MARKERS) -> float:
    """A 1-2-5 time step (s) giving at most ``max_markers`` circles over ``duration``."""
    if duration <= 0:
        return 1.0
    raw = duration / max(max_markers - 1, 1)
    decade = 10.0 ** math.floor(math.log10(raw))
    for step in (1.0, 2.0, 5.0, 10.0):
        if step * decade >= raw - 1e-12 * decade:
            return step * decade
    return 10.0 * decade  # pragma: no cover


def marker_indices(t: np.ndarray, step: float) -> np.ndarray:
    """Tick indices nearest to t = 0, step, 2·step … within the run."""
    if len(t) == 0:
        return np.zeros(0, dtype=int)
    times = np.arange(0.0, t[-1] + 0.5 * step * 1e-9 + 1e-12, step)
    idx = np.clip(np.searchsorted(t, times - 1e-9), 0, len(t) - 1)
    return np.unique(idx)


def figure_tip_trajectory(run: RunData) -> Figure:
    """Master and slave tip paths in the plane with labelled time circles (Imaida Figs 16-19)."""
    fig = _new_figure("tip_trajectory")
    ax = fig.subplots()
    t = run.t
    step = marker_step(float(t[-1] - t[0]) if len(t) else 0.0)
    idx = marker_indices(t, step)
    # label offsets (points) differ per side so the two numbers of one instant do not overlap
    for side, label, offset in (("master", "master tip", (4, 4)),
                                ("slave", "slave tip", (4, -10))):
        x = run.col(f"{side}.x")
        style = _STYLE[side]
        ax.plot(x[:, 0], x[:, 1], label=label, **style)
        ax.plot(x[idx, 0], x[idx, 1], "o", markerfacecolor="white",
                markeredgecolor=style["color"], markersize=6, linestyle="none")
        for i in idx:
            ax.annotate(f"{t[i]:g}", (x[i, 0], x[i, 1]), textcoords="offset points",
                        xytext=offset, fontsize=7, color=style["color"])
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m), arm base frame")
    ax.set_ylabel("y (m), arm base frame")
    ax.legend(fontsize=8, loc="best", title=f"circles every {step:g} s", title_fontsize=8)
    _style_axes(ax)
    fig.suptitle(_title(run, "tip trajectories"), fontsize=11)
    return fig


def has_energy(run: RunData) -> bool:
    """The run recorded the tip forces and velocities the energy flows need."""
    return run.has("master.f", "master.xd", "slave.f", "slave.xd")


def figure_energy(run: RunData) -> Figure:
    """Energy flows (J), the wave channel's energy or TDPA's observers, TDPA's damping."""
    fig = _new_figure("energy")
    e = energy_signals(run.arrays, run.dt)
    t = run.t
    tdpa = run.has("master.ctrl.tdpa_beta") or run.has("slave.ctrl.tdpa_beta")
    second = "wave_channel" in e or "tdpa_W_master" in e or "tdpa_W_slave" in e
    n = 1 + int(second) + int(tdpa)
    axes = np.atleast_1d(fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0])
    ax = axes[0]
    ax.plot(t, e["operator"], label="operator → master $E_{op}$", **_STYLE["master"])
    ax.plot(t, e["environment"], label="slave → environment $E_{env}$", **_STYLE["slave"])
    ax.plot(t, e["two_port"], label="two-port $E = E_{op} - E_{env}$ (passive: ≥ 0)",
            color="tab:blue", linewidth=1.6)
    ax.axhline(0.0, color="0.4", linewidth=0.6)
    ax.set_ylabel("energy (J)")
    _panel(ax, "a", "energy flows at the two ports")
    letter = iter("bcd")
    if second:
        ax = axes[1]
        if "wave_channel" in e:
            ax.plot(t, e["wave_channel"], label="stored in the wave channel (≥ 0 for constant "
                    "delays)", color="tab:green", linewidth=1.4)
            what = "wave channel energy"
        else:
            for side in ("master", "slave"):
                if f"tdpa_W_{side}" in e:
                    ax.plot(t, e[f"tdpa_W_{side}"], label=f"{side} observer $W_{side[0]}$",
                            **_STYLE[side])
            what = "TDPA passivity observers (≥ 0 kept by the controller)"
        ax.axhline(0.0, color="0.4", linewidth=0.6)
        ax.set_ylabel("energy (J)")
        _panel(ax, next(letter), what)
    if tdpa:
        ax = axes[-1]
        for side in ("master", "slave"):
            if run.has(f"{side}.ctrl.tdpa_beta"):
                ax.plot(t, run.col(f"{side}.ctrl.tdpa_beta").sum(axis=1),
                        label=f"{side} PC damping $\\beta_{side[0]}$", **_STYLE[side])
        ax.set_ylabel("β (N·s/m or N·m·s/rad)")
        _panel(ax, next(letter), "TDPA passivity controller: added damping")
    for ax in axes:
        ax.legend(fontsize=8, loc="best")
        _style_axes(ax)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(_title(run, "energy"), fontsize=11)
    return fig


def make_figures(run: RunData) -> dict[str, Figure]:
    """The figures that apply to this run, by file stem."""
    figs: dict[str, Figure] = {}
    if run.has("master.q", "slave.q"):
        figs["time_response"] = figure_time_response(run)
    if run.has("master.tau", "slave.tau"):
        figs["motor_command"] = figure_motor_command(run)
    if run.has("channel.fwd_delay", "channel.bwd_delay"):
        figs["channel"] = figure_channel(run)
    if is_task_run(run):
        figs["tip_trajectory"] = figure_tip_trajectory(run)
    if has_energy(run):
        figs["energy"] = figure_energy(run)
    return figs


def plot_run(run_dir: str | Path, out_dir: str | Path | None = None) -> list[Path]:
    """Write the PNG figures of the run in ``run_dir`` into ``out_dir`` (default: ``run_dir``)."""
    run = load_run(run_dir)
    out = Path(out_dir) if out_dir is not None else Path(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = make_figures(run)
    if not figs:
        raise PlotError(f"{run_dir}: record.h5 holds none of master.q/slave.q, master.tau, "
                        "channel.*_delay; nothing to plot")
    written = []
    for stem, fig in figs.items():
        path = out / f"{stem}.png"
        fig.savefig(path, dpi=DPI)
        written.append(path)
    return written
