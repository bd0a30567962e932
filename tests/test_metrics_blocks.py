"""The metrics as runs compute them (accumulated over row blocks, :func:`metrics.compute_metrics`)
equal the whole-array definitions.

A streamed run is evaluated block by block, so every metric is a running sum, extremum or carried
window. These tests evaluate one real contact run (a 1-DOF PD push onto the elastic wall) with
blocks of 37 rows — not a divisor of the run, so windows and delays straddle block edges — and
compare with one block and with whole-array numpy: the contact metrics against
:func:`metrics.contact_metrics` (the function the analytic tests in test_metrics_contact.py
check), the rest against their formulas. Tolerance 1e-12 relative: block sums regroup
floating-point additions (rounding ~1e-16 per add over ~10³ adds); the maxima are exact.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.metrics import compute_metrics, contact_metrics
from teleop_sim.engine.system import System

from .conftest import scenario_dict

REL = 1e-12


@pytest.fixture(scope="module")
def wall_run():
    d = scenario_dict()
    d["scenario"].update(duration=0.6)
    d["slave"]["environment"] = {"kind": "elastic_wall", "stiffness": 500.0, "damping": 2.0}
    d["operator"]["force"] = [{"kind": "constant", "value": 1.0}]
    d["channel"] = {"forward": {"kind": "constant", "delay": 0.005},
                    "backward": {"kind": "constant", "delay": 0.005}}
    return System.build(scenario_from_dict(d)).run()


def _close(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=REL, abs=1e-15)


def test_blocks_of_37_rows_equal_one_block(wall_run) -> None:
    small, whole = compute_metrics(wall_run, block=37), compute_metrics(wall_run, block=10**9)
    assert small.keys() == whole.keys()
    bad = {k: (small[k], whole[k]) for k in small if not _close(small[k], whole[k])}
    assert not bad


def test_contact_metrics_equal_the_whole_array_definitions(wall_run) -> None:
    a = wall_run.arrays
    f = np.linalg.norm(np.asarray(a["slave.f"], dtype=float), axis=1)
    dt = float(a["t"][1] - a["t"][0])
    ref = contact_metrics(f, dt)
    got = compute_metrics(wall_run, block=37)
    assert ref["contact_time_fraction"] > 0.5  # the run really is in contact
    for key, value in ref.items():
        assert _close(got[key], value), (key, got[key], value)
    assert got["max_contact_force"] == float(np.max(f))  # a maximum: exact
    tail = float(np.mean(f[-round(1.0 / dt):]))
    assert _close(got["contact_overshoot"], (np.max(f) - tail) / tail)


def test_error_and_energy_metrics_equal_the_whole_array_formulas(wall_run) -> None:
    a = wall_run.arrays
    dt = float(a["t"][1] - a["t"][0])
    n1 = round(wall_run.info["T1"] / dt)
    xm, xs = np.asarray(a["master.q"], float), np.asarray(a["slave.q"], float)
    delayed = np.concatenate([np.repeat(xm[:1], n1, axis=0), xm[:-n1]]) if n1 else xm
    e = np.linalg.norm(wall_run.info["position_scale"] * delayed - xs, axis=1)
    got = compute_metrics(wall_run, block=37)
    assert _close(got["rms_position_error"], math.sqrt(np.mean(e**2)))
    assert got["max_position_error"] == float(np.max(e))
    p_op = np.sum(np.asarray(a["master.f"], float) * np.asarray(a["master.xd"], float), axis=1)
    p_env = np.sum(np.asarray(a["slave.f"], float) * np.asarray(a["slave.xd"], float), axis=1)
    assert _close(got["operator_energy"], float(np.sum(p_op)) * dt)
    assert _close(got["two_port_energy"], float(np.cumsum(p_op - p_env)[-1]) * dt)
