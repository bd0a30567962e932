"""Wave-variable teleoperator (Anderson & Spong 1989; Niemeyer & Slotine 1991): closed-form
hybrid matrix for ``teleop-sim analyze``.

The controller (:mod:`teleop_sim.core.controllers.wave`) on mass-damper plants, wave impedance b,
r = sqrt(2b), delays e1 = e^{−sT1}, e2 = e^{−sT2}, port variables [I1, I2, V1, V2] =
[ẋ_m, −ẋ_s, f_h, f_env] (:mod:`teleop_sim.core.analysis.twoport`)::

    V1 = Z_m I1 + F_m,  Z_m = m_m s + b_m + B_m      F_m = b I1 − r v_m,  u_m = r I1 − v_m
    u_s = e1 u_m,  v_m = e2 v_s                      b W = r u_s − F_s,  v_s = u_s − (2/r) F_s
    F_s = Z_c (W + I2),  Z_c = B_s + K_s/s           V2 = F_s + Z_s I2,  Z_s = m_s s + b_s

(W = ẋ_sd, the decoded velocity command). Solving the slave side for a given u_s and V2::

    F_s = g u_s + Z_p I2,   g = r Z_c/(b + Z_c),   Z_p = b Z_c/(b + Z_c)
    I2 = (V2 − g u_s)/(Z_p + Z_s)
    v_s = α u_s + β V2,     α = (b − Z_c)/(b + Z_c) + (2/r) Z_p g/(Z_p + Z_s),
                            β = −(2/r) Z_p/(Z_p + Z_s)

and closing the channel, u_m (1 + α e1 e2) = r I1 − e2 β V2, gives the hybrid matrix
[V1, I2] = H [I1, V2] in closed form (:func:`wave_hybrid`); it is the controller family's
two-port (``controllers.wave.two_port``). It equals the kernel eliminated numerically from the
equations above (an SVD null space, written independently in tests/test_analysis_honesty.py)
— but without that elimination's ~1e-12 rounding, which matters for Llewellyn's
η = 1 of a lossless channel. Llewellyn's pole conditions (a)-(b) on h11, h22 are not decided
(the poles are roots of 1 + α e^{−s(T1+T2)}, transcendental): ``hybrid_poles_ok = None``.
"""

from __future__ import annotations

import math

import numpy as np

from teleop_sim.core.analysis import _validate as v
from teleop_sim.core.analysis.model import LinearTeleoperator, hybrid_kernel


def wave_hybrid(s: np.ndarray, p: dict[str, float]) -> np.ndarray:
    """H(s), (N, 2, 2), of the wave teleoperator with parameters ``p`` (see
    :func:`wave_teleoperator`) at complex frequencies ``s`` (N,)."""
    b, r = p["b"], math.sqrt(2.0 * p["b"])
    e1, e2 = np.exp(-s * p["T1"]), np.exp(-s * p["T2"])
    zm = p["m_m"] * s + p["b_m"] + p["B_m"]
    zs = p["m_s"] * s + p["b_s"]
    zc = p["B_s"] + p["K_s"] / s
    g = r * zc / (b + zc)
    zp = b * zc / (b + zc)
    den = zp + zs
    alpha = (b - zc) / (b + zc) + (2.0 / r) * zp * g / den
    beta = -(2.0 / r) * zp / den
    q = 1.0 + alpha * e1 * e2
    # u_m = (r I1 − e2 β V2)/q ; v_m = e2 (α e1 u_m + β V2)
    um_i, um_v = r / q, -e2 * beta / q
    vm_i, vm_v = e2 * alpha * e1 * um_i, e2 * (alpha * e1 * um_v + beta)
    H = np.empty((s.size, 2, 2), dtype=complex)
    H[:, 0, 0] = zm + b - r * vm_i          # V1 = Z_m I1 + b I1 − r v_m
    H[:, 0, 1] = -r * vm_v
    H[:, 1, 0] = -g * e1 * um_i / den       # I2 = (V2 − g e1 u_m)/(Z_p + Z_s)
    H[:, 1, 1] = (1.0 - g * e1 * um_v) / den
    return H


def wave_teleoperator(*, b: float, K_s: float, B_s: float, B_m: float = 0.0, m_m: float,
                      b_m: float = 0.0, m_s: float, b_s: float = 0.0, T1: float = 0.0,
                      T2: float = 0.0, label: str = "") -> LinearTeleoperator:
    """The wave-variable teleoperator as a :class:`LinearTeleoperator` (family
    ``wave_variables``). b, B_s, B_m in N·s/m, K_s in N/m, masses in kg, delays in s (or the
    rotary units)."""
    p = {"b": v.positive("b", b, "N·s/m"), "K_s": v.nonneg("K_s", K_s, "N/m"),
         "B_s": v.positive("B_s", B_s, "N·s/m"), "B_m": v.nonneg("B_m", B_m, "N·s/m"),
         "m_m": v.positive("m_m", m_m, "kg"), "b_m": v.nonneg("b_m", b_m, "N·s/m"),
         "m_s": v.positive("m_s", m_s, "kg"), "b_s": v.nonneg("b_s", b_s, "N·s/m"),
         "T1": v.nonneg("T1", T1, "s"), "T2": v.nonneg("T2", T2, "s")}
    return LinearTeleoperator(
        family="wave_variables", params=p,
        kernel_fn=lambda s: hybrid_kernel(wave_hybrid(s, p)), T1=p["T1"], T2=p["T2"],
        hybrid_poles_ok=None,
        hybrid_poles_note="not decided: poles of h11, h22 are roots of 1 + α e^{−s(T1+T2)}",
        label=label or f"wave variables (b={b:g}, K_s={K_s:g}, B_s={B_s:g})",
    )
