"""Two-port matrices and conversions (teleop_sim.core.analysis.twoport), checked against the
textbook
closed forms the papers quote (Imaida eqs. 27-30, 33, 35; Yokokohji eq. 36, 49-52)."""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.analysis import (
    Impedance,
    TwoPort,
    convert,
    frequency_grid,
    imaida_pd,
    yokokohji_scheme,
)
from teleop_sim.core.errors import ConfigError

# Relative tolerance for algebra that is exact up to round-off: the 2×2 solves here lose at most
# a few digits to cancellation (|z11| ~ K/ω = 1e4 against O(1) results at ω = 1e-3).
RTOL = 1e-9

W = np.geomspace(1e-3, 1e3, 301)


def _asym_pd():
    # Deliberately asymmetric so that no formula can pass by symmetry: T1 ≠ T2, K_m ≠ K_s, ...
    return imaida_pd(m_m=1.3, m_s=0.7, b_m=0.1, b_s=0.2, K_m=12.0, K_s=8.0, D1_m=0.3,
                     D1_s=0.1, D2_m=0.9, D2_s=1.4, T1=0.03, T2=0.07)


def _z_closed_form(w: np.ndarray) -> np.ndarray:
    """Imaida eq. (21) with the parameters of ``_asym_pd``, written out independently."""
    s = 1j * w
    Z = np.empty((w.size, 2, 2), complex)
    Z[:, 0, 0] = 1.3 * s + 0.1 + 0.3 + 0.9 + 12.0 / s
    Z[:, 0, 1] = (12.0 / s + 0.9) * np.exp(-0.07 * s)
    Z[:, 1, 0] = (8.0 / s + 1.4) * np.exp(-0.03 * s)
    Z[:, 1, 1] = 0.7 * s + 0.2 + 0.1 + 1.4 + 8.0 / s
    return Z


def test_impedance_matches_imaida_eq21():
    Z = _asym_pd().impedance(W)
    np.testing.assert_allclose(Z, _z_closed_form(W), rtol=1e-13)


def test_hybrid_matches_imaida_eqs_27_to_30():
    s = 1j * W
    Z = _z_closed_form(W)
    z22 = Z[:, 1, 1]
    # (27)-(30): h11 = z11 − z12 z21 / z22, h12 = z12/z22, h21 = −z21/z22, h22 = 1/z22
    ref = np.empty_like(Z)
    ref[:, 0, 0] = Z[:, 0, 0] - Z[:, 0, 1] * Z[:, 1, 0] / z22
    ref[:, 0, 1] = Z[:, 0, 1] / z22
    ref[:, 1, 0] = -Z[:, 1, 0] / z22
    ref[:, 1, 1] = 1.0 / z22
    H = _asym_pd().hybrid(W)
    np.testing.assert_allclose(H, ref, rtol=RTOL)
    # and the paper's own spelled-out (28): (D2m + Km/s) e^{−sT2} / (Ms s + D1s + bs + D2s + Ks/s)
    np.testing.assert_allclose(
        H[:, 0, 1], (0.9 + 12.0 / s) * np.exp(-0.07 * s) / (0.7 * s + 0.1 + 0.2 + 1.4 + 8.0 / s),
        rtol=RTOL,
    )


def test_inverse_hybrid_is_inverse_and_delta_h_is_z11_over_z22():
    tp = _asym_pd().two_port(W)
    H, G, Z = tp.hybrid(), tp.inverse_hybrid(), tp.impedance()
    np.testing.assert_allclose(G @ H, np.broadcast_to(np.eye(2), H.shape), atol=1e-9)  # (33)
    dH = H[:, 0, 0] * H[:, 1, 1] - H[:, 0, 1] * H[:, 1, 0]
    np.testing.assert_allclose(dH, Z[:, 0, 0] / Z[:, 1, 1], rtol=RTOL)  # (35)
    # (33) element by element
    np.testing.assert_allclose(G[:, 0, 0], H[:, 1, 1] / dH, rtol=RTOL)
    np.testing.assert_allclose(G[:, 0, 1], -H[:, 0, 1] / dH, rtol=RTOL)


def test_chain_and_scattering_match_yokokohji_36_and_49():
    tp = _asym_pd().two_port(W)
    Z = tp.impedance()
    detZ = Z[:, 0, 0] * Z[:, 1, 1] - Z[:, 0, 1] * Z[:, 1, 0]
    K = tp.chain()
    # (36): K = (1/z21) [[z11, |Z|], [1, z22]]
    ref = np.stack([np.stack([Z[:, 0, 0], detZ], -1),
                    np.stack([np.ones_like(detZ), Z[:, 1, 1]], -1)], -2) / Z[:, 1, 0, None, None]
    np.testing.assert_allclose(K, ref, rtol=RTOL)
    # (49)-(50) with a = (V + I)/2, b = (V − I)/2 and V = Z I: S = (Z − I)(Z + I)^{-1}
    eye = np.eye(2)
    S_ref = (Z - eye) @ np.linalg.inv(Z + eye)
    np.testing.assert_allclose(tp.scattering(), S_ref, rtol=RTOL, atol=1e-12)


@pytest.mark.parametrize("src", ["z", "y", "h", "g", "k"])
def test_round_trip_conversions(src):
    Z = _z_closed_form(W)
    M = convert(Z, "z", src)
    for dst in ("z", "y", "h", "g", "k"):
        back = convert(convert(M, src, dst), dst, "z")
        np.testing.assert_allclose(back, Z, rtol=RTOL)


def test_round_trip_through_scattering():
    # S with z0 = 1 is ill-conditioned for |Z| >> 1: S → I − 2 Z⁻¹, so Z is stored in the
    # O(1/|Z|) deviation of S from I and comes back with a normwise error ~ eps·|Z|²/z0². The
    # bound below is that estimate with a factor-100 margin (|Z| reaches 1.3e3 at 1e3 rad/s).
    Z = _z_closed_form(W)
    back = convert(convert(Z, "z", "s"), "s", "z")
    norm = np.linalg.norm(Z, axis=(1, 2))
    err = np.linalg.norm(back - Z, axis=(1, 2))
    assert np.all(err <= 100 * np.finfo(float).eps * (1.0 + norm) ** 2 * norm)


def test_scattering_reference_impedance_is_a_free_choice_for_passivity():
    # A passive RLC-like two-port (symmetric position servo without delay) has max σ <= 1 for
    # any reference impedance z0 > 0 (Yokokohji eq. 51 holds for every normalisation).
    tp = yokokohji_scheme("position_servo", m_m=6.0, b_m=0.1, m_s=6.0, b_s=0.1).two_port(W)
    for z0 in (0.1, 1.0, 50.0):
        sig = np.linalg.svd(tp.scattering(z0=z0), compute_uv=False)
        assert sig.max() <= 1.0 + 1e-9  # round-off margin


def test_missing_matrix_raises_or_gives_nan():
    ideal = yokokohji_scheme("ideal_coupling", m_m=6.0, b_m=0.1, m_s=6.0, b_s=0.1, k1=8.0,
                             k2=70.0)
    tp = ideal.two_port(W)
    with pytest.raises(ConfigError, match=r"Z matrix .* does not exist"):
        tp.impedance()
    assert np.all(np.isnan(tp.impedance(strict=False)))
    assert not tp.exists("z").any() and not tp.exists("y").any()
    # its chain matrix exists and is the identity (Yokokohji eq. 37)
    np.testing.assert_allclose(tp.chain(), np.broadcast_to(np.eye(2), (W.size, 2, 2)),
                               atol=1e-9)


def test_from_matrix_accepts_constant_matrix():
    H = np.array([[0.0, 1.0], [-1.0, 0.0]])  # ideal transparency, Imaida (26)
    tp = TwoPort.from_matrix(W[:5], H, "h")
    np.testing.assert_allclose(tp.inverse_hybrid(), np.broadcast_to([[0, -1], [1, 0]], (5, 2, 2)),
                               atol=1e-15)  # (32): G_ideal


def test_frequency_grid_resolves_delay_phase():
    w = frequency_grid(1e-3, 1e3, 500, delay=1.5)
    assert w[0] == pytest.approx(1e-3) and w[-1] == pytest.approx(1e3)
    assert np.all(np.diff(w) > 0)
    # e^{-jω·1.5} turns every 2π/1.5 rad/s; at least 24 samples per turn everywhere
    assert np.diff(w).max() <= 2 * np.pi / 1.5 / 24 * (1 + 1e-9)


def test_impedance_helper():
    z = Impedance(2.0, 3.0, 4.0)
    s = np.array([2j])
    assert z(s)[0] == pytest.approx(2 * 2j + 3 + 4 / 2j)
    scaled = z.scaled(0.1)
    assert (scaled.m, scaled.b, scaled.k) == pytest.approx((0.2, 0.3, 0.4), rel=1e-15)
    assert Impedance(1, 1, 1).minus(Impedance(0.5, 0.5, 0.5)) == Impedance(0.5, 0.5, 0.5)
    with pytest.raises(ConfigError, match="not a passive impedance"):
        Impedance(0.1, 1, 1).minus(Impedance(0.5, 0.5, 0.5))
    with pytest.raises(ConfigError, match="expected a value >= 0"):
        Impedance(-1.0)


@pytest.mark.parametrize(
    "bad, match",
    [
        ([], "empty"),
        ([0.0, 1.0], "expected every ω > 0"),
        ([np.nan], "NaN"),
        ([[1.0, 2.0]], "1-D"),
        (["a"], "1-D array"),
    ],
)
def test_grid_validation(bad, match):
    with pytest.raises(ConfigError, match=match):
        _asym_pd().two_port(bad)


def test_convert_rejects_wrong_shape_and_kind():
    with pytest.raises(ConfigError, match="expected"):
        convert(np.zeros((3, 3)), "z", "h")
    with pytest.raises(ConfigError, match="expected one of"):
        convert(np.eye(2), "q", "h")  # type: ignore[arg-type]
