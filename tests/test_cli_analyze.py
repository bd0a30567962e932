"""`teleop-sim analyze`: JSON keys and the papers' numbers through the CLI."""

from __future__ import annotations

import json

from teleop_sim.cli import main
from teleop_sim.scenario import dump_toml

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
