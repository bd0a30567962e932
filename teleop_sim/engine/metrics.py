"""Named metrics of a run, computed from its named signals (README "Metrics" lists them).

Notation: N ticks, Δt; n1 = round(T1/Δt) the nominal forward delay in ticks; s = the slave's
position scale (1/n for Imaida's scaled PD, k_p for Cho & Park, else 1); κ_f the force scale.
The delayed master reference is x_m^d(t) = x_m(t − T1) (x_m(0) before t = T1).

- ``max_abs_tau_master`` / ``_slave``: max_k max_j |τ_j(t_k)|.
- ``rms_position_error``, ``max_position_error``, ``final_position_error``: of
  e(t) = s·q_m(t − T1) − q_s(t) (joint space, Euclidean over joints): sqrt(mean ‖e‖²),
  max ‖e‖, ‖e(t_end)‖. ``*_task``: the same with tip positions x (m).
- ``std_tracking_error``: Cho & Park's J = std(x_s − k_p x_m^d) (first joint / coordinate).
- ``max_contact_force``: max ‖f_s‖ (N).
- ``force_tracking_rms``: sqrt(mean ‖f_m(t) − κ_f f_s(t − T2)‖²) (N).
- ``contact_overshoot``: (max ‖f_s‖ − ‖f_s‖_end) / ‖f_s‖_end with ‖f_s‖_end the mean over the
  last second; NaN when the final force is below 1e-6 N (no contact at the end).
- ``motor_command_deviation``: mean ‖τ_m + κ_f τ_s‖ — Imaida Fig. 20's "motor command
  deviation between master and slave" (τ_m = −τ_s for an ideal static PD coupling).
- ``completion_time``: first time the task operator reached its final (done) phase; NaN if not.
- ``operator_energy``: E_op = Σ f_m·ẋ_m Δt, the energy the operator put into the master (J).
- ``two_port_energy``: E(t) = Σ (f_m·ẋ_m − f_s·ẋ_s) Δt, the passivity observer of the whole
  teleoperator two-port; ``two_port_energy_min`` its minimum over the run (passive: ≥ 0).
- ``T1_nominal``, ``T2_nominal`` (s), ``position_scale``, ``force_scale``: the reference the
  error metrics above use (so a table of runs says which delay each error was measured against).

Contact metrics that survive impulses (:func:`contact_metrics`): "in contact" means
‖f_s‖ > θ = :data:`CONTACT_FORCE_THRESHOLD` (0.01 N, an absolute level: a threshold relative to
the peak would let a single spike decide the contact time; a free tool's inertial reading is
~2·10⁻⁴ N on the peg-in-hole arm).

- ``max_contact_force`` stays the raw single-sample maximum;
- ``max_contact_force_filtered``: max of the trailing moving average of ‖f_s‖ over
  W = :data:`FORCE_PEAK_WINDOW` (20 ms, M = round(W/Δt) samples, full windows only; a run
  shorter than W gives the mean): a one-tick spike of height A counts as A·Δt/W, a force held
  for at least W counts fully;
- ``contact_overshoot_filtered``: ``contact_overshoot`` with that filtered peak;
- ``contact_time_fraction``: share of ticks in contact;
- ``contact_impulse``: ∫ ‖f_s‖ dt over the ticks in contact (N·s, rectangle rule Σ ‖f_s‖ Δt);
- ``mean_contact_force``: contact_impulse / contact time (N; NaN if never in contact).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

CONTACT_FORCE_THRESHOLD = 0.01
"""N: ‖f_s‖ above this is contact (see the module docstring)."""
FORCE_PEAK_WINDOW = 0.02
"""s: window of the moving average behind ``max_contact_force_filtered``."""


def _delayed(x: np.ndarray, ticks: int) -> np.ndarray:
    if ticks <= 0:
        return x
    out = np.empty_like(x)
    out[:ticks] = x[0]
    out[ticks:] = x[:-ticks]
    return out


def _norm_rows(a: np.ndarray) -> np.ndarray:
    """Euclidean norm of each row (|a| for a 1-D signal)."""
    return np.sqrt(np.sum(a**2, axis=1)) if a.ndim > 1 else np.abs(a)


def position_error(xm: np.ndarray, xs: np.ndarray, n1: int, scale: float = 1.0) -> np.ndarray:
    """e(t) = s·x_m(t − T1) − x_s(t), (N, k) like the inputs; T1 = n1 ticks (x_m(0) before)."""
    return scale * _delayed(xm, n1) - xs


def force_error(fm: np.ndarray, fs: np.ndarray, n2: int, scale: float = 1.0) -> np.ndarray:
    """e_f(t) = f_m(t) − κ_f f_s(t − T2), (N, k); T2 = n2 ticks (f_s(0) before)."""
    return fm - scale * _delayed(fs, n2)


def moving_average(x: np.ndarray, m: int) -> np.ndarray:
    """Trailing moving average of a 1-D signal over ``m`` samples, full windows only.

    y_i = (1/m) Σ_{j=i}^{i+m−1} x_j for i = 0 … N − m (length N − m + 1); for N < m the single
    mean of x. Cumulative sums in float64 (exact to ~1e-16 relative for the force levels here).
    """
    x = np.asarray(x, dtype=float)
    m = max(1, int(m))
    if x.size == 0:
        return x
    if x.size < m:
        return np.array([float(np.mean(x))])
    c = np.concatenate(([0.0], np.cumsum(x)))
    return (c[m:] - c[:-m]) / m


def contact_metrics(f_norm: np.ndarray, dt: float, *,
                    threshold: float = CONTACT_FORCE_THRESHOLD,
                    window: float = FORCE_PEAK_WINDOW) -> dict[str, float]:
    """Contact metrics of a force magnitude ‖f_s‖ (N,) sampled every ``dt`` s.

    Returns ``max_contact_force_filtered`` (N), ``contact_time_fraction`` (-),
    ``contact_impulse`` (N·s), ``mean_contact_force`` (N), definitions in the module docstring.
    """
    f = np.asarray(f_norm, dtype=float)
    out: dict[str, float] = {}
    if f.size == 0:
        return out
    inside = f > threshold
    n_in = int(np.count_nonzero(inside))
    impulse = float(np.sum(f[inside])) * dt
    out["max_contact_force_filtered"] = float(np.max(moving_average(f, round(window / dt))))
    out["contact_time_fraction"] = n_in / f.size
    out["contact_impulse"] = impulse
    out["mean_contact_force"] = impulse / (n_in * dt) if n_in else math.nan
    return out


def energy_signals(arrays: dict[str, np.ndarray], dt: float) -> dict[str, np.ndarray]:
    """Energy flows of a run as (N,) signals in J (those whose inputs were recorded).

    - ``operator``: E_op(t) = Σ f_m·ẋ_m Δt, energy the operator put into the master;
    - ``environment``: E_env(t) = Σ f_s·ẋ_s Δt, energy the slave put into the environment;
    - ``two_port``: E_op − E_env, the passivity observer of the whole teleoperator (≥ 0 when
      the two-port is passive);
    - ``wave_channel``: Σ (F_m ẋ_m − F_s ẋ_sd) Δt from the wave controllers' ``power`` traces:
      the energy stored in the wave channel, Σ over waves in flight of (u² + v²)/2 Δt ≥ 0 for
      constant delays (:mod:`teleop_sim.core.controllers.wave`); negative values are energy the
      channel generated (time-varying delays);
    - ``tdpa_W_master``, ``tdpa_W_slave``: the TDPA passivity observers W (recorded traces).

    Sums are cumulative (rectangle rule), as in ``operator_energy`` / ``two_port_energy``.
    """
    out: dict[str, np.ndarray] = {}
    if all(k in arrays for k in ("master.f", "master.xd", "slave.f", "slave.xd")):
        p_op = np.sum(arrays["master.f"] * arrays["master.xd"], axis=1)
        p_env = np.sum(arrays["slave.f"] * arrays["slave.xd"], axis=1)
        out["operator"] = np.cumsum(p_op) * dt
        out["environment"] = np.cumsum(p_env) * dt
        out["two_port"] = np.cumsum(p_op - p_env) * dt
    pm, ps = arrays.get("master.ctrl.power"), arrays.get("slave.ctrl.power")
    if pm is not None and ps is not None and "slave.ctrl.xd_des" in arrays:
        pm = np.asarray(pm, dtype=float).reshape(len(pm), -1).sum(axis=1)
        ps = np.asarray(ps, dtype=float).reshape(len(ps), -1).sum(axis=1)
        out["wave_channel"] = np.cumsum(pm - ps) * dt
    for side in ("master", "slave"):
        w = arrays.get(f"{side}.ctrl.tdpa_W")
        if w is not None:
            out[f"tdpa_W_{side}"] = np.asarray(w, dtype=float).reshape(len(w), -1).sum(axis=1)
    return out


BLOCK_TICKS = 1 << 17
"""Ticks read per block by :func:`compute_metrics` (memory: a few blocks of the signals used)."""


class _Blocks:
    """Row blocks of a run's signals: arrays in memory or datasets of a record on disk."""

    def __init__(self, arrays: Any) -> None:
        self.arrays = arrays
        dataset = getattr(arrays, "dataset", None)
        self._source = dataset if callable(dataset) else arrays.__getitem__
        shape = getattr(arrays, "shape", None)
        self.n = int(shape("t")[0]) if callable(shape) else len(arrays["t"])

    def shape(self, name: str) -> tuple[int, ...]:
        shape = getattr(self.arrays, "shape", None)
        return tuple(shape(name)) if callable(shape) else np.shape(self.arrays[name])

    def rows(self, name: str, a: int, b: int) -> np.ndarray:
        return np.asarray(self._source(name)[a:b], dtype=float)

    def delayed(self, name: str, a: int, b: int, lag: int) -> np.ndarray:
        """Rows a .. b − 1 of x(t − lag·Δt), with x(0) before t = lag·Δt (``_delayed``)."""
        if lag <= 0:
            return self.rows(name, a, b)
        lo, hi = a - lag, b - lag
        if lo >= 0:
            return self.rows(name, lo, hi)
        first = self.rows(name, 0, 1)
        head = np.repeat(first, min(-lo, b - a), axis=0)
        return head if hi <= 0 else np.concatenate([head, self.rows(name, 0, hi)])


def compute_metrics(result: Any, block: int = BLOCK_TICKS) -> dict[str, float]:
    """All metrics of :mod:`teleop_sim.engine.metrics` for a
    :class:`~teleop_sim.engine.result.Result`.

    The pair's scales, the nominal delays and the task's completion time come from
    ``result.info`` (recorded by the run, so a loaded run evaluates the same way). The signals
    are read in blocks of ``block`` ticks and every metric is accumulated over the blocks
    (sums, extrema, a cumulative sum carried across blocks, the last second kept for
    ``contact_overshoot``), so a long run streamed to disk is evaluated in bounded memory; means
    and sums are sums of block sums, equal to whole-array numpy to rounding (~1e-16 relative).
    """
    src = _Blocks(result.arrays)
    n = src.n
    out: dict[str, float] = {}
    if n == 0:
        return out
    info = result.info
    t01 = src.rows("t", 0, 2)
    dt = float(t01[1] - t01[0]) if n > 1 else float(info["dt"])
    T1, T2 = float(info["T1"]), float(info["T2"])
    n1 = round(T1 / dt)
    n2 = round(T2 / dt)
    pos_scale, force_scale = float(info["position_scale"]), float(info["force_scale"])
    errors = [(suffix, key) for suffix, key in (("", "q"), ("_task", "x"))
              if src.shape(f"master.{key}") == src.shape(f"slave.{key}")]
    same_tau = src.shape("master.tau") == src.shape("slave.tau")
    last = max(1, round(1.0 / dt))
    window = max(1, round(FORCE_PEAK_WINDOW / dt))

    tau_max = {"master": 0.0, "slave": 0.0}
    err = {s: [0.0, 0.0, 0.0] for s, _ in errors}  # Σ e², max e, final e
    track = [0, 0.0, 0.0]  # count, mean, M2 of x_s − s·x_m^d (Chan's parallel update)
    fs_max, ef2, dev_sum = 0.0, 0.0, 0.0
    fs_tail = np.zeros(0)  # the last second of ‖f_s‖
    ma_carry = np.zeros(0)  # the last window − 1 samples of ‖f_s‖ (moving average)
    ma_max, fs_sum_all = -math.inf, 0.0
    n_in, impulse_sum = 0, 0.0
    e_carry, e_min, e_last, p_op_sum = 0.0, math.inf, 0.0, 0.0
    for a in range(0, n, block):
        b = min(n, a + block)
        for side in ("master", "slave"):
            tau_max[side] = max(tau_max[side],
                                float(np.max(np.abs(src.rows(f"{side}.tau", a, b)))))
        for suffix, key in errors:
            e = _norm_rows(pos_scale * src.delayed(f"master.{key}", a, b, n1)
                           - src.rows(f"slave.{key}", a, b))
            acc = err[suffix]
            acc[0] += float(np.sum(e**2))
            acc[1] = max(acc[1], float(np.max(e)))
            acc[2] = float(e[-1])
        d = src.rows("slave.q", a, b)[:, 0] - pos_scale * src.delayed("master.q", a, b, n1)[:, 0]
        cnt, mean, m2 = track
        bn, bmean = d.size, float(np.mean(d))
        bm2 = float(np.sum((d - bmean) ** 2))
        tot = cnt + bn
        delta = bmean - mean
        track = [tot, mean + delta * bn / tot, m2 + bm2 + delta**2 * cnt * bn / tot]

        fs_rows = src.rows("slave.f", a, b)
        fs = _norm_rows(fs_rows)
        fs_max = max(fs_max, float(np.max(fs)))
        fm_rows = src.rows("master.f", a, b)
        ef = _norm_rows(fm_rows - force_scale * src.delayed("slave.f", a, b, n2))
        ef2 += float(np.sum(ef**2))
        fs_tail = np.concatenate([fs_tail, fs])[-last:]
        inside = fs > CONTACT_FORCE_THRESHOLD
        n_in += int(np.count_nonzero(inside))
        impulse_sum += float(np.sum(fs[inside]))
        fs_sum_all += float(np.sum(fs))
        x = np.concatenate([ma_carry, fs])
        if x.size >= window:
            c = np.concatenate(([0.0], np.cumsum(x)))
            ma_max = max(ma_max, float(np.max((c[window:] - c[:-window]) / window)))
        ma_carry = x[-(window - 1):] if window > 1 else np.zeros(0)
        if same_tau:
            dev = _norm_rows(src.rows("master.tau", a, b)
                             + force_scale * src.rows("slave.tau", a, b))
            dev_sum += float(np.sum(dev))
        p_op = np.sum(fm_rows * src.rows("master.xd", a, b), axis=1)
        p_env = np.sum(fs_rows * src.rows("slave.xd", a, b), axis=1)
        e_two = np.cumsum(np.concatenate(([e_carry], p_op - p_env)))[1:]  # sequential, as one
        e_carry = float(e_two[-1])
        e_min = min(e_min, float(np.min(e_two * dt)))
        e_last = float(e_two[-1] * dt)
        p_op_sum += float(np.sum(p_op))

    out["max_abs_tau_master"] = tau_max["master"]
    out["max_abs_tau_slave"] = tau_max["slave"]
    for suffix, _ in errors:
        sq, mx, final = err[suffix]
        out[f"rms_position_error{suffix}"] = math.sqrt(sq / n)
        out[f"max_position_error{suffix}"] = mx
        out[f"final_position_error{suffix}"] = final
    out["std_tracking_error"] = math.sqrt(track[2] / track[0])
    out["max_contact_force"] = fs_max
    out["force_tracking_rms"] = math.sqrt(ef2 / n)
    f_end = float(np.mean(fs_tail))
    out["contact_overshoot"] = (fs_max - f_end) / f_end if f_end > 1e-6 else math.nan
    # contact_metrics (module doc), accumulated: a run shorter than the window gives its mean
    peak = ma_max if n >= window else fs_sum_all / n
    out["max_contact_force_filtered"] = peak
    out["contact_time_fraction"] = n_in / n
    out["contact_impulse"] = impulse_sum * dt
    out["mean_contact_force"] = impulse_sum * dt / (n_in * dt) if n_in else math.nan
    out["contact_overshoot_filtered"] = (peak - f_end) / f_end if f_end > 1e-6 else math.nan
    if same_tau:
        out["motor_command_deviation"] = dev_sum / n
    out["completion_time"] = float(info.get("completion_time", math.nan))
    out["operator_energy"] = p_op_sum * dt
    out["two_port_energy"] = e_last
    out["two_port_energy_min"] = e_min
    out["T1_nominal"], out["T2_nominal"] = float(T1), float(T2)
    out["position_scale"], out["force_scale"] = pos_scale, force_scale
    out["diverged"] = float(result.diverged)
    return out
