"""Transparency and maneuverability: H/G against their ideal values, terminated responses and
Yokokohji's maneuverability indices J_p, J_f (eqs. 38-47).

:func:`transparency_deviation` gives |h_ij − ideal| and |g_ij − ideal| (Imaida Sec. 2.4,
Table 1; ideal H = [[0, k], [−1/n, 0]], G = [[0, −n], [1/k, 0]] with position scale n and force
scale k, their eqs. 26, 32 and 37).

The two-port is closed by the operator at port 1 (τ_op − f_m = Z_G ẋ_m, Yokokohji eq. 4 with
Z_G of eq. 22) and by the object at port 2 (f_s = Z_L ẋ_s, eq. 3 with Z_L of eq. 21).
:func:`terminated_responses` solves the kernel for the four transfer functions from the
operator's muscle force τ_op to x_m, x_s, f_m, f_s; for the general form (5)-(6) they equal
Yokokohji's closed forms (38)-(41), and for Z_L = 0 / ∞ the limits (44)-(47). Working from the
kernel makes J_p, J_f available for every family (Imaida, Cho & Park, Delgado too).

Indices (eqs. 42-43)::

    J_p = ∫_0^{ω_max} |G_mp(jω) − G_sp(jω)| |1/(1 + jωT)| dω    [m/N · rad/s]
    J_f = ∫_0^{ω_max} |G_mf(jω) − G_sf(jω)| |1/(1 + jωT)| dω    [rad/s]

Yokokohji Sec. IV-B uses ω_max = 100 Hz and 1/T = 50 Hz; these are read as angular
frequencies ω_max = 2π·100 rad/s and 1/T = 2π·50 rad/s (T = 3.18 ms), which satisfies their
requirement T ω_max > 1 (= 2).

Without operator stiffness (c_op = 0) and with a free slave, a steady push leaves a constant
position error, so |G_mp − G_sp| ~ 1/ω and J_p diverges logarithmically at ω → 0; the integral
then depends (weakly) on the lower end of the grid, 1e-7 ω_max.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np

from teleop_sim.core.analysis import _validate as v
from teleop_sim.core.analysis.model import LinearTeleoperator
from teleop_sim.core.analysis.twoport import Impedance, TwoPort
from teleop_sim.core.errors import ConfigError

Load = Impedance | Literal["free", "rigid"]

W_MAX_DEFAULT = 2.0 * math.pi * 100.0  # Yokokohji Sec. IV-B: 100 Hz [rad/s]
T_LAG_DEFAULT = 1.0 / (2.0 * math.pi * 50.0)  # 1/T = 50 Hz [s]


def transparency_deviation(
    two_port: TwoPort, n: float = 1.0, k: float = 1.0
) -> dict[str, np.ndarray]:
    """|p_ij − p_ij,ideal| for p = h and g, keys ``h11`` ... ``g22``, each ``(N,)``.

    Elements of a matrix that does not exist at some ω are NaN there.
    """
    nn, kk = v.positive("n", n), v.positive("k", k)
    ideal = {"h": np.array([[0.0, kk], [-1.0 / nn, 0.0]]),
             "g": np.array([[0.0, -nn], [1.0 / kk, 0.0]])}
    out: dict[str, np.ndarray] = {}
    for name, mat in (("h", two_port.hybrid(strict=False)),
                      ("g", two_port.inverse_hybrid(strict=False))):
        dev = np.abs(mat - ideal[name])
        for i in range(2):
            for j in range(2):
                out[f"{name}{i + 1}{j + 1}"] = dev[:, i, j]
    return out


def terminated_responses(two_port: TwoPort, Z_G: Impedance, Z_L: Load) -> dict[str, np.ndarray]:
    """G_mp, G_sp [m/N], G_mf, G_sf [-] at the grid of ``two_port``, each ``(N,)`` complex.

    ``Z_L``: an :class:`Impedance`, ``"free"`` (Z_L = 0, slave in free space) or ``"rigid"``
    (Z_L = ∞, slave clamped: x_s = 0).
    """
    if not isinstance(Z_G, Impedance):
        raise ConfigError(f"Z_G = {Z_G!r}; expected an Impedance (operator m_op, b_op, c_op)")
    s = two_port.s
    ker = two_port.kernel
    mi, mv = ker[:, :, 0:2], ker[:, :, 2:4]
    zg = Z_G(s)
    A = np.empty((s.size, 2, 2), dtype=complex)
    A[:, :, 0] = mi[:, :, 0] - zg[:, None] * mv[:, :, 0]
    rhs = -mv[:, :, 0]
    if isinstance(Z_L, str):
        v.one_of("Z_L", Z_L, ("free", "rigid"))
    rigid = isinstance(Z_L, str) and Z_L == "rigid"
    if rigid:
        # Unknowns (I1, V2): I2 = 0 and the wall takes whatever force the slave applies.
        A[:, :, 1] = mv[:, :, 1]
    else:
        zl = np.zeros_like(s) if isinstance(Z_L, str) else _imp(Z_L)(s)
        # V2 = Z_L ẋ_s = −Z_L I2.
        A[:, :, 1] = mi[:, :, 1] - zl[:, None] * mv[:, :, 1]
    det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
    if np.any(det == 0.0):
        i = int(np.argmax(det == 0.0))
        raise ConfigError(f"terminated system is singular at ω = {two_port.w[i]:g} rad/s")
    x = np.linalg.solve(A, rhs[:, :, None])[:, :, 0]
    i1 = x[:, 0]
    f_m = 1.0 - zg * i1
    if rigid:
        x_s = np.zeros_like(s)
        f_s = x[:, 1]
    else:
        i2 = x[:, 1]
        x_s = -i2 / s
        f_s = -zl * i2
    return {"G_mp": i1 / s, "G_sp": x_s, "G_mf": f_m, "G_sf": f_s}


def _imp(z: object) -> Impedance:
    if not isinstance(z, Impedance):
        raise ConfigError(f"Z_L = {z!r}; expected an Impedance, 'free' or 'rigid'")
    return z


def integration_grid(w_max: float, n: int = 20000) -> np.ndarray:
    """Grid on (0, w_max] for the J integrals: log points near 0 merged with linear points."""
    hi = v.positive("w_max", w_max, "rad/s")
    if isinstance(n, bool) or not isinstance(n, int) or n < 100:
        raise ConfigError(f"n = {n!r}; expected an integer >= 100 integration points")
    return np.union1d(np.geomspace(hi * 1e-7, hi, n // 2), np.linspace(hi / n, hi, n // 2))


def maneuverability_indices(
    model: LinearTeleoperator | TwoPort,
    Z_G: Impedance,
    Z_L: Load,
    *,
    w_max: float = W_MAX_DEFAULT,
    T: float = T_LAG_DEFAULT,
    n: int = 20000,
) -> tuple[float, float]:
    """(J_p, J_f) of eqs. (42)-(43) by the trapezoid rule on :func:`integration_grid`.

    ``model``: a model (evaluated on the integration grid) or a TwoPort already sampled on a grid
    starting near 0 and ending at ``w_max``. ``T`` [s]: time constant of the weighting lag.
    The segment [0, ω_1] (ω_1 = 1e-7 ω_max) is added as integrand(ω_1)·ω_1.
    """
    TT = v.nonneg("T", T, "s")
    if isinstance(model, TwoPort):
        tp = model
    else:
        tp = model.two_port(integration_grid(w_max, n))
    r = terminated_responses(tp, Z_G, Z_L)
    weight = 1.0 / np.abs(1.0 + 1j * tp.w * TT)
    ip = np.abs(r["G_mp"] - r["G_sp"]) * weight
    jf = np.abs(r["G_mf"] - r["G_sf"]) * weight
    w = tp.w
    return (
        float(np.trapezoid(ip, w) + ip[0] * w[0]),
        float(np.trapezoid(jf, w) + jf[0] * w[0]),
    )
