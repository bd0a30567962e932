"""Imaida & Senda PD teleoperator: two-port, Table 2 limits, conditions (13)-(18), (22)-(24),
and the paper's numbers (Sec. 3.1, Table 3: M = 1 kg, b = 0, T = 0.05 s, K = 10 N/m)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from teleop_sim.core.analysis import (
    frequency_grid,
    imaida_condition_15,
    imaida_condition_16,
    imaida_condition_24,
    imaida_h11_dc,
    imaida_hybrid_limits,
    imaida_min_D1,
    imaida_pd,
    imaida_rhs_24,
    imaida_satisfies_24,
    imaida_sup_rhs_24,
    llewellyn,
    llewellyn_model,
    transparency_deviation,
)
from teleop_sim.core.errors import ConfigError

K, T = 10.0, 0.05
TYPE_A = dict(m_m=1.0, m_s=1.0, K=K, D1=0.5, D2=0.0, T=T)  # Table 3, type A
TYPE_B = dict(m_m=1.0, m_s=1.0, K=K, D1=0.02, D2=1.0, T=T)  # Table 3, type B


def test_h11_dc_matches_the_paper():
    # Sec. 3.1: "The magnitude of h11 at ω → 0 is 2.0 with a type A controller, while it is 1.04
    # with a type B controller." Table 2: D1m + Km(D1s + bs)/Ks + Km(T1 + T2).
    assert imaida_h11_dc(imaida_pd(**TYPE_A)) == pytest.approx(2.0, rel=1e-15)
    assert imaida_h11_dc(imaida_pd(**TYPE_B)) == pytest.approx(1.04, rel=1e-15)


@pytest.mark.parametrize("params, dc", [(TYPE_A, 2.0), (TYPE_B, 1.04)])
def test_h11_dc_is_the_limit_of_the_sampled_h11(params, dc):
    # h11(jω) = h11(0) + O(ω): at ω = 1e-6 rad/s the first-order term is ~1e-6 × (scale ~ 10),
    # so 1e-4 relative leaves two decades of margin while a wrong limit would miss by O(1).
    h = imaida_pd(**params).hybrid(np.array([1e-6]))[0, 0, 0]
    assert abs(h) == pytest.approx(dc, rel=1e-4)
    assert abs(np.angle(h)) < 1e-4  # Table 2: phase 0


def test_table2_limits_with_asymmetric_gains_and_b():
    # Table 2 prints D1m (not D1m + b_m) in h11; expanding (27) gives D1m + b_m. An asymmetric
    # case with b ≠ 0 separates the two readings (they differ by b_m = 0.3).
    m = imaida_pd(m_m=2.0, m_s=0.5, b_m=0.3, b_s=0.2, K_m=6.0, K_s=9.0, D1_m=0.4, D1_s=0.1,
                  D2_m=0.7, D2_s=0.2, T1=0.02, T2=0.08)
    lim = imaida_hybrid_limits(m)
    w = np.array([1e-7])
    H, G = m.hybrid(w)[0], m.inverse_hybrid(w)[0]
    # tolerances: first-order terms in ω = 1e-7 are ~1e-6 relative
    assert H[0, 0].real == pytest.approx(lim["h11"], rel=1e-5)
    assert lim["h11"] == pytest.approx(0.4 + 0.3 + 6.0 / 9.0 * 0.3 + 6.0 * 0.1, rel=1e-15)
    assert H[0, 1].real == pytest.approx(lim["h12"], rel=1e-5)  # K_m/K_s
    assert H[1, 0].real == pytest.approx(lim["h21"], rel=1e-5)  # −1
    assert abs(H[1, 1]) / 1e-7 == pytest.approx(lim["h22_slope"], rel=1e-5)  # ω/K_s
    assert np.angle(H[1, 1]) == pytest.approx(math.pi / 2, abs=1e-4)
    assert abs(G[0, 0]) / 1e-7 == pytest.approx(lim["g11_slope"], rel=1e-5)  # ω/K_m
    assert G[0, 1].real == pytest.approx(lim["g12"], rel=1e-5)
    assert G[1, 0].real == pytest.approx(lim["g21"], rel=1e-5)  # K_s/K_m
    assert G[1, 1].real == pytest.approx(lim["g22"], rel=1e-5)


def test_high_frequency_asymptotes():
    # Table 2, ω → ∞: |h11| → M_m ω, |h22| → 1/(M_s ω); at ω = 1e5 the next terms are
    # (b + D1 + D2)/(M ω) ~ 1e-5 relative.
    w = np.array([1e5])
    H = imaida_pd(**TYPE_B).hybrid(w)[0]
    assert abs(H[0, 0]) == pytest.approx(1e5, rel=1e-4)
    assert abs(H[1, 1]) == pytest.approx(1e-5, rel=1e-4)


def test_min_D1_type_a_is_KT():
    # (18): D1 + b >= K T, and with D2 = 0 the sup of (24)'s right side is its ω → 0 limit K T.
    assert imaida_min_D1(K, T, 0.0) == pytest.approx(K * T, rel=1e-15)
    assert imaida_min_D1(K, T, 0.0, b=0.1) == pytest.approx(K * T - 0.1, rel=1e-14)


def test_type_b_design_satisfies_24():
    # Sec. 3.1: D1 = 0.02 at D2 = 1 satisfies (24) (Fig. 5); measured D1_min = 0.01407.
    ok, d1min = imaida_satisfies_24(imaida_pd(**TYPE_B))
    assert ok
    assert 0.0 < d1min < 0.02


def test_sup_of_24_against_a_dense_independent_grid():
    # The solver's value must equal the max over a fine grid of ω up to the error of that grid:
    # the grid max is a lower bound, off by at most |f''|·Δx²/8 ~ 1e-2·(1e-4)²/8 in x = ωT.
    x = np.linspace(1e-6, 60.0, 600_001)
    for d2 in (0.1, 0.25, 0.5, 1.0):
        sup, w_star = imaida_sup_rhs_24(K=K, T=T, D2=d2)
        grid_max = float(np.max(imaida_rhs_24(x / T, K=K, T=T, D2=d2)))
        assert grid_max <= sup + 1e-13
        assert sup - grid_max < 1e-9
        if w_star > 0:
            assert imaida_rhs_24(np.array([w_star]), K=K, T=T, D2=d2)[0] == pytest.approx(
                sup, abs=1e-13)


def test_min_D1_decreases_with_D2_fig4():
    # Fig. 4 (T = 0.05 s, K = 10 N/m, D2 = 0 ... 1): D1 can be set smaller as D2 grows, but
    # D1 + b never reaches 0 for K > 0.
    d2s = [0.0, 0.1, 0.25, 0.5, 1.0, 2.0, 5.0]
    mins = [imaida_min_D1(K, T, d2) for d2 in d2s]
    assert all(a > b for a, b in itertools.pairwise(mins))
    assert all(m > 0.0 for m in mins)
    # measured values (the reproduction, not a target): 0.5, 0.3, 0.0818, 0.0316, 0.0141
    np.testing.assert_allclose(mins[:5], [0.5, 0.3, 0.08176, 0.03155, 0.01407], rtol=1e-3)


def test_condition_23_equals_llewellyn_on_the_impedance_matrix():
    # Llewellyn's 3rd condition on Z (21) for the symmetric case is 2× [(D1+b+D2)² − (D2 cos ωT
    # − (K/ω) sin ωT)²], i.e. (23); computed here from the sampled Z, independently of (24).
    p = dict(m_m=1.0, m_s=1.0, b_m=0.2, b_s=0.2, K=K, D1=0.05, D2=0.6, T=T)
    w = frequency_grid(1e-2, 1e3, 2000, delay=2 * T)
    ll = llewellyn(imaida_pd(**p).two_port(w), representation="z")
    rhs = 0.6 * np.cos(w * T) - K / w * np.sin(w * T)
    np.testing.assert_allclose(ll.margin, 2 * ((0.05 + 0.2 + 0.6) ** 2 - rhs**2), rtol=1e-9,
                               atol=1e-9)
    # and (24)'s margin has the same sign wherever it is not ~0
    m24 = imaida_condition_24(w, K=K, T=T, D1=0.05, D2=0.6, b=0.2)
    big = np.abs(m24) > 1e-9
    assert np.all(np.sign(m24[big]) == np.sign(ll.margin[big]))


def test_condition_15_equals_llewellyn_for_type_a_asymmetric():
    # Type A with T1 ≠ T2: only T1 + T2 enters (Table 7), (15) is Llewellyn's condition / 2.
    p = dict(m_m=1.0, m_s=2.0, b_m=0.1, b_s=0.3, K_m=5.0, K_s=20.0, D1_m=0.4, D1_s=0.6,
             T1=0.01, T2=0.09)
    w = frequency_grid(1e-2, 1e3, 2000, delay=0.1)
    ll = llewellyn(imaida_pd(**p).two_port(w), representation="z")
    m15 = imaida_condition_15(w, K_m=5.0, K_s=20.0, D1_m=0.4, D1_s=0.6, b_m=0.1, b_s=0.3,
                              T1=0.01, T2=0.09)
    np.testing.assert_allclose(ll.margin, 2 * m15, rtol=1e-9, atol=1e-9)
    # (16): the delay-only bound; (0.5)(0.9) − 100·0.01/4 = 0.2 > 0, so (15) holds everywhere
    assert imaida_condition_16(K_m=5.0, K_s=20.0, D1_m=0.4, D1_s=0.6, b_m=0.1, b_s=0.3,
                               T1=0.01, T2=0.09) == pytest.approx(0.45 - 0.25, rel=1e-12)
    assert np.all(m15 > 0)


def test_llewellyn_verdict_flips_at_min_D1():
    # D1 just above / below the solver's D1_min must pass / fail Llewellyn on a grid that contains
    # the worst frequency (ω* from the solver), for D2 = 1 (the type B design).
    d1min = imaida_min_D1(K, T, 1.0)
    _, w_star = imaida_sup_rhs_24(K=K, T=T, D2=1.0)
    w = np.union1d(frequency_grid(1e-2, 1e3, 3000, delay=2 * T), [w_star])
    above = llewellyn_model(imaida_pd(m_m=1, m_s=1, K=K, D1=d1min + 1e-4, D2=1.0, T=T), w)
    below = llewellyn_model(imaida_pd(m_m=1, m_s=1, K=K, D1=d1min - 1e-4, D2=1.0, T=T), w)
    assert above.stable and not below.stable
    assert below.worst_w == pytest.approx(w_star, rel=0.02)


def test_llewellyn_eta_is_representation_invariant():
    w = frequency_grid(1e-2, 1e3, 1000, delay=2 * T)
    tp = imaida_pd(**TYPE_B).two_port(w)
    eta_h = llewellyn(tp, representation="h").eta
    eta_z = llewellyn(tp, representation="z").eta
    eta_g = llewellyn(tp, representation="g").eta
    np.testing.assert_allclose(eta_h, eta_z, rtol=1e-9)
    np.testing.assert_allclose(eta_g, eta_z, rtol=1e-9)


def test_scaled_teleoperator_appendix_a():
    # (38): master params = (k/n) × slave params; then ΔH = k/n at every ω (40) and the DC
    # values of h12, h21 are the scaled ideal ones k, −1/n (37).
    k, n = 2.0, 0.5
    r = k / n
    m = imaida_pd(m_m=r * 1.5, m_s=1.5, b_m=r * 0.2, b_s=0.2, K_m=r * 8.0, K_s=8.0,
                  D1_m=r * 0.6, D1_s=0.6, T1=0.02, T2=0.02, n=n)
    H = m.hybrid(np.geomspace(1e-2, 1e3, 50))
    dH = H[:, 0, 0] * H[:, 1, 1] - H[:, 0, 1] * H[:, 1, 0]
    np.testing.assert_allclose(dH, r, rtol=1e-9)
    lim = imaida_hybrid_limits(m)
    assert lim["h12"] == pytest.approx(k) and lim["h21"] == pytest.approx(-1.0 / n)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(m_m=-1.0), "m_m = -1 kg; expected a value > 0"),
        (dict(T=-0.1), "T = -0.1 s; expected a value >= 0"),
        (dict(K=-1.0), "K_m = -1 N/m; expected a value >= 0"),
        (dict(K_m=3.0), "give either K"),
        (dict(D1=True), "expected a finite real number"),
        (dict(b_s=float("nan")), "expected a finite real number"),
        (dict(n=0.0), "n = 0; expected a value > 0"),
    ],
)
def test_rejects_nonphysical_parameters(kw, match):
    p = {**TYPE_B, **kw}
    with pytest.raises(ConfigError, match=match):
        imaida_pd(**p)


def test_condition_functions_reject_bad_input():
    with pytest.raises(ConfigError, match="T = -1 s"):
        imaida_min_D1(10.0, -1.0, 0.0)
    with pytest.raises(ConfigError, match="empty"):
        imaida_rhs_24([], K=1.0, T=1.0, D2=0.0)
    with pytest.raises(ConfigError, match="symmetric"):
        imaida_satisfies_24(imaida_pd(m_m=1, m_s=1, K_m=1.0, K_s=2.0, T=0.1))


def test_type_b_is_closer_to_ideal_h11_at_low_frequency():
    # Sec. 3.1 / Fig. 6: in the low-frequency region |h11| is closer to the ideal 0 for type B
    # (1.04 vs 2.0 at DC); in the high-frequency region both approach M ω.
    w = np.array([1e-2, 0.1, 1e4])
    dev_a = transparency_deviation(imaida_pd(**TYPE_A).two_port(w))
    dev_b = transparency_deviation(imaida_pd(**TYPE_B).two_port(w))
    assert np.all(dev_b["h11"][:2] < dev_a["h11"][:2])
    assert dev_a["h11"][2] == pytest.approx(dev_b["h11"][2], rel=1e-3)
    # ideal DC values of h12 (1) and h21 (−1) are met by both (K_m = K_s), to O(ω)
    assert dev_b["h12"][0] < 1e-2 and dev_b["h21"][0] < 1e-2
