"""Cho & Park impedance controllers with force loop-back: two-port (eqs 5, 7 → 9), conventional
absolute stability (10), bounded-impedance f*(ω) (11)-(12) and the Table 2 parameter sets."""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.analysis import (
    TABLE2_COMMON,
    TABLE2_RTT,
    TABLE2_STABLE,
    TABLE2_UNSTABLE,
    Impedance,
    bounded_hybrid,
    cho_park,
    cho_park_condition_10,
    cho_park_hybrid,
    frequency_grid,
    fstar,
    llewellyn_model,
)
from teleop_sim.core.errors import ConfigError

ZH_MAX = Impedance(0.0, 6.75, 22.5)  # Sec. 5: Z_h,max = 6.75 + 22.5/s (Adams & Hannaford)
ZH_MIN = ZH_MAX.scaled(0.1)  # "the operator maintains over 10 % of Z_h,max"
ZE_MAX = Impedance(0.0, 0.0, 1e6)  # Z_e,max = 10^6/s
HALF = TABLE2_RTT / 2.0  # only T1 + T2 enters f* (through h12 h21)
W = frequency_grid(1e-3, 1e2, 3000, delay=TABLE2_RTT)


def _model(slave, rtt=TABLE2_RTT, **kw):
    return cho_park(**TABLE2_COMMON, **slave, T1=rtt / 2, T2=rtt / 2, **kw)


@pytest.mark.parametrize("slave", [TABLE2_UNSTABLE, TABLE2_STABLE])
def test_exact_model_gives_eq9(slave):
    # The kernel is derived from the control laws (5), (7) on the plants (1), (2); with an exact
    # plant model the inner loops must cancel it and leave the paper's eq. (9), whatever the
    # plant. 1e-10: the 2×2 solve of the kernel at ω = 1e-3 (|h11| ~ 40) loses a few digits.
    ref = cho_park_hybrid(W, **TABLE2_COMMON, **slave, T1=0.3, T2=1.2)
    for plant in ({}, dict(m_m=0.3, b_m=0.1, m_s=2.0, b_s=1.0)):
        H = cho_park(**TABLE2_COMMON, **slave, T1=0.3, T2=1.2, **plant).hybrid(W)
        np.testing.assert_allclose(H, ref, rtol=1e-10, atol=1e-13)


def test_model_error_enters_h11_as_derived():
    # Master plant m_m = 0.3, controller's model m̂_m = 0.2 (b exact): (1) with (5) gives
    # F_h = [(m̄_m/m̂_m)(m_m s + b_m − b̂_m) + b̄_m + k̄_m/s] V_m + k_f e^{−sT2} F_e.
    m = _model(TABLE2_STABLE, m_m=0.3, b_m=0.1, m_s=2.0, b_s=1.0, m_m_model=0.2)
    s = 1j * W
    h11 = 0.02 / 0.2 * (0.3 * s + 0.1 - 0.1) + 0.05 + 0.04 / s
    np.testing.assert_allclose(m.hybrid(W)[:, 0, 0], h11, rtol=1e-10)
    # the slave side and h12 stay as in (9): the loop-back cancels f_e^dd for any model
    ref = cho_park_hybrid(W, **TABLE2_COMMON, **TABLE2_STABLE, T1=HALF, T2=HALF)
    np.testing.assert_allclose(m.hybrid(W)[:, 0, 1], ref[:, 0, 1], rtol=1e-10)


@pytest.mark.parametrize("slave", [TABLE2_UNSTABLE, TABLE2_STABLE])
def test_llewellyn_margin_is_eq10(slave):
    m = _model(slave)
    ll = llewellyn_model(m, W)
    c10 = cho_park_condition_10(W, bbar_m=TABLE2_COMMON["bbar_m"], mbar_s=slave["mbar_s"],
                                bbar_s=slave["bbar_s"], kbar_s=slave["kbar_s"],
                                k_p=TABLE2_COMMON["k_p"], k_f=TABLE2_COMMON["k_f"],
                                rtt=TABLE2_RTT)
    np.testing.assert_allclose(ll.margin, c10, rtol=1e-9, atol=1e-15)
    # the conventional criterion is conservative: both sets fail it at RTT = 1.5 s. The slave
    # term of (10) is >= 0, so the margin is bounded below by −2 k_p k_f = −0.01 (cos = −1).
    assert not ll.stable
    assert -2 * 0.1 * 0.05 - 1e-15 <= ll.margin.min() < 0.0


def test_bounded_hybrid_reading_reproduces_the_bounded_terminations():
    # Reading Z_h1 = Z_h,min (series), Z_h2 = Z_h,max − Z_h,min (shunt), Z_e2 = Z_e,max: closing
    # the new master port of H* with ANY passive Z_x must look, from the slave port, exactly like
    # closing the original port with Z_h1 + Z_x‖Z_h2, i.e. a human impedance inside
    # [Z_h,min, Z_h,max], plus the shunt Z_e2 at the slave. Output admittance of a hybrid
    # two-port closed at port 1 by Z: h22 − h12 h21 / (h11 + Z).
    w = np.geomspace(1e-2, 1e2, 200)
    s = 1j * w
    H = _model(TABLE2_UNSTABLE).hybrid(w)
    Hs = bounded_hybrid(H, s, ZH_MIN, ZH_MAX, ZE_MAX)

    def y_out(h, z):
        return h[:, 1, 1] - h[:, 0, 1] * h[:, 1, 0] / (h[:, 0, 0] + z)

    zh1, zh2 = ZH_MIN(s), ZH_MAX.minus(ZH_MIN)(s)
    for zx in (Impedance(0.0, 0.0, 0.0), Impedance(0.1, 2.0, 5.0), Impedance(3.0, 50.0, 1e3)):
        z = zx(s)
        lhs = y_out(Hs, z) - 1.0 / ZE_MAX(s)
        rhs = y_out(H, zh1 + z * zh2 / (z + zh2)) if not zx.is_zero else y_out(H, zh1)
        np.testing.assert_allclose(lhs, rhs, rtol=1e-10)
    # Z_x → ∞ (open) gives Z_h,max: the limit of the formula with a huge Z_x
    huge = Impedance(0.0, 1e12, 0.0)(s)
    np.testing.assert_allclose(y_out(Hs, huge) - 1.0 / ZE_MAX(s), y_out(H, ZH_MAX(s)),
                               rtol=1e-8)


def test_table2_fstar_first_set_violates_at_low_frequency():
    # Sec. 5 / Fig. 5: the first ("unstable") set does not satisfy (12) at low frequencies.
    # Measured here: max f* = 5.31e-3 at 1.87 rad/s, f* > 0 for ω < 2.87 rad/s.
    res = fstar(_model(TABLE2_UNSTABLE).two_port(W), ZH_MIN, ZH_MAX, ZE_MAX)
    assert not res.satisfied
    assert res.max == pytest.approx(5.31e-3, rel=0.01)  # the reproduction's value (1 %: grid)
    assert 1.0 < res.argmax_w < 3.0
    assert res.violated_w is not None and res.violated_w[1] < 3.0


def test_table2_fstar_second_set_violates_far_less():
    # The paper says the revised set (k̄_s = 45, b̄_s = 5.5) satisfies (12) at all frequencies.
    # With RTT = T_max = 1.5 s we find a residual violation 40× smaller than the first set's
    # (max f* = 1.34e-4 at 0.72 rad/s, for ω < 1.02 rad/s): invisible at the scale of their
    # Fig. 5, but not <= 0. Bisection on the RTT puts its limit at 1.406 s (the first set's at
    # 0.708 s), see the next test.
    first = fstar(_model(TABLE2_UNSTABLE).two_port(W), ZH_MIN, ZH_MAX, ZE_MAX)
    second = fstar(_model(TABLE2_STABLE).two_port(W), ZH_MIN, ZH_MAX, ZE_MAX)
    assert second.max == pytest.approx(1.345e-4, rel=0.01)
    assert second.max < first.max / 30.0
    assert second.violated_w is not None and second.violated_w[1] < 1.1
    # both are far below 0 above the violating band (the paper's "relaxed" region)
    assert second.fstar[W > 5.0].max() < -1e-2


def test_second_set_satisfies_12_at_a_slightly_shorter_round_trip():
    # RTT = 1.35 s, below the second set's measured limit 1.406 s and above the first's 0.708 s
    w = frequency_grid(1e-3, 1e2, 3000, delay=1.35)
    res2 = fstar(_model(TABLE2_STABLE, rtt=1.35).two_port(w), ZH_MIN, ZH_MAX, ZE_MAX)
    res1 = fstar(_model(TABLE2_UNSTABLE, rtt=1.35).two_port(w), ZH_MIN, ZH_MAX, ZE_MAX)
    # f* ~ −c ω² near 0; "satisfied" within 1e-12 of 0 at the lowest grid point (ω = 1e-3)
    assert res2.max < 1e-12
    assert not res1.satisfied


def test_bounds_are_validated():
    H = _model(TABLE2_STABLE).hybrid(W[:3])
    s = 1j * W[:3]
    with pytest.raises(ConfigError, match="not a passive impedance"):
        bounded_hybrid(H, s, ZH_MAX, ZH_MIN, ZE_MAX)  # min and max swapped
    with pytest.raises(ConfigError, match="Zh_max = 0"):
        bounded_hybrid(H, s, Impedance(), Impedance(), ZE_MAX)
    with pytest.raises(ConfigError, match="expected one of rigid"):
        bounded_hybrid(H, s, ZH_MIN, ZH_MAX, "soft")  # type: ignore[arg-type]
    # rigid = infinite Z_e,max: the 1/Z_e2 term vanishes
    np.testing.assert_allclose(bounded_hybrid(H, s, ZH_MIN, ZH_MAX, "rigid")[:, 1, 1],
                               bounded_hybrid(H, s, ZH_MIN, ZH_MAX, ZE_MAX)[:, 1, 1]
                               - 1.0 / ZE_MAX(s), rtol=1e-12)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(mbar_m=0.0), "mbar_m = 0; expected a value > 0"),
        (dict(T1=-0.5), "T1 = -0.5 s; expected a value >= 0"),
        (dict(bbar_s=-1.0), "bbar_s = -1; expected a value >= 0"),
        (dict(m_m=1.0), "plant parameters incomplete"),
        (dict(m_m=-1.0, b_m=0.0, m_s=1.0, b_s=0.0), "m_m = -1 kg"),
        (dict(m_s_model=1.0), "needs the plant"),
    ],
)
def test_rejects_bad_parameters(kw, match):
    p = {**TABLE2_COMMON, **TABLE2_STABLE, **kw}
    with pytest.raises(ConfigError, match=match):
        cho_park(**p)
