"""`analyze` says what it used: the delay of each line (worst case of a time-varying one, or why
there is none), Imaida's min D1 for T1 ≠ T2, the wave-variable two-port, TDPA refused with a
reason, a threshold on every verdict line."""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.apps.cli import main
from teleop_sim.core.analysis import format_report, imaida_min_D1, imaida_pd
from teleop_sim.core.analysis.imaida import imaida_min_D1_model
from teleop_sim.core.analysis.stability import is_passive, llewellyn_model
from teleop_sim.core.analysis.wave import wave_teleoperator
from teleop_sim.core.errors import ConfigError
from teleop_sim.core.scenario import dump_toml, load_scenario, scenario_from_dict
from teleop_sim.engine.linear_model import analysis_delay, analyze_scenario, model_from_scenario

from .conftest import scenario_dict

DT = 1e-3
WAVE = {"kind": "wave_variables", "b": 10.0, "K_s": 10.0, "B_s": 10.0, "B_m": 0.5}


def _line(cfg: dict, tmp_path=None) -> dict:
    data = scenario_dict(channel={"forward": cfg, "backward": {"kind": "constant", "delay": 0}})
    sc = scenario_from_dict(data, file="t.toml", path=(tmp_path / "t.toml") if tmp_path else None)
    return analysis_delay(sc.channel.forward, DT, sc.base_dir)


def test_delay_used_for_each_kind(tmp_path) -> None:
    assert _line({"kind": "constant", "delay": 0.05})["used"] == 0.05
    f = _line({"kind": "function", "offset": 0.6, "amplitude": 0.5, "angular_frequency": 0.3})
    assert f["used"] == pytest.approx(1.1) and f["nominal"] == 0.6 and "largest" in f["note"]
    b = _line({"kind": "bounded_random", "h": 0.25, "kappa": 0.2, "d": 0.45})
    assert b["used"] == pytest.approx(0.45) and "h + κ" in b["note"]
    b = _line({"kind": "bounded_random", "h": 0.25, "kappa": 0.2, "d": 0.45, "h_max": 0.5})
    assert b["used"] == 0.5 and "h_max" in b["note"]
    u = _line({"kind": "jitter", "base": 0.06, "distribution": "uniform", "scale": 0.04})
    assert u["used"] == pytest.approx(0.1) and u["nominal"] == pytest.approx(0.08)
    e = _line({"kind": "jitter", "base": 0.06, "distribution": "exponential", "scale": 0.04})
    assert e["max"] is None and e["used"] == pytest.approx(0.1)  # the mean, and it says so
    assert "unbounded" in e["note"] and "not a bound" in e["note"]
    c = _line({"kind": "jitter", "base": 0.06, "distribution": "normal", "scale": 0.01,
               "max_delay": 0.09})
    assert c["used"] == 0.09 and "max_delay" in c["note"]
    (tmp_path / "trace.csv").write_text("0.0,0.02\n0.5,0.07\n1.0,0.03\n")
    t = _line({"kind": "trace", "file": "trace.csv"}, tmp_path)
    assert t["used"] == pytest.approx(0.07) and t["nominal"] == pytest.approx(0.04)
    blk = _line({"kind": "buffered", "size": 11, "release": "block"})
    assert blk["used"] == pytest.approx(0.010) and blk["nominal"] == pytest.approx(0.005)
    fifo = _line({"kind": "buffered", "size": 11, "release": "fifo"})
    assert fifo["used"] == fifo["nominal"] == pytest.approx(0.010) and "constant" in fifo["note"]


def test_report_prints_the_delays_and_loss(tmp_path) -> None:
    data = scenario_dict(channel={
        "forward": {"kind": "function", "offset": 0.04, "amplitude": 0.01,
                    "angular_frequency": 1.0},
        "backward": {"kind": "constant", "delay": 0.05, "loss": {"kind": "bernoulli", "p": 0.1}}})
    data["controller"].update(D1=0.02, D2=1.0)
    r = analyze_scenario(scenario_from_dict(data))
    assert r["T1"] == pytest.approx(0.05) and r["T2"] == 0.05  # the worst case of 0.04 ± 0.01
    text = format_report(r)
    assert "delay T1 (forward, function) = 0.05 s: time-varying" in text
    assert "delay T2 (backward, constant) = 0.05 s: constant delay; packet loss (bernoulli) " \
           "is not in the linear model" in text


def test_imaida_min_D1_for_unequal_delays_is_the_llewellyn_boundary() -> None:
    """T1 = 0.02 s, T2 = 0.08 s, K = 10, D2 = 1: (24) at T = (T1 + T2)/2 = 0.05 s. Independent
    check: Llewellyn's sampled criteria on the T1 ≠ T2 model hold just above that D1 and fail
    just below (±1 % of D1_min, far above the grid's resolution of the η minimum)."""
    base = dict(m_m=1.0, m_s=1.0, K=10.0, D2=1.0, T1=0.02, T2=0.08)
    d1, t_used, note = imaida_min_D1_model(imaida_pd(D1=0.02, **base))
    assert t_used == pytest.approx(0.05) and d1 == imaida_min_D1(10.0, 0.05, 1.0)
    assert "T1 + T2" in note
    w = np.geomspace(1e-2, 1e3, 20000)
    assert llewellyn_model(imaida_pd(D1=1.01 * d1, **base), w).stable
    assert not llewellyn_model(imaida_pd(D1=0.99 * d1, **base), w).stable
    # asymmetric gains: no closed form, and the report says why
    r = analyze_scenario(scenario_from_dict(scenario_dict(controller={
        "kind": "pd", "K_m": 10.0, "K_s": 5.0, "D1": 0.5, "D2": 0.0})))
    assert "min_D1" not in r and "need symmetric gains" in r["min_D1_note"]
    assert "need symmetric gains" in format_report(r)


def _wave_reference(p, plant, T1, T2):
    """The wave teleoperator's two-port eliminated numerically from its defining equations (an
    independent derivation of analysis.wave's closed form, kept here on purpose). Variables
    [I1, I2, V1, V2] = [ẋ_m, −ẋ_s, f_h, f_env]; internal u_m, v_m, u_s, v_s, F_m, F_s and the
    decoded velocity W = ẋ_sd::

        V1 = (m_m s + b_m + B_m) I1 + F_m        F_m = b I1 − sqrt(2b) v_m
        u_m = sqrt(2b) I1 − v_m                  v_m = e^{−sT2} v_s,   u_s = e^{−sT1} u_m
        F_s = (B_s + K_s/s)(W + I2)              b W = sqrt(2b) u_s − F_s
        v_s = u_s − sqrt(2/b) F_s                V2 = F_s + (m_s s + b_s) I2

    The rows combining to zero on the internals are the left null space of their block (its
    last two left singular vectors), so the kernel is that null space times the external block.
    """
    from teleop_sim.core.analysis.twoport import TwoPort

    m_m, b_m, m_s, b_s = plant
    b, r = p["b"], np.sqrt(2.0 * p["b"])

    def kernel(s):
        n = s.size
        e1, e2 = np.exp(-s * T1), np.exp(-s * T2)
        zc = p["B_s"] + p["K_s"] / s
        ext = np.zeros((n, 9, 4), dtype=complex)
        itl = np.zeros((n, 9, 7), dtype=complex)
        # internal columns: u_m, v_m, u_s, v_s, F_m, F_s, W
        ext[:, 0, 2], ext[:, 0, 0] = 1.0, -(m_m * s + b_m + p["B_m"])
        itl[:, 0, 4] = -1.0
        itl[:, 1, 4], ext[:, 1, 0], itl[:, 1, 1] = 1.0, -b, r
        itl[:, 2, 0], ext[:, 2, 0], itl[:, 2, 1] = 1.0, -r, 1.0
        itl[:, 3, 1], itl[:, 3, 3] = 1.0, -e2
        itl[:, 4, 2], itl[:, 4, 0] = 1.0, -e1
        itl[:, 5, 5], itl[:, 5, 6], ext[:, 5, 1] = 1.0, -zc, -zc
        itl[:, 6, 6], itl[:, 6, 2], itl[:, 6, 5] = b, -r, 1.0
        itl[:, 7, 3], itl[:, 7, 2], itl[:, 7, 5] = 1.0, -1.0, 2.0 / r
        ext[:, 8, 3], itl[:, 8, 5], ext[:, 8, 1] = 1.0, -1.0, -(m_s * s + b_s)
        u, _, _ = np.linalg.svd(itl)
        return np.conj(np.swapaxes(u[:, :, -2:], 1, 2)) @ ext

    return lambda w: TwoPort(w, kernel(1j * w)).hybrid()


def test_wave_two_port_closed_form_and_verdicts() -> None:
    """The closed form equals an independent numerical elimination of the defining equations (SVD
    null space: agreement 1e-9 absolute, its rounding measured 1.4e-11); the controller
    family's two_port is the closed form; statically it transmits
    force and velocity exactly (h12(0) = 1: f_h = f_env; h21(0) = −1: ẋ_s = ẋ_m); it is
    passive and absolutely stable for any constant delays, where a Type A PD with D1 < K T is
    not."""
    from teleop_sim.core.controllers.wave import Plant, WaveParams, two_port

    params = WaveParams(b=10.0, K_s=10.0, B_s=10.0, B_m=0.5)
    w = np.geomspace(1e-3, 1e3, 400)
    for T1, T2 in ((0.0, 0.0), (0.05, 0.05), (0.1, 0.5)):
        ours = wave_teleoperator(m_m=1.0, m_s=1.0, T1=T1, T2=T2, **{k: v for k, v in
                                                                   WAVE.items() if k != "kind"})
        ref = _wave_reference(params.model_dump(), (1.0, 0.0, 1.0, 0.0), T1, T2)
        np.testing.assert_allclose(ours.hybrid(w), ref(w), rtol=0, atol=1e-9)
        family = two_port(params, Plant(1, 0, 1, 0), T1, T2)
        np.testing.assert_array_equal(family.hybrid(w), ours.hybrid(w))
        h0 = ours.hybrid(np.array([1e-7]))[0]
        assert h0[0, 1] == pytest.approx(1.0, abs=1e-5) and h0[1, 0] == pytest.approx(-1, abs=1e-5)
    data = scenario_dict(channel={"forward": {"kind": "constant", "delay": 0.1},
                                  "backward": {"kind": "constant", "delay": 0.5}})
    data["controller"] = dict(WAVE)
    r = analyze_scenario(scenario_from_dict(data))
    assert r["family"] == "wave_variables" and r["passive"] is True
    assert r["sigma_max"] <= 1.0 + 1e-9 and r["llewellyn_stable"] is True
    assert r["llewellyn_min_eta"] >= 1.0 - 1e-9
    assert "pole conditions (a)-(b) not decided" in format_report(r)
    data["controller"] = {"kind": "pd", "K": 10.0, "D1": 0.2, "D2": 0.0}  # D1 < K·(T1+T2)/2
    pd = model_from_scenario(scenario_from_dict(data))[0]
    assert not is_passive(pd.two_port(w))[0] and not llewellyn_model(pd, w).stable


def test_tdpa_is_refused_with_a_reason(tmp_path, capsys) -> None:
    data = scenario_dict()
    data["controller"] = {"kind": "tdpa", "inner": {"kind": "pd", "K": 10.0, "D1": 0.5}}
    path = tmp_path / "tdpa.toml"
    path.write_text(dump_toml(data))
    assert main(["analyze", str(path)]) == 2
    err = capsys.readouterr().err
    assert "TDPA is nonlinear" in err and "two_port_energy_min" in err
    assert "Traceback" not in err
    with pytest.raises(ConfigError, match="TDPA is nonlinear"):
        model_from_scenario(scenario_from_dict(data))


@pytest.mark.parametrize("name", ["imaida_sim_case2", "delgado_local_delay", "cho_park_stable",
                                  "yokokohji_fig8_case1"])
def test_every_verdict_prints_its_threshold(name: str) -> None:
    sc = load_scenario(name)
    report = analyze_scenario(sc, **sc.analysis.kwargs())
    text = format_report(report)
    # the JSON names the condition of each verdict key it holds
    assert report["thresholds"] and set(report["thresholds"]) <= set(report)
    if "llewellyn_min_eta" in report:
        assert report["thresholds"]["llewellyn_min_eta"].startswith(">= 1")
    verdicts = [ln for ln in text.splitlines() if any(w in ln for w in
                                                      ("OK", "VIOLATED", "not decided"))]
    assert verdicts
    for line in verdicts:
        assert "needs" in line, line
    assert text.splitlines()[1].startswith("  delay T1 (forward")
    if name == "delgado_local_delay":
        assert "= 0.5 s: time-varying" in text and "μ-test Γ < 1           : OK (Γ = " in text
        assert report["thresholds"]["mu_bound"] == "< 1"
