"""The scenario's package of a split-run handshake: TOML text plus its data files, nothing else.

A scenario naming data files (a CSV force profile, a delay trace) travels with their content
under new names; the server writes them into its own folder and validates the scenario there.
A package that names a file it does not carry, or a name that is not the package's own, is
refused before anything is read (no path of the peer is ever opened).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import teleop_sim
from teleop_sim.core.errors import ScenarioError
from teleop_sim.engine.session_protocol import estimate_offset, package_scenario, unpack_scenario

SHIPPED = Path(teleop_sim.__file__).parent.parent / "scenarios" / "imaida_sim_case2.toml"


def scenario_with_files(folder: Path) -> Path:
    """imaida_sim_case2 with a trace delay and a CSV force, both beside the scenario file."""
    (folder / "traces").mkdir()
    (folder / "traces" / "net.csv").write_text("send_time,delay\n0,0.03\n1,0.07\n")
    (folder / "push.csv").write_text("t,f\n0,0\n0.5,1\n1,0\n")
    text = SHIPPED.read_text()
    text = text.replace('forward = { kind = "constant", delay = 0.05 }',
                        'forward = { kind = "trace", file = "traces/net.csv", beyond = "hold" }')
    text = text.replace('force = [ { kind = "step", value = 1.0, start = 10.0, stop = 20.0 } ]',
                        'force = [ { kind = "csv", file = "push.csv" } ]')
    path = folder / "case.toml"
    path.write_text(text)
    return path


def test_data_files_travel_in_the_package_and_give_the_same_run(tmp_path):
    src = tmp_path / "master_side"
    src.mkdir()
    sc = teleop_sim.load_scenario(scenario_with_files(src), ["scenario.duration=1.5"])
    pkg = json.loads(json.dumps(package_scenario(sc)))  # what goes over the wire: JSON
    assert sorted(pkg["files"]) == ["data/0_push.csv", "data/1_net.csv"]  # in table order
    assert "traces/net.csv" not in pkg["scenario"] and "data/1_net.csv" in pkg["scenario"]
    dst = tmp_path / "server_side"
    dst.mkdir()
    again = unpack_scenario(pkg, dst)
    assert again.base_dir == dst
    a, b = teleop_sim.run(sc), teleop_sim.run(again)
    for key in ("channel.fwd_delay", "operator.muscle", "slave.q"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert np.nanmax(a["channel.fwd_delay"]) > 0.05  # the trace, not the file's 50 ms


@pytest.mark.parametrize("name", ["../evil.csv", "/etc/hostname", "data/../x.csv",
                                  "traces/net.csv", "data/x.csv"])
def test_a_file_name_not_of_the_package_is_refused(tmp_path, name):
    pkg = {"scenario": SHIPPED.read_text(), "filename": "x.toml", "files": {name: ""}}
    with pytest.raises(ScenarioError, match="refused"):
        unpack_scenario(pkg, tmp_path)
    assert not any(tmp_path.iterdir())  # nothing was written


def test_a_scenario_naming_a_file_the_package_lacks_is_refused_unread(tmp_path):
    text = SHIPPED.read_text().replace(
        'forward = { kind = "constant", delay = 0.05 }',
        f'forward = {{ kind = "trace", file = "{tmp_path / "absent.csv"}" }}')
    pkg = {"scenario": text, "filename": "x.toml", "files": {}}
    with pytest.raises(ScenarioError, match="did not carry"):
        unpack_scenario(pkg, tmp_path)


def test_the_clock_offset_is_the_exchange_with_the_smallest_round_trip():
    # server clock = client clock + 5 s; one-way 1 ms each way except a slow sample
    samples = [(0.0, 5.001, 5.002, 0.003), (1.0, 6.050, 6.051, 1.052), (2.0, 7.001, 7.0015, 2.0025)]
    est = estimate_offset(samples)
    assert est["offset_s"] == pytest.approx(5.0, abs=1e-12)
    assert est["rtt_s"] == pytest.approx(0.002, abs=1e-12)
