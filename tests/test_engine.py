"""System / Run: built once, run again bit-identically, stepped by hand, run past its tables.

Every comparison here is exact (``assert_array_equal``): the same arithmetic in the same order
must give the same bits, whatever the chunk size or the way the caller steps the run.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.scenario import load_scenario, scenario_from_dict
from teleop_sim.engine.evaluate import evaluate
from teleop_sim.engine.system import System

from .conftest import scenario_dict

# one scenario per kind of loop path: profile operator on slide arms (static hand table),
# task-script operator with contact, Pinocchio impedance (traces through a row buffer),
# loop-back traces with an environment joint, a random time-varying delay
CASES = ["imaida_sim_case2", "imaida_peg_case2", "do_namerikawa_free", "cho_park_stable",
         "delgado_internet"]


def _assert_same(a, b) -> None:
    assert a.arrays.keys() == b.arrays.keys()
    for name in a.arrays:
        np.testing.assert_array_equal(np.asarray(a.arrays[name]), np.asarray(b.arrays[name]),
                                      err_msg=name)
    assert (a.completed, a.diverged, a.sim_time_s) == (b.completed, b.diverged, b.sim_time_s)
    assert a.events == b.events


def _scenario(name: str, duration: float):
    try:
        return load_scenario(name, [f"scenario.duration={duration}"])
    except Exception as exc:  # a case renamed by another change shows as a clear failure
        pytest.fail(f"shipped scenario {name}: {exc}")


@pytest.mark.parametrize("name", CASES)
def test_one_system_run_twice_is_bit_identical(name: str) -> None:
    # long enough for each case's operator to have pushed (imaida_sim_case2's push starts at
    # 10 s) and the delayed peer to have answered
    duration = {"imaida_sim_case2": 10.3, "do_namerikawa_free": 1.5,
                "cho_park_stable": 0.8}.get(name, 0.3)
    system = System.build(_scenario(name, duration))
    first = system.run()
    second = system.run()
    _assert_same(first, second)
    assert first.metrics.keys() == second.metrics.keys()
    # the run did something: an arm moved
    assert np.ptp(first["master.q"]) > 0 or np.ptp(first["slave.q"]) > 0


@pytest.mark.parametrize("name", ["imaida_peg_case2", "cho_park_stable"])
def test_stepping_by_hand_equals_run(name: str) -> None:
    """Single steps, odd-sized advances and small chunks (so the record crosses many chunk
    boundaries) give the record of one ``run()`` with the default chunk."""
    sc = _scenario(name, 0.8)  # cho_park_stable's hand force starts at 0.5 s
    reference = System.build(sc).run()
    system = System.build(sc, chunk_ticks=32)
    run = system.start()
    for _ in range(7):
        assert run.step()
    for n in (1, 30, 33, 64, 5):
        assert run.advance(n) == n
    run.advance(system.n_ticks - run.k)
    assert run.k == system.n_ticks
    result = run.finish()
    assert result.metrics == {}  # a Result is data: evaluation is a separate step
    _assert_same(reference, result)
    ev = evaluate(result)
    assert ev.metrics.keys() == reference.metrics.keys()
    for key, value in ev.metrics.items():
        assert value == reference.metrics[key] or (np.isnan(value)
                                                   and np.isnan(reference.metrics[key])), key
    assert ev.expectations == reference.expectations


def _lossy_rig(duration: float) -> dict:
    return scenario_dict(
        scenario={"duration": duration},
        operator={"force": [{"kind": "sine", "amplitude": 1.0, "frequency": 2.0}]},
        channel={"forward": {"kind": "constant", "delay": 0.02,
                             "loss": {"kind": "bernoulli", "p": 0.2}},
                 "backward": {"kind": "constant", "delay": 0.03}},
        controller={"kind": "pd", "K": 30.0, "D1": 1.0, "D2": 0.5},
    )


def test_a_run_past_the_scenario_duration_continues_its_tables() -> None:
    """A 0.1 s scenario advanced to 0.35 s (3.5x its duration, in chunks of 32 ticks) records
    what the 0.35 s scenario records: operator profiles, the channel's delays and losses and the
    record all continue past the duration the System was built for."""
    short = System.build(scenario_from_dict(_lossy_rig(0.1)), chunk_ticks=32)
    run = short.start()
    assert run.advance(350) == 350
    past = run.finish()
    assert past.completed and past.sim_time_s == pytest.approx(0.35)
    long = System.build(scenario_from_dict(_lossy_rig(0.35))).run()
    _assert_same(long, past)
    assert np.any(past["channel.fwd_lost"][100:] == 1.0)  # losses drawn past the horizon
    # and the System is unchanged by it: its next run is the 0.1 s one again
    again = short.run()
    assert again.sim_time_s == pytest.approx(0.1)
    np.testing.assert_array_equal(again["slave.q"], long["slave.q"][:100])


def test_run_memory_does_not_grow_with_duration() -> None:
    """Structural: every per-tick buffer of a Run has the chunk's rows, whatever the duration."""
    shapes = []
    for duration in (0.1, 100.0):
        system = System.build(_scenario("cho_park_stable", duration), chunk_ticks=64)
        run = system.start()
        op = system.operator
        traces = [a.shape for c in (system.controllers.master, system.controllers.slave)
                  for a in c.traces.values()]
        chunk = run.chunk
        shapes.append((chunk.sensordata.shape, chunk.qacc.shape, chunk.rx_fwd.shape,
                       chunk.geom_xpos.shape, op.muscle.shape, op.phase_index.shape, traces))
    assert shapes[0] == shapes[1]
    assert shapes[0][0][0] == 64


def test_finished_run_refuses_more_ticks() -> None:
    system = System.build(_scenario("imaida_sim_case2", 0.05))
    run = system.start()
    run.advance(10)
    run.finish()
    with pytest.raises(RuntimeError, match="finished"):
        run.advance(1)


def test_a_streamed_run_reads_back_as_the_same_signals(tmp_path) -> None:
    """A run streamed into record.h5 in chunks of 32 ticks reads back (lazily, by name) as the
    in-memory run's signals, bit for bit; its metrics re-evaluate from the file to the same
    numbers (the evaluation inputs travel in the file's attributes)."""
    from teleop_sim import load_run
    from teleop_sim.engine.store import RECORD_FILE, H5Sink, LazySignals

    sc = _scenario("imaida_peg_case2", 0.3)
    memory = System.build(sc).run()
    system = System.build(sc, chunk_ticks=32)
    sink = H5Sink(tmp_path / "run" / RECORD_FILE, chunk_ticks=32, attrs={"dt": system.dt})
    streamed = system.run(sink=sink)
    streamed.save(tmp_path / "run")
    back = load_run(tmp_path / "run")
    assert isinstance(back.arrays, LazySignals)
    _assert_same(memory, back)
    for name in ("t", "xpos", "xquat"):
        np.testing.assert_array_equal(np.asarray(back.geometry[name]), memory.geometry[name])
    again = evaluate(back)
    assert again.metrics.keys() == memory.metrics.keys()
    for key, value in again.metrics.items():
        assert value == memory.metrics[key] or (np.isnan(value)
                                                and np.isnan(memory.metrics[key])), key
    assert back.expectations == memory.expectations
