"""Delgado, Barreiro, Falcón & Díaz-Cacho: (γ-)four-channel control under time-varying delay.

Plants ``P_m X_m = F_m``, ``P_s X_s = F_s`` with ``P = M s² + B s`` (eqs. 1, 24), positions and
*plant* forces exchanged (y = (x, f), eq. A2), controllers (eqs. 5-6)::

    f_mc = C_m x_m + C_2 f_sd + C_4 x_sd − C_6 f_h,     f_m = f_h − f_mc
    f_sc = −C_s x_s + C_3 f_md + C_1 x_md + C_5 f_e,    f_s = f_e + f_sc

(``f_e`` is the force the environment applies to the slave, so it enters with + here, unlike the
``f_s`` of Imaida/Yokokohji.) Zero-delay characteristic polynomial (eq. 11)::

    Δ_Λ = (P_m + C_m)(P_s + C_s) + (C_1 + C_3 P_m)(C_4 + C_2 P_s)

Robust stability under delays 0 <= τ(t) <= h_max, |τ̇| <= d < 1 (eqs. 2-3, Theorem 1):
``Γ = max_ω ρ(φ(jω) (I + G(jω))⁻¹ G(jω)) < 1`` with G = D Π⁻¹ C (eqs. 17-18) and the
Kao–Rantzer multiplier φ (eq. 19). The controllers C_i here are real constants (the paper's
schemes, Table 1 and eq. 25, all are); M, B in the paper's machine units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from teleop_sim.core.analysis import _validate as v
from teleop_sim.core.analysis.model import LinearTeleoperator
from teleop_sim.core.errors import ConfigError

SCHEMES: tuple[str, ...] = ("PE", "FP", "PF", "3C-i", "3C-ii", "gamma-4C")
_GAINS = ("C1", "C2", "C3", "C4", "C5", "C6", "C_m", "C_s")


def delgado_scheme_gains(
    scheme: str, *, K: float, gamma: float | None = None, K_prime: float = 0.0
) -> dict[str, float]:
    """Controller constants of Table 1 / eq. (25) for ``scheme`` in :data:`SCHEMES`.

    ``K`` = C_m = C_s > 0 (local position gain), ``gamma`` > 1 (γ-4C only), ``K_prime`` = C_5 =
    C_6 = K' (force feed-through; 0 in Table 1).
    """
    v.one_of("scheme", scheme, SCHEMES)
    k = v.positive("K", K)
    kp = v.real("K_prime", K_prime)
    table = {
        "PE": (k, 0.0, 0.0, -k),
        "FP": (0.0, 0.0, 1.0, -k),
        "PF": (k, -1.0, 0.0, 0.0),
        "3C-i": (k, -1.0, 0.0, -k),
        "3C-ii": (k, 0.0, 1.0, -k),
    }
    if scheme == "gamma-4C":
        if gamma is None:
            raise ConfigError("scheme 'gamma-4C' needs gamma (> 1, eq. 25)")
        g = v.real("gamma", gamma)
        if g <= 1.0:
            raise ConfigError(
                f"gamma = {g:g}; expected gamma > 1 (γ = 1 is the ideal-transparency limit where "
                "Δ_Λ = (P+K)²(1 − 1/γ) vanishes and the loop is ill-posed, Remark 3)"
            )
        c1, c2, c3, c4 = k, -1.0 / g, 1.0, -k / g
    else:
        if gamma is not None:
            raise ConfigError(f"gamma is a parameter of 'gamma-4C' only, not of '{scheme}'")
        c1, c2, c3, c4 = table[scheme]
    return {"C1": c1, "C2": c2, "C3": c3, "C4": c4, "C5": kp, "C6": kp, "C_m": k, "C_s": k}


def delgado_4c(
    *,
    C1: float, C2: float, C3: float, C4: float, C_m: float, C_s: float,
    M_m: float, B_m: float, M_s: float | None = None, B_s: float | None = None,
    C5: float = 0.0, C6: float = 0.0, T1: float = 0.0, T2: float = 0.0,
    gamma: float | None = None, scheme: str = "", label: str = "",
    kv: dict[str, float] | None = None, exchange: str = "plant",
) -> LinearTeleoperator:
    """Two-port of the generic 4C scheme (eqs. 5-6) with constant delays T1 (m → s), T2 (s → m).

    Parameters (keyword only; the TOML keys): C1..C6, C_m, C_s the controller constants of eqs.
    (5)-(6); M_m, B_m, M_s, B_s the plants P = M s² + B s (slave defaults to the master); T1,
    T2 [s]; ``gamma`` and ``scheme`` are only recorded (for :func:`delgado_gamma_min`).
    ``kv`` gives the position controllers a velocity part, C(s) = C + kv·s, for any of C1, C4,
    C_m, C_s (the family's PD controllers); ``exchange = "external"`` sends the measured
    external forces instead of the plant forces (Appendix B).

    Kernel (variables [I1, I2, V1, V2] = [s x_m, −s x_s, f_h, −f_e])::

        plant:    (P_m + C_m) X_m + (C_4 + C_2 P_s) e^{−sT2} X_s = (1 + C_6) F_h
                  (P_s + C_s) X_s − (C_1 + C_3 P_m) e^{−sT1} X_m = (1 + C_5) F_e
        external: (P_m + C_m) X_m + C_4 e^{−sT2} X_s = (1 + C_6) F_h − C_2 e^{−sT2} F_e
                  (P_s + C_s) X_s − C_1 e^{−sT1} X_m = (1 + C_5) F_e + C_3 e^{−sT1} F_h
    """
    g = {n: v.real(n, x) for n, x in zip(_GAINS, (C1, C2, C3, C4, C5, C6, C_m, C_s), strict=True)}
    mm, bm = v.positive("M_m", M_m), v.nonneg("B_m", B_m)
    ms = mm if M_s is None else v.positive("M_s", M_s)
    bs = bm if B_s is None else v.nonneg("B_s", B_s)
    t1, t2 = v.nonneg("T1", T1, "s"), v.nonneg("T2", T2, "s")
    params = dict(g, M_m=mm, B_m=bm, M_s=ms, B_s=bs, T1=t1, T2=t2)
    if gamma is not None:
        params["gamma"] = v.real("gamma", gamma)

    velocity = {n: v.real(f"kv.{n}", x) for n, x in (kv or {}).items()}
    unknown = sorted(set(velocity) - {"C1", "C4", "C_m", "C_s"})
    if unknown:
        raise ConfigError(f"kv: found {unknown}; expected velocity parts of C1, C4, C_m, C_s")
    if exchange not in ("plant", "external"):
        raise ConfigError(f"exchange = {exchange!r}; expected 'plant' or 'external'")
    params.update({f"{n}_kv": x for n, x in velocity.items()})

    def c(name: str, s: np.ndarray) -> np.ndarray | float:
        return g[name] + velocity[name] * s if name in velocity else g[name]

    def kernel(s: np.ndarray) -> np.ndarray:
        pm, ps = mm * s**2 + bm * s, ms * s**2 + bs * s
        e1, e2 = np.exp(-s * t1), np.exp(-s * t2)
        ker = np.zeros((s.size, 2, 4), dtype=complex)
        ker[:, 0, 0] = (pm + c("C_m", s)) / s
        ker[:, 0, 2] = -(1.0 + g["C6"])
        ker[:, 1, 1] = -(ps + c("C_s", s)) / s
        ker[:, 1, 3] = 1.0 + g["C5"]
        if exchange == "plant":
            ker[:, 0, 1] = -(c("C4", s) + g["C2"] * ps) * e2 / s
            ker[:, 1, 0] = -(c("C1", s) + g["C3"] * pm) * e1 / s
        else:  # Appendix B: the received force is the other side's measured external force
            ker[:, 0, 1] = -c("C4", s) * e2 / s
            ker[:, 0, 3] = -g["C2"] * e2
            ker[:, 1, 0] = -c("C1", s) * e1 / s
            ker[:, 1, 2] = -g["C3"] * e1
        return ker

    name = scheme or "4C"
    return LinearTeleoperator(
        family="delgado_4c", params=params, kernel_fn=kernel, T1=t1, T2=t2,
        hybrid_poles_ok=None,
        hybrid_poles_note="not decided (Delgado's criterion is the μ-test, not Llewellyn's)",
        label=label or (f"{name} (γ={gamma:g})" if gamma is not None else name),
        extra={"scheme": scheme, "exchange": exchange},
    )


def delgado_scheme(
    scheme: str, *, K: float, M_m: float, B_m: float, M_s: float | None = None,
    B_s: float | None = None, gamma: float | None = None, K_prime: float = 0.0,
    T1: float = 0.0, T2: float = 0.0, label: str = "",
) -> LinearTeleoperator:
    """:func:`delgado_4c` with the constants of a named scheme (Table 1, eq. 25)."""
    gains = delgado_scheme_gains(scheme, K=K, gamma=gamma, K_prime=K_prime)
    return delgado_4c(**gains, M_m=M_m, B_m=B_m, M_s=M_s, B_s=B_s, T1=T1, T2=T2,
                      gamma=gamma, scheme=scheme, label=label)


def _require(model: LinearTeleoperator) -> dict[str, float]:
    if model.family != "delgado_4c":
        raise ConfigError(f"expected a delgado_4c model, got family '{model.family}'")
    return dict(model.params)


def delgado_characteristic_polynomial(model: LinearTeleoperator) -> np.ndarray:
    """Δ_Λ(s) of eq. (11) (eq. B5 for the external exchange), coefficients in *ascending*
    powers of s (length 5); valid with the velocity parts ``kv`` too (every C is then of
    degree <= 1 in s)."""
    p = _require(model)
    pm = np.array([0.0, p["B_m"], p["M_m"]])
    ps = np.array([0.0, p["B_s"], p["M_s"]])
    P = np.polynomial.polynomial

    def c(name: str) -> list[float]:
        return [p[name], p.get(f"{name}_kv", 0.0)]

    a = P.polymul(P.polyadd(pm, c("C_m")), P.polyadd(ps, c("C_s")))
    if model.extra.get("exchange", "plant") == "plant":
        b = P.polymul(P.polyadd(c("C1"), p["C3"] * pm), P.polyadd(c("C4"), p["C2"] * ps))
    else:
        b = P.polymul(c("C1"), c("C4"))
    out = np.zeros(5)
    c = P.polyadd(a, b)
    out[: c.size] = c
    return out


def delgado_poles(model: LinearTeleoperator) -> np.ndarray:
    """Zero-delay closed-loop poles: roots of Δ_Λ (eq. 11), sorted by (real, imag) [1/s].

    Raises ConfigError when the s⁴ coefficient M_m M_s (1 + C_2 C_3) vanishes: the loop is then
    ill-posed (Remark 3, γ = 1), not merely of lower order.
    """
    c = delgado_characteristic_polynomial(model)
    if abs(c[4]) <= 1e-12 * np.max(np.abs(c)):
        raise ConfigError(
            "Δ_Λ loses its s⁴ term (1 + C2·C3 = 0): the 4C loop is ill-posed (Delgado Remark 3)"
        )
    roots = np.roots(c[::-1])
    return roots[np.lexsort((roots.imag, roots.real))]


def delgado_G(model: LinearTeleoperator, w: np.ndarray) -> np.ndarray:
    """G(jω) = D Π⁻¹ C of eqs. (17)-(18), ``(N, 4, 4)``; signals ordered (x_m, f_m, x_s, f_s)."""
    p = _require(model)
    s = 1j * v.grid(w)
    pm, ps = p["M_m"] * s**2 + p["B_m"] * s, p["M_s"] * s**2 + p["B_s"] * s
    am, as_ = 1.0 / (pm + p["C_m"]), 1.0 / (ps + p["C_s"])
    G = np.zeros((s.size, 4, 4), dtype=complex)
    G[:, 0, 2], G[:, 0, 3] = am * p["C4"], am * p["C2"]
    G[:, 1, 2], G[:, 1, 3] = pm * am * p["C4"], pm * am * p["C2"]
    G[:, 2, 0], G[:, 2, 1] = -as_ * p["C1"], -as_ * p["C3"]
    G[:, 3, 0], G[:, 3, 1] = -ps * as_ * p["C1"], -ps * as_ * p["C3"]
    return G


def kao_rantzer_phi(w: np.ndarray, h_max: float, d: float, c: float) -> np.ndarray:
    """Multiplier φ(jω) of eq. (19), ``(N,)`` complex:

        φ(s) = k (h² s² + c h s) / (h² s² + a h s + k c),  k = 1 + 1/sqrt(1 − d),  a = sqrt(2 k c)

    It bounds the gain of (delay − identity): ≈ h ω at low ω, → k at high ω.
    """
    wg = v.grid(w)
    h = v.nonneg("h_max", h_max, "s")
    dd = v.in_range("d", d, 0.0, 1.0)
    cc = v.positive("c", c)
    k = 1.0 + 1.0 / math.sqrt(1.0 - dd)
    a = math.sqrt(2.0 * k * cc)
    s = 1j * wg
    return k * (h * h * s * s + cc * h * s) / (h * h * s * s + a * h * s + k * cc)


def closed_loop_spectral_radius(model: LinearTeleoperator, w: np.ndarray) -> np.ndarray:
    """ρ((I + G)⁻¹ G)(jω), ``(N,)``; inf where I + G is singular.

    Uses the spectral mapping λ ↦ λ/(1 + λ) on the eigenvalues of G (same eigenvectors), which
    avoids one 4×4 solve per frequency.
    """
    lam = np.linalg.eigvals(delgado_G(model, w))
    with np.errstate(divide="ignore", invalid="ignore"):
        mapped = np.abs(lam / (1.0 + lam))
    mapped[~np.isfinite(mapped)] = np.inf
    return np.max(mapped, axis=1)


@dataclass(frozen=True)
class MuResult:
    """Outcome of the μ-test (Theorem 1) for one (h_max, d).

    ``w`` [rad/s] grid; ``rho`` = ρ((I+G)⁻¹G); ``bound`` = |φ| ρ, the upper bound on μ of Fig. 13;
    ``Gamma`` = max of ``bound`` at the optimised ``c``; ``passes`` = nominally stable and Γ < 1.
    ``c_at_limit``: the optimum sits at the lower end of the c search (the infimum is the
    limit c → 0, where φ → k, the constant bound on the delay operator).
    """

    w: np.ndarray
    rho: np.ndarray
    bound: np.ndarray
    Gamma: float
    c: float
    c_at_limit: bool
    nominal_stable: bool
    passes: bool


def _mu_grid(h_max: float, n: int) -> np.ndarray:
    # φ changes near h ω ~ sqrt(k c) and h ω ~ k; the plants near sqrt(K/M) ~ 10 rad/s and B/M.
    lo = min(1e-3, 1e-4 / h_max) if h_max > 0 else 1e-3
    hi = max(1e5, 1e4 / h_max) if h_max > 0 else 1e5
    return np.geomspace(lo, hi, n)


_C_LO, _C_HI = 1e-6, 1e6


def _optimise_c(w: np.ndarray, rho: np.ndarray, h: float, d: float) -> tuple[float, float]:
    """min over c of max_ω |φ_c(jω)| ρ(ω): log-grid of 49 values, then golden section."""

    def gamma(log_c: float) -> float:
        return float(np.max(np.abs(kao_rantzer_phi(w, h, d, math.exp(log_c))) * rho))

    grid = np.linspace(math.log(_C_LO), math.log(_C_HI), 49)
    vals = np.array([gamma(x) for x in grid])
    i = int(np.argmin(vals))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    gr = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    for _ in range(40):
        c1, c2 = b - gr * (b - a), a + gr * (b - a)
        if gamma(c1) < gamma(c2):
            b = c2
        else:
            a = c1
    x = (a + b) / 2.0
    best = min(gamma(x), float(vals[i]))
    return best, math.exp(x if gamma(x) <= vals[i] else grid[i])


def delgado_mu_test(
    model: LinearTeleoperator, h_max: float, d: float, *, c: float | None = None,
    w: np.ndarray | None = None, n: int = 3000,
) -> MuResult:
    """Robust stability test of Theorem 1 (eqs. 19-21) for delay bounds h_max [s], d [-].

    ``c``: fix the multiplier constant; None optimises it (Γ is a max over ω of |φ_c| ρ, so the
    ρ curve is computed once and only |φ_c| is re-evaluated). ``w``: frequency grid (default
    ``n`` log points covering the multiplier and the plants, see ``_mu_grid``).
    """
    h = v.nonneg("h_max", h_max, "s")
    dd = v.in_range("d", d, 0.0, 1.0)
    wg = _mu_grid(h, n) if w is None else v.grid(w)
    poles = delgado_poles(model)
    nominal = bool(np.all(poles.real < -1e-9 * max(1.0, float(np.max(np.abs(poles))))))
    rho = closed_loop_spectral_radius(model, wg)
    if h == 0.0:
        # φ ≡ 0 without delay: the test reduces to nominal stability.
        return MuResult(wg, rho, np.zeros_like(rho), 0.0, math.nan, False, nominal, nominal)
    if not np.all(np.isfinite(rho)):
        cc = 1.0 if c is None else v.positive("c", c)
        return MuResult(wg, rho, np.full_like(rho, np.inf), math.inf, cc, False, nominal, False)
    if c is None:
        gam, cc = _optimise_c(wg, rho, h, dd)
    else:
        cc = v.positive("c", c)
        gam = float(np.max(np.abs(kao_rantzer_phi(wg, h, dd, cc)) * rho))
    bound = np.abs(kao_rantzer_phi(wg, h, dd, cc)) * rho
    return MuResult(
        w=wg, rho=rho, bound=bound, Gamma=gam, c=cc,
        c_at_limit=c is None and cc <= _C_LO * 1.01,
        nominal_stable=nominal, passes=nominal and gam < 1.0,
    )


def delgado_gamma_min(
    h_max: float, d: float, *, K: float, M_m: float, B_m: float, M_s: float | None = None,
    B_s: float | None = None, K_prime: float = 0.0, gamma_max: float = 1e6, rtol: float = 1e-3,
    n: int = 1500,
) -> float:
    """Smallest γ > 1 for which the γ-4C scheme passes the μ-test (Fig. 14), to ``rtol``.

    Bisection on log(γ − 1), which assumes Γ decreases with γ (true for identical plants, where
    ρ((I+G)⁻¹G) = 1/(√γ − 1) at every ω, so Γ = k/(√γ − 1) and γ_min = (1 + k)², independent
    of h_max). Returns inf if even ``gamma_max`` fails.
    """
    def passes(g: float) -> bool:
        model = delgado_scheme("gamma-4C", K=K, M_m=M_m, B_m=B_m, M_s=M_s, B_s=B_s, gamma=g,
                               K_prime=K_prime)
        return delgado_mu_test(model, h_max, d, n=n).passes

    v.nonneg("h_max", h_max, "s")
    v.in_range("d", d, 0.0, 1.0)
    if not passes(gamma_max):
        return math.inf
    lo, hi = math.log(1e-9), math.log(gamma_max - 1.0)
    if passes(1.0 + math.exp(lo)):
        return 1.0 + math.exp(lo)
    while (math.exp(hi) - math.exp(lo)) > rtol * (1.0 + math.exp(hi)):
        mid = 0.5 * (lo + hi)
        if passes(1.0 + math.exp(mid)):
            hi = mid
        else:
            lo = mid
    return 1.0 + math.exp(hi)


def delgado_gamma_min_map(
    h_values: np.ndarray, d_values: np.ndarray, **kw: float
) -> np.ndarray:
    """γ_min over a grid, ``(len(d_values), len(h_values))`` (rows d, columns h_max), Fig. 14.

    ``kw``: as :func:`delgado_gamma_min` (K, M_m, B_m, ...).
    """
    hs = np.atleast_1d(np.asarray(h_values, dtype=float))
    ds = np.atleast_1d(np.asarray(d_values, dtype=float))
    if hs.size == 0 or ds.size == 0:
        raise ConfigError("h_values and d_values must each hold at least one value")
    out = np.empty((ds.size, hs.size))
    for i, d in enumerate(ds):
        for j, h in enumerate(hs):
            out[i, j] = delgado_gamma_min(float(h), float(d), **kw)  # type: ignore[arg-type]
    return out
