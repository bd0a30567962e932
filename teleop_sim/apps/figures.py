"""PNG figures of the frequency-domain analysis (matplotlib, Agg backend, never ``show()``).

Each ``figure_*`` builds and returns a :class:`matplotlib.figure.Figure`; each ``plot_*`` builds
it, saves it as PNG at ``path`` and returns the path. :func:`write_figures` writes the set that
applies to one model (plus optional comparison models) into a folder.

===============================  =============================================================
figure                           reproduces
===============================  =============================================================
:func:`figure_bode_hg`           Imaida Fig. 6: |·| and phase of h11..h22, g11..g22
:func:`figure_imaida_condition`  Imaida Figs. 4-5: right side of (24) vs ω, and the D1 design
:func:`figure_cho_fstar`         Cho & Park Fig. 5: f*(ω) for two parameter sets
:func:`figure_maneuverability`   Yokokohji Figs. 4 and 7: J_p, J_f bars per object
:func:`figure_delgado_mu`        Delgado Fig. 13: the bound |φ| ρ((I+G)⁻¹G) on μ vs ω
:func:`figure_delgado_gamma_map` Delgado Fig. 14: γ_min over (h_max, d)
===============================  =============================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from teleop_sim.core.analysis.delgado import delgado_gamma_min_map, delgado_mu_test
from teleop_sim.core.analysis.imaida import imaida_gains_symmetric, imaida_min_D1, imaida_rhs_24
from teleop_sim.core.analysis.maneuverability import Load, maneuverability_indices
from teleop_sim.core.analysis.model import LinearTeleoperator
from teleop_sim.core.analysis.stability import Termination, fstar
from teleop_sim.core.analysis.twoport import Impedance, frequency_grid
from teleop_sim.core.errors import ConfigError

_ELEMENTS = ((0, 0), (0, 1), (1, 0), (1, 1))
_IDEAL_H = np.array([[0.0, 1.0], [-1.0, 0.0]])
_IDEAL_G = np.array([[0.0, -1.0], [1.0, 0.0]])


def _new_figure(width: float, height: float) -> Figure:
    fig = Figure(figsize=(width, height), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | Path) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png")
    return out


def figure_bode_hg(models: Sequence[LinearTeleoperator], w: np.ndarray | None = None) -> Figure:
    """4×4 grid: columns |h_ij|, ∠h_ij, |g_ij|, ∠g_ij; rows ij = 11, 12, 21, 22; one line per
    model (Imaida Fig. 6 compares Type A and Type B); dotted: ideal magnitude 1 of h12, h21."""
    if not models:
        raise ConfigError("figure_bode_hg needs at least one model")
    rtt = max(m.round_trip for m in models)
    wg = frequency_grid(1e-2, 1e3, 800, delay=rtt) if w is None else w
    fig = _new_figure(14, 10)
    axes = fig.subplots(4, 4, sharex=True)
    for m in models:
        tp = m.two_port(wg)
        for col, (mat, name) in enumerate(((tp.hybrid(strict=False), "h"),
                                           (tp.inverse_hybrid(strict=False), "g"))):
            for row, (i, j) in enumerate(_ELEMENTS):
                val = mat[:, i, j]
                axm, axp = axes[row, 2 * col], axes[row, 2 * col + 1]
                axm.loglog(wg, np.abs(val), label=m.label)
                axp.semilogx(wg, np.degrees(np.angle(val)), label=m.label)
                axm.set_ylabel(f"|{name}{i + 1}{j + 1}|")
                axp.set_ylabel(f"∠{name}{i + 1}{j + 1} [deg]")
                ideal = (_IDEAL_H if name == "h" else _IDEAL_G)[i, j]
                if ideal != 0.0:
                    axm.axhline(abs(ideal), color="k", ls=":", lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel("ω [rad/s]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Hybrid (H) and inverse hybrid (G) elements (Imaida Fig. 6)")
    return fig


def plot_bode_hg(models: Sequence[LinearTeleoperator], path: str | Path,
                 w: np.ndarray | None = None) -> Path:
    return _save(figure_bode_hg(models, w), path)


def figure_imaida_condition(
    K: float, T: float, b: float = 0.0, D2_values: Sequence[float] = (0.0, 0.1, 0.25, 0.5, 1.0),
    design: tuple[float, float] | None = None, w: np.ndarray | None = None,
) -> Figure:
    """Left: right side of (24) for several D2 (Fig. 4, T = 0.05 s, K = 10 N/m there). Right
    (if ``design`` = (D1, D2)): that D2's right side and the left side D1 + b (Fig. 5)."""
    wg = np.linspace(0.05, 200.0, 4000) if w is None else w
    fig = _new_figure(11 if design else 6, 4)
    axes = fig.subplots(1, 2 if design else 1, squeeze=False)[0]
    for d2 in D2_values:
        axes[0].plot(wg, imaida_rhs_24(wg, K=K, T=T, D2=d2), label=f"D2 = {d2:g}")
    axes[0].set(xlabel="ω [rad/s]", ylabel="|D2 cos ωT − (K/ω) sin ωT| − D2",
                title=f"right side of (24), K = {K:g}, T = {T:g} s")
    axes[0].axhline(0.0, color="k", lw=0.6)
    axes[0].legend(fontsize=8)
    if design:
        d1, d2 = design
        axes[1].plot(wg, imaida_rhs_24(wg, K=K, T=T, D2=d2), label="right side of (24)")
        axes[1].axhline(d1 + b, color="C1", ls="--", label=f"D1 + b = {d1 + b:g}")
        d1min = imaida_min_D1(K, T, d2, b)
        axes[1].axhline(d1min + b, color="C2", ls=":", label=f"min D1 + b = {d1min + b:.4g}")
        axes[1].set(xlabel="ω [rad/s]", ylabel="N·s/m", title=f"design D1 = {d1:g}, D2 = {d2:g}")
        axes[1].set_ylim(min(-0.05, d1min - 0.05), max(2.5 * (d1 + b), 2.5 * d1min, 0.1))
        axes[1].legend(fontsize=8)
    return fig


def plot_imaida_condition(path: str | Path, K: float, T: float, b: float = 0.0,
                          D2_values: Sequence[float] = (0.0, 0.1, 0.25, 0.5, 1.0),
                          design: tuple[float, float] | None = None) -> Path:
    return _save(figure_imaida_condition(K, T, b, D2_values, design), path)


def figure_cho_fstar(
    models: Sequence[LinearTeleoperator], Zh_min: Impedance, Zh_max: Impedance,
    Ze_max: Termination, w: np.ndarray | None = None,
) -> Figure:
    """f*(ω) of Cho & Park (12) per model: full range (left) and zoomed at 0 (right)."""
    if not models:
        raise ConfigError("figure_cho_fstar needs at least one model")
    rtt = max(m.round_trip for m in models)
    wg = frequency_grid(1e-2, 1e2, 1500, delay=rtt) if w is None else w
    fig = _new_figure(11, 4)
    ax_full, ax_zoom = fig.subplots(1, 2)
    peaks = []
    for m in models:
        res = fstar(m.two_port(wg), Zh_min, Zh_max, Ze_max)
        peaks.append(res.max)
        for ax in (ax_full, ax_zoom):
            ax.semilogx(wg, res.fstar, label=f"{m.label}: max {res.max:.3g} @ "
                        f"{res.argmax_w:.3g} rad/s")
    top = max(max(peaks), 1e-6)
    ax_zoom.set_ylim(-2.0 * top, 1.5 * top)
    for ax, title in ((ax_full, "f*(ω), (12): stable iff <= 0"), (ax_zoom, "zoom near 0")):
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set(xlabel="ω [rad/s]", ylabel="f*", title=title)
    ax_full.legend(fontsize=7)
    return fig


def plot_cho_fstar(models: Sequence[LinearTeleoperator], path: str | Path, Zh_min: Impedance,
                   Zh_max: Impedance, Ze_max: Termination,
                   w: np.ndarray | None = None) -> Path:
    return _save(figure_cho_fstar(models, Zh_min, Zh_max, Ze_max, w), path)


def figure_maneuverability(
    models: Sequence[LinearTeleoperator], Z_G: Impedance, loads: Mapping[str, Load],
    indices: Mapping[str, Mapping[str, tuple[float, float]]] | None = None,
) -> Figure:
    """Grouped bars of J_p (left) and J_f (right): one group per load, one bar per model.

    ``indices`` (label → load → (J_p, J_f)) skips the computation when already known.
    """
    if not models or not loads:
        raise ConfigError("figure_maneuverability needs models and loads")
    vals = indices or {
        m.label: {n: maneuverability_indices(m, Z_G, z) for n, z in loads.items()}
        for m in models
    }
    fig = _new_figure(11, 4)
    axes = fig.subplots(1, 2)
    names = list(loads)
    width = 0.8 / len(models)
    x = np.arange(len(names))
    for k, m in enumerate(models):
        for ax, idx in zip(axes, (0, 1), strict=True):
            ax.bar(x + k * width, [vals[m.label][n][idx] for n in names], width, label=m.label)
    for ax, title in zip(axes, ("J_p (42)", "J_f (43)"), strict=True):
        ax.set_xticks(x + 0.4 - width / 2, names, fontsize=8)
        ax.set_title(title)
    axes[0].legend(fontsize=7)
    return fig


def plot_maneuverability(models: Sequence[LinearTeleoperator], path: str | Path,
                         Z_G: Impedance, loads: Mapping[str, Load]) -> Path:
    return _save(figure_maneuverability(models, Z_G, loads), path)


def figure_delgado_mu(model: LinearTeleoperator, cases: Sequence[tuple[float, float]]) -> Figure:
    """|φ(jω)| ρ((I+G)⁻¹G)(jω) for each (h_max, d), with the pass line at 1 (Fig. 13)."""
    if not cases:
        raise ConfigError("figure_delgado_mu needs at least one (h_max, d) case")
    fig = _new_figure(7, 4)
    ax = fig.subplots()
    for h, d in cases:
        res = delgado_mu_test(model, h, d)
        ax.loglog(res.w, np.maximum(res.bound, 1e-12),
                  label=f"h_max = {h:g} s, d = {d:g}: Γ = {res.Gamma:.3g}")
    ax.axhline(1.0, color="k", ls="--", lw=0.8)
    ax.set(xlabel="ω [rad/s]", ylabel="upper bound on μ", title=f"μ-test, {model.label}")
    ax.legend(fontsize=7)
    return fig


def plot_delgado_mu(model: LinearTeleoperator, path: str | Path,
                    cases: Sequence[tuple[float, float]]) -> Path:
    return _save(figure_delgado_mu(model, cases), path)


def figure_delgado_gamma_map(h_values: np.ndarray, d_values: np.ndarray,
                             gamma_map: np.ndarray) -> Figure:
    """γ_min (colour, log scale) over h_max (x) and d (y), Fig. 14; map from
    :func:`teleop_sim.core.analysis.delgado_gamma_min_map`."""
    g = np.asarray(gamma_map, dtype=float)
    if g.shape != (len(d_values), len(h_values)):
        raise ConfigError(f"gamma_map has shape {g.shape}; expected "
                          f"({len(d_values)}, {len(h_values)}) (rows d, columns h_max)")
    fig = _new_figure(7, 5)
    ax = fig.subplots()
    mesh = ax.pcolormesh(h_values, d_values, np.log10(g), shading="nearest")
    fig.colorbar(mesh, ax=ax, label="log10 γ_min")
    ax.set(xlabel="h_max [s]", ylabel="d = max |dτ/dt|", title="γ_min passing the μ-test")
    return fig


def plot_delgado_gamma_map(path: str | Path, h_values: np.ndarray, d_values: np.ndarray,
                           gamma_map: np.ndarray) -> Path:
    return _save(figure_delgado_gamma_map(h_values, d_values, gamma_map), path)


def write_figures(
    model: LinearTeleoperator,
    out_dir: str | Path,
    *,
    compare: Sequence[LinearTeleoperator] = (),
    operator: Impedance | None = None,
    loads: Mapping[str, Load] | None = None,
    Zh_min: Impedance | None = None,
    Zh_max: Impedance | None = None,
    Ze_max: Termination | None = None,
    h_max: float | None = None,
    d: float | None = None,
    gamma_map_size: int = 4,
    w: np.ndarray | None = None,
) -> list[Path]:
    """Write every figure that applies to ``model`` (and ``compare``) into ``out_dir``.

    Always ``bode_hg.png`` (if H exists). ``imaida_condition.png`` for symmetric ``imaida_pd``;
    ``fstar.png`` for ``cho_park`` (default: Cho & Park's bounds) or when Zh_max is given;
    ``maneuverability.png`` when ``operator`` is given (``yokokohji``: Sec. IV-B operator);
    ``delgado_mu.png`` and ``delgado_gamma_min.png`` (``gamma_map_size``² cells, 0 = skip) for
    ``delgado_4c``. ``w``: grid [rad/s] of the Bode and f* plots (default: per figure).
    Returns the written paths.
    """
    from teleop_sim.core.analysis.report import (
        CHO_ZE_MAX,
        CHO_ZH_MAX,
        CHO_ZH_MIN,
        YOKOKOHJI_OPERATOR,
    )

    out = Path(out_dir)
    models = [model, *compare]
    paths: list[Path] = []
    try:
        paths.append(plot_bode_hg(models, out / "bode_hg.png", w))
    except ConfigError:
        pass
    if model.family == "imaida_pd" and imaida_gains_symmetric(model):
        p = model.params  # T1 ≠ T2: (24) at T = (T1 + T2)/2 (imaida_min_D1_model)
        paths.append(plot_imaida_condition(out / "imaida_condition.png", p["K_m"],
                                           0.5 * (p["T1"] + p["T2"]), p["b_m"],
                                           design=(p["D1_m"], p["D2_m"])))
    if Zh_max is None and model.family == "cho_park":
        Zh_min, Zh_max, Ze_max = CHO_ZH_MIN, CHO_ZH_MAX, Ze_max or CHO_ZE_MAX
    if Zh_max is not None:
        paths.append(plot_cho_fstar(models, out / "fstar.png", Zh_min or Impedance(), Zh_max,
                                    Ze_max or "rigid", w))
    if operator is None and model.family == "yokokohji":
        operator = YOKOKOHJI_OPERATOR
    if operator is not None:
        paths.append(plot_maneuverability(models, out / "maneuverability.png", operator,
                                          loads or {"free": "free", "rigid": "rigid"}))
    if model.family == "delgado_4c":
        cases = [(h_max, d)] if h_max is not None and d is not None else []
        cases = list(dict.fromkeys([*cases, (0.5, 0.45), (0.5, 0.1), (0.05, 0.45)]))
        paths.append(plot_delgado_mu(model, out / "delgado_mu.png", cases))
        p = model.params
        if gamma_map_size > 0 and "gamma" in p:
            hs = np.linspace(0.05, 1.0, gamma_map_size)
            ds = np.linspace(0.0, 0.9, gamma_map_size)
            gm = delgado_gamma_min_map(hs, ds, K=p["C_m"], M_m=p["M_m"], B_m=p["B_m"],
                                       M_s=p["M_s"], B_s=p["B_s"], K_prime=p["C5"])
            paths.append(plot_delgado_gamma_map(out / "delgado_gamma_min.png", hs, ds, gm))
    return paths


def write_scenario_figures(scenario: object, out_dir: str | Path, **kw: object) -> list[Path]:
    """:func:`write_figures` for the model of a loaded scenario (see ``analyze_scenario``).

    Only the arguments :func:`write_figures` takes are passed on (operator, delay bounds);
    ``kw`` overrides them.
    """
    from teleop_sim.engine.linear_model import model_from_scenario

    model, extra = model_from_scenario(scenario)
    args: dict[str, object] = {k: extra[k] for k in ("operator", "h_max", "d") if k in extra}
    if "environment" in extra:
        args["loads"] = {"scenario": extra["environment"], "free": "free", "rigid": "rigid"}
    args.update(kw)
    return write_figures(model, out_dir, **args)  # type: ignore[arg-type]
