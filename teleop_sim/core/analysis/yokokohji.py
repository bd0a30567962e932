"""Yokokohji & Yoshikawa: the general 1-DOF bilateral control form and its two-port.

General control form (their eqs. 5-6), 16 gains::

    τ_m = (K_mpm + K'_mpm d/dt + K''_mpm d²/dt²) x_m + K_mfm f_m
          − (K_mps + K'_mps d/dt + K''_mps d²/dt²) x_s − K_mfs f_s
    τ_s = (K_spm + K'_spm d/dt + K''_spm d²/dt²) x_m + K_sfm f_m
          − (K_sps + K'_sps d/dt + K''_sps d²/dt²) x_s − K_sfs f_s

Python names (also the TOML keys of ``kind = "yokokohji"``, scheme ``general``): ``K_mpm``
(position), ``Kv_mpm`` (= K'_mpm, velocity), ``Ka_mpm`` (= K''_mpm, acceleration), ``K_mfm``
(force), likewise for ``mps``, ``mfs``, ``spm``, ``sfm``, ``sps``, ``sfs``. In the s-domain
(eqs. 12-13) P_m = K''_mpm s + K'_mpm + K_mpm/s, Q_m = K_mfm, R_m (mps), S_m = K_mfs, and
P_s, Q_s, R_s, S_s for the slave. Eliminating τ from (10)-(13)::

    [Z_m − P_m    −R_m      ] [I_m ]   [1 + Q_m   −S_m      ] [V_m]
    [−P_s        −(Z_s + R_s)] [−I_s] = [Q_s       −(1 + S_s)] [V_s]        (14)

which is exactly the two-port's kernel. The paper's closed forms N11, N12, N21, N22, D_Z, D_Y
(eqs. 15-19) are :func:`yokokohji_network`; eq. (16) is garbled in the OCR'd text, and solving
(14) gives ``N12 = S_m (Z_s + R_s) − (1 + S_s) R_m`` (consistent with det N = D_Y D_Z, which
(19) and (20) need). Optional delays T1 (m → s), T2 (s → m) multiply every gain acting on the
other side's signals (R_m, S_m by e^{−sT2}; P_s, Q_s by e^{−sT1}); the paper assumes none.

This module is the one place the paper's gain formulas are written: the conventional schemes
of Sec. IV-B (:func:`conventional_gains`), the expansion of (70)-(71) into the 16 gains
(:func:`intervening_gains`, (65)-(66) when m̂ = b̂ = ĉ = λ = 0) and Sec. VII-C's κ form
(:func:`experiment_gains`). The ``yokokohji`` controller family
(:mod:`teleop_sim.core.controllers.yokokohji`) runs the gains these return, and its two-port is
:func:`yokokohji` of the same gains, so simulation and analysis read one formula.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from teleop_sim.core.analysis import _validate as v
from teleop_sim.core.analysis.model import LinearTeleoperator
from teleop_sim.core.errors import ConfigError

_BLOCKS = ("mpm", "mps", "spm", "sps")
_FORCES = ("mfm", "mfs", "sfm", "sfs")
GAIN_NAMES: tuple[str, ...] = tuple(
    f"{p}_{b}" for b in _BLOCKS for p in ("K", "Kv", "Ka")
) + tuple(f"K_{f}" for f in _FORCES)
PRESETS: tuple[str, ...] = (
    "position_servo", "force_reflection", "force_reflecting_servo",
    "ideal_coupling", "intervening_impedance", "experiment",
)
CONVENTIONAL: tuple[str, ...] = ("position_servo", "force_reflection", "force_reflecting_servo")


def conventional_gains(name: str, *, K: float = 400.0, B: float = 50.0, K_mfm: float = 2.5,
                       K_mfs: float | None = None, relative: bool = False) -> dict[str, float]:
    """The gains of a conventional scheme of Sec. IV-B (the others are 0).

    ``position_servo``: K_mpm = K_mps = −K, K'_mpm = −B, K_spm = K_sps = K, K'_sps = B, i.e.
    τ_m = K(x_s − x_m) − B ẋ_m, τ_s = K(x_m − x_s) − B ẋ_s. ``force_reflection``: τ_m = −K_mfs f_s
    (K_mfs = 1 by default) and the slave servo. ``force_reflecting_servo``: τ_m = K_mfm f_m −
    K_mfs f_s (2.5, 3.5 by default: Sec. VII-C's τ_m = −f_s − K_f (f_s − f_m) with K_f = 2.5)
    and the slave servo. ``relative``: damping of the velocity *error* (K'_mps = −B,
    K'_spm = B) instead of each arm's own velocity. K (N/m), B (N·s/m), force gains (-).
    """
    v.one_of("scheme", name, CONVENTIONAL)
    rel = B if relative else 0.0
    slave = {"K_spm": K, "K_sps": K, "Kv_spm": rel, "Kv_sps": B}
    if name == "position_servo":
        return {"K_mpm": -K, "K_mps": -K, "Kv_mpm": -B, "Kv_mps": -rel, **slave}
    if name == "force_reflection":
        return {"K_mfs": 1.0 if K_mfs is None else K_mfs, **slave}
    return {"K_mfm": K_mfm, "K_mfs": 3.5 if K_mfs is None else K_mfs, **slave}


def intervening_gains(*, m_m: float, b_m: float, m_s: float, b_s: float, k1: float, k2: float,
                      m_hat: float = 0.0, b_hat: float = 0.0, c_hat: float = 0.0,
                      lam: float = 0.0, k_mf: float = 0.0, k_sf: float = 0.0) -> dict[str, float]:
    """The 16 gains of (70)-(71) ((65)-(66) when m̂ = b̂ = ĉ = λ = 0) for the arm model m, b.

    (70): τ_m = m_m[ẍ_ms + k1(ẋ_ms − ẋ_m) + k2(x_ms − x_m)] + b_m ẋ_m
               − (1 + k_mf)/2 (m̂ ẍ_ms + b̂ ẋ_ms + ĉ x_ms) + (λ/2) m_m f_ms − k_mf (f_ms − f_m) − f_ms
    (71): τ_s = m_s[ẍ_ms + k1(ẋ_ms − ẋ_s) + k2(x_ms − x_s)] + b_s ẋ_s
               − (1 + k_sf)/2 (m̂ ẍ_ms + b̂ ẋ_ms + ĉ x_ms) − (λ/2) m_s f_ms + k_sf (f_ms − f_s) + f_ms
    expanded in x_m, ẋ_m, ẍ_m, f_m, x_s, ... (x_ms = (x_m + x_s)/2 splits every x_ms term half
    to the x_m gains, half to the x_s gains; f_ms likewise). (71) ends in "+ k_sf (f_ms − f_s) +
    f_ms", not the OCR'd "− ... − f_ms" of (66): see :func:`yokokohji_preset`.
    """
    mm, ms = m_m, m_s
    am = 0.5 * (1.0 + k_mf)
    a_s = 0.5 * (1.0 + k_sf)
    # τ_m = own·(x_m, ẋ_m, ẍ_m, f_m) + peer·(x_s, ...); (5) has peer = −(K_mps, ...)
    return {
        "K_mpm": -0.5 * mm * k2 - 0.5 * am * c_hat,
        "Kv_mpm": -0.5 * mm * k1 + b_m - 0.5 * am * b_hat,
        "Ka_mpm": 0.5 * mm - 0.5 * am * m_hat,
        "K_mfm": 0.25 * lam * mm + 0.5 * k_mf - 0.5,
        "K_mps": -(0.5 * mm * k2 - 0.5 * am * c_hat),
        "Kv_mps": -(0.5 * mm * k1 - 0.5 * am * b_hat),
        "Ka_mps": -(0.5 * mm - 0.5 * am * m_hat),
        "K_mfs": -(0.25 * lam * mm - 0.5 * k_mf - 0.5),
        # τ_s = peer·(x_m, ...) − (K_sps, ...)·(x_s, ...)
        "K_spm": 0.5 * ms * k2 - 0.5 * a_s * c_hat,
        "Kv_spm": 0.5 * ms * k1 - 0.5 * a_s * b_hat,
        "Ka_spm": 0.5 * ms - 0.5 * a_s * m_hat,
        "K_sfm": -0.25 * lam * ms + 0.5 * k_sf + 0.5,
        "K_sps": -(-0.5 * ms * k2 - 0.5 * a_s * c_hat),
        "Kv_sps": -(-0.5 * ms * k1 + b_s - 0.5 * a_s * b_hat),
        "Ka_sps": -(0.5 * ms - 0.5 * a_s * m_hat),
        "K_sfs": -(-0.25 * lam * ms - 0.5 * k_sf + 0.5),
    }


def experiment_gains(*, M_bar: float, kappa: float = 0.8, K_v: float = 166.7,
                     K_p: float = 1333.3) -> dict[str, float]:
    """Sec. VII-C's "proposed type" with the dynamics-compensation coefficient κ:

        τ_m = κM̄ẍ_ms + K_v(ẋ_s − ẋ_m) + K_p(x_s − x_m) − f_ms
        τ_s = κM̄ẍ_ms + K_v(ẋ_m − ẋ_s) + K_p(x_m − x_s) + f_ms

    i.e. (70)-(71) with m = M̄ on both arms, b = 0, k1 = 2K_v/M̄, k2 = 2K_p/M̄, λ = 0, k_f = 0 and
    m̂ = 2(1 − κ)M̄: with κ < 1 the operator feels the intervening inertia 2(1 − κ)M̄.
    M̄ (kg), K_v (N·s/m), K_p (N/m).
    """
    return intervening_gains(m_m=M_bar, b_m=0.0, m_s=M_bar, b_s=0.0, k1=2.0 * K_v / M_bar,
                             k2=2.0 * K_p / M_bar, m_hat=2.0 * (1.0 - kappa) * M_bar)


def yokokohji(
    *, m_m: float, b_m: float, m_s: float, b_s: float, T1: float = 0.0, T2: float = 0.0,
    label: str = "", cutoff: float | None = None, **gains: float,
) -> LinearTeleoperator:
    """Two-port of the general form (5)-(6) on the plants (1)-(2).

    Parameters (keyword only): m_m, m_s [kg] (> 0), b_m, b_s [N·s/m] (>= 0); T1, T2 [s];
    any of :data:`GAIN_NAMES` (default 0): position gains [N/m], velocity [N·s/m],
    acceleration [kg], force gains [-]. ``cutoff`` [Hz]: the accelerations are low-passed,
    F(s) = ω_c/(s + ω_c) on every K'' term (the continuous equivalent of the controller's
    ``filtered`` acceleration source; its half-sample backward difference is neglected).
    """
    unknown = sorted(set(gains) - set(GAIN_NAMES))
    if unknown:
        raise ConfigError(
            f"unknown Yokokohji gain(s) {', '.join(unknown)}; expected names from "
            f"{', '.join(GAIN_NAMES)}"
        )
    g = {n: v.real(n, gains.get(n, 0.0)) for n in GAIN_NAMES}
    mm, ms = v.positive("m_m", m_m, "kg"), v.positive("m_s", m_s, "kg")
    bm, bs = v.nonneg("b_m", b_m, "N·s/m"), v.nonneg("b_s", b_s, "N·s/m")
    t1, t2 = v.nonneg("T1", T1, "s"), v.nonneg("T2", T2, "s")
    params = dict(g, m_m=mm, b_m=bm, m_s=ms, b_s=bs, T1=t1, T2=t2)
    if cutoff is not None:
        params["cutoff"] = v.positive("cutoff", cutoff, "Hz")

    def kernel(s: np.ndarray) -> np.ndarray:
        P = pqrs(params, s, t1, t2)
        zm, zs = mm * s + bm, ms * s + bs
        ker = np.zeros((s.size, 2, 4), dtype=complex)
        # (14) as A [I_m, −I_s] − B [V_m, V_s] = 0, with [I1, I2] = [I_m, −I_s].
        ker[:, 0, 0], ker[:, 0, 1] = zm - P["P_m"], -P["R_m"]
        ker[:, 1, 0], ker[:, 1, 1] = -P["P_s"], -(zs + P["R_s"])
        ker[:, 0, 2], ker[:, 0, 3] = -(1.0 + P["Q_m"]), P["S_m"]
        ker[:, 1, 2], ker[:, 1, 3] = -P["Q_s"], 1.0 + P["S_s"]
        return ker

    if cutoff is not None and any(g[f"Ka_{b}"] for b in _BLOCKS):
        ok, note = None, "not decided with the acceleration filter"
    else:
        ok, note = _hybrid_poles(g, mm, bm, ms, bs, t1 + t2)
    return LinearTeleoperator(
        family="yokokohji", params=params, kernel_fn=kernel, T1=t1, T2=t2,
        hybrid_poles_ok=ok, hybrid_poles_note=note, label=label or "general form (5)-(6)",
    )


def pqrs(g: Mapping[str, float], s: np.ndarray, t1: float = 0.0,
         t2: float = 0.0) -> dict[str, np.ndarray]:
    """P, Q, R, S of (12)-(13) at complex frequencies ``s`` (velocity → force form), the
    received signals' terms times their delay (R_m, S_m by e^{−sT2}; P_s, Q_s by e^{−sT1}).

    ``g``: the 16 gains by name (:data:`GAIN_NAMES`) and optionally ``cutoff`` (Hz), which
    low-passes every K'' term: K'' s ω_c/(s + ω_c).
    """
    cutoff = g.get("cutoff")
    lag = 1.0 if cutoff is None else (2.0 * np.pi * cutoff) / (s + 2.0 * np.pi * cutoff)

    def poly(block: str) -> np.ndarray:
        return g[f"Ka_{block}"] * s * lag + g[f"Kv_{block}"] + g[f"K_{block}"] / s

    e1, e2 = np.exp(-s * t1), np.exp(-s * t2)
    one = np.ones_like(s)
    return {
        "P_m": poly("mpm"), "Q_m": g["K_mfm"] * one,
        "R_m": poly("mps") * e2, "S_m": g["K_mfs"] * e2,
        "P_s": poly("spm") * e1, "Q_s": g["K_sfm"] * e1,
        "R_s": poly("sps"), "S_s": g["K_sfs"] * one,
    }


def _hybrid_poles(g: Mapping[str, float], mm: float, bm: float, ms: float, bs: float,
                  rtt: float) -> tuple[bool | None, str]:
    # H = [[D_Y/N22, ·], [·, D_Z/N22]]: the poles of h11 and h22 are the zeros of s·N22, a
    # polynomial when there is no delay.
    if rtt > 0.0:
        return None, "not decided with delays (s·N22 is not a polynomial)"
    sn22 = _s_n22_poly(g, ms, bs)
    c = np.trim_zeros(sn22, "b")
    if c.size <= 1:
        return None, "N22 is constant or zero; not decided"
    roots = np.roots(c[::-1])
    scale = max(1.0, float(np.max(np.abs(roots))))
    ok = bool(np.all(roots.real < -1e-9 * scale))
    where = "all in LHP" if ok else "not all in LHP"
    return ok, f"poles of h11, h22 = zeros of s·N22 ({where})"


def _s_n22_poly(g: Mapping[str, float], ms: float, bs: float) -> np.ndarray:
    """s·N22 = (1 + Q_m)(s Z_s + s R_s) − Q_s s R_m, ascending coefficients (no delay)."""
    s_zs = np.array([0.0, bs, ms])
    s_rs = np.array([g["K_sps"], g["Kv_sps"], g["Ka_sps"]])
    s_rm = np.array([g["K_mps"], g["Kv_mps"], g["Ka_mps"]])
    return (1.0 + g["K_mfm"]) * (s_zs + s_rs) - g["K_sfm"] * s_rm


def yokokohji_network(model: LinearTeleoperator, w: np.ndarray) -> dict[str, np.ndarray]:
    """N11, N12, N21, N22, D_Z, D_Y (eqs. 15-19) at jω, each ``(N,)``; Z = N/D_Z, |Z| = D_Y/D_Z."""
    if model.family != "yokokohji":
        raise ConfigError(f"expected a yokokohji model, got family '{model.family}'")
    p = model.params
    s = 1j * v.grid(w)
    P = pqrs(p, s, model.T1, model.T2)
    zm, zs = p["m_m"] * s + p["b_m"], p["m_s"] * s + p["b_s"]
    Pm, Qm, Rm, Sm = P["P_m"], P["Q_m"], P["R_m"], P["S_m"]
    Ps, Qs, Rs, Ss = P["P_s"], P["Q_s"], P["R_s"], P["S_s"]
    return {
        "N11": (1 + Ss) * (zm - Pm) + Sm * Ps,
        "N12": Sm * (zs + Rs) - (1 + Ss) * Rm,
        "N21": (1 + Qm) * Ps + Qs * (zm - Pm),
        "N22": (1 + Qm) * (zs + Rs) - Qs * Rm,
        "D_Z": (1 + Ss) * (1 + Qm) - Sm * Qs,
        "D_Y": (zm - Pm) * (zs + Rs) + Ps * Rm,
    }


def yokokohji_scattering(model: LinearTeleoperator, w: np.ndarray) -> np.ndarray:
    """Eq. (52): S = [[D_Y + N11 − N22 − D_Z, 2 N12], [2 N21, D_Y − N11 + N22 − D_Z]] / den,
    den = D_Y + N11 + N22 + D_Z; ``(N, 2, 2)`` (reference impedance 1)."""
    n = yokokohji_network(model, w)
    den = n["D_Y"] + n["N11"] + n["N22"] + n["D_Z"]
    S = np.empty((den.size, 2, 2), dtype=complex)
    S[:, 0, 0] = n["D_Y"] + n["N11"] - n["N22"] - n["D_Z"]
    S[:, 0, 1] = 2 * n["N12"]
    S[:, 1, 0] = 2 * n["N21"]
    S[:, 1, 1] = n["D_Y"] - n["N11"] + n["N22"] - n["D_Z"]
    return S / den[:, None, None]


def intervening_singular_values(
    w: np.ndarray, *, k1: float, k2: float, m_hat: float = 0.0, b_hat: float = 0.0,
    c_hat: float = 0.0, lam: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form singular values (73)-(74) of S for the scheme (70)-(71), each ``(N,)``:

        σ1 = |Ẑ − 2| / |Ẑ + 2|,  Ẑ = m̂ s + b̂ + ĉ/s
        σ2 = |E − λ/2| / |E + λ/2|,  E = s + k1 + k2/s
    """
    s = 1j * v.grid(w)
    zh = m_hat * s + b_hat + c_hat / s
    e = s + k1 + k2 / s
    return np.abs(zh - 2.0) / np.abs(zh + 2.0), np.abs(e - lam / 2.0) / np.abs(e + lam / 2.0)


def yokokohji_preset(name: str, **kw: float | str) -> dict[str, float]:
    """Gains of a named scheme; pass the result (and the plant) to :func:`yokokohji`.

    Conventional schemes of Sec. IV-B (kp = 400 N/m, kv = 50 N·s/m by default):
    ``position_servo`` (kp, kv, velocity): K_mpm = K_mps = −kp, K_spm = K_sps = kp,
    K'_mpm = K'_mps = −kv, K'_spm = K'_sps = kv.
    ``force_reflection`` (kp, kv, kf=1, velocity): K_mfs = kf, K_spm = K_sps = kp,
    K'_spm = K'_sps = kv.
    ``force_reflecting_servo`` (kp, kv, kfm=2.5, kfs=3.5, velocity): K_mfm = kfm, K_mfs = kfs,
    K_spm = K_sps = kp, K'_spm = K'_sps = kv (also Case 1 of Sec. VI-D).

    ``velocity="relative"`` is the servo on the velocity *error* written above. The OCR'd text
    lists only K'_mpm = −50 and K'_sps = 50 (``velocity="local"``, the default: damping of each
    arm on its own velocity) — the reading that reproduces Fig. 8's torques (case 1
    max|τ_m| = 18.6 N vs the paper's 18.78; the relative reading gives 14.1 N), and the one the
    ``yokokohji`` controller uses by default. With that literal reading the force-reflection and
    force-reflecting-servo schemes are unstable against object 2 (closed-loop poles at
    Re s = +0.046 and +0.003 1/s with the Sec. IV-B operator), yet Sec. VI-D simulates the
    force-reflecting servo on object 2 as stable: the growth is so slow (time constants of 20 s
    and 300 s) that a 1-2 s simulation cannot show it. The orderings of Fig. 4 hold under both
    readings.
    ``ideal_coupling`` (65)-(66) (k1, k2, k_mf=0, k_sf=0, and the arm model m_m, b_m, m_s, b_s).
    ``intervening_impedance`` (70)-(71): as ideal_coupling plus m_hat, b_hat, c_hat, lam.
    ``experiment``: Sec. VII-C's κ form (M_bar, kappa=0.8, K_v=166.7, K_p=1333.3).
    The formulas are :func:`conventional_gains`, :func:`intervening_gains` and
    :func:`experiment_gains`.

    Eq. (66) is printed with "− k_sf (f_ms − f_s) − f_ms"; the basic form (54), the
    derivation (55)-(59) and (71) all need "+ k_sf (f_ms − f_s) + f_ms" (and the paper's own
    Q_s = (k_sf + 1)/2, S_s = (k_sf − 1)/2 agree with the latter), which is what is used here.
    """
    v.one_of("preset", name, PRESETS)
    if name in CONVENTIONAL:
        allowed = {"position_servo": {"kp", "kv", "velocity"},
                   "force_reflection": {"kp", "kv", "kf", "velocity"},
                   "force_reflecting_servo": {"kp", "kv", "kfm", "kfs", "velocity"}}[name]
        _only(name, kw, allowed)
        kp, kv = v.real("kp", kw.get("kp", 400.0)), v.real("kv", kw.get("kv", 50.0))
        rel = v.one_of("velocity", kw.get("velocity", "local"), ("relative", "local"))
        key = "kf" if name == "force_reflection" else "kfs"
        return conventional_gains(
            name, K=kp, B=kv, K_mfm=v.real("kfm", kw.get("kfm", 2.5)),
            K_mfs=None if key not in kw else v.real(key, kw[key]), relative=rel == "relative")
    if name == "experiment":
        _only(name, kw, {"M_bar", "kappa", "K_v", "K_p"})
        if "M_bar" not in kw:
            raise ConfigError("preset 'experiment' needs M_bar")
        return experiment_gains(M_bar=v.positive("M_bar", kw["M_bar"], "kg"),
                                kappa=v.real("kappa", kw.get("kappa", 0.8)),
                                K_v=v.real("K_v", kw.get("K_v", 166.7)),
                                K_p=v.real("K_p", kw.get("K_p", 1333.3)))
    base = {"k1", "k2", "k_mf", "k_sf", "m_m", "b_m", "m_s", "b_s"}
    extra = {"m_hat", "b_hat", "c_hat", "lam"} if name == "intervening_impedance" else set()
    _only(name, kw, base | extra)
    for req in ("k1", "k2", "m_m", "b_m", "m_s", "b_s"):
        if req not in kw:
            raise ConfigError(f"preset '{name}' needs {req}")
    return intervening_gains(
        m_m=v.positive("m_m", kw["m_m"]), b_m=v.nonneg("b_m", kw["b_m"]),
        m_s=v.positive("m_s", kw["m_s"]), b_s=v.nonneg("b_s", kw["b_s"]),
        k1=v.real("k1", kw["k1"]), k2=v.real("k2", kw["k2"]),
        m_hat=v.real("m_hat", kw.get("m_hat", 0.0)), b_hat=v.real("b_hat", kw.get("b_hat", 0.0)),
        c_hat=v.real("c_hat", kw.get("c_hat", 0.0)), lam=v.real("lam", kw.get("lam", 0.0)),
        k_mf=v.real("k_mf", kw.get("k_mf", 0.0)), k_sf=v.real("k_sf", kw.get("k_sf", 0.0)))


def yokokohji_scheme(
    name: str, *, m_m: float, b_m: float, m_s: float, b_s: float, T1: float = 0.0,
    T2: float = 0.0, label: str = "", **kw: float | str,
) -> LinearTeleoperator:
    """:func:`yokokohji` with a preset's gains; the arm model of ideal_coupling /
    intervening_impedance defaults to the plant (pass ``model_m_m`` etc. to mismatch it), the M̄
    of ``experiment`` to m_m (as the controller's default)."""
    if name == "experiment":
        kw = {"M_bar": m_m, **kw}
    if name in ("ideal_coupling", "intervening_impedance"):
        arm = {k: kw.pop(f"model_{k}", val) for k, val in
               (("m_m", m_m), ("b_m", b_m), ("m_s", m_s), ("b_s", b_s))}
        kw = {**kw, **arm}
    gains = yokokohji_preset(name, **kw)
    return yokokohji(m_m=m_m, b_m=b_m, m_s=m_s, b_s=b_s, T1=T1, T2=T2,
                     label=label or name.replace("_", " "), **gains)


def yokokohji_characteristic_polynomial(
    model: LinearTeleoperator, Z_G: tuple[float, float, float],
    Z_L: tuple[float, float, float] | str,
) -> np.ndarray:
    """Eq. (48) s²[D_Y + N11 Z_L + N22 Z_G + D_Z Z_L Z_G], ascending coefficients (no delay).

    ``Z_G`` = (m_op, b_op, c_op), ``Z_L`` = (m_w, b_w, c_w), ``"free"`` (Z_L = 0) or
    ``"rigid"`` (Z_L = ∞: the denominator s[N11 + D_Z Z_G] of eq. 46).
    """
    if model.family != "yokokohji" or model.round_trip > 0.0:
        raise ConfigError("eq. (48) needs a yokokohji model without delay")
    g = p = model.params
    P = np.polynomial.polynomial

    def sp(block: str) -> np.ndarray:
        return np.array([g[f"K_{block}"], g[f"Kv_{block}"], g[f"Ka_{block}"]])

    s_zm, s_zs = np.array([0.0, p["b_m"], p["m_m"]]), np.array([0.0, p["b_s"], p["m_s"]])
    qm, qs, sm, ss = g["K_mfm"], g["K_sfm"], g["K_mfs"], g["K_sfs"]
    a, b = s_zm - sp("mpm"), s_zs + sp("sps")
    s2_dy = P.polyadd(P.polymul(a, b), P.polymul(sp("spm"), sp("mps")))
    s_n11 = (1 + ss) * a + sm * sp("spm")
    s_n22 = (1 + qm) * b - qs * sp("mps")
    dz = (1 + ss) * (1 + qm) - sm * qs
    s_zg = np.array([Z_G[2], Z_G[1], Z_G[0]])
    if isinstance(Z_L, str):
        v.one_of("Z_L", Z_L, ("free", "rigid"))
        if Z_L == "free":
            return P.polyadd(s2_dy, P.polymul(s_n22, s_zg))
        return P.polyadd(s_n11, dz * s_zg)
    s_zl = np.array([Z_L[2], Z_L[1], Z_L[0]])
    out = P.polyadd(s2_dy, P.polymul(s_n11, s_zl))
    out = P.polyadd(out, P.polymul(s_n22, s_zg))
    return P.polyadd(out, dz * P.polymul(s_zl, s_zg))


def _only(name: str, kw: Mapping[str, object], allowed: set[str]) -> None:
    extra = sorted(set(kw) - allowed)
    if extra:
        raise ConfigError(
            f"preset '{name}' takes {', '.join(sorted(allowed))}; got unexpected {', '.join(extra)}"
        )
