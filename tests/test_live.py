"""``teleop-sim live``: the run's loop paced to the wall clock, devices, replay, the viewer.

Every test goes through the real CLI entry point. The UDP device is the shipped fake device
(``teleop-sim device``) in a second, real process talking over real loopback sockets; the
viewer is MuJoCo's real passive viewer on an Xvfb display (skipped, with the reason, when Xvfb
is not installed). No timing is asserted: only that the paced loop computes exactly what
``teleop-sim run`` computes, and what the files hold.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from teleop_sim.apps.cli import main

TIMING_KEYS = ("realtime_factor", "lateness_p50_s", "lateness_p99_s", "lateness_max_s",
               "overruns", "ticks", "wall_s")


def _records_equal(a: Path, b: Path, *, skip: tuple[str, ...] = ()) -> list[str]:
    """Names of the datasets (signals and geometry) that differ between two record.h5."""
    bad = []
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        names = set()
        fa.visit(lambda n: names.add(n) if isinstance(fa[n], h5py.Dataset) else None)
        fb.visit(lambda n: names.add(n) if isinstance(fb[n], h5py.Dataset) else None)
        for n in sorted(names):
            if n in skip:
                continue
            if n not in fa or n not in fb or not np.array_equal(fa[n][:], fb[n][:],
                                                                equal_nan=True):
                bad.append(n)
    return bad


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ----------------------------------------------------------------------------------------------
def test_live_scenario_headless_equals_run_bit_for_bit(tmp_path, capsys):
    """The demo (task operator with vision, peg-in-hole contact) for 1 s: the paced loop
    records exactly what `run` records — every signal and the geometry."""
    common = ["--set", "scenario.duration=1.0"]
    assert main(["run", "default", "--out", str(tmp_path / "run"), "--rerun", "off",
                 "--quiet", *common]) in (0, 1)
    code = main(["live", "default", "--headless", "--out", str(tmp_path / "live"), *common])
    assert code in (0, 1)  # 1 s of a 12 s task: its claims may fail; same as `run`'s code
    live = tmp_path / "live" / "default"
    assert _records_equal(tmp_path / "run" / "default" / "record.h5",
                          live / "record.h5") == []
    metrics = json.loads((live / "metrics.json").read_text())
    timing = metrics["timing"]
    assert set(TIMING_KEYS) <= set(timing)
    assert timing["ticks"] == 1000 and timing["overruns"] == int(timing["overruns"]) >= 0
    assert 0 <= timing["lateness_p50_s"] <= timing["lateness_p99_s"] <= timing["lateness_max_s"]
    assert metrics["live"]["ended_by"] == "duration" and metrics["completed"] is True
    # the saved scenario replays the session (same scenario, same duration)
    assert (live / "scenario.toml").is_file() and not (live / "operator_force.csv").exists()
    assert "real-time factor" in capsys.readouterr().out


def test_no_display_without_headless_is_exit_2(monkeypatch, capsys):
    for var in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(var, raising=False)
    assert main(["live", "default"]) == 2
    err = capsys.readouterr().err
    assert "no display" in err and "--headless" in err and "Traceback" not in err


@pytest.mark.parametrize("args, words", [
    (["--device", "joystick"], ["--device", "joystick", "udp://HOST:PORT"]),
    (["--device", "udp://nohost"], ["udp://HOST:PORT"]),
    (["--device", "mouse"], ["mouse", "drop --headless"]),
    (["--duration", "-1"], ["--duration", "-1"]),
    (["--speed", "0"], ["--speed"]),
    (["--set", "device.stiffness=0"], ["device.stiffness"]),
    (["--device", "touch"], ["--device touch", "teleop-sim[devices]"]),
    (["--device", "forcedimension"], ["--device forcedimension", "teleop-sim[devices]"]),
])
def test_bad_live_input_is_exit_2_with_a_clear_message(args, words, capsys):
    assert main(["live", "default", "--headless", *args]) == 2
    err = capsys.readouterr().err
    assert all(w in err for w in words), err
    assert "Traceback" not in err


def test_ctrl_c_ends_an_open_ended_session_and_saves_it(tmp_path):
    """`--duration inf` runs until Ctrl-C: a real SIGINT to a real process ends the session at
    the next 16-tick check; everything is written like a run (exit 0: the ordinary end)."""
    import signal

    proc = subprocess.Popen([sys.executable, "-m", "teleop_sim.apps.cli", "live",
                             "imaida_sim_case2", "--headless", "--duration", "inf", "--out",
                             str(tmp_path), "--quiet"], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not list(tmp_path.glob(".imaida_sim_case2.partial-*/record.h5")):
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        time.sleep(0.7)  # the record file exists: the session is running
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    session = tmp_path / "imaida_sim_case2"
    metrics = json.loads((session / "metrics.json").read_text())
    assert metrics["interrupted"] is True and metrics["live"]["ended_by"] == "interrupt"
    with h5py.File(session / "record.h5", "r") as f:
        n = f["t"].shape[0]
    assert n > 0 and n % 16 == 1  # ended at a 16-tick check, that tick kept
    assert metrics["timing"]["ticks"] == n
    assert f"duration = {n * 0.001!r}" in (session / "scenario.toml").read_text()


def test_a_udp_device_that_never_answers_is_exit_2(tmp_path, capsys):
    url = f"udp://127.0.0.1:{_free_udp_port()}"
    code = main(["live", "default", "--headless", "--device", url, "--device-timeout", "0.3",
                 "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert "no packet from a device" in err and f"teleop-sim device {url}" in err
    assert not (tmp_path / "default").exists()  # nothing half-written


def test_udp_device_session_replays_bit_for_bit(tmp_path):
    """The fake device (a second process) plays a 2 cm, 0.5 Hz sine of the handle; the session
    runs 1.5 s; `run OUT/default/scenario.toml` replays it bit for bit, and `--set` replays the
    same person's force against another controller."""
    url = f"udp://127.0.0.1:{_free_udp_port()}"
    device = subprocess.Popen(
        [sys.executable, "-m", "teleop_sim.apps.cli", "device", url, "--json", "--wait", "60",
         "--max-force", "3.3"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        code = main(["live", "default", "--headless", "--device", url, "--duration", "1.5",
                     "--out", str(tmp_path / "live"), "--quiet"])
        out, err = device.communicate(timeout=60)
    finally:
        if device.poll() is None:
            device.kill()
    assert code == 0, err
    summary = json.loads(out)
    assert summary["bye"] is True  # the session told the device it ended
    assert summary["force_packets"] >= 1000  # ~1 per tick (UDP on loopback may drop a few)
    assert summary["max_force_n"] <= 3.3 + 1e-9  # saturated to the device's announced limit
    session = tmp_path / "live" / "default"
    assert (session / "operator_force.csv").is_file()
    with h5py.File(session / "record.h5", "r") as f:
        x = f["master.x"][:, 0]
        muscle = f["operator.muscle"][:]
        n = f["t"].shape[0]
    assert n == 1500
    # the handle moved the master: the coupling pulled the tip along the sine (>= 5 mm of the
    # 2 cm amplitude within 1.5 s of a 2 s period, after the coupling's lag)
    assert np.ptp(x) > 0.005 and np.any(muscle != 0)
    metrics = json.loads((session / "metrics.json").read_text())
    assert metrics["expectations"] == []  # the scripted operator's claims are not the person's
    dev = metrics["live"]["device"]  # what the device was: its hello, the packets
    assert dev["max_force_n"] == 3.3 and dev["rate_hz"] == 1000.0 and dev["received"] > 1000

    assert main(["run", str(session / "scenario.toml"), "--out", str(tmp_path / "replay"),
                 "--quiet"]) == 0
    replay = tmp_path / "replay" / "default_replay" / "record.h5"
    assert _records_equal(session / "record.h5", replay) == []

    assert main(["run", str(session / "scenario.toml"), "--out", str(tmp_path / "other"),
                 "--quiet", "--set", "controller.D2=1.0"]) == 0
    with h5py.File(session / "record.h5", "r") as a, \
            h5py.File(tmp_path / "other" / "default_replay" / "record.h5", "r") as b:
        assert np.array_equal(a["operator.muscle"][:], b["operator.muscle"][:])  # same person
        assert not np.array_equal(a["slave.q"][:], b["slave.q"][:])  # another controller


def test_fake_device_bad_input_is_exit_2(capsys):
    assert main(["device", "udp://127.0.0.1:1", "--rate", "0"]) == 2
    assert "--rate" in capsys.readouterr().err
    assert main(["device", "http://x:1"]) == 2
    assert "udp://HOST:PORT" in capsys.readouterr().err


# ----------------------------------------------------------------------------------------------
# set_delay: a delay changed while running (the viewer's keys use it)
def test_set_delay_changes_the_lag_from_the_next_send():
    from teleop_sim.core.channel.line import DelayLine
    from teleop_sim.core.channel.profiles import ConstantDelay

    line = DelayLine(ConstantDelay(delay=0.05), dt=0.001, width=1, initial=np.array([-1.0]),
                     rng=np.random.default_rng(0))
    held, delays = [], []
    for k in range(200):
        if k == 100:
            line.set_delay(0.02)  # from tick 100 on: 20 ticks instead of 50
        got = line.receive(k)
        held.append(float(got[0]))
        line.send(k, np.array([float(k)]))
        delays.append(line.stats(k)[0])
    assert held[99] == 49.0  # 50 ticks behind before the change
    # packet 100 (20 ms) overtakes packets 70-99 still in flight (50 ms): seen at tick 120
    assert held[119] == 69.0 and held[120] == 100.0 and held[199] == 179.0
    assert delays[99] == 0.05 and delays[100] == 0.02
    line.reset()  # the change is part of a run, not of the line
    for k in range(60):
        got = line.receive(k)
        line.send(k, np.array([float(k)]))
    assert float(got[0]) == 9.0


def test_set_delay_is_refused_under_theory_timing():
    from teleop_sim.core.channel.line import DelayLine
    from teleop_sim.core.channel.profiles import ConstantDelay
    from teleop_sim.core.errors import ConfigError

    line = DelayLine(ConstantDelay(delay=0.05), dt=0.001, width=1, initial=np.zeros(1),
                     rng=np.random.default_rng(0), timing="theory")
    with pytest.raises(ConfigError, match="packet"):
        line.set_delay(0.1)


# ----------------------------------------------------------------------------------------------
# the viewer, on a real X display
@pytest.fixture(scope="module")
def xvfb():
    exe = shutil.which("Xvfb")
    if exe is None:
        pytest.skip("Xvfb is not installed (apt-get install -y xvfb): the viewer needs a display")
    for n in range(91, 120):
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists():
            break
    proc = subprocess.Popen([exe, f":{n}", "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 10
    while not Path(f"/tmp/.X11-unix/X{n}").exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.skip(f"Xvfb :{n} did not start")
        time.sleep(0.05)
    yield f":{n}"
    proc.terminate()
    proc.wait(timeout=10)


def _viewer_env(display: str) -> dict:
    env = {**os.environ, "DISPLAY": display, "LP_NUM_THREADS": "1"}
    env.pop("WAYLAND_DISPLAY", None)
    return env


def test_viewer_session_equals_run_and_records_a_delay_change(xvfb, tmp_path):
    """The viewer path (a real window on Xvfb, synced at ~60 Hz) computes what `run` computes,
    also across a pause (Space, Space 0.3 s later) and a reset (End: the session starts again
    from the initial state); a key pressed in the window (Page Up: forward delay +10 ms) is
    applied from the next tick, recorded per packet and as an event, and replayed."""
    # argv[1] says which keys reach the viewer's key queue — exactly as GLFW's key callback
    # puts them there: before the first sync, and (pause) a second Space 0.3 s later
    script = """
import sys, threading
from teleop_sim.apps import live_viewer
from teleop_sim.apps.cli import main
real_init = live_viewer.LiveViewer.__init__
def init(self, *a, **k):
    real_init(self, *a, **k)
    what = sys.argv[1]
    if what == "key":
        self.keys.put(live_viewer.KEY_PAGE_UP)
    elif what == "reset":
        self.keys.put(live_viewer.KEY_END)
    elif what == "pause":
        self.keys.put(live_viewer.KEY_SPACE)
        threading.Timer(0.3, self.keys.put, (live_viewer.KEY_SPACE,)).start()
    elif what == "close":  # what the window's close button does: the viewer exits
        threading.Timer(0.5, self.handle.close).start()
live_viewer.LiveViewer.__init__ = init
sys.exit(main(sys.argv[2:]))
"""
    common = ["--set", "scenario.duration=0.5"]
    run = subprocess.run([sys.executable, "-m", "teleop_sim.apps.cli", "run", "default",
                          "--out", str(tmp_path / "run"), "--quiet", *common],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode in (0, 1), run.stderr
    runs = {}
    for key in ("nokey", "pause", "reset", "key"):
        proc = subprocess.run([sys.executable, "-c", script, key, "live", "default", "--out",
                               str(tmp_path / key), "--quiet", *common],
                              capture_output=True, text=True, timeout=120,
                              env=_viewer_env(xvfb))
        assert proc.returncode in (0, 1), proc.stderr
        runs[key] = tmp_path / key / "default"
    for same in ("nokey", "pause", "reset"):
        assert _records_equal(tmp_path / "run" / "default" / "record.h5",
                              runs[same] / "record.h5") == [], same
    events = {k: [e["event"] for e in json.loads((runs[k] / "metrics.json").read_text())
                  ["events"]] for k in runs}
    # closing the window ends a 20 s session early; it is saved like any other
    proc = subprocess.run([sys.executable, "-c", script, "close", "live", "default", "--out",
                           str(tmp_path / "close"), "--quiet", "--duration", "20"],
                          capture_output=True, text=True, timeout=120, env=_viewer_env(xvfb))
    assert proc.returncode == 0, proc.stderr
    closed = json.loads((tmp_path / "close" / "default" / "metrics.json").read_text())
    assert closed["live"]["ended_by"] == "window" and 0 < closed["timing"]["ticks"] < 20000
    assert "pause" in events["pause"] and "reset" in events["reset"]
    assert "pause" not in events["nokey"] and "reset" not in events["nokey"]
    with h5py.File(runs["key"] / "record.h5", "r") as f:
        fwd = f["channel.fwd_delay"][:]
        bwd = f["channel.bwd_delay"][:]
    assert np.all(fwd == 0.06) and np.all(bwd == 0.05)  # from tick 0: the key came first
    events = json.loads((runs["key"] / "metrics.json").read_text())["events"]
    assert any(e["event"] == "delay_change" and "forward delay 60 ms" in e["detail"]
               for e in events)
    # the saved scenario replays the changed delay as a trace line: the same record (the PD
    # family does not read the nominal delays, which become the trace's mean)
    assert (runs["key"] / "forward_delay.csv").is_file()
    assert main(["run", str(runs["key"] / "scenario.toml"), "--out", str(tmp_path / "replay"),
                 "--quiet"]) in (0, 1)
    assert _records_equal(runs["key"] / "record.h5",
                          tmp_path / "replay" / "default_replay" / "record.h5") == []


MOUSE_SCRIPT = """
import json, sys
import mujoco
import numpy as np
from teleop_sim.apps.live_viewer import LiveViewer
from teleop_sim.core.scenario import load_scenario
from teleop_sim.engine.system import System

system = System.build(load_scenario("default", ["scenario.duration=0.1"]))
viewer = LiveViewer(system, mouse=True)
source = viewer.mouse_source()
d = system.world.data
hand = system.world.master.body
pert = viewer.handle.perturb
out = {"none": source(0, 0.0).tolist()}
with viewer.handle.lock():
    pert.select = hand
    pert.active = int(mujoco.mjtPertBit.mjPERT_TRANSLATE)
    pert.localpos[:] = 0.0
    pert.localmass = 1.0
    # the drag's reference point (what Ctrl+right-drag moves): 5 cm, then 10 cm in +x
    pert.refselpos[:] = d.xpos[hand] + np.array([0.05, 0.0, 0.0])
out["5cm"] = source(0, 0.0).tolist()
out["left_on_hand"] = d.xfrc_applied[hand].tolist()
with viewer.handle.lock():
    pert.refselpos[:] = d.xpos[hand] + np.array([0.10, 0.0, 0.0])
out["10cm"] = source(0, 0.0).tolist()
with viewer.handle.lock():
    pert.select = system.world.slave.body
out["slave"] = source(1, 0.001).tolist()
viewer.close()
print(json.dumps(out))
"""


def test_mouse_perturbation_is_the_operator_force(xvfb):
    """--device mouse: a perturbation of the master's hand (set from code, as the viewer's
    Ctrl+right-drag sets it) becomes the operator's force on the hand, a spring toward the drag;
    a perturbation of a slave body, or none, gives none. (In a child process: a viewer's X
    connection must not outlive the test's display inside the test process.)"""
    proc = subprocess.run([sys.executable, "-c", MOUSE_SCRIPT], capture_output=True, text=True,
                          timeout=120, env=_viewer_env(xvfb))
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["none"] == [0.0, 0.0]  # nothing selected
    fx, fy = out["5cm"]
    assert fx > 0 and abs(fy) < 1e-9 * fx  # toward the drag, in x only
    assert out["10cm"][0] == pytest.approx(2 * fx, rel=1e-6)  # a spring: twice as far, twice
    assert out["left_on_hand"] == [0.0] * 6  # the drag's own xfrc is taken off the body
    assert out["slave"] == [0.0, 0.0]  # a slave body is not the operator's hand


# ----------------------------------------------------------------------------------------------
# Rerun while running
@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_rerun_connect_streams_each_chunk_while_running(tmp_path):
    """--rerun connect to a real Rerun server (the wheel's `rerun` binary, saving what it
    receives): every signal arrives in one chunk per record chunk (512 ticks), sent as they
    were recorded — not one block at the end — and the streamed series equal the record."""
    from teleop_sim.apps.recording import load_recording, rerun_cli_binary

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    saved = tmp_path / "stream.rrd"
    server = subprocess.Popen([str(rerun_cli_binary()), "--port", str(port), "--save",
                               str(saved)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                break
            except OSError:
                assert time.monotonic() < deadline and server.poll() is None, "no server"
                time.sleep(0.1)
        code = main(["live", "default", "--headless", "--set", "scenario.duration=1.2",
                     "--out", str(tmp_path / "out"), "--quiet", "--rerun", "connect",
                     "--rerun-url", f"127.0.0.1:{port}"])
        assert code in (0, 1)
        time.sleep(1.0)  # the server writes what it received
    finally:
        server.terminate()
        server.wait(timeout=30)
    import rerun as rr

    chunks = [c for c in rr.chunk.RrdReader(saved).stream() if c.entity_path == "/master/q"]
    rows = sorted(c.num_rows for c in chunks)
    assert rows[-3:] == [176, 512, 512]  # 1200 ticks as recorded: 512 + 512 + 176
    streamed = load_recording(saved)
    with h5py.File(tmp_path / "out" / "default" / "record.h5", "r") as f:
        assert np.array_equal(streamed["master.q"], f["master.q"][:])
        assert np.allclose(streamed["t"], f["t"][:], rtol=0, atol=1e-9)  # ns timeline


def test_rerun_save_writes_the_file_run_writes(tmp_path):
    """--rerun save: `recording.rrd` at the end, the same series as `run --rerun save`."""
    from teleop_sim.apps.recording import load_recording

    common = ["--set", "scenario.duration=0.3", "--rerun", "save", "--quiet"]
    assert main(["run", "default", "--out", str(tmp_path / "run"), *common]) in (0, 1)
    assert main(["live", "default", "--headless", "--out", str(tmp_path / "live"),
                 *common]) in (0, 1)
    a = load_recording(tmp_path / "run" / "default" / "recording.rrd")
    b = load_recording(tmp_path / "live" / "default" / "recording.rrd")
    assert sorted(a) == sorted(b) and len(a) > 20
    for name in a:
        assert np.array_equal(a[name], b[name], equal_nan=True), name
