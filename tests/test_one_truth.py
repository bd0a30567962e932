"""One truth per run: validate refuses what run refuses, the start is checked, metrics.json
carries the recording's events, and error messages name real keys."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr

from teleop_sim.apps.cli import main
from teleop_sim.apps.recording import _event_text
from teleop_sim.core.scenario import dump_toml

from .conftest import scenario_dict

PLANAR = {
    "scenario": {"name": "planar_start", "duration": 0.05},
    "master": {"arm": "planar_2dof", "q0": [0.5, 1.0]},
    "slave": {"arm": "planar_2dof", "q0": [0.5, 1.0],
              "environment": {"kind": "elastic_wall", "stiffness": 500.0}},
    "channel": {"forward": {"kind": "constant", "delay": 0.05},
                "backward": {"kind": "constant", "delay": 0.05}},
    "controller": {"kind": "pd", "K": 20.0, "D1": 1.0, "D2": 0.2},
}


def _write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / f"{data['scenario']['name']}.toml"
    p.write_text(dump_toml(data))
    return p


@pytest.mark.parametrize("command", ["validate", "run"])
def test_validate_and_run_refuse_the_same_build_error(tmp_path, capsys, command) -> None:
    # a task phase force with one component for a planar task: only building the operator
    # finds it (validate used to accept it, run refused it)
    args = [command, "default", "--set", "operator.task.phases.0.force=[1.0]"]
    if command == "run":
        args += ["--out", str(tmp_path / "o"), "--quiet"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "key 'operator'" in err and "force has 1 components; expected 2" in err
    assert not (tmp_path / "o" / "default").exists()


@pytest.mark.parametrize("command", ["validate", "run"])
def test_start_inside_the_wall_is_refused_naming_geoms_and_depth(tmp_path, capsys,
                                                                  command) -> None:
    # the elastic wall's default position (0.03, 0, 0) is made for the linear rig: at
    # q0 = (0.5, 1.0) rad the planar arm's first link lies through the plate
    args = [command, str(_write(tmp_path, PLANAR))]
    if command == "run":
        args += ["--out", str(tmp_path / "o"), "--quiet"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "key 'slave.environment'" in err
    assert "slave/link1_collision is 39.9 mm inside env/plate_collision" in err
    assert "start_in_contact" in err


def test_start_in_contact_on_purpose_still_bounds_the_depth(tmp_path, capsys) -> None:
    data = {**PLANAR, "slave": {**PLANAR["slave"], "start_in_contact": True}}
    assert main(["validate", str(_write(tmp_path, data))]) == 2
    assert "expected at most 10 mm" in capsys.readouterr().err


def test_environment_out_of_reach(tmp_path, capsys) -> None:
    env = {"kind": "elastic_wall", "stiffness": 500.0, "position": [3.0, 0.0, 0.0]}
    data = {**PLANAR, "slave": {**PLANAR["slave"], "q0": [0.0, 0.0], "environment": env}}
    assert main(["validate", str(_write(tmp_path, data))]) == 2
    err = capsys.readouterr().err
    # reach of two 0.2 m links: 0.4 m (sampled, +2 %), the probe 0.02 m
    assert "key 'slave.environment.position'" in err and "0.408 m + tool 0.02 m" in err


def test_metrics_json_events_are_the_recordings(tmp_path) -> None:
    # the 1-DOF rig pushed into an elastic wall 5 mm in front of its probe: contact begins (and
    # ends when the push stops)
    data = scenario_dict(scenario={"name": "wall", "duration": 1.0},
                         slave={"arm": "linear_1dof", "environment": {
                             "kind": "elastic_wall", "position": [0.055, 0.0, 0.0]}},
                         operator={"force": [{"kind": "step", "value": 5.0, "start": 0.0,
                                              "stop": 0.6}]})
    out = tmp_path / "o"
    assert main(["run", str(_write(tmp_path, data)), "--out", str(out), "--quiet",
                 "--rerun", "save"]) == 0
    events = json.loads((out / "wall" / "metrics.json").read_text())["events"]
    assert [e["event"] for e in events][:1] == ["contact begins"]
    batches = [c.to_record_batch() for c in rr.chunk.RrdReader(
        str(out / "wall" / "recording.rrd")).stream()
        if c.entity_path == "/events" and not c.is_static]
    table = pa.Table.from_batches(batches)
    col = next(n for n in table.column_names if n.startswith("TextLog:text"))
    texts = [row[0] if isinstance(row, list) else row for row in table[col].to_pylist()]
    t = table["sim_time"].cast("int64").to_numpy() / 1e9
    assert texts == [_event_text(e) for e in events]
    assert np.allclose(t, [e["t"] for e in events], atol=1e-9)


def test_table_level_errors_name_the_field(tmp_path, capsys) -> None:
    data = scenario_dict(controller={"kind": "pd", "K": 10.0, "D1": -0.5, "D2": 0.0})
    assert main(["validate", str(_write(tmp_path, data))]) == 2
    err = capsys.readouterr().err
    assert "key 'controller.D1': found -0.5" in err and "<top level>" not in err
    data = scenario_dict(scenario={"control_period": 0.0015})
    assert main(["validate", str(_write(tmp_path, data))]) == 2
    assert "key 'scenario.control_period': found 0.0015" in capsys.readouterr().err
