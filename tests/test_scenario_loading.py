"""Scenario loading: the issue's example loads as written; overrides; TOML round trip."""

from __future__ import annotations

from pathlib import Path

import pytest

from teleop_sim.core.errors import ScenarioError
from teleop_sim.core.scenario import (
    apply_overrides,
    dump_toml,
    load_scenario,
    parse_override,
    read_toml,
    scenario_from_dict,
)

from .conftest import REPO, scenario_dict

# The runtime issue's example, verbatim: it must load exactly as written.
ISSUE_EXAMPLE = '''
[scenario]
name = "imaida_sim_case2"
description = "Type B PD (grounded + relative damping) pushing a held 1 kg mass, 50 ms each way"
source = "Imaida & Senda, Sec. 3.2, Table 4 case 2, Fig. 7"
duration = 40.0           # s
control_period = 0.001    # s
physics_timestep = 0.001  # s
seed = 0

[master]
arm = "linear_1dof"
params = { mass = 1.0, damping = 0.0 }

[slave]
arm = "linear_1dof"
params = { mass = 1.0, damping = 0.0 }
environment = { kind = "grasped_object", mass = 1.0, damping = 0.0, stiffness = 0.0 }

[operator]
impedance = { mass = 0.0, damping = 0.0, stiffness = 0.0 }
force = [ { kind = "step", value = 1.0, start = 10.0, stop = 20.0 } ]

[channel]
forward = { kind = "constant", delay = 0.05 }
backward = { kind = "constant", delay = 0.05 }

[controller]
kind = "pd"
K = 10.0
D1 = 0.02
D2 = 1.0

[expect]
# assertions on named metrics and on signal samples, e.g. approx/rel, lt, gt, between;
# design the form and document it
'''


def test_issue_example_loads_exactly_as_written(tmp_path: Path) -> None:
    path = tmp_path / "imaida_sim_case2.toml"
    path.write_text(ISSUE_EXAMPLE)
    sc = load_scenario(path)
    assert sc.name == "imaida_sim_case2"
    assert sc.scenario.duration == 40.0 and sc.scenario.n_ticks == 40000
    assert sc.scenario.substeps == 1
    assert sc.controller == {"kind": "pd", "K": 10.0, "D1": 0.02, "D2": 1.0}
    assert sc.slave.environment.kind == "grasped_object"


def test_shipped_case2_starts_with_the_issue_text() -> None:
    shipped = (REPO / "scenarios" / "imaida_sim_case2.toml").read_text()
    assert shipped.startswith(ISSUE_EXAMPLE.lstrip("\n"))


def test_overrides_reach_nested_keys_and_list_items() -> None:
    raw = scenario_dict()
    data = apply_overrides(raw, ["controller.K=25", "operator.force.0.value=2.5",
                                 'master.arm="linear_1dof"', "channel.forward.delay=0.07"],
                           file="x")
    assert data["controller"]["K"] == 25
    assert data["operator"]["force"][0]["value"] == 2.5
    assert data["channel"]["forward"]["delay"] == 0.07
    assert raw["controller"]["K"] == 10.0  # the original is untouched
    sc = scenario_from_dict(data)
    assert sc.controller_params().K == 25


def test_override_values_are_toml_typed() -> None:
    assert parse_override("a.b=1")[1] == 1
    assert parse_override("a.b=1.5")[1] == 1.5
    assert parse_override("a.b=true")[1] is True
    assert parse_override("a.b=[1, 2]")[1] == [1, 2]
    assert parse_override("a.b=word")[1] == "word"
    with pytest.raises(ScenarioError, match="KEY=VALUE"):
        parse_override("no_equals_sign")


def test_dump_toml_round_trips(tmp_path: Path) -> None:
    data = scenario_dict(expect={"slave.q[0] @ 0.5": {"gt": 0.0}})
    path = tmp_path / "x.toml"
    path.write_text(dump_toml(data))
    assert read_toml(path) == data


def test_every_shipped_scenario_validates() -> None:
    from teleop_sim.core.paths import shipped_scenarios

    assert {"default", "imaida_stability_map"} <= set(shipped_scenarios())  # examples/
    for path in shipped_scenarios().values():
        sc = load_scenario(path)
        assert sc.name, path
