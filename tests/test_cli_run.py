"""`teleop-sim run` outputs, exit codes and the [expect] table."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from teleop_sim import load_run
from teleop_sim.apps.cli import main
from teleop_sim.core.scenario import dump_toml

from .conftest import scenario_dict

# K·T = 100 · 0.1 = 10 ≫ D1 + b = 0: Imaida (18) fails by far and the loop grows without bound
UNSTABLE = scenario_dict(
    scenario={"name": "unstable", "duration": 30.0},
    channel={
        "forward": {"kind": "constant", "delay": 0.1},
        "backward": {"kind": "constant", "delay": 0.1},
    },
    controller={"kind": "pd", "K": 100.0, "D1": 0.0, "D2": 0.0},
    limits={"max_abs_q": 10.0},
)


def _write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / f"{data['scenario']['name']}.toml"
    p.write_text(dump_toml(data))
    return p


def test_divergence_exits_3_and_keeps_files(tmp_path, capsys) -> None:
    path = _write(tmp_path, UNSTABLE)
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    assert code == 3
    out = tmp_path / "out" / "unstable"
    summary = json.loads((out / "metrics.json").read_text())
    assert summary["diverged"] is True and summary["completed"] is False
    assert "exceeded" in summary["diverged_reason"]
    traj = load_run(out).arrays
    n = traj["t"].size
    assert 0 < n < 30000  # stopped early, everything up to the stop kept
    assert np.max(np.abs(traj["master.q"])) > 1.0  # it really grew
    assert all(traj[k].shape[0] == n for k in traj)
    # the run ends at the first tick out of [limits]: every kept row is within them, and the
    # next state (one more tick of growth) is not
    q_all = np.concatenate([traj["master.q"], traj["slave.q"]], axis=1)
    assert np.all(np.isfinite(q_all)) and np.max(np.abs(q_all)) <= 10.0
    assert np.max(np.abs(q_all[-1])) > 9.0


def test_expected_divergence_exits_0(tmp_path) -> None:
    data = {**UNSTABLE, "expect": {"diverged": {"equals": True}}}
    assert main(["run", str(_write(tmp_path, data)), "--out", str(tmp_path / "o"), "--quiet"]) == 0


def test_failed_expectation_exits_1_and_is_recorded(tmp_path) -> None:
    data = scenario_dict(
        expect={
            "max_abs_tau_slave": {"lt": 1e-6},
            "final_position_error": {"lt": 1.0},
            "slave.q[0] @ 0.5": {"gt": 0.0},
        }
    )
    code = main(["run", str(_write(tmp_path, data)), "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 1
    summary = json.loads((tmp_path / "o" / "test_1dof" / "metrics.json").read_text())
    by_q = {e["quantity"]: e for e in summary["expectations"]}
    assert by_q["max_abs_tau_slave"]["passed"] is False
    assert by_q["final_position_error"]["passed"] is True
    assert by_q["slave.q[0] @ 0.5"]["passed"] is True
    assert by_q["max_abs_tau_slave"]["value"] > 1e-6


def test_known_deviation_does_not_fail_the_run(tmp_path) -> None:
    data = scenario_dict(expect={"max_abs_tau_slave": {"lt": 1e-6, "known_deviation": "x"}})
    assert main(["run", str(_write(tmp_path, data)), "--out", str(tmp_path / "o"), "--quiet"]) == 0


def test_metrics_json_and_trajectory_contents(tmp_path) -> None:
    path = _write(tmp_path, scenario_dict())
    assert (
        main(
            ["run", str(path), "--out", str(tmp_path / "o"), "--quiet", "--set", "controller.K=20"]
        )
        == 0
    )
    out = tmp_path / "o" / "test_1dof"
    summary = json.loads((out / "metrics.json").read_text())
    for key in (
        "scenario",
        "completed",
        "diverged",
        "sim_time_s",
        "wall_time_s",
        "metrics",
        "expectations",
    ):
        assert key in summary
    for metric in (
        "max_abs_tau_master",
        "max_abs_tau_slave",
        "rms_position_error",
        "max_position_error",
        "final_position_error",
        "std_tracking_error",
        "max_contact_force",
        "force_tracking_rms",
        "contact_overshoot",
        "motor_command_deviation",
        "completion_time",
        "two_port_energy",
    ):
        assert metric in summary["metrics"]
    traj = load_run(out).arrays
    for key in (
        "t",
        "master.q",
        "master.qd",
        "master.qdd",
        "slave.q",
        "slave.qd",
        "slave.qdd",
        "master.tau",
        "slave.tau",
        "master.f",
        "slave.f",
        "master.x",
        "slave.x",
        "channel.fwd_delay",
        "channel.bwd_delay",
    ):
        assert key in traj
        assert traj[key].shape[0] == 1000
    resolved = (out / "scenario.toml").read_text()
    assert "K = 20" in resolved  # the override is in the resolved scenario
    np.testing.assert_allclose(traj["channel.fwd_delay"], 0.05)


def test_an_expectation_past_the_end_of_the_run_fails_with_the_reason(tmp_path) -> None:
    # BASE_1DOF runs 1 s: a sample at 1.01 s or a window ending at 3 s is not in the record, so it
    # must fail and say why (it used to read the last sample); an open-ended window is fine
    data = scenario_dict(expect={"slave.q[0] @ 1.01": {"gt": -1e9},
                                 "max(slave.q[0]) @ 0.5:3": {"gt": -1e9},
                                 "max(slave.q[0]) @ 0.5:": {"gt": -1e9},
                                 "slave.q[0] @ 1.0": {"gt": -1e9}})
    code = main(["run", str(_write(tmp_path, data)), "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 1
    summary = json.loads((tmp_path / "o" / "test_1dof" / "metrics.json").read_text())
    by_q = {e["quantity"]: e for e in summary["expectations"]}
    for past in ("slave.q[0] @ 1.01", "max(slave.q[0]) @ 0.5:3"):
        assert by_q[past]["passed"] is False and by_q[past]["value"] is None
        assert "past the end of the recorded run" in by_q[past]["error"]
    assert by_q["max(slave.q[0]) @ 0.5:"]["passed"] is True
    # the record's last row is at 1 s − Δt; "@ 1.0" is the end of the 1 s run, still in it
    assert by_q["slave.q[0] @ 1.0"]["passed"] is True
