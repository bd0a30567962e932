"""analyze_linear / analyze_scenario: the JSON behind `teleop-sim analyze`, and the cross-check
between the controllers' own two-ports and the analysis package's independent builders."""

from __future__ import annotations

import copy
import json
from typing import Any

import numpy as np
import pytest

from teleop_sim.core.analysis import (
    TABLE2_COMMON,
    TABLE2_STABLE,
    Impedance,
    analyze_linear,
    cho_park,
    delgado_mu_test,
    delgado_scheme,
    format_report,
    imaida_pd,
    yokokohji_scheme,
)
from teleop_sim.core.errors import ConfigError
from teleop_sim.core.scenario import load_scenario, scenario_from_dict
from teleop_sim.engine.linear_model import analyze_scenario, model_from_scenario

BASE: dict[str, Any] = {
    "scenario": {"name": "analysis_test", "duration": 1.0},
    "master": {"arm": "linear_1dof", "params": {"mass": 1.0, "damping": 0.0}},
    "slave": {"arm": "linear_1dof", "params": {"mass": 1.0, "damping": 0.0}},
    "channel": {"forward": {"kind": "constant", "delay": 0.05},
                "backward": {"kind": "constant", "delay": 0.05}},
    "controller": {"kind": "pd", "K": 10.0, "D1": 0.02, "D2": 1.0},
}


def _scenario(**tables: Any):
    data = copy.deepcopy(BASE)
    data.update(copy.deepcopy(tables))
    return scenario_from_dict(data)


def _strict_json(result: dict) -> dict:
    # JSON-ready means: serialisable without NaN/inf and back to the same values
    return json.loads(json.dumps(result, allow_nan=False))


def test_pd_keys_and_values():
    r = _strict_json(analyze_linear(imaida_pd(m_m=1, m_s=1, K=10, D1=0.02, D2=1.0, T=0.05)))
    assert r["family"] == "imaida_pd"
    assert r["h11_dc"] == pytest.approx(1.04, rel=1e-12)
    assert 0.0 < r["min_D1"] < 0.02 and r["imaida_24_satisfied"] is True
    assert r["llewellyn_stable"] is True and r["passive"] is True
    for key in ("poles", "mu_bound", "gamma_min", "fstar_max", "Jp"):
        assert key not in r  # not applicable / no inputs given
    assert "Imaida (24) min D1" in format_report(r)


def test_pd_type_a_below_bound_is_flagged():
    r = analyze_linear(imaida_pd(m_m=1, m_s=1, K=10, D1=0.4, T=0.05))
    assert r["min_D1"] == pytest.approx(0.5) and r["imaida_24_satisfied"] is False
    assert r["llewellyn_stable"] is False
    assert "VIOLATED" in format_report(r)


def test_cho_park_defaults_to_the_papers_bounds():
    r = _strict_json(analyze_linear(cho_park(**TABLE2_COMMON, **TABLE2_STABLE, T1=0.75,
                                             T2=0.75)))
    assert r["fstar_max"] == pytest.approx(1.345e-4, rel=0.02)  # see test_analysis_cho_park
    assert 0.3 < r["fstar_argmax_w"] < 1.1 and r["fstar_satisfied"] is False
    assert "h11_dc" not in r  # h11 = k̄_m/s + ... diverges at DC


def test_delgado_keys():
    m = delgado_scheme("gamma-4C", K=0.1, M_m=0.001, B_m=0.02, gamma=12)
    r = _strict_json(analyze_linear(m, h_max=0.5, d=0.45))
    np.testing.assert_allclose(np.array(r["poles"]), [[-10, 0]] * 4, atol=1e-2)  # 4-fold root
    assert r["nominally_stable"] is True
    assert r["mu_bound"] == pytest.approx(delgado_mu_test(m, 0.5, 0.45).Gamma, rel=1e-12)
    assert r["mu_passes"] is True
    assert r["gamma_min"] == pytest.approx(11.21, rel=2e-3)
    assert "μ-test" in format_report(r)


def test_yokokohji_defaults_to_the_papers_operator():
    m = yokokohji_scheme("ideal_coupling", m_m=6, b_m=0.1, m_s=6, b_s=0.1, k1=8, k2=70)
    r = _strict_json(analyze_linear(m, environment=Impedance(3.0, 1.0, 50.0)))
    for key in ("Jp", "Jf", "Jp_free", "Jf_free", "Jp_rigid", "Jf_rigid"):
        assert abs(r[key]) < 1e-10  # ideal response III (see test_analysis_yokokohji)
    assert r["closed_loop_stable"] is True


def test_shipped_imaida_scenario():
    r = _strict_json(analyze_scenario(load_scenario("imaida_sim_case2")))
    assert r["h11_dc"] == pytest.approx(1.04, rel=1e-12)  # Sec. 3.1
    assert r["min_D1"] < 0.02 and r["llewellyn_stable"] is True
    assert r["plant"] == {"m_m": 1.0, "b_m": 0.0, "m_s": 1.0, "b_s": 0.0}
    assert "grasped object" in r["environment_model"]
    assert r["Jp"] > 0 and r["Jf"] > 0


def _cho_park_reference(params, plant, T1, T2):
    """Cho & Park's two-port written out independently of teleop_sim.core.analysis.cho_park (kept
    here on purpose: a second derivation is a test, not package code). m', b' the real plant,
    m, b the controller's model, r = m/m̄, e1 = e^{−sT1}, e2 = e^{−sT2}::

        (m'_m s + b'_m − b_m + r_m b̄_m + r_m k̄_m/s) I1 − r_m V1 + r_m k_f e2 V2 = 0
        (−m'_s s − b'_s + b_s − r_s b̄_s − r_s k̄_s/s) I2
            − m_s k_p e1 [(b̄_s/m̄_s − b̄_m/m̄_m) + (k̄_s/m̄_s − k̄_m/m̄_m)/s] I1
            − (m_s/m̄_m) k_p e1 V1 + (r_s + (m_s/m̄_m) k_p k_f e1 e2) V2 = 0
    """
    from teleop_sim.core.analysis.model import LinearTeleoperator

    mi, si = params.master_impedance, params.slave_impedance
    mm_r, bm_r, ms_r, bs_r = plant
    cm, cs = params.plant_master, params.plant_slave
    kp, kf = params.k_p, params.k_f
    rm, rs = cm.mass / mi.mass, cs.mass / si.mass

    def kernel(s):
        e1, e2 = np.exp(-s * T1), np.exp(-s * T2)
        ker = np.zeros((s.size, 2, 4), dtype=complex)
        ker[:, 0, 0] = mm_r * s + bm_r - cm.damping + rm * mi.damping + rm * mi.stiffness / s
        ker[:, 0, 2] = -rm
        ker[:, 0, 3] = rm * kf * e2
        ker[:, 1, 1] = -ms_r * s - bs_r + cs.damping - rs * si.damping - rs * si.stiffness / s
        ker[:, 1, 0] = -cs.mass * kp * e1 * (
            (si.damping / si.mass - mi.damping / mi.mass)
            + (si.stiffness / si.mass - mi.stiffness / mi.mass) / s)
        ker[:, 1, 2] = -cs.mass / mi.mass * kp * e1
        ker[:, 1, 3] = rs + cs.mass / mi.mass * kp * kf * e1 * e2
        return ker

    return LinearTeleoperator(family="cho_park", params={}, kernel_fn=kernel, T1=T1, T2=T2)


def test_cho_park_controller_two_port_equals_the_analysis_builder():
    # The scenario → model mapping (plant from the arm files, delays from the channel, model
    # values from the controller table) must give our builder's two-port; and an independent
    # derivation of (1)+(5), (2)+(7) written out here (_cho_park_reference) must agree with it.
    # The controller's model differs from the plant so that plant terms do not cancel.
    ctrl = {"kind": "impedance_loopback", "k_p": 0.1, "k_f": 0.05,
            "master_impedance": {"mass": 0.02, "damping": 0.05, "stiffness": 0.04},
            "slave_impedance": {"mass": 0.09, "damping": 5.5, "stiffness": 45.0},
            "plant_master": {"mass": 0.8, "damping": 0.1},
            "plant_slave": {"mass": 1.3, "damping": 0.2}}
    sc = _scenario(controller=ctrl,
                   channel={"forward": {"kind": "constant", "delay": 0.3},
                            "backward": {"kind": "constant", "delay": 0.5}})
    model, _ = model_from_scenario(sc)
    ours = cho_park(**TABLE2_COMMON, **TABLE2_STABLE, T1=0.3, T2=0.5, m_m=1.0, b_m=0.0,
                    m_s=1.0, b_s=0.0, m_m_model=0.8, b_m_model=0.1, m_s_model=1.3,
                    b_s_model=0.2)
    w = np.geomspace(1e-2, 1e2, 200)
    np.testing.assert_allclose(model.hybrid(w), ours.hybrid(w), rtol=1e-10, atol=1e-14)
    theirs = _cho_park_reference(sc.controller_params(), (1.0, 0.0, 1.0, 0.0), T1=0.3, T2=0.5)
    np.testing.assert_allclose(theirs.hybrid(w), ours.hybrid(w), rtol=1e-10, atol=1e-14)
    r = analyze_scenario(sc)
    assert "fstar_max" in r and r["plant"]["m_s"] == pytest.approx(1.0)


def test_four_channel_scenario_and_delay_bounds():
    ctrl = {"kind": "four_channel", "preset": "gamma-4C", "K": 0.1, "gamma": 12.0}
    line = {"kind": "bounded_random", "h": 0.25, "kappa": 0.2, "d": 0.45, "h_max": 0.5}
    sc = _scenario(controller=ctrl, channel={"timing": "theory", "forward": line,
                                             "backward": line},
                   master={"arm": "linear_1dof", "params": {"mass": 0.001, "damping": 0.02}},
                   slave={"arm": "linear_1dof", "params": {"mass": 0.001, "damping": 0.02}})
    model, extra = model_from_scenario(sc)
    assert extra["h_max"] == 0.5 and extra["d"] == 0.45
    # a time-varying delay is modelled at its worst case, h_max = 0.5 s, not at h = 0.25 s
    assert extra["_notes"]["delays"]["forward"]["used"] == 0.5
    assert extra["_notes"]["delays"]["forward"]["nominal"] == 0.25
    ours = delgado_scheme("gamma-4C", K=0.1, M_m=0.001, B_m=0.02, gamma=12.0, T1=0.5, T2=0.5)
    w = np.geomspace(1e-2, 1e3, 100)
    np.testing.assert_allclose(model.impedance(w), ours.impedance(w), rtol=1e-12)
    r = analyze_scenario(sc, gamma_min=False)
    assert r["mu_passes"] is True and "gamma_min" not in r


@pytest.mark.parametrize(
    "scheme, ours",
    [
        ({"kind": "intervening_impedance"},
         dict(name="intervening_impedance", k1=8.0, k2=70.0, m_hat=2.0, b_hat=1.0, lam=0.21)),
        ({"kind": "ideal_coupling"}, dict(name="ideal_coupling", k1=8.0, k2=70.0)),
        ({"kind": "symmetric_position_servo"}, dict(name="position_servo", velocity="local")),
        ({"kind": "force_reflecting_servo"},
         dict(name="force_reflecting_servo", velocity="local")),
    ],
)
def test_yokokohji_controller_two_port_equals_the_analysis_builder(scheme, ours):
    plant = {"arm": "linear_1dof", "params": {"mass": 6.0, "damping": 0.1}}
    sc = _scenario(controller={"kind": "yokokohji", "scheme": scheme},
                   channel={"forward": {"kind": "constant", "delay": 0.0},
                            "backward": {"kind": "constant", "delay": 0.0}},
                   master=plant, slave=copy.deepcopy(plant),
                   operator={"impedance": {"mass": 2.0, "damping": 2.0, "stiffness": 10.0}})
    model, _ = model_from_scenario(sc)
    name = ours.pop("name")
    ref = yokokohji_scheme(name, m_m=6.0, b_m=0.1, m_s=6.0, b_s=0.1, **ours)
    w = np.geomspace(1e-2, 1e3, 100)
    np.testing.assert_allclose(model.two_port(w).chain(), ref.two_port(w).chain(), rtol=1e-9,
                               atol=1e-12)


def test_unsupported_scenarios_are_rejected():
    with pytest.raises(ConfigError, match="no linear frequency-domain model"):
        model_from_scenario(_scenario(controller={"kind": "none"}))
    two_dof = {"arm": "planar_2dof"}
    with pytest.raises(ConfigError, match="analysis is 1-DOF"):
        model_from_scenario(_scenario(master=two_dof, slave=copy.deepcopy(two_dof)))


def test_analyze_linear_rejects_non_models():
    with pytest.raises(ConfigError, match="expected a LinearTeleoperator"):
        analyze_linear("pd")  # type: ignore[arg-type]


def test_every_family_registers_its_linear_model_or_why_not():
    # `analyze` reads the family's registered model (register(..., linear=...)); a family
    # without one must say why (register(..., linear_refusal=...)), and that text is the error.
    from teleop_sim.core.controllers.registry import list_controllers

    fams = list_controllers()
    assert {f.kind for f in fams if f.linear is not None} == {
        "pd", "impedance_loopback", "four_channel", "yokokohji", "wave_variables"}
    for f in fams:
        assert (f.linear is None) != (f.linear_refusal is None), f.kind
        if f.linear_refusal:
            with pytest.raises(ConfigError, match="no linear frequency-domain model: "):
                model_from_scenario(_scenario(controller={"kind": f.kind, **(
                    {"inner": {"kind": "pd", "K": 1.0}} if f.kind == "tdpa" else {})}))


def test_a_compliant_wall_is_analysed_with_its_simulated_plate_mass():
    # an elastic wall with the default (unset) plate mass: analyze uses the plate the simulation
    # builds, plate_mass at the physics timestep (10 g here), not a missing value
    from teleop_sim.core.environments import plate_mass

    wall = 'slave.environment={ kind = "elastic_wall" }'
    sc = load_scenario("imaida_sim_case2", overrides=[wall])
    r = analyze_scenario(sc)
    m = plate_mass(sc.slave.environment, sc.scenario.physics_timestep)
    assert m == 0.01
    assert r["environment_model"].startswith(f"elastic_wall in contact: plate {m:g} kg")
    assert r["Jp"] > 0 and r["Jf"] > 0
