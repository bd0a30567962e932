"""Yokokohji & Yoshikawa: general form (5)-(6), network closed forms (15)-(20), (36), (52),
maneuverability (38)-(47), ideal coupling (65)-(66), intervening impedance (70)-(74)."""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.analysis import (
    YOKOKOHJI_GAIN_NAMES,
    Impedance,
    intervening_singular_values,
    is_passive,
    maneuverability_indices,
    scattering_singular_values,
    terminated_responses,
    yokokohji,
    yokokohji_characteristic_polynomial,
    yokokohji_network,
    yokokohji_preset,
    yokokohji_scattering,
    yokokohji_scheme,
)
from teleop_sim.core.errors import ConfigError

PLANT = dict(m_m=6.0, b_m=0.1, m_s=6.0, b_s=0.1)  # Sec. IV-B
Z_G = Impedance(2.0, 2.0, 10.0)  # operator m_op, b_op, c_op (Sec. IV-B)
OBJECTS = {
    "object 1": Impedance(0.5, 0.1, 1.0),
    "object 2": Impedance(3.0, 1.0, 50.0),
    "object 3": Impedance(1.0e4, 2.0e4, 4.0e4),
}
LOADS = {"free": "free", **OBJECTS, "rigid": "rigid"}
CONVENTIONAL = ("position_servo", "force_reflection", "force_reflecting_servo")
W = np.geomspace(1e-2, 1e3, 400)
CASE3 = dict(k1=8.0, k2=70.0, m_hat=2.0, b_hat=1.0, c_hat=0.0, lam=0.21)  # Sec. VI-D case 3


def _random_gains(seed: int) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    return {n: float(rng.normal(scale=3.0)) for n in YOKOKOHJI_GAIN_NAMES}


def _z_from_network(net):
    Z = np.empty((net["D_Z"].size, 2, 2), complex)
    Z[:, 0, 0], Z[:, 0, 1] = net["N11"], net["N12"]
    Z[:, 1, 0], Z[:, 1, 1] = net["N21"], net["N22"]
    return Z / net["D_Z"][:, None, None]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_matches_closed_forms_15_to_20(seed):
    # arbitrary 16 gains: the kernel solve (14) against the closed forms; det N = D_Y D_Z is the
    # identity (19)-(20) need (and what fixes the garbled (16)).
    m = yokokohji(**PLANT, **_random_gains(seed))
    net = yokokohji_network(m, W)
    np.testing.assert_allclose(m.impedance(W), _z_from_network(net), rtol=1e-9)
    detN = net["N11"] * net["N22"] - net["N12"] * net["N21"]
    np.testing.assert_allclose(detN, net["D_Y"] * net["D_Z"], rtol=1e-9)
    Y = m.two_port(W).admittance()
    np.testing.assert_allclose(Y[:, 0, 0], net["N22"] / net["D_Y"], rtol=1e-9)  # (20)
    np.testing.assert_allclose(m.two_port(W).scattering(), yokokohji_scattering(m, W),
                               rtol=1e-9, atol=1e-12)  # (52)


@pytest.mark.parametrize("name", CONVENTIONAL)
def test_terminated_responses_match_38_to_47(name):
    m = yokokohji_scheme(name, **PLANT)
    net = yokokohji_network(m, W)
    s = 1j * W
    zg = Z_G(s)
    for zl_imp in OBJECTS.values():
        zl = zl_imp(s)
        r = terminated_responses(m.two_port(W), Z_G, zl_imp)
        den = s**2 * (net["D_Y"] + net["N11"] * zl + net["N22"] * zg + net["D_Z"] * zl * zg)
        np.testing.assert_allclose(r["G_mp"], s * (net["N22"] + net["D_Z"] * zl) / den,
                                   rtol=1e-8)  # (38)
        np.testing.assert_allclose(r["G_sp"], s * net["N21"] / den, rtol=1e-8)  # (39)
        np.testing.assert_allclose(r["G_mf"], s**2 * (net["D_Y"] + net["N11"] * zl) / den,
                                   rtol=1e-8)  # (40)
        np.testing.assert_allclose(r["G_sf"], s**2 * net["N21"] * zl / den, rtol=1e-8)  # (41)
    free = terminated_responses(m.two_port(W), Z_G, "free")
    den0 = s**2 * (net["D_Y"] + net["N22"] * zg)
    np.testing.assert_allclose(free["G_mp"] - free["G_sp"], s * (net["N22"] - net["N21"]) / den0,
                               rtol=1e-8)  # (44)
    rigid = terminated_responses(m.two_port(W), Z_G, "rigid")
    np.testing.assert_allclose(rigid["G_mp"] - rigid["G_sp"],
                               net["D_Z"] / (s * (net["N11"] + net["D_Z"] * zg)), rtol=1e-8)  # (46)
    np.testing.assert_allclose(rigid["G_mf"] - rigid["G_sf"],
                               (net["N11"] - net["N21"]) / (net["N11"] + net["D_Z"] * zg),
                               rtol=1e-8)  # (47)


def test_ideal_coupling_is_ideal_response_III():
    # (65)-(66): D_Z = D_Y = 0 and N11 = N21 = N22 (conditions A-D), K = I (37), J_p = J_f = 0
    # for any Z_L. "Zero" is relative to the conventional schemes' J (>= 0.02 and >= 200): the
    # residue is round-off, < 1e-12 of those.
    m = yokokohji_scheme("ideal_coupling", **PLANT, k1=8.0, k2=70.0)
    net = yokokohji_network(m, W)
    scale = np.abs(net["N11"])
    assert np.all(np.abs(net["D_Z"]) < 1e-12) and np.all(np.abs(net["D_Y"]) < 1e-12 * scale**2)
    np.testing.assert_allclose(net["N21"], net["N11"], rtol=1e-12)
    np.testing.assert_allclose(net["N22"], net["N11"], rtol=1e-12)
    for load in LOADS.values():
        jp, jf = maneuverability_indices(m, Z_G, load, n=4000)
        assert jp < 1e-12 * 0.02 and jf < 1e-12 * 200
    # lossless: both singular values of S are exactly 1 ((73)-(74) with zero intervening Z, λ=0)
    np.testing.assert_allclose(scattering_singular_values(m.two_port(W)), 1.0, atol=1e-9)


def test_intervening_impedance_singular_values_73_74():
    # (70)-(71) built from the 16 gains; the singular values of the resulting S must equal the
    # paper's closed forms, which do not involve the arm masses at all.
    for plant in (PLANT, dict(m_m=2.0, b_m=0.5, m_s=9.0, b_s=0.0)):
        m = yokokohji_scheme("intervening_impedance", **plant, **CASE3)
        sv = scattering_singular_values(m.two_port(W))
        s1, s2 = intervening_singular_values(W, **CASE3)
        ref = np.sort(np.stack([s1, s2], 1), axis=1)[:, ::-1]
        np.testing.assert_allclose(sv, ref, rtol=1e-9, atol=1e-12)
        ok, smax, _ = is_passive(m.two_port(W))
        assert ok and smax <= 1.0  # (73)-(74) <= 1: passive
        # (72): S is symmetric with equal diagonal (α, β structure)
        S = m.two_port(W).scattering()
        np.testing.assert_allclose(S[:, 0, 0], S[:, 1, 1], rtol=1e-9)
        np.testing.assert_allclose(S[:, 0, 1], S[:, 1, 0], rtol=1e-9)


@pytest.mark.parametrize("velocity", ["relative", "local"])
def test_fig4_ordering_of_conventional_schemes(velocity):
    # Sec. IV-B: "Symmetric position servo type shows small J_p but J_f is large. Force-
    # reflecting servo types give larger J_p than symmetric position servo types, but J_f is
    # smaller than the other two schemes." (ω_max = 100 Hz, 1/T = 50 Hz), for every load.
    J = {n: {ln: maneuverability_indices(yokokohji_scheme(n, **PLANT, velocity=velocity),
                                         Z_G, load, n=6000)
             for ln, load in LOADS.items()} for n in CONVENTIONAL}
    for ln in LOADS:
        pos, fr, frs = (J[n][ln] for n in CONVENTIONAL)
        assert pos[0] < frs[0], ln
        assert frs[1] < pos[1] and frs[1] < fr[1], ln


def test_closed_loop_stability_of_the_two_gain_readings():
    # The OCR'd gains ("local" velocity damping) make force reflection and the force-reflecting
    # servo unstable with object 2 (roots with Re s = +0.046 and +0.003 1/s), although Sec. VI-D
    # simulates the force-reflecting servo on object 2; with the velocity-error servo
    # ("relative"; the default is the printed "local") every scheme is stable with every load.
    def max_re(name, velocity, load):
        m = yokokohji_scheme(name, **PLANT, velocity=velocity)
        zl = load if isinstance(load, str) else (load.m, load.b, load.k)
        c = np.trim_zeros(yokokohji_characteristic_polynomial(m, (2.0, 2.0, 10.0), zl), "b")
        return np.roots(c[::-1]).real.max()

    for name in CONVENTIONAL:
        for load in LOADS.values():
            assert max_re(name, "relative", load) < 0.0
    obj2 = OBJECTS["object 2"]
    assert max_re("force_reflection", "local", obj2) == pytest.approx(0.046, abs=2e-3)
    assert max_re("force_reflecting_servo", "local", OBJECTS["object 2"]) > 0.0
    assert max_re("position_servo", "local", OBJECTS["object 2"]) < 0.0


def test_characteristic_polynomial_is_the_denominator_of_38():
    m = yokokohji_scheme("force_reflecting_servo", **PLANT)
    w = np.array([0.3, 2.0, 40.0])
    s = 1j * w
    net = yokokohji_network(m, w)
    zl = OBJECTS["object 2"](s)
    ref = s**2 * (net["D_Y"] + net["N11"] * zl + net["N22"] * Z_G(s) + net["D_Z"] * zl * Z_G(s))
    c = yokokohji_characteristic_polynomial(m, (2.0, 2.0, 10.0), (3.0, 1.0, 50.0))
    np.testing.assert_allclose(np.polynomial.polynomial.polyval(s, c), ref, rtol=1e-12)


def test_hybrid_pole_verdict():
    assert yokokohji_scheme("position_servo", **PLANT).hybrid_poles_ok is True
    assert yokokohji_scheme("position_servo", **PLANT, T1=0.01).hybrid_poles_ok is None


def test_preset_and_gain_validation():
    with pytest.raises(ConfigError, match="unknown Yokokohji gain"):
        yokokohji(**PLANT, K_mmm=1.0)
    with pytest.raises(ConfigError, match="expected one of position_servo"):
        yokokohji_preset("teleport")
    with pytest.raises(ConfigError, match="needs k1"):
        yokokohji_preset("ideal_coupling", k2=1.0, **PLANT)
    with pytest.raises(ConfigError, match="unexpected lam"):
        yokokohji_preset("ideal_coupling", k1=1.0, k2=1.0, lam=1.0, **PLANT)
    with pytest.raises(ConfigError, match="velocity = 'sideways'"):
        yokokohji_preset("position_servo", velocity="sideways")
    with pytest.raises(ConfigError, match="m_s = 0 kg"):
        yokokohji(m_m=1.0, b_m=0.0, m_s=0.0, b_s=0.0)
    with pytest.raises(ConfigError, match="T2 = -1 s"):
        yokokohji(**PLANT, T2=-1.0)
