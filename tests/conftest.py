"""Shared fixtures: paths and a helper to build scenarios from dicts."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[1]

BASE_1DOF: dict[str, Any] = {
    "scenario": {
        "name": "test_1dof",
        "duration": 1.0,
        "control_period": 0.001,
        "physics_timestep": 0.001,
        "seed": 0,
    },
    "master": {"arm": "linear_1dof", "params": {"mass": 1.0, "damping": 0.0}},
    "slave": {"arm": "linear_1dof", "params": {"mass": 1.0, "damping": 0.0}},
    "operator": {
        "impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
        "force": [{"kind": "step", "value": 1.0, "start": 0.1, "stop": 0.5}],
    },
    "channel": {
        "forward": {"kind": "constant", "delay": 0.05},
        "backward": {"kind": "constant", "delay": 0.05},
    },
    "controller": {"kind": "pd", "K": 10.0, "D1": 0.5, "D2": 0.0},
}


def scenario_dict(**changes: Any) -> dict[str, Any]:
    """A deep copy of the 1-DOF base scenario with top-level tables updated (shallow merge)."""
    data = copy.deepcopy(BASE_1DOF)
    for table, values in changes.items():
        if isinstance(values, dict) and isinstance(data.get(table), dict):
            data[table] = {**data[table], **values}
        else:
            data[table] = values
    return data


def indented_block_after(doc: str, marker: str) -> str:
    """The indented literal block following the line of ``doc`` that contains ``marker``.

    Tests parse the TOML examples in module docstrings with it, so the docs cannot drift.
    """
    lines = doc.splitlines()
    start = next(i for i, line in enumerate(lines) if marker in line) + 1
    block: list[str] = []
    for line in lines[start:]:
        if line.strip() and not line.startswith("    "):
            break
        block.append(line[4:])
    return "\n".join(block)


@pytest.fixture
def repo() -> Path:
    return REPO
