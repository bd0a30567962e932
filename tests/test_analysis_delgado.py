"""Delgado et al. (γ-)4C: zero-delay poles (eq. 11, Table 1), the 4C two-port (eqs. 5-6, 12,
26), the μ-test under time-varying delay (eqs. 17-21) and γ_min (Fig. 14)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from teleop_sim.core.analysis import (
    closed_loop_spectral_radius,
    delgado_4c,
    delgado_characteristic_polynomial,
    delgado_G,
    delgado_gamma_min,
    delgado_gamma_min_map,
    delgado_mu_test,
    delgado_poles,
    delgado_scheme,
    kao_rantzer_phi,
)
from teleop_sim.core.errors import ConfigError

# Table 1: P_m = P_s = P = 0.001 s² + 0.02 s, C_m = C_s = K = 0.1, K' = 0
PLANT = dict(M_m=0.001, B_m=0.02)
K = 0.1
OMNI = dict(M_m=0.00118, B_m=0.0199)  # eq. (23), identified Phantom Omni (machine units)


def _poles(scheme, gamma=None):
    return delgado_poles(delgado_scheme(scheme, K=K, **PLANT, gamma=gamma))


def test_table1_poles_of_simple_roots():
    # Simple roots: numpy.roots is accurate to ~1e-12 relative; 1e-8 absolute [1/s] is ample.
    pe = _poles("PE")
    np.testing.assert_allclose(pe, [-20, -10 - 10j, -10 + 10j, 0], atol=1e-8)
    # FP, PF: P² + PK + K² = 0 → P = K e^{±j2π/3}; s = −10 ± sqrt(100 + 1000 P) exactly
    exact = []
    for p in (K * np.exp(2j * np.pi / 3), K * np.exp(-2j * np.pi / 3)):
        r = np.sqrt(100.0 + 1000.0 * p)
        exact += [-10 + r, -10 - r]
    exact = np.sort_complex(np.array(exact))
    for scheme in ("FP", "PF"):
        got = np.sort_complex(_poles(scheme))
        np.testing.assert_allclose(got, exact, atol=1e-8)
        # the paper's rounded values: −18.7 ± 5i, −1.3 ± 5i (rounding to 0.1 → 0.05)
        np.testing.assert_allclose(np.sort(got.real), [-18.7, -18.7, -1.3, -1.3], atol=0.05)
        np.testing.assert_allclose(np.sort(np.abs(got.imag)), [5, 5, 5, 5], atol=0.05)


@pytest.mark.parametrize("scheme", ["3C-i", "3C-ii"])
def test_table1_poles_3c(scheme):
    # 0, −20 and a double root at −10: a double root is found to ~sqrt(eps)·10 ≈ 1e-7.
    got = _poles(scheme)
    np.testing.assert_allclose(np.sort(got.real), [-20, -10, -10, 0], atol=1e-6)
    np.testing.assert_allclose(got.imag, 0, atol=1e-6)


def test_table1_gamma_4c_quadruple_pole():
    # Δ_Λ = (P + K)²(1 − 1/γ) = 1e-6 (1 − 1/γ)(s + 10)⁴: coefficients checked exactly, the roots
    # with the conditioning of a 4-fold root, eps^(1/4)·|root| ≈ 1e-3 (measured 3e-3): 1e-2.
    g = 1.07
    c = delgado_characteristic_polynomial(delgado_scheme("gamma-4C", K=K, **PLANT, gamma=g))
    ref = 1e-6 * (1 - 1 / g) * np.array([1e4, 4e3, 600.0, 40.0, 1.0])  # (s+10)^4 ascending
    np.testing.assert_allclose(c, ref, rtol=1e-12)
    np.testing.assert_allclose(_poles("gamma-4C", g), -10.0, atol=1e-2)


def test_remark6_poles_with_different_plants():
    # Remark 6: with P_m ≠ P_s the γ-4C poles are those of (M_m s² + B_m s + K)(M_s s² + B_s s + K)
    m = delgado_scheme("gamma-4C", K=K, M_m=0.001, B_m=0.02, M_s=0.001 / 3, B_s=0.04, gamma=12)
    ref = np.concatenate([np.roots([0.001, 0.02, K]), np.roots([0.001 / 3, 0.04, K])])
    np.testing.assert_allclose(np.sort_complex(delgado_poles(m)), np.sort_complex(ref),
                               atol=1e-6)


def test_gamma_4c_impedance_matches_eq26():
    # Position form f = Z x of (12) for γ-4C: (1/(1+K')) [[P+K, −(P+K)/γ], [−(P+K), P+K]].
    # (26) prints the prefactor 1/(1+K')²; with Λ of (11) and Δ_Z = (1+C5)(1+C6) it is
    # 1/(1+K') — the two agree for the paper's K' = 0 (K' = 0.5 here separates them).
    g, kp = 3.0, 0.5
    w = np.geomspace(1e-2, 1e3, 60)
    s = 1j * w
    P = 0.001 * s**2 + 0.02 * s
    m = delgado_scheme("gamma-4C", K=K, **PLANT, gamma=g, K_prime=kp)
    Zpos = np.empty((w.size, 2, 2), complex)
    Zpos[:, 0, 0], Zpos[:, 0, 1] = P + K, -(P + K) / g
    Zpos[:, 1, 0], Zpos[:, 1, 1] = -(P + K), P + K
    Zpos /= 1 + kp
    # port variables: I1 = s x_m, I2 = −s x_s, V1 = f_h, V2 = −f_e
    sign = np.array([[1, -1], [-1, 1]])
    np.testing.assert_allclose(m.impedance(w), Zpos * sign / s[:, None, None], rtol=1e-12)


def test_constant_delay_enters_the_4c_kernel():
    # With delays the cross terms gain e^{−sT}: z12 (master row, slave position) ∝ e^{−sT2}.
    w = np.geomspace(1e-1, 1e2, 40)
    z0 = delgado_scheme("PE", K=K, **PLANT).impedance(w)
    zd = delgado_scheme("PE", K=K, **PLANT, T1=0.01, T2=0.03).impedance(w)
    np.testing.assert_allclose(zd[:, 0, 1], z0[:, 0, 1] * np.exp(-0.03j * w), rtol=1e-12)
    np.testing.assert_allclose(zd[:, 1, 0], z0[:, 1, 0] * np.exp(-0.01j * w), rtol=1e-12)


def test_G_structure_eq18():
    m = delgado_scheme("gamma-4C", K=K, **PLANT, gamma=12)
    w = np.array([3.0])
    G = delgado_G(m, w)[0]
    s = 3j
    P = 0.001 * s**2 + 0.02 * s
    assert G[0, 2] == pytest.approx((-K / 12) / (P + K))
    assert G[1, 3] == pytest.approx(P * (-1 / 12) / (P + K))
    assert G[3, 1] == pytest.approx(-P * 1.0 / (P + K))
    assert np.all(G[:2, :2] == 0) and np.all(G[2:, 2:] == 0)


def test_kao_rantzer_multiplier_limits():
    # φ ≈ h s at low ω (|φ| = h ω), → k = 1 + 1/sqrt(1 − d) at high ω (eq. 19). Tolerances: the
    # next terms are O(hω/sqrt(kc)) at low ω and O(sqrt(kc)/(hω)) at high ω, both ~1e-4 here.
    h, d, c = 0.5, 0.45, 1.0
    k = 1 + 1 / math.sqrt(1 - d)
    lo = kao_rantzer_phi(np.array([1e-4]), h, d, c)[0]
    hi = kao_rantzer_phi(np.array([1e5]), h, d, c)[0]
    assert abs(lo) == pytest.approx(h * 1e-4, rel=1e-3)
    assert abs(hi) == pytest.approx(k, rel=1e-3)
    # |φ(jω)|² = k² (x⁴ + c² x²)/(x⁴ + k² c²), x = hω, because a² = 2 k c
    x = 0.5 * 7.0
    ref = k * math.sqrt((x**4 + c**2 * x**2) / (x**4 + k**2 * c**2))
    assert abs(kao_rantzer_phi(np.array([7.0]), h, d, c)[0]) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("plant", [PLANT, OMNI])
def test_mu_test_experiment_gamma_12_passes_and_1_07_fails(plant):
    # Sec. 6: γ = 12 with h_max = 0.5 s, d = 0.45 (their experiment) is robustly stable.
    ok = delgado_mu_test(delgado_scheme("gamma-4C", K=K, **plant, gamma=12), 0.5, 0.45)
    bad = delgado_mu_test(delgado_scheme("gamma-4C", K=K, **plant, gamma=1.07), 0.5, 0.45)
    assert ok.nominal_stable and ok.passes and ok.Gamma < 1.0
    assert bad.nominal_stable and not bad.passes and bad.Gamma > 1.0


def test_mu_bound_closed_form_for_identical_plants():
    # For P_m = P_s the γ-4C closed loop has ρ((I+G)⁻¹G) = 1/(√γ − 1) at EVERY ω (the transparent
    # structure makes it frequency independent), so Γ = sup|φ|·ρ and the best multiplier is the
    # c → 0 limit, sup|φ| → k: Γ = k/(√γ − 1). Measured Γ(γ = 12) = 0.9530.
    g, h, d = 12.0, 0.5, 0.45
    k = 1 + 1 / math.sqrt(1 - d)
    m = delgado_scheme("gamma-4C", K=K, **PLANT, gamma=g)
    w = np.geomspace(1e-3, 1e5, 500)
    np.testing.assert_allclose(closed_loop_spectral_radius(m, w), 1 / (math.sqrt(g) - 1),
                               rtol=1e-9)
    res = delgado_mu_test(m, h, d)
    # the c search stops at c = 1e-6, where sup|φ| exceeds k by O(c²): 1e-9 relative
    assert res.Gamma == pytest.approx(k / (math.sqrt(g) - 1), rel=1e-9)
    assert res.c_at_limit


def test_schemes_with_a_pole_at_zero_fail_nominal_stability():
    res = delgado_mu_test(delgado_scheme("PE", K=K, **PLANT), 0.5, 0.45)
    assert not res.nominal_stable and not res.passes


def test_gamma_min_equals_closed_form_and_ignores_h_max():
    # From the closed form above: γ_min = (1 + k)², k = 1 + 1/sqrt(1 − d) — 11.21 at d = 0.45,
    # so the experiment's γ = 12 sits just above it. It does not depend on h_max (the bound is
    # reached at high frequency, where |φ| → k for any h_max), nor on the Fig. 12 plant mismatch
    # P_s = (M/3) s² + 2 B s (the high-frequency ρ is the same). Bisection rtol 1e-3.
    for d in (0.1, 0.45):
        ref = (2 + 1 / math.sqrt(1 - d)) ** 2
        for h in (0.05, 0.5):
            g = delgado_gamma_min(h, d, K=K, **PLANT, n=600)
            assert g == pytest.approx(ref, rel=2e-3)
            assert ref <= g * (1 + 1e-12)  # bisection returns a passing γ
    g_mis = delgado_gamma_min(0.5, 0.45, K=K, M_m=0.001, B_m=0.02, M_s=0.001 / 3, B_s=0.04,
                              n=600)
    assert g_mis == pytest.approx((2 + 1 / math.sqrt(0.55)) ** 2, rel=2e-3)


def test_gamma_min_map_shape_and_monotone_in_d():
    hs, ds = np.array([0.1, 0.5]), np.array([0.0, 0.3, 0.6])
    gm = delgado_gamma_min_map(hs, ds, K=K, **PLANT, n=400, rtol=1e-2)
    assert gm.shape == (3, 2)
    assert np.all(np.diff(gm, axis=0) > 0)  # larger delay rate → larger γ_min
    np.testing.assert_allclose(gm[:, 0], gm[:, 1], rtol=2e-2)  # h_max plays no role


def test_delgado_rejects_bad_input():
    with pytest.raises(ConfigError, match="gamma > 1"):
        delgado_scheme("gamma-4C", K=K, **PLANT, gamma=1.0)
    with pytest.raises(ConfigError, match="needs gamma"):
        delgado_scheme("gamma-4C", K=K, **PLANT)
    with pytest.raises(ConfigError, match="expected one of PE"):
        delgado_scheme("5C", K=K, **PLANT)
    with pytest.raises(ConfigError, match=re.escape("M_m = -0.001; expected a value > 0")):
        delgado_scheme("PE", K=K, M_m=-0.001, B_m=0.02)
    with pytest.raises(ConfigError, match="d = 1; expected 0 <= d < 1"):
        delgado_mu_test(delgado_scheme("gamma-4C", K=K, **PLANT, gamma=12), 0.5, 1.0)
    with pytest.raises(ConfigError, match=re.escape("h_max = -0.1 s")):
        delgado_mu_test(delgado_scheme("gamma-4C", K=K, **PLANT, gamma=12), -0.1, 0.2)
    with pytest.raises(ConfigError, match="ill-posed"):
        delgado_poles(delgado_4c(C1=K, C2=-1.0, C3=1.0, C4=-K, C_m=K, C_s=K, **PLANT))
    with pytest.raises(ConfigError, match="empty"):
        delgado_G(delgado_scheme("PE", K=K, **PLANT), [])
