"""Resources: runs that cannot fit are refused before they start; data files are checked for
size, encoding, finite values and increasing times; damaged scenario files are clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from teleop_sim.apps.cli import main
from teleop_sim.core.scenario import dump_toml

from .conftest import scenario_dict


def _write(tmp_path: Path, data: dict, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(dump_toml(data))
    return p


def test_outputs_that_cannot_fit_on_disk_are_refused_before_the_run(tmp_path, capsys) -> None:
    # 10^6 s at 1 ms = 10^9 ticks: the record streams (memory stays flat) but its outputs need
    # ~10^12 bytes, more than any test machine's free disk
    path = _write(tmp_path, scenario_dict(scenario={"duration": 1e6}))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "key 'scenario.duration'" in err and "expected outputs that fit" in err
    assert "1000000000 ticks" in err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def _csv_scenario(tmp_path: Path, csv_name: str) -> Path:
    data = scenario_dict(operator={"force": [{"kind": "csv", "file": csv_name}]})
    return _write(tmp_path, data)


@pytest.mark.parametrize(("content", "expected"), [
    (b"t,f\n0,0\n1,\xff\xfe\n", "is not a text CSV file (byte 10 is not valid UTF-8)"),
    (b"0,0\n\x00\x00\n", "NUL bytes"),
    (b"t,f\n0,0\n1,nan\n", "non-finite value"),
    (b"t,f\n0,0\n1,inf\n", "non-finite value"),
    (b"t,f\n0,0\n2,1\n1,2\n", "times must be strictly increasing"),
    (b"", "holds no data rows"),
    (b"t,f\n0,0\n1,one\n", "expected 2 numbers"),
])
def test_bad_data_files(tmp_path, capsys, content, expected) -> None:
    (tmp_path / "force.csv").write_bytes(content)
    assert main(["validate", str(_csv_scenario(tmp_path, "force.csv"))]) == 2
    err = capsys.readouterr().err
    assert expected in err and "force.csv" in err and "key 'operator'" in err
    assert "Traceback" not in err


def test_oversized_data_file(tmp_path, capsys) -> None:
    big = tmp_path / "big.csv"
    with big.open("wb") as fh:  # sparse: 200 MB on paper, nothing on disk
        fh.truncate(200_000_000)
    assert main(["validate", str(_csv_scenario(tmp_path, "big.csv"))]) == 2
    assert "200.0 MB; expected a CSV table of at most 100 MB" in capsys.readouterr().err


def test_missing_and_folder_data_files(tmp_path, capsys) -> None:
    assert main(["validate", str(_csv_scenario(tmp_path, "nope.csv"))]) == 2
    assert "file 'nope.csv' not found" in capsys.readouterr().err
    (tmp_path / "adir").mkdir()
    assert main(["validate", str(_csv_scenario(tmp_path, "adir"))]) == 2
    assert "file 'adir' not found" in capsys.readouterr().err


def test_trace_delay_file_is_checked_too(tmp_path, capsys) -> None:
    (tmp_path / "trace.csv").write_bytes(b"0,0.01\n0.5,-0.2\n")
    data = scenario_dict(channel={"forward": {"kind": "trace", "file": "trace.csv"},
                                  "backward": {"kind": "constant", "delay": 0.0}})
    assert main(["validate", str(_write(tmp_path, data))]) == 2
    err = capsys.readouterr().err
    assert "trace.csv" in err and "expected >= 0" in err


@pytest.mark.parametrize(("content", "expected"), [
    (b"[scenario]\nname = \"a\xff\"\n", "line 2, column 10 (byte 20) is not valid UTF-8"),
    (b"\xfe\xff\x00[", "line 1, column 1 (byte 0) is not valid UTF-8"),
    (b"[scenario\n", "not valid TOML"),
])
def test_damaged_scenario_files(tmp_path, capsys, content, expected) -> None:
    path = tmp_path / "damaged.toml"
    path.write_bytes(content)
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert expected in err and str(path) in err and "Traceback" not in err


def test_oversized_scenario_file(tmp_path, capsys) -> None:
    path = tmp_path / "huge.toml"
    with path.open("wb") as fh:
        fh.truncate(20_000_000)
    assert main(["validate", str(path)]) == 2
    assert "20.0 MB; expected a TOML scenario of at most 10 MB" in capsys.readouterr().err
