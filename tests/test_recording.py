"""Rerun recordings: content read back with Rerun's own reader, sinks, CLI modes, events."""

from __future__ import annotations

import dataclasses
import json
import socket
import subprocess
import time
import types
from pathlib import Path

import numpy as np
import pytest
import rerun as rr

import teleop_sim
from teleop_sim.apps import recording as recmod
from teleop_sim.apps.cli import main
from teleop_sim.apps.recording import (
    RecordingError,
    collect_events,
    contact_events,
    entity_path,
    load_recording,
    normalize_url,
    record_result,
    rerun_cli_binary,
    series_signals,
    signal_group,
    spawn_viewer,
    time_column,
)
from teleop_sim.core.scenario import dump_toml, scenario_from_dict
from teleop_sim.engine.system import run

from .conftest import scenario_dict

# Pushing a 1-DOF slave into an elastic wall 3 cm in front of its tool: contacts begin and end.
WALL = scenario_dict(
    scenario={"name": "rec_wall", "duration": 2.0},
    slave={"arm": "linear_1dof", "params": {"mass": 1.0, "damping": 0.0},
           "environment": {"kind": "elastic_wall", "position": [0.07, 0.0, 0.0]}},
    operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
              "force": [{"kind": "step", "value": 3.0, "start": 0.1, "stop": 1.0}]},
    controller={"kind": "pd", "K": 10.0, "D1": 0.5, "D2": 0.5},
)
# A hinge arm (shoulder only) tied to an elastic cord: rotating bodies and a tendon in the scene.
CORD = scenario_dict(
    scenario={"name": "rec_cord", "duration": 1.0},
    master={"arm": "planar_kyoto", "params": {}, "lock": ["elbow", "wrist"]},
    slave={"arm": "planar_kyoto", "params": {}, "lock": ["elbow", "wrist"],
           "environment": {"kind": "elastic_cord"}},
    operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
              "force": [{"kind": "step", "value": 2.0, "start": 0.05}]},
)

# Rerun stores 3D positions/translations/vectors as float32: |x| ≤ 3 m gives a rounding error
# ≤ 3 · 2^-24 ≈ 1.8e-7 m; 1e-6 m leaves margin and still catches any real geometry error (mm).
F32_ATOL = 1e-6


def _read_chunks(path: Path) -> dict[str, list]:
    """entity path → list of (is_static, pyarrow RecordBatch), straight from Rerun's reader."""
    out: dict[str, list] = {}
    for chunk in rr.chunk.RrdReader(path).stream():
        out.setdefault(chunk.entity_path, []).append((chunk.is_static, chunk.to_record_batch()))
    return out


def _temporal(chunks: dict[str, list], entity: str, component: str) -> tuple[np.ndarray, list]:
    """(time ns (R,), values per row) of one component of an entity, sorted by time."""
    times, values = [], []
    for static, batch in chunks.get(entity, []):
        if static or component not in batch.schema.names:
            continue
        times.append(batch.column("sim_time").cast("int64").to_numpy())
        values += batch.column(component).to_pylist()
    if not times:
        return np.zeros(0, dtype=np.int64), []
    t = np.concatenate(times)
    order = np.argsort(t, kind="stable")
    return t[order], [values[i] for i in order]


def _static(chunks: dict[str, list], entity: str) -> set[str]:
    return {n for static, b in chunks.get(entity, []) if static for n in b.schema.names}


@pytest.fixture(scope="module")
def wall_run(tmp_path_factory):
    res = run(scenario_from_dict(WALL))
    out = res.save(tmp_path_factory.mktemp("wall") / "rec_wall")
    rrd = record_result(res, out, mode="save")
    return res, out, rrd


@pytest.fixture(scope="module")
def cord_run(tmp_path_factory):
    res = run(scenario_from_dict(CORD))
    out = res.save(tmp_path_factory.mktemp("cord") / "rec_cord")
    rrd = record_result(res, out, mode="save")
    return res, out, rrd


# ---------------------------------------------------------------------------------------------
def test_save_returns_the_rrd_path(wall_run) -> None:
    _res, out, rrd = wall_run
    assert rrd == out / "recording.rrd"
    assert rrd.stat().st_size > 0
    reader = rr.chunk.RrdReader(rrd)
    assert [s.application_id for s in reader.recordings()] == ["teleop-sim"]
    assert len(reader.blueprints()) == 1  # the default blueprint travels in the file


def test_every_series_has_one_row_per_tick_equal_to_npz(wall_run) -> None:
    _res, out, rrd = wall_run
    chunks = _read_chunks(rrd)
    npz = teleop_sim.load_run(out).arrays
    n = npz["t"].size
    expected_ns = np.round(npz["t"] * 1e9).astype(np.int64)
    names = [k for k in npz if k != "t"]
    assert len(names) > 20  # master/slave/received/channel/operator signals
    for name in names:
        t_ns, rows = _temporal(chunks, entity_path(name), "Scalars:scalars")
        assert t_ns.size == n, name
        np.testing.assert_array_equal(t_ns, expected_ns, err_msg=name)
        values = np.asarray(rows, dtype=float)
        # exact: float64 scalars are stored as they are
        np.testing.assert_array_equal(values, npz[name].reshape(n, -1), err_msg=name)


def test_load_recording_is_the_npz_twin(wall_run) -> None:
    _res, out, rrd = wall_run
    npz = teleop_sim.load_run(out).arrays
    back = load_recording(rrd)
    assert set(back) == set(npz)
    for name in npz:
        if name == "t":
            # ns integers → s: |round(t·1e9)/1e9 − t| ≤ 0.5 ns plus float rounding
            np.testing.assert_allclose(back["t"], npz["t"], rtol=0, atol=1e-9)
        else:
            assert back[name].shape == npz[name].shape, name
            np.testing.assert_array_equal(back[name], npz[name], err_msg=name)


def test_scene_entities_exist(wall_run) -> None:
    res, _out, rrd = wall_run
    chunks = _read_chunks(rrd)
    g = len(res.geometry["t"])
    assert 0 < g < len(res.arrays["t"]) / 10  # reduced rate (60 Hz of a 1 kHz loop)
    for body in ("master.carriage", "slave.carriage", "master.hand", "slave.tool"):
        t_ns, _rows = _temporal(chunks, f"/world/bodies/{body}", "Transform3D:translation")
        assert t_ns.size == g, body
    assert "Boxes3D:half_sizes" in _static(chunks, "/world/bodies/slave.carriage/"
                                                   "slave.carriage_visual")
    assert "Ellipsoids3D:half_sizes" in _static(chunks, "/world/bodies/slave.tool/"
                                                        "slave.tool_collision")
    assert "Ellipsoids3D:half_sizes" in _static(chunks, "/world/bodies/master.hand/marker")
    wall_geoms = [e for e in chunks if e.startswith("/world/bodies/env.")
                  and any("Boxes3D:half_sizes" in b.schema.names for _, b in chunks[e])]
    assert wall_geoms, "the environment's geoms are in the scene"
    for side in ("master", "slave"):
        assert _temporal(chunks, f"/world/tips/{side}", "Points3D:positions")[0].size == g
        assert "LineStrips3D:strips" in _static(chunks, f"/world/traces/{side}")
    for kind in ("operator", "environment"):
        assert _temporal(chunks, f"/world/forces/{kind}", "Arrows3D:vectors")[0].size == g
    assert "TextDocument:text" in _static(chunks, "/info/run")
    assert "TextDocument:text" in _static(chunks, "/info/signals")


def test_body_poses_and_tip_points_match_the_run(cord_run) -> None:
    """Translations are MuJoCo's xpos; tip points (computed from body pose + site offset with
    the quaternion rotation) land on the slave's recorded tip ``slave.x`` + base."""
    res, _out, rrd = cord_run
    chunks = _read_chunks(rrd)
    model = res.world.model
    every = round(res.geometry["t"][1] / res.arrays["t"][1])
    link = model.body("slave/link1").id
    _, rows = _temporal(chunks, "/world/bodies/slave.link1", "Transform3D:translation")
    np.testing.assert_allclose(np.asarray(rows)[:, 0], res.geometry["xpos"][:, link],
                               atol=F32_ATOL)
    _, quats = _temporal(chunks, "/world/bodies/slave.link1", "Transform3D:quaternion")
    wxyz = res.geometry["xquat"][:, link]
    np.testing.assert_allclose(np.asarray(quats)[:, 0], wxyz[:, [1, 2, 3, 0]], atol=F32_ATOL)
    assert np.ptp(wxyz[:, 3]) > 1e-3  # the link really rotated, so the rotation is exercised
    for side, view in (("slave", res.world.slave), ("master", res.world.master)):
        _, pts = _temporal(chunks, f"/world/tips/{side}", "Points3D:positions")
        tip = np.asarray(pts)[:, 0, :] - view.base
        expected = res.arrays[f"{side}.x"][::every][: len(tip)]
        np.testing.assert_allclose(tip[:, :2], expected, atol=F32_ATOL)


def test_cord_is_drawn_as_a_tendon(cord_run) -> None:
    res, _out, rrd = cord_run
    chunks = _read_chunks(rrd)
    t_ns, strips = _temporal(chunks, "/world/tendons/env.cord", "LineStrips3D:strips")
    assert t_ns.size == len(res.geometry["t"])
    first = np.asarray(strips[0][0])
    assert first.shape == (2, 3)  # anchor site → tool end site
    # the moving end is at the slave's tip (the cord is tied to the tool)
    tip = res.arrays["slave.x"][0] + res.world.slave.base[:2]
    assert np.min(np.linalg.norm(first[:, :2] - tip, axis=1)) < 0.02  # within the tool radius


def test_force_arrows_are_slave_f_at_the_tool(wall_run) -> None:
    res, _out, rrd = wall_run
    chunks = _read_chunks(rrd)
    every = round(res.geometry["t"][1] / res.arrays["t"][1])
    text = next(b for s, b in chunks["/info/run"] if s
                and "TextDocument:text" in b.schema.names).column("TextDocument:text")
    scale = float(text.to_pylist()[0][0].split("1 N = ")[1].split(" m")[0])
    _, vec = _temporal(chunks, "/world/forces/environment", "Arrows3D:vectors")
    vec = np.asarray(vec)[:, 0, :]
    f = res.arrays["slave.f"][::every][: len(vec)]
    np.testing.assert_allclose(vec[:, :2], f * scale, atol=F32_ATOL)  # ≤ 0.15 m, float32
    peak = np.max(np.linalg.norm(vec, axis=1))
    assert 0.05 < peak <= 0.15 + 1e-6  # the 1-2-5 scale keeps the largest arrow ≤ 0.15 m


def test_rrd_verify_passes(wall_run, cord_run) -> None:
    try:
        exe = rerun_cli_binary()
    except RecordingError as exc:
        pytest.fail(f"the rerun binary of the rerun-sdk wheel was not found: {exc}")
    for _, _, rrd in (wall_run, cord_run):
        proc = subprocess.run([str(exe), "rrd", "verify", str(rrd)], capture_output=True,
                              text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr


def test_events_hold_contacts_from_slave_f(wall_run) -> None:
    res, _out, rrd = wall_run
    chunks = _read_chunks(rrd)
    t_ns, texts = _temporal(chunks, "/events", "TextLog:text")
    texts = [row[0] for row in texts]
    # independent: first tick whose |slave.f| exceeds max(0.01 N, 2 % of the peak)
    mag = np.linalg.norm(res.arrays["slave.f"], axis=1)
    first = int(np.argmax(mag > max(0.01, 0.02 * mag.max())))
    assert first > 0  # the wall is 3 cm away: no contact at t = 0
    begins = [t for t, s in zip(t_ns, texts, strict=True) if s.startswith("contact begins")]
    assert begins and begins[0] == round(res.arrays["t"][first] * 1e9)
    assert any(s.startswith("contact ends") for s in texts)


def test_series_are_sent_in_columns_not_per_sample(monkeypatch, wall_run, tmp_path) -> None:
    res, _, _ = wall_run
    calls = {"log": 0, "send_columns": 0}
    for name in calls:
        original = getattr(rr.RecordingStream, name)

        def counted(self, *a, _orig=original, _name=name, **k):
            calls[_name] += 1
            return _orig(self, *a, **k)

        monkeypatch.setattr(rr.RecordingStream, name, counted)
    record_result(res, tmp_path, mode="save")
    n_series = len(series_signals(res.arrays))
    assert calls["send_columns"] >= n_series
    # per-sample logging would need ≥ N = 2000 calls per signal; static setup is O(entities)
    assert calls["log"] < 4 * n_series + 50


def test_two_runs_in_one_process_do_not_mix(tmp_path) -> None:
    short = run(scenario_from_dict(scenario_dict(scenario={"name": "a", "duration": 0.2})))
    long = run(scenario_from_dict(scenario_dict(scenario={"name": "b", "duration": 0.3})))
    pa = record_result(short, tmp_path / "a")
    pb = record_result(long, tmp_path / "b")
    ids = {str(rr.chunk.RrdReader(p).recordings()[0].recording_id) for p in (pa, pb)}
    assert len(ids) == 2
    assert load_recording(pa)["master.q"].shape[0] == 200
    assert load_recording(pb)["master.q"].shape[0] == 300


# ---------------------------------------------------------------------------------------------
def test_contact_events_analytic() -> None:
    t = np.arange(3000) * 1e-3
    f = np.zeros((3000, 2))
    f[1000:2000, 0] = 5.0
    f[1500:1550, 0] = 0.0  # a 50 ms bounce inside the contact: shorter than the 0.1 s release
    ev = contact_events(t, f)
    assert [e["event"] for e in ev] == ["contact begins", "contact ends"]
    assert ev[0]["t"] == t[1000] and ev[1]["t"] == t[2000]
    # hysteresis: ripple between θ/2 and θ after the contact does not end it
    g = f.copy()
    g[2000:2500, 0] = 0.07  # θ = max(0.01, 0.02 · 5) = 0.1 N; 0.07 > θ/2
    ev = contact_events(t, g)
    assert ev[1]["t"] == t[2500]
    assert contact_events(t, np.zeros((3000, 2))) == []


def test_divergence_and_run_events_are_logged() -> None:
    res = run(scenario_from_dict(scenario_dict(scenario={"name": "d", "duration": 0.2})))
    fake = dataclasses.replace(res, diverged=True, diverged_reason="|q| exceeded 10",
                               events=[{"t": 0.05, "event": "phase", "detail": "insert"}])
    ev = collect_events(fake)
    assert ev[0] == {"t": 0.05, "event": "phase", "detail": "insert", "level": "INFO"}
    assert ev[-1]["event"] == "diverged" and ev[-1]["level"] == "ERROR"
    assert ev[-1]["t"] == pytest.approx(res.sim_time_s)


def test_names_groups_and_time_column() -> None:
    assert entity_path("slave.received.q") == "/slave/received/q"
    assert entity_path("master.ctrl.energy") == "/master/ctrl/energy"
    assert signal_group("master.q") == "positions"
    assert signal_group("slave.received.q") == "positions"
    assert signal_group("slave.xd") == "velocities"
    assert signal_group("slave.f_joint") == "forces"
    assert signal_group("operator.hand_force") == "forces"
    assert signal_group("master.tau") == "torques"
    assert signal_group("channel.fwd_lost") == "channel"
    assert signal_group("slave.ctrl.damping") == "controller"
    k = np.arange(1_000_001)
    ns = time_column(k * 1e-3).as_arrow_array().cast("int64").to_numpy()
    np.testing.assert_array_equal(ns, k * 1_000_000)  # exact despite k·0.001 rounding


def test_normalize_url() -> None:
    assert normalize_url(None) == "rerun+http://127.0.0.1:9876/proxy"
    assert normalize_url("127.0.0.1:9999") == "rerun+http://127.0.0.1:9999/proxy"
    assert normalize_url("http://viewer:1234") == "rerun+http://viewer:1234/proxy"
    assert normalize_url("rerun+https://h:5/proxy") == "rerun+https://h:5/proxy"
    for bad in ("ftp://h:1/proxy", "rerun+http://h:1/other", "rerun+http://h:x/proxy"):
        with pytest.raises(RecordingError, match="viewer URL"):
            normalize_url(bad)
    with pytest.raises(RecordingError, match="unknown"):
        record_result(None, ".", mode="stream")  # checked before anything is touched


# ---------------------------------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _short_scenario(tmp_path: Path) -> Path:
    p = tmp_path / "rec_cli.toml"
    p.write_text(dump_toml(scenario_dict(scenario={"name": "rec_cli", "duration": 0.2})))
    return p


def _outputs(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


def test_cli_off_writes_no_recording(tmp_path) -> None:
    code = main(["run", str(_short_scenario(tmp_path)), "--out", str(tmp_path / "o"),
                 "--rerun", "off", "--quiet"])
    assert code == 0
    assert _outputs(tmp_path / "o" / "rec_cli") == {"metrics.json", "record.h5",
                                                    "scenario.toml"}


def test_cli_save_writes_the_recording(tmp_path, capsys) -> None:
    code = main(["run", str(_short_scenario(tmp_path)), "--out", str(tmp_path / "o"),
                 "--rerun", "save"])
    assert code == 0
    rrd = tmp_path / "o" / "rec_cli" / "recording.rrd"
    assert rrd.is_file()
    assert f"rerun {rrd}" in capsys.readouterr().out


def test_cli_connect_to_closed_port_exits_2_and_keeps_results(tmp_path, capsys) -> None:
    port = _free_port()  # bound then released: nothing listens there
    code = main(["run", str(_short_scenario(tmp_path)), "--out", str(tmp_path / "o"),
                 "--rerun", "connect", "--rerun-url", f"rerun+http://127.0.0.1:{port}/proxy",
                 "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert f"127.0.0.1:{port}" in err and "no Rerun viewer is reachable" in err
    assert _outputs(tmp_path / "o" / "rec_cli") == {"metrics.json", "record.h5",
                                                    "scenario.toml"}
    assert json.loads((tmp_path / "o" / "rec_cli" / "metrics.json").read_text())["completed"]


def test_cli_spawn_without_display_exits_2_and_keeps_results(tmp_path, capsys,
                                                             monkeypatch) -> None:
    for var in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setattr(recmod, "DEFAULT_PORT", _free_port())  # never reuse a running viewer
    # the display check is the X11/Wayland one on every OS (only this module's view of sys)
    monkeypatch.setattr(recmod, "sys", types.SimpleNamespace(platform="linux"))
    code = main(["run", str(_short_scenario(tmp_path)), "--out", str(tmp_path / "o"),
                 "--rerun", "spawn", "--quiet"])
    assert code == 2
    assert "no display" in capsys.readouterr().err
    assert (tmp_path / "o" / "rec_cli" / "record.h5").is_file()
    assert not (tmp_path / "o" / "rec_cli" / "recording.rrd").exists()


def test_spawn_without_viewer_on_path_fails_clearly(monkeypatch) -> None:
    monkeypatch.setenv("DISPLAY", ":0")  # pretend a display, so the viewer lookup is reached
    monkeypatch.setenv("PATH", "")
    monkeypatch.setattr(recmod, "rerun_cli_binary",
                        lambda: (_ for _ in ()).throw(RecordingError("not in this wheel")))
    assert recmod.find_viewer() is None
    with pytest.raises(RecordingError, match="no `rerun` executable on PATH"):
        spawn_viewer(rr.RecordingStream("teleop-sim-test"), port=_free_port())


def _wait_for_served(served: Path, n: int, deadline: float) -> dict:
    """Poll the file a gRPC server saves until it holds all n rows of slave.q."""
    got: dict = {}
    while time.monotonic() < deadline:  # the server writes what it received on its own
        if served.exists() and served.stat().st_size > 0:
            try:
                got = load_recording(served)
            except Exception:  # a file being written may end mid-message
                got = {}
            if got.get("slave.q") is not None and len(got["slave.q"]) == n:
                break
        time.sleep(0.1)
    return got


# the server's file has no footer until the server exits; reading it while written is intended
@pytest.mark.filterwarnings("ignore:RRD file has no footer")
def test_connect_streams_to_a_running_server(tmp_path) -> None:
    """The positive path: a headless gRPC server (the wheel's binary) saves what it receives."""
    res = run(scenario_from_dict(scenario_dict(scenario={"name": "srv", "duration": 0.3})))
    port = _free_port()
    served = tmp_path / "served.rrd"
    proc = subprocess.Popen([str(rerun_cli_binary()), "--serve-grpc", "--port", str(port),
                             "--save", str(served)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30.0  # server start-up: well under 1 s when idle
        while not recmod.port_open("127.0.0.1", port, timeout=0.2):
            assert proc.poll() is None, "the rerun server exited"
            assert time.monotonic() < deadline, "the rerun server did not start listening"
            time.sleep(0.05)
        assert record_result(res, tmp_path, mode="connect", url=f"127.0.0.1:{port}") is None
        got = _wait_for_served(served, 300, deadline)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert not (tmp_path / "recording.rrd").exists()
    np.testing.assert_array_equal(got["slave.q"], res.arrays["slave.q"])
    np.testing.assert_array_equal(got["channel.fwd_delay"], res.arrays["channel.fwd_delay"])
