"""``teleop-sim bench``: it runs, emits the documented JSON keys, skips missing cases with a reason.

No timing is asserted (a benchmark, not a timed test): only structure and the identities that
tie the reported figures together.
"""

from __future__ import annotations

import json
import math

import pytest

from teleop_sim.apps import bench
from teleop_sim.apps.cli import main

TOP_KEYS = {"schema", "quick", "repeat", "duration_s", "versions", "platform", "cpus", "cases",
            "budgets", "all_pass"}
CASE_KEYS = {"status", "reason", "scenario", "description"}
OK_KEYS = CASE_KEYS | {"samples", "sim_time_s", "ticks", "substeps", "diverged", "build_s",
                       "floor_us_per_ms", "rest_floor_us_per_ms", "loop_us_per_ms",
                       "run_us_per_ms", "rtf",
                       "ratio_to_floor", "loop_ratio_to_floor", "recording",
                       "arms_floor_us_per_ms", "ratio_to_arms_floor", "cli"}
RECORDING_KEYS = {"status", "reason", "record_us_per_ms", "ratio"}
BUDGET_KEYS = {"description", "value", "limit", "pass", "case"}


def test_bench_quick_json_has_the_documented_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--quick", "--json", "--repeat", "1"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) == TOP_KEYS
    assert report["schema"] == bench.SCHEMA and report["quick"] is True
    assert report["duration_s"] == bench.QUICK_DURATION and report["repeat"] == 1
    assert set(report["cases"]) == {c.name for c in bench.CASES}
    assert set(report["budgets"]) == {b.name for b in bench.BUDGETS}
    for name, case in report["cases"].items():
        assert case["status"] in ("ok", "skipped", "error"), name
        if case["status"] != "ok":
            assert set(case) == CASE_KEYS and case["reason"], name
            continue
        assert set(case) == OK_KEYS, name
        assert set(case["recording"]) == RECORDING_KEYS
        # minima over repeat × the case's samples per repetition (the warm-up not counted)
        per_rep = {c.name: c.samples for c in bench.CASES}[name]
        assert case["samples"] == report["repeat"] * per_rep, name
        if not case["diverged"]:  # a diverged run stops early and is normalised by its length
            assert case["sim_time_s"] == pytest.approx(bench.QUICK_DURATION, abs=1e-12)
        # the figures are one measurement seen three ways: µs/ms · RTF = 1000 µs/ms exactly
        # (up to rounding, 1e-9 relative) and the ratio is run over floor
        assert case["run_us_per_ms"] * case["rtf"] == pytest.approx(1000.0, rel=1e-9)
        assert case["ratio_to_floor"] == pytest.approx(
            case["run_us_per_ms"] / case["floor_us_per_ms"], rel=1e-12)
        assert case["loop_us_per_ms"] <= case["run_us_per_ms"]  # the loop is part of the run
    # the 1-DOF rig and the two delay cases only need shipped pieces: they always run
    for name in ("pd_1dof", "delay_1ms", "delay_10s"):
        assert report["cases"][name]["status"] == "ok"
    delay = report["budgets"]["delay_10s_vs_1ms"]
    assert delay["pass"] is (delay["value"] <= delay["limit"])
    for b in report["budgets"].values():
        assert set(b) == BUDGET_KEYS
        assert (b["pass"] is None) == (b["value"] is None)
    measured = [b["pass"] for b in report["budgets"].values() if b["pass"] is not None]
    assert report["all_pass"] == all(measured)


def test_missing_scenario_and_controller_are_skipped_with_a_reason(
        monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:
    shipped = _shipped("imaida_sim_case2")
    assert 'kind = "pd"' in shipped
    bad = tmp_path / "bad_controller.toml"
    bad.write_text(shipped.replace('kind = "pd"', 'kind = "no_such_controller"'))
    monkeypatch.setattr(bench, "CASES", (
        bench.BenchCase("missing", "no_such_scenario_anywhere", "not shipped"),
        bench.BenchCase("bad_ctl", str(bad), "unknown controller"),
    ))
    report = bench.run_bench(quick=True, repeat=1)
    missing, bad_ctl = report["cases"]["missing"], report["cases"]["bad_ctl"]
    assert missing["status"] == "skipped" and "no_such_scenario_anywhere" in missing["reason"]
    assert bad_ctl["status"] == "skipped" and "no_such_controller" in bad_ctl["reason"]
    assert all(b["pass"] is None for b in report["budgets"].values())
    assert report["all_pass"] is None
    text = bench.format_report(report)
    assert "missing          skipped:" in text
    assert text.count("SKIP") == len(bench.BUDGETS)


def test_text_report_has_a_budget_line_each(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(bench, "CASES", tuple(c for c in bench.CASES
                                              if c.name in ("delay_1ms", "delay_10s")))
    report = bench.run_bench(quick=True, repeat=1)
    text = bench.format_report(report)
    for b in bench.BUDGETS:
        assert b.description in text
    line = next(t for t in text.splitlines() if "10 s delay" in t)
    assert line.split()[0] in ("PASS", "OVER")
    assert math.isfinite(report["budgets"]["delay_10s_vs_1ms"]["value"])


def test_bench_rejects_bad_options() -> None:
    assert main(["bench", "--duration", "-1"]) == 2
    assert main(["bench", "--repeat", "0"]) == 2


def _shipped(name: str) -> str:
    from teleop_sim.core.paths import scenarios_dir

    return (scenarios_dir() / f"{name}.toml").read_text()
