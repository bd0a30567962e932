"""Bad input through the CLI: every malformed scenario exits 2 naming the key, no traceback."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from teleop_sim.apps.cli import main
from teleop_sim.core.scenario import dump_toml

from .conftest import scenario_dict


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


def _drop(data: dict, dotted: str) -> dict:
    *head, last = dotted.split(".")
    node = data
    for h in head:
        node = node[h]
    del node[last]
    return data


def _set(data: dict, dotted: str, value) -> dict:
    *head, last = dotted.split(".")
    node = data
    for h in head:
        node = node[int(h)] if isinstance(node, list) else node[h]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value
    return data


# (case id, builder producing TOML text, substring the message must contain)
BAD = [
    (
        "missing_duration",
        lambda: dump_toml(_drop(scenario_dict(), "scenario.duration")),
        "scenario.duration",
    ),
    ("missing_controller", lambda: dump_toml(_drop(scenario_dict(), "controller")), "controller"),
    (
        "wrong_type_duration",
        lambda: dump_toml(_set(scenario_dict(), "scenario.duration", "long")),
        "scenario.duration",
    ),
    (
        "negative_duration",
        lambda: dump_toml(_set(scenario_dict(), "scenario.duration", -1.0)),
        "scenario.duration",
    ),
    (
        "unknown_controller",
        lambda: dump_toml(_set(scenario_dict(), "controller.kind", "pdd")),
        "controller",
    ),
    (
        "unknown_arm",
        lambda: dump_toml(_set(scenario_dict(), "master.arm", "no_such_arm")),
        "no_such_arm",
    ),
    (
        "negative_delay",
        lambda: dump_toml(_set(scenario_dict(), "channel.forward.delay", -0.01)),
        "channel.forward.delay",
    ),
    (
        "period_not_multiple",
        lambda: dump_toml(_set(scenario_dict(), "scenario.physics_timestep", 0.0003)),
        "physics_timestep",
    ),
    (
        "negative_gain",
        lambda: dump_toml(_set(scenario_dict(), "controller.K", -10.0)),
        "controller",
    ),
    (
        "unknown_controller_key",
        lambda: dump_toml(_set(scenario_dict(), "controller.Kp", 1.0)),
        "controller.Kp",
    ),
    ("broken_toml", lambda: "[scenario\nname = 'x'\n", "not valid TOML"),
    ("unknown_top_key", lambda: dump_toml({**scenario_dict(), "extra": {"a": 1}}), "extra"),
    (
        "unknown_nested_key_did_you_mean",
        lambda: dump_toml(_set(scenario_dict(), "scenario.durration", 1.0)),
        "did you mean",
    ),
    (
        "unknown_delay_kind",
        lambda: dump_toml(_set(scenario_dict(), "channel.forward.kind", "cst")),
        "channel.forward",
    ),
    (
        "unknown_profile_kind",
        lambda: dump_toml(_set(scenario_dict(), "operator.force.0.kind", "stepp")),
        "operator.force.0",
    ),
    (
        "bad_name",
        lambda: dump_toml(_set(scenario_dict(), "scenario.name", "a b/c")),
        "scenario.name",
    ),
    ("q0_wrong_length", lambda: dump_toml(_set(scenario_dict(), "master.q0", [0.0, 1.0])), "q0"),
    (
        "unknown_arm_param",
        lambda: dump_toml(_set(scenario_dict(), "master.params", {"weight": 1.0})),
        "weight",
    ),
    (
        "negative_mass_param",
        lambda: dump_toml(_set(scenario_dict(), "slave.params", {"mass": -1.0})),
        "mass",
    ),
    (
        "bad_expect_check",
        lambda: dump_toml({**scenario_dict(), "expect": {"max_abs_tau_slave": {"aprox": 1.0}}}),
        "expect.max_abs_tau_slave",
    ),
    (
        "approx_without_tolerance",
        lambda: dump_toml({**scenario_dict(), "expect": {"max_abs_tau_slave": {"approx": 1.0}}}),
        "tolerance",
    ),
    (
        "negative_seed",
        lambda: dump_toml(_set(scenario_dict(), "scenario.seed", -3)),
        "scenario.seed",
    ),
]


@pytest.mark.parametrize("case,builder,needle", BAD, ids=[b[0] for b in BAD])
def test_bad_scenario_exits_2(case, builder, needle, tmp_path, capsys) -> None:
    path = _write(tmp_path, builder())
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2, err
    assert needle in err, err
    assert str(path) in err or "bad.toml" in err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_validate_reports_the_same_errors(tmp_path, capsys) -> None:
    path = _write(tmp_path, dump_toml(_set(scenario_dict(), "controller.K", "ten")))
    assert main(["validate", str(path)]) == 2
    assert "controller.K" in capsys.readouterr().err


def test_bad_override_exits_2(tmp_path, capsys) -> None:
    path = _write(tmp_path, dump_toml(scenario_dict()))
    code = main(
        [
            "run",
            str(path),
            "--set",
            "operator.force.3.value=2",
            "--quiet",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert code == 2
    assert "operator.force.3" in capsys.readouterr().err


def test_missing_file_exits_2(tmp_path, capsys) -> None:
    assert main(["run", str(tmp_path / "nope.toml"), "--quiet"]) == 2
    assert "not found" in capsys.readouterr().err


def test_usage_error_exits_2(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["run", "--rerun", "sometimes"])
    assert exc.value.code == 2


def test_good_scenario_runs_and_writes_outputs(tmp_path, capsys) -> None:
    path = _write(tmp_path, dump_toml(scenario_dict()))
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["completed"] is True and summary["diverged"] is False
    out = tmp_path / "out" / "test_1dof"
    assert {p.name for p in out.iterdir()} >= {"metrics.json", "record.h5", "scenario.toml"}
