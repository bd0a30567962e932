"""A blown-up run is a diverged run: per-arm bounds, absurd contact forces, the tool through an
object — each with its reason, exit 3, the ticks before the first offending one kept.

The case (the issue's, as a new user would write it): two planar_2dof arms, PD with D1 = 0,
D2 = 0.2, K = 20 over 50 ms delays (Imaida (24) needs D1 > K·T = 1: far from it), a 3 N push
toward the rubber wall. Measured before these checks: the elbow reached 571 rad/s by 2.5 s, the
probe was driven into the wall and the record showed a steady ~1.1·10⁵ N "contact" for the
rest of the run, which ended "completed", exit 0.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from teleop_sim.apps.cli import main
from teleop_sim.core.scenario import dump_toml, scenario_from_dict
from teleop_sim.engine.divergence import resolve_limits
from teleop_sim.engine.run_dir import read_run_dir
from teleop_sim.engine.system import System

from .conftest import scenario_dict

Q0 = [0.7853981633974483, -1.5707963267948966]
PD_WALL = {
    "scenario": {"name": "pd_wall", "duration": 4.0},
    "master": {"arm": "planar_2dof", "q0": Q0},
    "slave": {"arm": "planar_2dof", "q0": Q0,
              "environment": {"kind": "rubber_wall", "position": [0.2828, -0.10, 0.0],
                              "normal": [0.0, 1.0, 0.0]}},
    "operator": {"space": "task", "impedance": {"mass": 0.5, "damping": 5.0},
                 "force": [{"kind": "constant", "value": -3.0, "axis": 1}]},
    "channel": {"forward": {"kind": "constant", "delay": 0.05},
                "backward": {"kind": "constant", "delay": 0.05}},
    "controller": {"kind": "pd", "K": 20.0, "D1": 0.0, "D2": 0.2},
}


def _run(tmp_path: Path, limits: dict) -> tuple[int, dict, dict]:
    data = {**PD_WALL, "limits": limits}
    path = tmp_path / "pd_wall.toml"
    path.write_text(dump_toml(data))
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    run_dir = tmp_path / "out" / "pd_wall"
    summary = json.loads((run_dir / "metrics.json").read_text())
    arrays = read_run_dir(run_dir).arrays
    traj = {k: np.asarray(arrays[k]) for k in ("t", "slave.qd", "slave.f")}
    return code, summary, traj


def test_rotary_arm_default_speed_bound(tmp_path) -> None:
    code, summary, traj = _run(tmp_path, {})
    assert code == 3
    assert summary["diverged"] is True and summary["completed"] is False
    assert "exceeded 100" in summary["diverged_reason"]
    assert summary["metrics"]["diverged"] == 1.0
    # every kept tick is within the bound, the run stopped where it was crossed (checked every
    # 16 ticks, the first offending tick found in the record)
    assert np.max(np.abs(traj["slave.qd"])) <= 100.0
    assert np.max(np.abs(traj["slave.qd"][-1])) > 50.0
    assert 0 < traj["t"].size < 4000


def test_absurd_contact_force(tmp_path) -> None:
    # (with the state bounds lifted the run ends in a MuJoCo instability warning at 2.27 s;
    # the probe is driven through the rubber at ~1 s with 286 N, far above what a 3 N push
    # through this coupling gives in steady contact: a 100 N bound catches it there)
    code, summary, traj = _run(tmp_path, {"max_abs_q": 1e3, "max_abs_qd": 1e4,
                                          "max_contact_force": 100.0})
    assert code == 3
    reason = summary["diverged_reason"]
    assert reason.startswith("contact force") and "max_contact_force = 100 N" in reason
    f = np.linalg.norm(traj["slave.f"], axis=1)
    # checked every 16 ticks: the ticks up to the detecting one are kept, and that one shows
    # the absurd force
    assert f[-1] > 100.0
    assert traj["t"].size < 4000 and (traj["t"].size - 1) % 16 == 0


def test_tool_through_an_object(tmp_path) -> None:
    # the rubber layer (a joint of range ±4 mm) pushed 0.38 mm beyond its range at 1.04 s
    code, summary, _ = _run(tmp_path, {"max_abs_q": 1e3, "max_abs_qd": 1e4,
                                       "max_contact_force": 1e9, "max_penetration": 2e-4})
    assert code == 3
    reason = summary["diverged_reason"]
    assert reason.startswith("tool through an object") and "env/compression" in reason


def test_bounds_default_per_arm_and_scenario_wins() -> None:
    sc = scenario_from_dict(PD_WALL)
    lim = resolve_limits(sc, System.build(sc).world)
    # planar_2dof's params.toml [limits]
    assert (lim.slave.max_abs_q, lim.slave.max_abs_qd, lim.max_contact_force) == (
        100.0, 100.0, 1e4)
    assert lim.max_penetration == 0.005
    one = scenario_from_dict(scenario_dict())  # linear_1dof: slide defaults
    lim1 = resolve_limits(one, System.build(one).world)
    assert (lim1.master.max_abs_q, lim1.master.max_abs_qd, lim1.max_contact_force) == (
        1e3, 1e4, 1e5)
    given = scenario_from_dict({**PD_WALL, "limits": {"max_abs_qd": 7.0}})
    lim2 = resolve_limits(given, System.build(given).world)
    assert lim2.master.max_abs_qd == lim2.slave.max_abs_qd == 7.0
    assert lim2.slave.max_abs_q == 100.0


@pytest.mark.parametrize("bad", [0.0, -1.0, float("inf"), float("nan")])
def test_limits_must_be_positive_and_finite(bad, tmp_path, capsys) -> None:
    path = tmp_path / "x.toml"
    path.write_text(dump_toml(scenario_dict(limits={"max_contact_force": bad})))
    assert main(["validate", str(path)]) == 2
    assert "limits.max_contact_force" in capsys.readouterr().err
