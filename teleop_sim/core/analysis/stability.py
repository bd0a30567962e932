"""Stability tests on two-ports: Llewellyn, Cho & Park's bounded-impedance f*(ω), passivity.

- Llewellyn's absolute stability (Llewellyn 1952, as used by Imaida Sec. 2.2-2.3 and Cho & Park
  eq. 10): for immittance parameters p (z, y, h or g), for all real ω,
  ``Re p11 >= 0``, ``Re p22 >= 0`` and ``2 Re p11 Re p22 − Re(p12 p21) − |p12 p21| >= 0``,
  together with conditions (a)-(b) on the poles of p11, p22, which a frequency grid cannot see
  (each model builder decides them analytically, :attr:`LinearTeleoperator.hybrid_poles_ok`).
  The normalised form ``η = (2 Re p11 Re p22 − Re(p12 p21)) / |p12 p21| >= 1`` is invariant
  under the choice of z/y/h/g, so the worst frequency is taken where η is smallest.
- Cho & Park's modified absolute stability (their eqs. 11-12): the human impedance is bounded
  to [Z_h,min, Z_h,max] and the environment to [0, Z_e,max] by absorbing fixed elements into
  the two-port. Reading (documented in :func:`bounded_hybrid`): Z_h1 = Z_h,min in series at the
  master port, Z_h2 = Z_h,max − Z_h,min in shunt across the new port, Z_e2 = Z_e,max in shunt at
  the slave port. Then an arbitrary passive human Z_h (0 … ∞) in parallel with Z_h2, plus Z_h1,
  spans exactly Z_h,min … Z_h,max, and this is the only reading under which their h* formulas
  hold (h11* = Z_h2 (Z_h1 + h11)/(Z_h,max + h11) needs Z_h1 + Z_h2 = Z_h,max).
- Passivity (Yokokohji eqs. 49-51): max singular value of the scattering matrix <= 1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from teleop_sim.core.analysis import _validate as v
from teleop_sim.core.analysis.model import LinearTeleoperator
from teleop_sim.core.analysis.twoport import Impedance, TwoPort
from teleop_sim.core.errors import ConfigError

Termination = Impedance | Literal["rigid"]


@dataclass(frozen=True)
class LlewellynResult:
    """Llewellyn's criteria sampled on a grid.

    Arrays are ``(N,)`` over ``w`` [rad/s]. ``margin`` = 2 Re p11 Re p22 − Re(p12 p21) −
    |p12 p21| (units of p11·p22; must be >= 0); ``eta`` is the dimensionless normalised form
    (must be >= 1; +inf where p12 p21 = 0). ``stable`` is True when every sampled condition holds
    and the pole conditions are not known to fail (``poles_ok`` is None when not decided).
    """

    w: np.ndarray
    representation: str
    re_p11: np.ndarray
    re_p22: np.ndarray
    margin: np.ndarray
    eta: np.ndarray
    poles_ok: bool | None
    stable: bool
    min_eta: float
    worst_w: float


@dataclass(frozen=True)
class FStarResult:
    """Cho & Park's f*(ω) (eq. 12) on a grid: stable for the bounded terminations iff f* <= 0.

    ``fstar`` ``(N,)`` [units of h11·h22]; ``max`` its largest value and ``argmax_w`` where
    [rad/s]; ``violated_w`` = (lowest, highest) sampled ω with f* > 0, or None.
    """

    w: np.ndarray
    fstar: np.ndarray
    max: float
    argmax_w: float
    satisfied: bool
    violated_w: tuple[float, float] | None


def llewellyn(
    two_port: TwoPort,
    representation: str = "auto",
    poles_ok: bool | None = None,
    tol: float = 1e-12,
) -> LlewellynResult:
    """Llewellyn's absolute-stability criteria (see module docstring) on ``two_port``'s grid.

    ``representation``: ``"h"``, ``"z"``, ``"g"``, ``"y"`` or ``"auto"`` (the first of h, z, g,
    y that exists at every sampled ω). ``tol``: conditions count as met down to −tol·scale,
    where scale is the size of the terms compared (round-off; the marginal cases of the papers,
    e.g. a lossless ideal coupling with η = 1 exactly, must not flip on 1e-16 noise).
    """
    order = ("h", "z", "g", "y") if representation == "auto" else (representation,)
    v.one_of("representation", order[0], ("h", "z", "g", "y"))
    p = None
    for kind in order:
        if two_port.exists(kind).all():  # type: ignore[arg-type]
            p = two_port.matrix(kind)  # type: ignore[arg-type]
            rep = kind
            break
    if p is None:
        raise ConfigError(
            f"none of the immittance matrices {', '.join(order)} exists at every frequency of "
            "the grid; Llewellyn's criteria need one of them"
        )
    r11, r22 = p[:, 0, 0].real, p[:, 1, 1].real
    prod = p[:, 0, 1] * p[:, 1, 0]
    margin = 2.0 * r11 * r22 - prod.real - np.abs(prod)
    with np.errstate(divide="ignore", invalid="ignore"):
        eta = np.where(
            np.abs(prod) > 0.0, (2.0 * r11 * r22 - prod.real) / np.abs(prod), np.inf
        )
    scale = np.abs(2.0 * r11 * r22) + 2.0 * np.abs(prod)
    ok_11 = r11 >= -tol * np.maximum(np.abs(p[:, 0, 0]), 1e-300)
    ok_22 = r22 >= -tol * np.maximum(np.abs(p[:, 1, 1]), 1e-300)
    ok_c = margin >= -tol * scale
    sampled = bool(np.all(ok_11 & ok_22 & ok_c))
    i = int(np.argmin(eta))
    return LlewellynResult(
        w=two_port.w,
        representation=rep,
        re_p11=r11,
        re_p22=r22,
        margin=margin,
        eta=eta,
        poles_ok=poles_ok,
        stable=sampled and poles_ok is not False,
        min_eta=float(eta[i]),
        worst_w=float(two_port.w[i]),
    )


def llewellyn_model(model: LinearTeleoperator, w: np.ndarray, **kw: object) -> LlewellynResult:
    """:func:`llewellyn` on a model, with its analytic pole verdict."""
    return llewellyn(model.two_port(w), poles_ok=model.hybrid_poles_ok, **kw)  # type: ignore[arg-type]


def bounded_hybrid(
    H: np.ndarray,
    s: np.ndarray,
    Zh_min: Impedance,
    Zh_max: Impedance,
    Ze_max: Termination,
) -> np.ndarray:
    """Cho & Park eq. (11): hybrid matrix H* of the two-port with bounded port impedances.

    ``H``: ``(N, 2, 2)`` hybrid matrix at ``s = jω`` ``(N,)``. Reading (see module docstring):
    Z_h1 = Z_h,min, Z_h2 = Z_h,max − Z_h,min, Z_e2 = Z_e,max (``"rigid"`` = ∞, so 1/Z_e2 = 0):

        h11* = Z_h2 (Z_h1 + h11) / (Z_h,max + h11)     h12* = Z_h2 h12 / (Z_h,max + h11)
        h21* = Z_h2 h21 / (Z_h,max + h11)              h22* = h22 − h12 h21/(Z_h,max + h11) + 1/Z_e2
    """
    if not isinstance(Zh_min, Impedance) or not isinstance(Zh_max, Impedance):
        raise ConfigError("Zh_min and Zh_max must be Impedance(m, b, k) objects")
    if Zh_max.is_zero:
        raise ConfigError("Zh_max = 0; expected a non-zero upper bound on the human impedance")
    zh2_imp = Zh_max.minus(Zh_min)
    zh1, zh2, zmax = Zh_min(s), zh2_imp(s), Zh_max(s)
    if isinstance(Ze_max, str):
        v.one_of("Ze_max", Ze_max, ("rigid",))
        inv_ze = np.zeros_like(s)
    elif isinstance(Ze_max, Impedance):
        if Ze_max.is_zero:
            raise ConfigError("Ze_max = 0; expected a non-zero upper bound (or 'rigid')")
        inv_ze = 1.0 / Ze_max(s)
    else:
        raise ConfigError(f"Ze_max = {Ze_max!r}; expected an Impedance or 'rigid'")
    h11, h12, h21, h22 = H[:, 0, 0], H[:, 0, 1], H[:, 1, 0], H[:, 1, 1]
    den = zmax + h11
    out = np.empty_like(H)
    out[:, 0, 0] = zh2 * (zh1 + h11) / den
    out[:, 0, 1] = zh2 * h12 / den
    out[:, 1, 0] = zh2 * h21 / den
    out[:, 1, 1] = h22 - h12 * h21 / den + inv_ze
    return out


def fstar(
    two_port: TwoPort, Zh_min: Impedance, Zh_max: Impedance, Ze_max: Termination
) -> FStarResult:
    """Cho & Park eq. (12): ``f*(ω) = −2 Re h11* Re h22* + Re(h12* h21*) + |h12* h21*| <= 0``.

    This is minus Llewellyn's third condition applied to H* of :func:`bounded_hybrid`.
    """
    Hs = bounded_hybrid(two_port.hybrid(), two_port.s, Zh_min, Zh_max, Ze_max)
    prod = Hs[:, 0, 1] * Hs[:, 1, 0]
    f = -2.0 * Hs[:, 0, 0].real * Hs[:, 1, 1].real + prod.real + np.abs(prod)
    i = int(np.argmax(f))
    bad = two_port.w[f > 0.0]
    return FStarResult(
        w=two_port.w,
        fstar=f,
        max=float(f[i]),
        argmax_w=float(two_port.w[i]),
        satisfied=bool(bad.size == 0),
        violated_w=(float(bad.min()), float(bad.max())) if bad.size else None,
    )


def scattering_singular_values(two_port: TwoPort, z0: float = 1.0) -> np.ndarray:
    """Singular values of S(jω) (Yokokohji eqs. 50-51), ``(N, 2)`` in decreasing order.

    ``z0`` [N·s/m] is the reference impedance of the waves a = (V + z0 I)/2, b = (V − z0 I)/2;
    Yokokohji uses z0 = 1. The two-port is passive at ω iff the largest one is <= 1 (for any
    z0 > 0).
    """
    S = two_port.scattering(z0=z0)
    return np.linalg.svd(S, compute_uv=False)


def is_passive(two_port: TwoPort, z0: float = 1.0, tol: float = 1e-9) -> tuple[bool, float, float]:
    """(passive, max σ, ω of the max) from :func:`scattering_singular_values`.

    ``tol``: σ up to 1 + tol counts as passive — the lossless ideal coupling of Yokokohji has
    σ = 1 exactly (eqs. 73-74 with zero intervening impedance), i.e. up to round-off.
    """
    sig = scattering_singular_values(two_port, z0)[:, 0]
    i = int(np.argmax(sig))
    return bool(sig[i] <= 1.0 + tol), float(sig[i]), float(two_port.w[i])
