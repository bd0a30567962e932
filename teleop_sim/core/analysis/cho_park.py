"""Cho & Park: master/slave impedance controllers with scale factors and force loop-back.

Desired behaviours (their eqs. 4 and 6)::

    m̄_m ẍ_m + b̄_m ẋ_m + k̄_m x_m = f_h − k_f f_e(t−T2)
    m̄_s (ẍ_s − k_p ẍ_m^d) + b̄_s (ẋ_s − k_p ẋ_m^d) + k̄_s (x_s − k_p x_m^d) = −f_e

realised on the plants m_m ẍ_m + b_m ẋ_m = u_m + f_h, m_s ẍ_s + b_s ẋ_s = u_s − f_e (eqs. 1-2)
by the control laws (5) and (7). The slave law needs ẍ_m^d, which it rebuilds from the delayed
master signals f_h^d, x_m^d, ẋ_m^d and the loop-back force f_e^dd = f_e(t − T1 − T2) (the slave
sends f_e to the master and the master echoes it back), so no delay is measured.

Reading of eq. (7): the printed coefficient of f_e(t) is (m̄_m − m_s)/m̄_m and the first term
has "m/m̄_s". Eliminating ẍ_s between (2) and (6) (with ẍ_m^d from the delayed (4)) gives
``(1 − m_s/m̄_s) f_e = (m̄_s − m_s)/m̄_s f_e`` and ``(b_s − m_s b̄_s/m̄_s) ẋ_s``; only with
these does (7) reproduce (6), so that is what :func:`cho_park` implements. The simulation's
controller must use the same reading.

With exact plant knowledge the hybrid matrix is eq. (9)::

    h11 = m̄_m s + b̄_m + k̄_m/s     h12 = k_f e^{−sT2}
    h21 = −k_p e^{−sT1}            h22 = s / (m̄_s s² + b̄_s s + k̄_s)

Units follow Table 2: the master is rotational (kg·m², N·m·s, N·m), the slave translational
(kg, N·s/m, N/m), k_p [m/rad], k_f [m].

The coefficients of (5) and (7) are written once, in :func:`cho_park_law`: the
``impedance_loopback`` controllers (:mod:`teleop_sim.core.controllers.cho_park`) run them and
:func:`cho_park` builds the two-port from the same coefficients on the real plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from teleop_sim.core.analysis import _validate as v
from teleop_sim.core.analysis.model import LinearTeleoperator, hurwitz
from teleop_sim.core.errors import ConfigError

# Cho & Park Table 2 (experiments). "unstable" and "stable" are their names for the two slave
# impedance sets; they share scale factors and master impedance.
TABLE2_COMMON: dict[str, float] = {
    "k_p": 0.1, "k_f": 0.05, "mbar_m": 0.02, "bbar_m": 0.05, "kbar_m": 0.04,
}
TABLE2_UNSTABLE: dict[str, float] = {"mbar_s": 0.09, "bbar_s": 3.73, "kbar_s": 80.0}
TABLE2_STABLE: dict[str, float] = {"mbar_s": 0.09, "bbar_s": 5.50, "kbar_s": 45.0}
TABLE2_RTT = 1.5  # T_max, the round-trip time the design must tolerate [s]


@dataclass(frozen=True)
class ChoParkLaw:
    """The coefficients of the control laws (5) and (7), x in rad or m, f in N·m or N::

        u_m = m_v ẋ_m + m_fh f_h − m_fe f_e^d − m_x x_m                                   (5)
        u_s = s_v ẋ_s − s_x x_s + s_fh f_h^d + s_vm ẋ_m^d + s_xm x_m^d + s_fe f_e
              − s_fedd f_e^dd                                                               (7)
    """

    m_v: float
    m_fh: float
    m_fe: float
    m_x: float
    s_v: float
    s_x: float
    s_fh: float
    s_vm: float
    s_xm: float
    s_fe: float
    s_fedd: float


def cho_park_law(*, mbar_m: float, bbar_m: float, kbar_m: float, mbar_s: float, bbar_s: float,
                 kbar_s: float, k_p: float, k_f: float, m_m: float, b_m: float, m_s: float,
                 b_s: float) -> ChoParkLaw:
    """The coefficients of (5), (7) for the desired impedances (eqs 4, 6), the scales k_p, k_f
    and the plant model m, b the controllers assume (eqs 1-2). With r_m = m_m/m̄_m,
    r_s = m_s/m̄_s::

        u_m = (b_m − r_m b̄_m) ẋ_m + (r_m − 1) f_h − r_m (k_f f_e^d + k̄_m x_m)              (5)
        u_s = (b_s − r_s b̄_s) ẋ_s − r_s k̄_s x_s + (m_s/m̄_m) k_p f_h^d
              + m_s k_p [(b̄_s/m̄_s − b̄_m/m̄_m) ẋ_m^d + (k̄_s/m̄_s − k̄_m/m̄_m) x_m^d]
              + (1 − r_s) f_e − (m_s/m̄_m) k_p k_f f_e^dd                                    (7)

    (7)'s f_e coefficient (1 − r_s) = (m̄_s − m_s)/m̄_s and first term are the corrected
    reading of the module docstring.
    """
    rm = m_m / mbar_m
    rs = m_s / mbar_s
    return ChoParkLaw(
        m_v=b_m - rm * bbar_m,
        m_fh=rm - 1.0,
        m_fe=rm * k_f,
        m_x=rm * kbar_m,
        s_v=b_s - rs * bbar_s,
        s_x=rs * kbar_s,
        s_fh=m_s / mbar_m * k_p,
        s_vm=m_s * k_p * (bbar_s / mbar_s - bbar_m / mbar_m),
        s_xm=m_s * k_p * (kbar_s / mbar_s - kbar_m / mbar_m),
        s_fe=1.0 - rs,
        s_fedd=m_s / mbar_m * k_p * k_f,
    )


def cho_park(
    *,
    mbar_m: float,
    bbar_m: float,
    kbar_m: float,
    mbar_s: float,
    bbar_s: float,
    kbar_s: float,
    k_p: float,
    k_f: float,
    T1: float = 0.0,
    T2: float = 0.0,
    m_m: float | None = None,
    b_m: float | None = None,
    m_s: float | None = None,
    b_s: float | None = None,
    m_m_model: float | None = None,
    b_m_model: float | None = None,
    m_s_model: float | None = None,
    b_s_model: float | None = None,
    label: str = "",
) -> LinearTeleoperator:
    """Two-port of Cho & Park's impedance-controlled teleoperator with force loop-back.

    Parameters (keyword only; the TOML keys of the controller):
        mbar_m, bbar_m, kbar_m: desired master impedance m̄_m, b̄_m, k̄_m (eq. 4) (> 0, >= 0, >= 0).
        mbar_s, bbar_s, kbar_s: desired slave impedance m̄_s, b̄_s, k̄_s (eq. 6).
        k_p: position scale factor [m/rad]; k_f: force scale factor [m] (eq. 3).
        T1: delay master → slave [s]; T2: slave → master [s] (the loop-back sees T1 + T2).
        m_m, b_m, m_s, b_s: plant (eqs. 1-2). Optional: without them (or with a model equal to
            them) the inner loops cancel the plant exactly and H is eq. (9).
        m_m_model, b_m_model, m_s_model, b_s_model: the plant values *used inside* (5) and (7)
            (default: the plant's), to study model error.
    """
    mbm = v.positive("mbar_m", mbar_m)
    bbm = v.nonneg("bbar_m", bbar_m)
    kbm = v.nonneg("kbar_m", kbar_m)
    mbs = v.positive("mbar_s", mbar_s)
    bbs = v.nonneg("bbar_s", bbar_s)
    kbs = v.nonneg("kbar_s", kbar_s)
    kp, kf = v.real("k_p", k_p), v.real("k_f", k_f)
    t1, t2 = v.nonneg("T1", T1, "s"), v.nonneg("T2", T2, "s")
    plant = {"m_m": m_m, "b_m": b_m, "m_s": m_s, "b_s": b_s}
    given = {k: x for k, x in plant.items() if x is not None}
    if given and len(given) != 4:
        missing = sorted(set(plant) - set(given))
        raise ConfigError(f"plant parameters incomplete: missing {', '.join(missing)}")
    if given:
        mm, bm = v.positive("m_m", m_m, "kg"), v.nonneg("b_m", b_m)
        ms, bs = v.positive("m_s", m_s, "kg"), v.nonneg("b_s", b_s)
    else:
        # Any plant works when the model is exact; a unit one keeps the algebra uniform.
        mm, bm, ms, bs = 1.0, 0.0, 1.0, 0.0
    mmh = mm if m_m_model is None else v.positive("m_m_model", m_m_model)
    bmh = bm if b_m_model is None else v.nonneg("b_m_model", b_m_model)
    msh = ms if m_s_model is None else v.positive("m_s_model", m_s_model)
    bsh = bs if b_s_model is None else v.nonneg("b_s_model", b_s_model)
    if not given and any(x is not None for x in (m_m_model, b_m_model, m_s_model, b_s_model)):
        raise ConfigError("a controller model (m_m_model, ...) needs the plant m_m, b_m, m_s, b_s")
    params = {
        "mbar_m": mbm, "bbar_m": bbm, "kbar_m": kbm, "mbar_s": mbs, "bbar_s": bbs,
        "kbar_s": kbs, "k_p": kp, "k_f": kf, "T1": t1, "T2": t2,
    }
    if given:
        params.update({"m_m": mm, "b_m": bm, "m_s": ms, "b_s": bs, "m_m_model": mmh,
                       "b_m_model": bmh, "m_s_model": msh, "b_s_model": bsh})

    law = cho_park_law(mbar_m=mbm, bbar_m=bbm, kbar_m=kbm, mbar_s=mbs, bbar_s=bbs,
                       kbar_s=kbs, k_p=kp, k_f=kf, m_m=mmh, b_m=bmh, m_s=msh, b_s=bsh)

    def kernel(s: np.ndarray) -> np.ndarray:
        e1, e2 = np.exp(-s * t1), np.exp(-s * t2)
        # Variables [I1, I2, V1, V2] = [V_m, −V_s, F_h, F_e], x = V/s.
        # Master, (1) with (5): (m_m s + b_m − m_v + m_x/s) V_m − (1 + m_fh) F_h + m_fe e2 F_e = 0
        ker = np.zeros((s.size, 2, 4), dtype=complex)
        ker[:, 0, 0] = mm * s + bm - law.m_v + law.m_x / s
        ker[:, 0, 2] = -(1.0 + law.m_fh)
        ker[:, 0, 3] = law.m_fe * e2
        # Slave, (2) with (7): (m_s s + b_s − s_v + s_x/s) V_s − e1 (s_vm + s_xm/s) V_m
        #   − s_fh e1 F_h + (1 − s_fe + s_fedd e1 e2) F_e = 0   (last term: the loop-back f_e^dd)
        ker[:, 1, 0] = -e1 * (law.s_vm + law.s_xm / s)
        ker[:, 1, 1] = -(ms * s + bs - law.s_v + law.s_x / s)
        ker[:, 1, 2] = -law.s_fh * e1
        ker[:, 1, 3] = 1.0 - law.s_fe + law.s_fedd * e1 * e2
        return ker

    # h22 = −(∂V_s/∂F_e) has the zeros of s·(m_s s + b_s − s_v + s_x/s) as poles; h11 only the
    # integrator k̄_m/s.
    ok = hurwitz(np.array([law.s_x, bs - law.s_v, ms])) if kbs > 0 else bs - law.s_v > 0
    note = ("h11: pole at s = 0 with residue k̄_m >= 0; h22: poles at the zeros of "
            "m_s s^2 + (b_s − b̂_s + m̂_s b̄_s/m̄_s) s + m̂_s k̄_s/m̄_s")
    return LinearTeleoperator(
        family="cho_park", params=params, kernel_fn=kernel, T1=t1, T2=t2,
        hybrid_poles_ok=bool(ok), hybrid_poles_note=note,
        label=label or f"impedance (k̄_s={kbs:g}, b̄_s={bbs:g}, m̄_s={mbs:g})",
    )


def cho_park_hybrid(
    w: np.ndarray, *, mbar_m: float, bbar_m: float, kbar_m: float, mbar_s: float,
    bbar_s: float, kbar_s: float, k_p: float, k_f: float, T1: float = 0.0, T2: float = 0.0,
) -> np.ndarray:
    """Closed form eq. (9), ``(N, 2, 2)``: the reference :func:`cho_park` must reproduce."""
    s = 1j * v.grid(w)
    H = np.empty((s.size, 2, 2), dtype=complex)
    H[:, 0, 0] = mbar_m * s + bbar_m + kbar_m / s
    H[:, 0, 1] = k_f * np.exp(-T2 * s)
    H[:, 1, 0] = -k_p * np.exp(-T1 * s)
    H[:, 1, 1] = s / (mbar_s * s**2 + bbar_s * s + kbar_s)
    return H


def cho_park_condition_10(
    w: np.ndarray, *, bbar_m: float, mbar_s: float, bbar_s: float, kbar_s: float,
    k_p: float, k_f: float, rtt: float,
) -> np.ndarray:
    """Left side of eq. (10) (conventional absolute stability; must be >= 0), ``(N,)``:

        [cos((T1+T2) ω) − 1] k_p k_f + 2 b̄_m b̄_s ω² / ((k̄_s − m̄_s ω²)² + (b̄_s ω)²)
    """
    wg = v.grid(w)
    return (np.cos(rtt * wg) - 1.0) * k_p * k_f + 2.0 * bbar_m * bbar_s * wg**2 / (
        (kbar_s - mbar_s * wg**2) ** 2 + (bbar_s * wg) ** 2
    )
