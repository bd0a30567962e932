"""Imaida & Senda: PD bilateral control with grounded (D1) and relative (D2) damping.

Control laws (their eqs. 19-20; Type A = eqs. 10-11 is the case D2 = 0)::

    τ_m = −K_m (x_m − x_s(t−T2)) − D2_m (ẋ_m − ẋ_s(t−T2)) − D1_m ẋ_m
    τ_s =  K_s (x_m(t−T1) − x_s) + D2_s (ẋ_m(t−T1) − ẋ_s) − D1_s ẋ_s

on the plants m_m ẍ_m + b_m ẋ_m = τ_m + f_m and m_s ẍ_s + b_s ẋ_s = τ_s − f_s (eqs. 1-2), give
the impedance matrix (eq. 21; eq. 12 for D2 = 0)::

    z11 = m_m s + b_m + D1_m + D2_m + K_m/s        z12 = (K_m/s + D2_m) e^{−sT2}
    z21 = (K_s/s + D2_s) e^{−sT1}                  z22 = m_s s + b_s + D1_s + D2_s + K_s/s

Units: translational rig N/m, N·s/m, kg, m/s (rotational: N·m/rad, N·m·s/rad, kg·m²).
Stability (Llewellyn): (13)-(18) for Type A, (22)-(24) for the symmetric Type B.
"""

from __future__ import annotations

import math

import numpy as np

from teleop_sim.core.analysis import _validate as v
from teleop_sim.core.analysis.model import LinearTeleoperator, hurwitz, impedance_kernel
from teleop_sim.core.errors import ConfigError


def _side(name: str, sym: float | None, m: float | None, s: float | None,
          default: float | None) -> tuple[float, float]:
    """Resolve a symmetric parameter (``K``) against its per-side pair (``K_m``, ``K_s``)."""
    if sym is not None:
        if m is not None or s is not None:
            raise ConfigError(
                f"give either {name} (both sides) or {name}_m/{name}_s, not both "
                f"(found {name}={sym!r}, {name}_m={m!r}, {name}_s={s!r})"
            )
        val = v.real(name, sym)
        return val, val
    if m is None and s is None:
        if default is None:
            raise ConfigError(f"missing {name}: give {name} or both {name}_m and {name}_s")
        return default, default
    if m is None or s is None:
        raise ConfigError(
            f"{name}_m = {m!r}, {name}_s = {s!r}; give both per-side values or the symmetric "
            f"{name}"
        )
    return v.real(f"{name}_m", m), v.real(f"{name}_s", s)


def imaida_pd(
    *,
    m_m: float,
    m_s: float,
    b_m: float = 0.0,
    b_s: float = 0.0,
    K: float | None = None,
    K_m: float | None = None,
    K_s: float | None = None,
    D1: float | None = None,
    D1_m: float | None = None,
    D1_s: float | None = None,
    D2: float | None = None,
    D2_m: float | None = None,
    D2_s: float | None = None,
    T: float | None = None,
    T1: float | None = None,
    T2: float | None = None,
    n: float = 1.0,
    label: str = "",
) -> LinearTeleoperator:
    """Two-port of Imaida's PD teleoperator (eq. 21; Type A eq. 12 when D2 = 0).

    Parameters (keyword only; the TOML keys of the ``pd`` controller):
        m_m, m_s: master/slave mass [kg] (> 0).  b_m, b_s: viscous coefficients [N·s/m] (>= 0).
        K or K_m, K_s: position gains [N/m] (>= 0).
        D1 or D1_m, D1_s: grounded damping [N·s/m] (default 0).
        D2 or D2_m, D2_s: relative damping [N·s/m] (default 0 = Type A).
        T (both ways) or T1 (master → slave), T2 (slave → master): delays [s] (>= 0, default 0).
        n: position scale of Appendix A (ideal x_s = x_m/n; default 1): the master servoes to
            n·x_s, the slave to x_m/n, so z12 gains a factor n and z21 a factor 1/n. With
            K_m = (k/n) K_s (eq. 38) this is their eq. (39). The force scale k enters only
            through such per-side gains.
    """
    mm, ms = v.positive("m_m", m_m, "kg"), v.positive("m_s", m_s, "kg")
    bm, bs = v.nonneg("b_m", b_m, "N·s/m"), v.nonneg("b_s", b_s, "N·s/m")
    Km, Ks = _side("K", K, K_m, K_s, None)
    for name, val in (("K_m", Km), ("K_s", Ks)):
        v.nonneg(name, val, "N/m")
    D1m, D1s = _side("D1", D1, D1_m, D1_s, 0.0)
    D2m, D2s = _side("D2", D2, D2_m, D2_s, 0.0)
    nn = v.positive("n", n)
    if T is not None:
        if T1 is not None or T2 is not None:
            raise ConfigError("give either T (both directions) or T1/T2, not both")
        t1 = t2 = v.nonneg("T", T, "s")
    else:
        t1 = v.nonneg("T1", 0.0 if T1 is None else T1, "s")
        t2 = v.nonneg("T2", 0.0 if T2 is None else T2, "s")
    params = {
        "m_m": mm, "m_s": ms, "b_m": bm, "b_s": bs, "K_m": Km, "K_s": Ks,
        "D1_m": D1m, "D1_s": D1s, "D2_m": D2m, "D2_s": D2s, "T1": t1, "T2": t2, "n": nn,
    }

    def kernel(s: np.ndarray) -> np.ndarray:
        Z = np.empty((s.size, 2, 2), dtype=complex)
        Z[:, 0, 0] = mm * s + bm + D1m + D2m + Km / s
        Z[:, 0, 1] = nn * (Km / s + D2m) * np.exp(-s * t2)
        Z[:, 1, 0] = (Ks / s + D2s) * np.exp(-s * t1) / nn
        Z[:, 1, 1] = ms * s + bs + D1s + D2s + Ks / s
        return impedance_kernel(Z)

    # h11 and h22 = 1/z22 have their poles at the zeros of s·z22 = m_s s² + (b_s+D1_s+D2_s) s
    # + K_s (the s = 0 pole of z11 cancels in h11, whose DC value is finite, Table 2).
    c_s = bs + D1s + D2s
    ok = hurwitz(np.array([Ks, c_s, ms])) if Ks > 0 else c_s > 0
    note = (
        f"zeros of m_s s^2 + (b_s+D1_s+D2_s) s + K_s = {ms:g} s^2 + {c_s:g} s + {Ks:g} "
        + ("in the open left half-plane" if ok else "not all in the open left half-plane")
    )
    kind = "B" if (D2m != 0.0 or D2s != 0.0) else "A"
    return LinearTeleoperator(
        family="imaida_pd", params=params, kernel_fn=kernel, T1=t1, T2=t2,
        hybrid_poles_ok=bool(ok), hybrid_poles_note=note,
        label=label or f"PD Type {kind} (K={Km:g}, D1={D1m:g}, D2={D2m:g})",
    )


def imaida_is_symmetric(model: LinearTeleoperator) -> bool:
    """True if K_m = K_s, D1_m = D1_s, D2_m = D2_s, b_m = b_s, T1 = T2, n = 1 (Imaida's (17),
    (22)-(24))."""
    p = model.params
    return (
        model.family == "imaida_pd" and p["n"] == 1.0
        and p["K_m"] == p["K_s"] and p["D1_m"] == p["D1_s"] and p["D2_m"] == p["D2_s"]
        and p["b_m"] == p["b_s"] and p["T1"] == p["T2"]
    )


def imaida_gains_symmetric(model: LinearTeleoperator) -> bool:
    """K_m = K_s, D1_m = D1_s, D2_m = D2_s, b_m = b_s, n = 1 (the delays may differ)."""
    p = model.params
    return (
        model.family == "imaida_pd" and p["n"] == 1.0
        and p["K_m"] == p["K_s"] and p["D1_m"] == p["D1_s"] and p["D2_m"] == p["D2_s"]
        and p["b_m"] == p["b_s"]
    )


def imaida_min_D1_model(model: LinearTeleoperator) -> tuple[float | None, float | None, str]:
    """(D1_min, the T it was evaluated at, a note) for an ``imaida_pd`` model.

    (22)-(24) are Llewellyn's conditions for symmetric gains and T1 = T2 = T. With symmetric
    gains and T1 ≠ T2 they still apply with T = (T1 + T2)/2: at s = jω, Re z11 = Re z22 =
    b + D1 + D2 does not involve the delays, and z12 z21 = (K/s + D2)² e^{−s(T1+T2)}, |z12| =
    |z21|, so Llewellyn's η depends on the delays only through T1 + T2; writing
    w = (D2 − jK/ω) e^{−jωT}, T = (T1+T2)/2, the third condition 2(Re z11)² − Re(w²) ≥ |w|²
    is Re z11 ≥ |Re w| = |D2 cos ωT − (K/ω) sin ωT|, i.e. (24). With asymmetric gains there is
    no closed form: (None, None, the reason) — Llewellyn's η on the grid is the test then.
    """
    if model.family != "imaida_pd":
        return None, None, "min D1 is Imaida's (22)-(24), for the pd family only"
    if not imaida_gains_symmetric(model):
        return None, None, ("min D1 not computed: Imaida's (22)-(24) need symmetric gains "
                            "(K_m = K_s, D1_m = D1_s, D2_m = D2_s, b_m = b_s, n = 1); "
                            "Llewellyn's η below is the test for this model")
    p = model.params
    T = 0.5 * (p["T1"] + p["T2"])
    d1 = imaida_min_D1(p["K_m"], T, p["D2_m"], p["b_m"])
    if p["T1"] == p["T2"]:
        return d1, T, f"(22)+(24) at T = {T:g} s"
    return d1, T, (f"T1 = {p['T1']:g} s ≠ T2 = {p['T2']:g} s: (24) depends on the delays only "
                   f"through T1 + T2, so it is evaluated at T = (T1 + T2)/2 = {T:g} s")


def imaida_h11_dc(model: LinearTeleoperator) -> float:
    """h11(ω → 0) (real, phase 0), Imaida Table 2, derived from (27):

        h11(0) = D1_m + b_m + (K_m/K_s)(D1_s + b_s) + K_m (T1 + T2)

    Table 2 prints the first term as D1_m only; expanding (27) to first order in s also gives
    b_m (their tables use b = 0, so the two agree on the paper's numbers). D2 drops out, and
    so does the position scale n (z12 z21 does not depend on it).
    """
    p = model.params
    if p["K_s"] == 0.0:
        raise ConfigError("h11(ω→0) is finite only with K_s > 0 (it is z11 ~ K_m/s otherwise)")
    return (p["D1_m"] + p["b_m"] + p["K_m"] / p["K_s"] * (p["D1_s"] + p["b_s"])
            + p["K_m"] * (p["T1"] + p["T2"]))


def imaida_hybrid_limits(model: LinearTeleoperator) -> dict[str, float]:
    """ω → 0 limits of the H and G elements (Imaida Table 2), from (27)-(30) and (33).

    Keys: ``h11``, ``h12``, ``h21`` (values), ``h22_slope`` (|h22| ≈ slope·ω, phase +π/2),
    ``g11_slope``, ``g12``, ``g21``, ``g22`` — with the b terms that Table 2 omits restored
    (see :func:`imaida_h11_dc`). Ideal values: H = [[0, 1], [−1, 0]], G = [[0, −1], [1, 0]]
    (with scales n, k: H = [[0, k], [−1/n, 0]], eq. 37; here h12 carries n K_m/K_s).
    """
    p = model.params
    Km, Ks = p["K_m"], p["K_s"]
    if Km == 0.0 or Ks == 0.0:
        raise ConfigError("the ω→0 limits of Table 2 need K_m > 0 and K_s > 0")
    rtt, nn = p["T1"] + p["T2"], p["n"]
    return {
        "h11": imaida_h11_dc(model),
        "h12": nn * Km / Ks,
        "h21": -1.0 / nn,
        "h22_slope": 1.0 / Ks,
        "g11_slope": 1.0 / Km,
        "g12": -nn,
        "g21": Ks / (nn * Km),
        "g22": p["D1_s"] + p["b_s"] + Ks / Km * (p["D1_m"] + p["b_m"]) + Ks * rtt,
    }


def imaida_condition_15(
    w: np.ndarray, *, K_m: float, K_s: float, D1_m: float, D1_s: float,
    b_m: float = 0.0, b_s: float = 0.0, T1: float = 0.0, T2: float = 0.0,
) -> np.ndarray:
    """Margin of (15): (D1_m + b_m)(D1_s + b_s) − K_m K_s/ω² sin²(ω(T1+T2)/2), ``(N,)``.

    Together with (13) D1_m + b_m >= 0 and (14) D1_s + b_s >= 0, Type A (D2 = 0) is absolutely
    stable iff the margin is >= 0 at every ω. Units (N·s/m)².
    """
    wg = v.grid(w)
    rtt = v.nonneg("T1", T1, "s") + v.nonneg("T2", T2, "s")
    lhs = (v.real("D1_m", D1_m) + v.nonneg("b_m", b_m)) * (
        v.real("D1_s", D1_s) + v.nonneg("b_s", b_s)
    )
    return lhs - v.real("K_m", K_m) * v.real("K_s", K_s) / wg**2 * np.sin(wg * rtt / 2.0) ** 2


def imaida_condition_16(
    *, K_m: float, K_s: float, D1_m: float, D1_s: float,
    b_m: float = 0.0, b_s: float = 0.0, T1: float = 0.0, T2: float = 0.0,
) -> float:
    """Margin of the delay-only sufficient condition (16) [(N·s/m)²]; (18) when symmetric:

        (D1_m + b_m)(D1_s + b_s) − K_m K_s (T1 + T2)²/4 >= 0   (and (13), (14)).
    """
    rtt = v.nonneg("T1", T1, "s") + v.nonneg("T2", T2, "s")
    lhs = (v.real("D1_m", D1_m) + v.nonneg("b_m", b_m)) * (
        v.real("D1_s", D1_s) + v.nonneg("b_s", b_s)
    )
    return lhs - v.real("K_m", K_m) * v.real("K_s", K_s) * rtt**2 / 4.0


def imaida_rhs_24(w: np.ndarray, *, K: float, T: float, D2: float) -> np.ndarray:
    """Right-hand side of (24), ``|D2 cos ωT − (K/ω) sin ωT| − D2`` [N·s/m], ``(N,)`` (Fig. 4)."""
    wg = v.grid(w)
    KK, TT, DD = v.nonneg("K", K, "N/m"), v.nonneg("T", T, "s"), v.real("D2", D2, "N·s/m")
    return np.abs(DD * np.cos(wg * TT) - KK / wg * np.sin(wg * TT)) - DD


def imaida_condition_24(
    w: np.ndarray, *, K: float, T: float, D1: float, D2: float, b: float = 0.0
) -> np.ndarray:
    """Margin of (24), ``D1 + b − rhs(ω)`` [N·s/m], ``(N,)``; must be >= 0 at every ω (Fig. 5)."""
    return v.real("D1", D1) + v.nonneg("b", b) - imaida_rhs_24(w, K=K, T=T, D2=D2)


def imaida_sup_rhs_24(*, K: float, T: float, D2: float) -> tuple[float, float]:
    """sup over ω > 0 of the right side of (24), and the ω [rad/s] where it is reached.

    ω = 0.0 is returned when the supremum is the ω → 0 limit ``|D2 − K T| − D2`` (e.g. Type A,
    D2 = 0, where it is K T). With x = ωT the function is ``|D2 cos x − K T sin(x)/x| − D2``;
    for x >= X it is below ``sqrt(D2² + (K T/X)²) − D2``, which bounds the search; a fine grid
    (Δx = 1e-3) locates the maximum and a golden-section search refines it to ~1e-12 in x.
    """
    KK, TT, DD = v.nonneg("K", K, "N/m"), v.nonneg("T", T, "s"), v.real("D2", D2, "N·s/m")
    a = KK * TT
    if TT == 0.0 or a == 0.0:
        # No delay (or no spring): rhs = |D2 cos| − D2 (or |D2| − D2 at T = 0); sup at ω→0.
        return (abs(DD) - DD, 0.0)

    def f(x: np.ndarray) -> np.ndarray:
        return np.abs(DD * np.cos(x) - a * np.sin(x) / x) - DD

    best, best_x = abs(DD - a) - DD, 0.0
    lo, x_hi = 1e-9, 64.0
    # Windows of growing length; the cap x = 4096 leaves a tail bound of at most
    # a²/(2·D2·4096²) above the best value found, ~1e-8 a²/D2 (the sup near x ≈ π, which
    # always exists for D2 > 0, is ≈ a²/(2π²·D2), so the window stops long before the cap).
    while True:
        x = np.arange(lo, x_hi, 1e-3)
        fx = f(x)
        i = int(np.argmax(fx))
        if fx[i] > best:
            best, best_x = float(fx[i]), float(x[i])
        tail = math.sqrt(DD * DD + (a / x_hi) ** 2) - DD
        if tail <= best + 1e-13 * a or x_hi >= 4096.0:
            break
        lo, x_hi = x_hi, x_hi * 4.0
    if best_x > 0.0:
        best_x = _golden_max(lambda t: float(f(np.array([t]))[0]),
                             max(best_x - 1e-3, 1e-9), best_x + 1e-3)
        best = max(best, float(f(np.array([best_x]))[0]))
    return best, best_x / TT


def imaida_min_D1(K: float, T: float, D2: float, b: float = 0.0) -> float:
    """Smallest grounded damping D1 [N·s/m] satisfying (22) and (24) for all ω (symmetric case).

    ``D1_min = max(sup_ω rhs24(ω), −D2) − b`` (the −D2 term is (22)). D2 = 0 gives (18):
    D1 + b >= K T. Example (Fig. 4): K = 10 N/m, T = 0.05 s → 0.5 at D2 = 0, ≈ 0.0141 at D2 = 1.
    """
    sup, _ = imaida_sup_rhs_24(K=K, T=T, D2=D2)
    return max(sup, -v.real("D2", D2)) - v.nonneg("b", b)


def imaida_satisfies_24(model: LinearTeleoperator) -> tuple[bool, float]:
    """(D1 >= D1_min, D1_min) for an ``imaida_pd`` model with symmetric gains (T1 ≠ T2 allowed,
    :func:`imaida_min_D1_model`); ConfigError otherwise."""
    d1_min, _, note = imaida_min_D1_model(model)
    if d1_min is None:
        raise ConfigError(note)
    return bool(model.params["D1_m"] >= d1_min), d1_min


def _golden_max(fn, lo: float, hi: float, tol: float = 1e-12) -> float:  # type: ignore[no-untyped-def]
    """Maximiser of a unimodal ``fn`` on [lo, hi] by golden-section search."""
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = fn(c), fn(d)
    while b - a > tol * max(1.0, abs(a)):
        if fc > fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = fn(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = fn(d)
    return (a + b) / 2.0
