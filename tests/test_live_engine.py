"""The engine's operator-source hook (live mode): a device's force is the muscle force τ_op.

``system.start(operator_source=f)`` takes tick k's muscle force from ``f(k, t)`` in place of the
scenario's profiles (engine step 6). A source that returns exactly what the profiles give must
record exactly what ``system.run()`` records — the hook changes where τ_op comes from, nothing
else (the static, precomputed hand-force path and the per-tick path give the same floats).
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.operator import profile_values
from teleop_sim.core.scenario import load_scenario
from teleop_sim.engine.evaluate import evaluated
from teleop_sim.engine.system import System


@pytest.mark.parametrize("name, overrides", [
    # joint space, slide arm: the profile step at 0.2 s
    ("imaida_sim_case2", ["scenario.duration=0.6", "operator.force.0.start=0.2"]),
    # task space with hand damping (the per-tick path in both runs), rotary arm
    ("default", ["scenario.duration=0.3"]),
])
def test_a_source_returning_the_profiles_records_the_same_run(name, overrides):
    sc = load_scenario(name, overrides)
    if sc.operator.task is not None:
        # the task script is not a function of time: replace it by a constant profile
        from teleop_sim.core.scenario import scenario_from_dict

        raw = dict(sc.raw)
        raw["operator"] = {k: v for k, v in raw["operator"].items() if k != "task"}
        raw["operator"]["force"] = [{"kind": "constant", "value": 3.0, "axis": 1}]
        sc = scenario_from_dict(raw, path=sc.path)
    system = System.build(sc, chunk_ticks=64)  # several chunks: the hook per chunk row
    reference = system.run()
    dim = len(system.operator.rest)
    calls = []

    def source(k: int, t: float) -> np.ndarray:
        calls.append(k)
        return profile_values(sc.operator.force, np.array([t]), dim, sc.base_dir)[0]

    run = system.start(operator_source=source)
    run.advance(system.n_ticks)
    live = evaluated(run.finish())
    assert calls == list(range(system.n_ticks))  # once per tick, in order
    for key in reference.arrays:
        assert np.array_equal(np.asarray(live[key]), np.asarray(reference[key]),
                              equal_nan=True), key
    assert np.any(reference["operator.muscle"] != 0)  # the profile did push


def test_the_source_drives_the_master():
    """A constant 2 N source on the free 1 kg 1-DOF master (the profile starts only at 10 s):
    at rest the PD gives no torque, so q̈ = F/m = 2 m/s² exactly at tick 0; then the master's
    damping D2 = 1 N·s/m takes D2·v ≤ 0.04 N off over the first 20 ms (v ≤ 0.04 m/s)."""
    sc = load_scenario("imaida_sim_case2", ["scenario.duration=0.04"])
    system = System.build(sc)
    run = system.start(operator_source=lambda k, t: np.array([2.0]))
    run.advance(system.n_ticks)
    res = run.finish()
    assert np.all(res["operator.muscle"] == 2.0)
    qdd = res["master.qdd"][:20, 0]
    assert qdd[0] == pytest.approx(2.0, abs=1e-12)
    assert np.all((qdd[1:] < 2.0) & (qdd[1:] > 2.0 - 0.045))


def test_a_csv_profile_is_parsed_once_per_file_version(tmp_path):
    """A replayed session's profile is evaluated once per chunk of ticks: the table is parsed
    once per file version (a changed file is parsed again), and the values are the same."""
    from teleop_sim.core.operator import profiles

    f = tmp_path / "force.csv"
    f.write_text("t,f0\n0.0,1.0\n1.0,3.0\n")
    prof = profiles.CsvForce(file=str(f))
    t = np.array([0.0, 0.5, 1.0])
    first = prof.local_values(t, None)
    table = profiles._csv_table(f.resolve(), "x")
    assert prof.local_values(t, None) == pytest.approx(first) and \
        profiles._csv_table(f.resolve(), "x") is table  # the same parsed table
    assert first == pytest.approx([1.0, 2.0, 3.0])
    f.write_text("t,f0\n0.0,1.0\n1.0,50.0\n")  # another size: another version
    assert prof.local_values(t, None) == pytest.approx([1.0, 25.5, 50.0])
