"""`teleop-sim analyze`: JSON keys and the papers' numbers through the CLI."""

from __future__ import annotations

import json

from teleop_sim.apps.cli import main
from teleop_sim.core.scenario import dump_toml

from .conftest import scenario_dict


def test_analyze_json_gives_imaida_numbers(capsys, tmp_path) -> None:
    assert main(["analyze", "imaida_sim_case2", "--json", "--out", str(tmp_path)]) == 0
    report = json.loads(capsys.readouterr().out)
    # Imaida Table 2 / Sec. 3: Type B (D1 = 0.02, D2 = 1) has |h11(0)| = 1.04 (exact formula)
    assert abs(report["h11_dc"] - 1.04) < 1e-9
    # (24) holds for D1 = 0.02 at D2 = 1: the smallest admissible D1 is below it
    assert report["min_D1"] < 0.02
    assert report["llewellyn_stable"] is True
    assert "fstar_max" not in report and "poles" not in report  # not this family's keys
    pngs = sorted(tmp_path.glob("*.png"))
    assert pngs and all(p.stat().st_size > 1000 for p in pngs)


def test_analyze_type_a_via_overrides(capsys) -> None:
    assert main(["analyze", "imaida_sim_case2", "--json", "--set", "controller.D1=0.5",
                 "--set", "controller.D2=0.0"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert abs(report["h11_dc"] - 2.0) < 1e-9  # Imaida: |h11(0)| = 2.0 for Type A
    assert abs(report["min_D1"] - 0.5) < 1e-6  # D1 + b >= K T = 0.5 at D2 = 0


def test_analyze_rejects_a_family_without_linear_model(tmp_path, capsys) -> None:
    path = tmp_path / "none.toml"
    data = scenario_dict()
    data["controller"] = {"kind": "none"}
    path.write_text(dump_toml(data))
    assert main(["analyze", str(path)]) == 2
    err = capsys.readouterr().err
    assert "cannot analyze" in err and "Traceback" not in err


def test_pd_two_port_matches_the_simulated_static_coupling() -> None:
    """One controller, two views: the PD's z12 at low frequency is K/s (a spring K) — the
    simulated static push gives x_m − x_s = F/K (Imaida: the coupling is a spring K)."""
    import numpy as np

    from teleop_sim.core.controllers.pd import PDParams, two_port
    from teleop_sim.core.scenario import scenario_from_dict
    from teleop_sim.engine.system import run

    params = PDParams(K=10.0, D1=0.5, D2=0.0)
    model = two_port(params, m_m=1.0, m_s=1.0, T1=0.05, T2=0.05)
    z = model.two_port(np.array([1e-4])).impedance()[0]
    # z12 = K e^{-sT}/s: at ω = 1e-4 rad/s, |z12|·ω = K to 1e-6 relative
    assert abs(abs(z[0, 1]) * 1e-4 - 10.0) < 1e-5
    # simulation: slave against a stiff held spring, 1 N pushes; at rest x_m − x_s = F/K
    data = scenario_dict(
        scenario={"duration": 30.0},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                  "force": [{"kind": "constant", "value": 1.0}]},
        slave={"environment": {"kind": "grasped_object", "mass": 1.0, "damping": 5.0,
                               "stiffness": 100.0}},
        controller={"kind": "pd", "K": 10.0, "D1": 0.5, "D2": 0.0})
    r = run(scenario_from_dict(data))
    gap = r["master.q"][-1, 0] - r["slave.q"][-1, 0]
    assert abs(gap - 1.0 / 10.0) < 1e-6  # settled to 1e-6 m after 30 s (decay time ~2 s)
