"""Nothing lost on interrupt, nothing half-written: real subprocesses, real signals, real OS
errors (no mocks).

A 200 s run (~20 s of wall time or more) is started as a separate ``teleop-sim`` process; once it
prints that its loop is starting the test waits a moment and sends SIGINT or SIGTERM. The
process must write every tick it recorded (marked interrupted) and exit 128 + signal.
"""

from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from teleop_sim import load_run
from teleop_sim.apps.cli import main
from teleop_sim.core.scenario import dump_toml

from .conftest import scenario_dict

LONG = scenario_dict(scenario={"name": "long", "duration": 200.0})


def _write(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / f"{data['scenario']['name']}.toml"
    p.write_text(dump_toml(data))
    return p


def _cli(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "teleop_sim.apps.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _wait_for_loop(proc: subprocess.Popen, timeout: float = 120.0) -> str:
    """Read stderr until the 'running' line (printed just before the loop starts)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if "running" in line:
            return line
        if proc.poll() is not None:
            break
    proc.kill()
    raise AssertionError("the run never started its loop")


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_writes_what_was_recorded(tmp_path, sig, code) -> None:
    out = tmp_path / "out"
    proc = _cli("run", str(_write(tmp_path, LONG)), "--out", str(out), "--rerun", "save")
    _wait_for_loop(proc)
    time.sleep(1.0)  # some ticks into the loop (the build before the line is done)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert "Traceback" not in err
    assert f"interrupted by {signal.Signals(sig).name}" in err
    run_dir = out / "long"
    summary = json.loads((run_dir / "metrics.json").read_text())
    assert summary["interrupted"] is True
    assert summary["completed"] is False and summary["diverged"] is False
    traj = load_run(run_dir).arrays
    n = traj["t"].size
    # stopped early, at a 16-tick check, everything up to it kept and consistent
    assert 1 <= n < 200_000
    assert (n - 1) % 16 == 0
    assert summary["sim_time_s"] == pytest.approx(n * 0.001, abs=1e-12)
    assert all(traj[k].shape[0] == n for k in traj)
    assert any(e["event"] == "interrupted" for e in summary["events"])
    assert (run_dir / "recording.rrd").stat().st_size > 0
    # no staging folder is left behind
    assert sorted(p.name for p in out.iterdir()) == ["long"]


def test_second_run_replaces_the_folder_without_stale_files(tmp_path) -> None:
    path = _write(tmp_path, scenario_dict(scenario={"name": "short", "duration": 0.05}))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet", "--rerun", "save"]) == 0
    (out / "short" / "time_response.png").write_bytes(b"old figure")
    assert (out / "short" / "recording.rrd").exists()
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in (out / "short").iterdir()) == [
        "metrics.json", "record.h5", "scenario.toml"]
    assert sorted(p.name for p in out.iterdir()) == ["short"]


def test_a_folder_that_is_not_a_run_is_not_replaced(tmp_path, capsys) -> None:
    path = _write(tmp_path, scenario_dict(scenario={"name": "mine", "duration": 0.05}))
    (tmp_path / "out" / "mine").mkdir(parents=True)
    (tmp_path / "out" / "mine" / "thesis.tex").write_text("precious")
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    assert "thesis.tex" in capsys.readouterr().err
    assert (tmp_path / "out" / "mine" / "thesis.tex").read_text() == "precious"


def test_unwritable_out_is_exit_2_before_the_run(tmp_path, capsys) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    path = _write(tmp_path, scenario_dict(scenario={"name": "x", "duration": 0.05}))
    assert main(["run", str(path), "--out", str(blocker / "sub"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and str(blocker) in err and "Traceback" not in err


def _limit_file_size() -> None:
    # a real OS limit: writes past 200 kB fail with EFBIG (SIGXFSZ ignored so the write returns
    # the error instead of killing the process), as a full disk fails with ENOSPC
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))


def test_failed_write_is_exit_2_and_leaves_the_old_outputs(tmp_path) -> None:
    out = tmp_path / "out"
    short = scenario_dict(scenario={"name": "big", "duration": 0.05})
    path = _write(tmp_path, short)
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    before = (out / "big" / "metrics.json").read_bytes()
    # 20 s with a recording: record.h5 and recording.rrd exceed 200 kB
    path = _write(tmp_path, {**short, "scenario": {**short["scenario"], "duration": 20.0}})
    proc = subprocess.run([sys.executable, "-m", "teleop_sim.apps.cli", "run", str(path), "--out",
                           str(out), "--quiet", "--rerun", "save"], capture_output=True,
                          text=True, preexec_fn=_limit_file_size, timeout=300,
                          env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and "--out" in proc.stderr
    assert "File too large" in proc.stderr
    # the earlier run's folder is untouched and no staging folder is left
    assert (out / "big" / "metrics.json").read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == ["big"]


def test_closed_stdout_is_not_a_traceback() -> None:
    # `true` exits at once, so the reading end is closed before teleop-sim (a second or so to
    # start) writes: its first write meets a closed pipe, as `| head` does on long output
    proc = subprocess.run(["bash", "-o", "pipefail", "-c",
                           f"{sys.executable} -m teleop_sim.apps.cli list | true"],
                          capture_output=True, text=True, timeout=120)
    assert proc.stderr == ""
    assert proc.returncode == 141  # documented: 128 + SIGPIPE, as a killed process reports


def _children(pid: int) -> list[int]:
    """PIDs whose parent is ``pid`` (from /proc)."""
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.append(int(stat.parent.name))
    return out


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to see workers")
def test_sigterm_ends_a_sweep_with_its_finished_points_written(tmp_path) -> None:
    out = tmp_path / "out"
    proc = _cli("sweep", "imaida_sim_case2", "--grid", "controller.K=1:200:200", "--set",
                "scenario.duration=0.5", "--jobs", "2", "--out", str(out), "--quiet")
    deadline = time.monotonic() + 60
    workers: list[int] = []
    while time.monotonic() < deadline and len(workers) < 2 and proc.poll() is None:
        workers = _children(proc.pid)  # the pool's two workers are up: points are running
        time.sleep(0.2)
    time.sleep(3.0)  # some points finished (each is well under a second of wall time)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "interrupted by SIGTERM" in err
    summary = json.loads((out / "imaida_sim_case2_sweep" / "results.json").read_text())
    assert summary["interrupted"] is True
    assert 0 < summary["counts"]["done"] < 200
    time.sleep(0.5)
    alive = [w for w in workers if Path(f"/proc/{w}").exists()
             and Path(f"/proc/{w}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"]
    assert alive == []  # the pool's workers ended with the sweep
