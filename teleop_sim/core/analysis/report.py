"""One call running every test that applies to a model: the function behind ``teleop-sim analyze``.

:func:`analyze_linear` returns a JSON-ready dict (floats, bools, lists; complex poles as
``[re, im]``). Keys that do not apply to a family, or that lack their inputs, are omitted:

===================  ==========================================================================
key                  meaning
===================  ==========================================================================
family, label        the model's family and legend label; ``params`` its resolved parameters
h11_dc               |h11(ω → 0)| (Imaida Table 2; omitted where h11 diverges at DC)
h_limits             Imaida Table 2 ω → 0 limits (``imaida_pd``)
min_D1               smallest D1 satisfying Imaida (22)-(24) for the model's K, T, D2, b
                     (symmetric gains; T = (T1 + T2)/2, ``min_D1_T``); ``min_D1_note`` says
                     how it was evaluated or why not
imaida_24_satisfied  the model's D1 >= min_D1
llewellyn_*          ``_stable``, ``_min_eta``, ``_worst_w`` [rad/s], ``_representation``,
                     ``_poles_ok`` (None: not decided)
passive, sigma_max   max singular value of S (Yokokohji 51) and where (``sigma_max_w``)
fstar_*              Cho & Park (12): ``_max``, ``_argmax_w`` [rad/s], ``_satisfied``,
                     ``_violated_w`` [lo, hi] rad/s
poles                Delgado (11) zero-delay closed-loop poles, ``nominally_stable``
mu_bound             Delgado Γ (20) for (h_max, d), with ``mu_passes``, ``mu_c``
gamma_min            Delgado smallest γ passing the μ-test for (h_max, d) (γ-4C models)
Jp, Jf               Yokokohji (42)-(43) for the given operator and environment; also
                     ``Jp_free``, ``Jf_free``, ``Jp_rigid``, ``Jf_rigid`` (Z_L = 0, ∞)
closed_loop_stable   roots of Yokokohji (48) for those terminations (``yokokohji``, no delay),
                     with ``closed_loop_max_real`` [1/s]
ill_posed            Delgado: Δ_Λ lost its s⁴ term (γ = 1); no poles or μ-test then
thresholds           {key: the condition its verdict is decided by} for the keys present
===================  ==========================================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from teleop_sim.core.analysis import _validate as v
from teleop_sim.core.analysis.delgado import delgado_gamma_min, delgado_mu_test, delgado_poles
from teleop_sim.core.analysis.imaida import imaida_h11_dc, imaida_hybrid_limits, imaida_min_D1_model
from teleop_sim.core.analysis.maneuverability import (
    T_LAG_DEFAULT,
    W_MAX_DEFAULT,
    Load,
    maneuverability_indices,
)
from teleop_sim.core.analysis.model import LinearTeleoperator
from teleop_sim.core.analysis.stability import Termination, fstar, is_passive, llewellyn_model
from teleop_sim.core.analysis.twoport import Impedance, frequency_grid
from teleop_sim.core.analysis.yokokohji import yokokohji_characteristic_polynomial
from teleop_sim.core.errors import ConfigError

# Cho & Park Sec. 5: the bounds their design procedure is run with (defaults for that family).
CHO_ZH_MAX = Impedance(0.0, 6.75, 22.5)
CHO_ZH_MIN = CHO_ZH_MAX.scaled(0.1)
CHO_ZE_MAX = Impedance(0.0, 0.0, 1e6)
# Yokokohji Sec. IV-B operator (m_op, b_op, c_op) = (2 kg, 2 N·s/m, 10 N/m).
YOKOKOHJI_OPERATOR = Impedance(2.0, 2.0, 10.0)


def default_grid(model: LinearTeleoperator, w_min: float = 1e-3, w_max: float = 1e3) -> np.ndarray:
    """2000 log points on [w_min, w_max] rad/s, densified for the model's round-trip delay."""
    return frequency_grid(w_min, w_max, 2000, delay=model.round_trip)


def analyze_linear(
    model: LinearTeleoperator,
    *,
    w: np.ndarray | None = None,
    operator: Impedance | None = None,
    environment: Load | None = None,
    Zh_min: Impedance | None = None,
    Zh_max: Impedance | None = None,
    Ze_max: Termination | None = None,
    h_max: float | None = None,
    d: float | None = None,
    gamma_min: bool = True,
    w_max_J: float = W_MAX_DEFAULT,
    T_J: float = T_LAG_DEFAULT,
) -> dict[str, Any]:
    """Every applicable verdict and margin for ``model`` (see the module docstring for keys).

    ``operator`` (Z_G) and ``environment`` (Z_L, an Impedance, "free" or "rigid") feed J_p, J_f;
    ``yokokohji`` models default to the Sec. IV-B operator. ``Zh_min``, ``Zh_max``, ``Ze_max``
    feed f*; ``cho_park`` models default to Cho & Park's Sec. 5 bounds. ``h_max`` [s] and ``d``
    feed Delgado's μ-test and γ_min. ``w``: grid for Llewellyn, passivity and f*.
    """
    if not isinstance(model, LinearTeleoperator):
        raise ConfigError(f"expected a LinearTeleoperator, got {type(model).__name__}")
    grid = default_grid(model) if w is None else v.grid(w)
    tp = model.two_port(grid)
    out: dict[str, Any] = {
        "family": model.family,
        "label": model.label,
        "params": {k: float(x) for k, x in model.params.items()},
        "T1": model.T1,
        "T2": model.T2,
    }
    _h11_dc(model, out)
    if model.family == "imaida_pd":
        d1, t_used, note = imaida_min_D1_model(model)
        out["min_D1_note"] = note
        if d1 is not None:
            out["min_D1"], out["min_D1_T"] = d1, t_used
            out["imaida_24_satisfied"] = bool(model.params["D1_m"] >= d1)
    try:
        ll = llewellyn_model(model, grid)
        out.update(
            llewellyn_stable=ll.stable, llewellyn_min_eta=ll.min_eta,
            llewellyn_worst_w=ll.worst_w, llewellyn_representation=ll.representation,
            llewellyn_poles_ok=ll.poles_ok,
        )
    except ConfigError:
        pass
    try:
        passive, smax, smax_w = is_passive(tp)
        out.update(passive=passive, sigma_max=smax, sigma_max_w=smax_w)
    except ConfigError:
        pass
    if model.family == "cho_park" and Zh_max is None:
        Zh_min, Zh_max = CHO_ZH_MIN, CHO_ZH_MAX
        Ze_max = CHO_ZE_MAX if Ze_max is None else Ze_max
    if Zh_max is not None:
        fs = fstar(tp, Zh_min if Zh_min is not None else Impedance(), Zh_max,
                   Ze_max if Ze_max is not None else "rigid")
        out.update(fstar_max=fs.max, fstar_argmax_w=fs.argmax_w, fstar_satisfied=fs.satisfied)
        if fs.violated_w is not None:
            out["fstar_violated_w"] = list(fs.violated_w)
    if model.family == "delgado_4c":
        _delgado(model, out, h_max, d, gamma_min)
    if operator is None and model.family == "yokokohji":
        operator = YOKOKOHJI_OPERATOR
    if operator is not None:
        _maneuverability(model, out, operator, environment, w_max_J, T_J)
    out["thresholds"] = {k: t for k, t in THRESHOLDS.items() if k in out}
    return json_ready(out)


THRESHOLDS = {
    "min_D1": "D1 >= min_D1",
    "llewellyn_min_eta": ">= 1 (with Re p11, Re p22 >= 0 at every ω)",
    "sigma_max": "<= 1",
    "fstar_max": "<= 0",
    "poles": "every Re p < 0",
    "mu_bound": "< 1",
    "gamma_min": "gamma >= gamma_min",
    "closed_loop_max_real": "< 0",
}
"""The condition each verdict key is decided by (``thresholds`` in the report)."""


def _h11_dc(model: LinearTeleoperator, out: dict[str, Any]) -> None:
    if model.family == "imaida_pd" and model.params["K_s"] > 0.0:
        out["h11_dc"] = abs(imaida_h11_dc(model))
        out["h_limits"] = imaida_hybrid_limits(model) if model.params["K_m"] > 0.0 else {}
        return
    # Generic probe: |h11| at two low frequencies a decade apart; a finite limit changes by far
    # less than a 1/ω divergence would (factor 10). Relative change < 1e-3 counts as converged
    # (the first-order term of a smooth h11 is ~ ω·(...) ≈ 1e-6 relative at ω = 1e-6 rad/s).
    probe = np.array([1e-6, 1e-5])
    try:
        h = model.two_port(probe).hybrid()[:, 0, 0]
    except ConfigError:
        return
    a, b = abs(h[0]), abs(h[1])
    if np.isfinite(a) and abs(a - b) <= 1e-3 * max(a, b, 1e-300):
        out["h11_dc"] = float(a)


def _delgado(model: LinearTeleoperator, out: dict[str, Any], h_max: float | None,
             d: float | None, want_gamma_min: bool) -> None:
    try:
        poles = delgado_poles(model)
    except ConfigError as exc:
        out["ill_posed"] = str(exc)
        return
    out["poles"] = [[float(p.real), float(p.imag)] for p in poles]
    scale = max(1.0, float(np.max(np.abs(poles))))
    out["nominally_stable"] = bool(np.all(poles.real < -1e-9 * scale))
    if h_max is None or d is None:
        return
    res = delgado_mu_test(model, h_max, d)
    out.update(mu_bound=res.Gamma, mu_passes=res.passes, mu_c=res.c, h_max=h_max, d=d)
    p = model.params
    if want_gamma_min and "gamma" in p:
        out["gamma_min"] = delgado_gamma_min(
            h_max, d, K=p["C_m"], M_m=p["M_m"], B_m=p["B_m"], M_s=p["M_s"], B_s=p["B_s"],
            K_prime=p["C5"],
        )


def _maneuverability(model: LinearTeleoperator, out: dict[str, Any], operator: Impedance,
                     environment: Load | None, w_max: float, T: float) -> None:
    loads: dict[str, Load] = {"free": "free", "rigid": "rigid"}
    env = "free" if environment is None else environment
    for name, load in {"": env, **loads}.items():
        jp, jf = maneuverability_indices(model, operator, load, w_max=w_max, T=T)
        suffix = f"_{name}" if name else ""
        out[f"Jp{suffix}"], out[f"Jf{suffix}"] = jp, jf
    if model.family == "yokokohji" and model.round_trip == 0.0:
        zl = env if isinstance(env, str) else (env.m, env.b, env.k)
        c = np.trim_zeros(
            yokokohji_characteristic_polynomial(model, (operator.m, operator.b, operator.k), zl),
            "b",
        )
        roots = np.roots(c[::-1]) if c.size > 1 else np.array([])
        out["closed_loop_max_real"] = float(roots.real.max()) if roots.size else -math.inf
        out["closed_loop_stable"] = bool(roots.size == 0 or roots.real.max() < 0.0)


def json_ready(obj: Any) -> Any:
    """Floats, bools, lists, dicts, str, None only; non-finite floats become None."""
    if isinstance(obj, Mapping):
        return {str(k): json_ready(x) for k, x in obj.items()}
    if isinstance(obj, list | tuple | np.ndarray):
        return [json_ready(x) for x in obj]
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | float | np.integer | np.floating):
        f = float(obj)
        return f if math.isfinite(f) else None
    return obj


def format_report(result: Mapping[str, Any]) -> str:
    """Human-readable summary of :func:`analyze_linear`'s dict: the delays used, then one
    verdict per line, each with the threshold it was decided against."""
    lines = [f"{result.get('label', '')} [{result.get('family', '')}]"]

    def verdict(ok: object) -> str:
        return "OK" if ok else ("not decided" if ok is None else "VIOLATED")

    delays = result.get("delays")
    if isinstance(delays, Mapping):
        for key, name in (("forward", "T1"), ("backward", "T2")):
            d = delays.get(key)
            if isinstance(d, Mapping):
                lines.append(f"  delay {name} ({key}, {d.get('kind')}) = {d.get('used'):.6g} s"
                             f": {d.get('note')}")
    elif "T1" in result:
        lines.append(f"  delays T1 = {result['T1']:g} s, T2 = {result['T2']:g} s (constant)")
    if "h11_dc" in result:
        lines.append(f"  |h11(ω→0)|            = {result['h11_dc']:.6g}  (ideal 0)")
    if "min_D1" in result:
        d1 = result.get("params", {}).get("D1_m")
        lines.append(f"  Imaida (24) min D1     = {result['min_D1']:.6g}  -> "
                     f"{verdict(result.get('imaida_24_satisfied'))} (needs D1 = {d1:g} >= "
                     f"{result['min_D1']:.6g}; {result.get('min_D1_note', '')})")
    elif "min_D1_note" in result:
        lines.append(f"  Imaida (24)            : {result['min_D1_note']}")
    if "llewellyn_stable" in result:
        poles = result.get("llewellyn_poles_ok")
        extra = "" if poles is not False else "; pole conditions (a)-(b) fail"
        if poles is None:
            extra = "; pole conditions (a)-(b) not decided"
        lines.append(f"  Llewellyn absolute     : {verdict(result['llewellyn_stable'])} "
                     f"(min η = {result['llewellyn_min_eta']:.6g} at "
                     f"{result['llewellyn_worst_w']:.4g} rad/s; needs η >= 1 and "
                     f"Re p11, Re p22 >= 0 at every ω{extra})")
    if "passive" in result:
        lines.append(f"  passivity (max σ(S))   : {verdict(result['passive'])} "
                     f"(σ = {result['sigma_max']:.6g} at {result['sigma_max_w']:.4g} rad/s; "
                     "needs σ <= 1)")
    if "fstar_max" in result:
        lines.append(f"  Cho & Park f* <= 0     : {verdict(result['fstar_satisfied'])} "
                     f"(max f* = {result['fstar_max']:.4g} at "
                     f"{result['fstar_argmax_w']:.4g} rad/s; needs f* <= 0 at every ω)")
    if "poles" in result:
        txt = ", ".join(f"{re:.4g}{im:+.4g}j" for re, im in result["poles"])
        lines.append(f"  zero-delay poles       : {txt} -> "
                     f"{verdict(result.get('nominally_stable'))} (needs every Re p < 0)")
    if "mu_bound" in result:
        lines.append(f"  μ-test Γ < 1           : {verdict(result['mu_passes'])} "
                     f"(Γ = {result['mu_bound']:.4g}, needs Γ < 1; h_max = {result['h_max']:g} s,"
                     f" d = {result['d']:g})")
    if "gamma_min" in result:
        gamma = result.get("params", {}).get("gamma")
        have = f"; the scenario's γ = {gamma:g}" if isinstance(gamma, (int, float)) else ""
        lines.append(f"  γ_min                  = {result['gamma_min']:.6g} (the μ-test passes "
                     f"for γ >= γ_min{have})")
    if "Jp" in result:
        lines.append(f"  J_p, J_f               = {result['Jp']:.4g}, {result['Jf']:.4g} "
                     f"(free {result['Jp_free']:.4g}, {result['Jf_free']:.4g}; rigid "
                     f"{result['Jp_rigid']:.4g}, {result['Jf_rigid']:.4g}; ideal 0)")
    if "closed_loop_stable" in result:
        lines.append(f"  closed loop (eq. 48)   : {verdict(result['closed_loop_stable'])} "
                     f"(max Re root = {result['closed_loop_max_real']:.4g} 1/s; needs < 0)")
    return "\n".join(lines)
