"""Split runs with two real processes on loopback: ``teleop-sim serve`` and ``run --remote``.

Every test here starts real processes (the CLI, the server), talks over real sockets and runs
in real time (a few simulated seconds each), so the comparisons with the in-process run carry
tolerances that the wall-clock scheduling explains (each test says which).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import teleop_sim
from teleop_sim.engine.session import FAULT_EXIT

PY = sys.executable
# imaida_sim_case2 with its 1 N push moved into a 4 s run (the file pushes from 10 to 20 s)
CASE2 = ["scenario.duration=4", "operator.force.0.start=0.5", "operator.force.0.stop=2.5"]


def cli(*args: str) -> list[str]:
    return [PY, "-m", "teleop_sim.apps.cli", *args]


def sets(overrides: list[str]) -> list[str]:
    return [a for o in overrides for a in ("--set", o)]


def wait_for_session(server: subprocess.Popen) -> None:
    """Until the server logs that a session starts (its run begins 0.3 s later)."""
    while True:
        line = server.stderr.readline()
        assert line, "the server ended before a session started"
        if "session from" in line:
            return


def start_server(*extra: str) -> tuple[subprocess.Popen, int]:
    """A ``serve --port 0 --once`` process and the port it printed."""
    proc = subprocess.Popen(cli("serve", "--port", "0", "--once", *extra),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    assert "listening on" in line, (line, proc.stderr.read() if proc.poll() else "")
    return proc, int(line.split("listening on ", 1)[1].split()[0].rsplit(":", 1)[1])


def ticks(x: np.ndarray, dt: float = 0.001) -> np.ndarray:
    return np.round(np.asarray(x) / dt)


class _Replay:
    """A line delivering what a split run delivered: at tick k the receiver holds the packet
    sent at tick k − age(k) (the recorded age), or the initial one while the age is NaN."""

    def __init__(self, age: np.ndarray, initial: np.ndarray) -> None:
        self.lag = [None if not np.isfinite(a) else round(a / 0.001) for a in age]
        self.initial = initial
        self.sent: list[np.ndarray] = []

    def send(self, k, payload):
        self.sent.append(np.array(payload, dtype=float))

    def receive(self, k):
        lag = self.lag[k]
        return self.initial if lag is None else self.sent[k - lag]

    def held_age(self, k):
        return np.nan if self.lag[k] is None else self.lag[k] * 0.001

    def packet_log(self, n):
        return np.full(n, np.nan), np.zeros(n)


def replay(sc, got):
    """Both sites stepped in lock-step in this process, each receiving at every tick the packet
    the split run's receiver held then: the in-process engine on the split run's deliveries."""
    from teleop_sim.engine.site import SiteSystem
    from teleop_sim.engine.site_merge import merge_sites
    from teleop_sim.engine.site_run import SiteRun

    ms, ss = SiteSystem.build(sc, "master"), SiteSystem.build(sc, "slave")
    fwd = _Replay(got["channel.fwd_age"], ss.peer_initial)
    bwd = _Replay(got["channel.bwd_age"], ms.peer_initial)
    mr, sr = SiteRun(ms, inbound=bwd, outbound=fwd), SiteRun(ss, inbound=fwd, outbound=bwd)
    for _ in range(got["t"].shape[0]):
        mr.advance(1)
        sr.advance(1)
    return merge_sites(sc, mr.finish(), sr.finish(), dt=ms.dt, T1=ms.T1, T2=ms.T2,
                       position_scale=ms.position_scale, force_scale=ms.force_scale)


def assert_replays(sc, got):
    """Every signal of the split run but the measured delays equals, bit for bit, the
    in-process engine given the split run's deliveries (:func:`replay`)."""
    again = replay(sc, got)
    for key in got.arrays:
        if key.startswith("channel.") and not key.endswith("_age"):
            continue  # measured on the wire
        np.testing.assert_array_equal(got[key], again[key], err_msg=key)


def excess_lag_ticks(got, nominal_ticks: int) -> int:
    """Largest age of a held packet beyond ``nominal_ticks`` (ticks), over both lines."""
    worst = 0
    for rec in ("fwd", "bwd"):
        age = got[f"channel.{rec}_age"]
        worst = max(worst, int(np.nanmax(ticks(age))) - nominal_ticks)
    return worst


def test_case2_over_remote_local_matches_the_in_process_run(tmp_path):
    """``imaida_sim_case2`` (50 ms emulated each way) with ``--remote local``: the CLI is the
    master, its child ``serve --once`` the slave.

    Why the split run differs from the in-process one, and by how much:
    - every packet's delay is 50 ms of emulation plus the loopback's own (tens of µs), so it
      is first seen 51 ticks after it was sent instead of 50 (ceil of the delay in ticks);
      against the in-process run with 51 ms delays only the scheduling remains;
    - a tick that runs late (the pacer's lateness on this shared 2-core machine: ms, tens of
      ms under load) makes the held packet older than 51 ticks for a few ticks.
    Two checks follow from that. Exactly, whatever the scheduling: the run equals, bit for
    bit, the in-process engine fed the split run's deliveries (:func:`replay`: each tick's
    inbox is the packet sent ``age`` ticks before) — the split run computes what the engine
    computes. Within a tolerance, while no held packet was more than 20 ticks older than the
    nominal 51 (a pacer stall under 20 ms): positions within 3 % of their full scale of the
    nominal in-process run (measured 0.7-0.9 %; a stall of 100 ms gave 5 %, one of over a second
    under a heavily loaded machine 50 %), the metrics within 3 %.
    """
    out = tmp_path / "out"
    proc = subprocess.run(cli("run", "imaida_sim_case2", *sets(CASE2), "--remote", "local",
                              "--out", str(out), "--quiet"),
                          capture_output=True, text=True, timeout=120)
    # the file's claims are about its 40 s run; this 4 s run fails them: exit 1, not 2 or 4
    assert proc.returncode == 1, proc.stderr
    got = teleop_sim.load_run(out / "imaida_sim_case2")
    summary = json.loads((out / "imaida_sim_case2" / "metrics.json").read_text())
    assert summary["completed"] and not summary["diverged"]
    sc = teleop_sim.load_scenario("imaida_sim_case2", CASE2)
    ref = teleop_sim.run(sc)
    assert set(got.arrays) == set(ref.arrays)
    assert_replays(sc, got)
    stall = excess_lag_ticks(got, 51)
    if stall <= 20:
        for key in ("master.q", "slave.q", "master.x", "slave.x"):
            scale = np.abs(ref[key]).max()
            assert scale > 0.5  # the push moved the arms (m)
            assert np.abs(got[key] - ref[key]).max() < 0.03 * scale, key
        for m in ("max_abs_tau_master", "max_abs_tau_slave", "rms_position_error"):
            assert got.metrics[m] == pytest.approx(ref.metrics[m], rel=0.03), m
    else:
        import warnings

        warnings.warn(f"a pacer stall held packets {stall} ticks beyond the nominal 51: the "
                      "comparison with the nominal in-process run does not apply (the exact "
                      "replay did)", stacklevel=1)
    t = summary["transport"]
    for line, rec, sender, receiver in (("forward", "fwd", "master", "slave"),
                                        ("backward", "bwd", "slave", "master")):
        # every packet arrived; its measured delay is 50 ms of emulation plus the network's
        # (the network part is measured across the two processes' clocks through the offset
        # estimate, whose error is at most half its ping's round trip: it may read below 0)
        err = t["clock_rtt_s"] / 2
        d = got[f"channel.{rec}_delay"]
        assert np.all(np.isfinite(d)) and not got[f"channel.{rec}_lost"].any()
        assert np.all(d >= 0.05 - err) and np.percentile(d, 50) < 0.051
        assert t[line]["received"] == 4000 and t[line]["rejected_total"] == 0
        assert abs(t[line]["network_delay"]["p50_s"]) < 0.001  # loopback: µs, not ms
        # no packet is held before its 50 ms + the network's delay: 51 ticks (50 at the
        # least, when the clock offset's error exceeds the network's µs), 51 for most ticks
        age = got[f"channel.{rec}_age"]
        held = np.flatnonzero(np.isfinite(age))
        assert held.size > 3000
        assert ticks(age[held]).min() >= 50 and np.median(ticks(age[held])) == 51
        j = held - ticks(age[held]).astype(int)
        for sig in ("q", "qd"):
            np.testing.assert_array_equal(got[f"{receiver}.received.{sig}"][held],
                                          got[f"{sender}.{sig}"][j])
    assert abs(t["clock_offset_s"]) < 1e-3  # one host: the clocks agree to the ping's error


def test_delgado_internet_runs_split_with_its_bounded_random_delays(tmp_path):
    """``delgado_internet`` (Omni arms, γ-4C, bounded random delays, theory timing) split: the
    emulation draws the scenario's own delays (same seed), so each packet's measured delay is
    the in-process packet-timing delay plus the loopback's (≥ 0 up to the clock offset's
    error, 99 % under 5 ms even under load)."""
    over = ["scenario.duration=3"]
    out = tmp_path / "out"
    proc = subprocess.run(cli("run", "delgado_internet", *sets(over), "--remote", "local",
                              "--out", str(out), "--quiet"),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode in (0, 1), proc.stderr
    got = teleop_sim.load_run(out / "delgado_internet")
    summary = json.loads((out / "delgado_internet" / "metrics.json").read_text())
    assert summary["completed"]
    assert "timing_note" in summary["transport"]  # theory timing applied as packet timing
    ref = teleop_sim.run(teleop_sim.load_scenario(
        "delgado_internet", [*over, 'channel.timing="packet"']))
    assert set(got.arrays) == set(ref.arrays)
    err = summary["transport"]["clock_rtt_s"] / 2  # the clock offset's error bound
    for rec in ("fwd", "bwd"):
        extra = got[f"channel.{rec}_delay"] - ref[f"channel.{rec}_delay"]
        assert np.all(np.isfinite(extra))
        # the network's part: ≥ 0 up to the offset's error; a few µs, ms at worst when a
        # process is descheduled between stamping a packet and sending it
        assert extra.min() >= -err and np.percentile(extra, 99) < 0.005 and extra.max() < 0.5
        assert 0.0 <= ref[f"channel.{rec}_delay"].min()
        assert ref[f"channel.{rec}_delay"].max() <= 0.028 + 1e-12  # h_max
    # the split run computes what the engine computes on its deliveries, bit for bit
    assert_replays(teleop_sim.load_scenario("delgado_internet", over), got)


def _garbage(port: int, count: int, seconds: float) -> subprocess.Popen:
    """A third process sending ``count`` datagrams of random bytes (1-1500 bytes; a tenth of
    them of a real packet's size) to the server's UDP port over ``seconds``."""
    code = f"""
import os, random, socket, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
rng = random.Random(7)
for i in range({count}):
    n = 32 + 8 * 3 if i % 10 == 0 else rng.randint(1, 1500)
    s.sendto(os.urandom(n), ("127.0.0.1", {port}))
    time.sleep({seconds} / {count})
"""
    return subprocess.Popen([PY, "-c", code])


def test_random_bytes_change_only_the_rejected_count(tmp_path):
    """While a session runs, 400 datagrams of random bytes go to the server's port from a third
    process: each is rejected and counted (none taken for a packet, none lost, the run
    completes and equals the engine on its deliveries, bit for bit)."""
    server, port = start_server()
    out = tmp_path / "out"
    master = subprocess.Popen(cli("run", "imaida_sim_case2", *sets(CASE2), "--remote",
                                  f"udp://127.0.0.1:{port}", "--out", str(out), "--quiet"),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_session(server)  # noise before it would be discarded with the socket's backlog
    noise = _garbage(port, 400, 2.0)
    noise.wait(timeout=30)
    _, err = master.communicate(timeout=120)
    assert server.wait(timeout=30) == 0
    assert master.returncode == 1, err
    summary = json.loads((out / "imaida_sim_case2" / "metrics.json").read_text())
    fwd = summary["transport"]["forward"]
    assert fwd["rejected_total"] == 400, fwd["rejected"]
    assert set(fwd["rejected"]) <= {"size", "magic"}
    assert fwd["received"] == 4000 and fwd["network_lost"] == 0 and fwd["lost"] == 0
    assert summary["transport"]["rejected_total"] == 400
    got = teleop_sim.load_run(out / "imaida_sim_case2")
    sc = teleop_sim.load_scenario("imaida_sim_case2", CASE2)
    assert_replays(sc, got)  # the noise changed no delivery the run computed with


def test_killing_the_server_ends_the_master_cleanly_with_its_data(tmp_path):
    """SIGKILL to the server 2 s into a 20 s run (by the wall clock): the master's watchdog
    (0.5 s) or the closed control connection ends its run, it writes what it recorded and
    exits 4."""
    server, port = start_server()
    out = tmp_path / "out"
    master = subprocess.Popen(cli("run", "imaida_sim_case2", "--set", "scenario.duration=20",
                                  "--remote", f"udp://127.0.0.1:{port}", "--timeout", "0.5",
                                  "--out", str(out), "--quiet"),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_session(server)
    time.sleep(2.3)
    server.kill()
    server.wait(timeout=10)
    t_kill = time.monotonic()
    _, err = master.communicate(timeout=60)
    assert master.returncode == FAULT_EXIT, err
    assert time.monotonic() - t_kill < 20  # it did not run on to the end of its 20 s
    assert "stopped safely" in err and "Traceback" not in err
    folder = out / "imaida_sim_case2"
    summary = json.loads((folder / "metrics.json").read_text())
    assert summary["transport"]["fault"]
    assert not summary["completed"]
    got = teleop_sim.load_run(folder)
    n = got["t"].shape[0]
    assert 500 < n < 20000 - 1000  # the ticks before the kill, not the whole run
    assert got["master.q"].shape == (n, 1) and "slave.q" not in got.arrays


def test_killing_the_master_ends_the_server_cleanly_with_its_data(tmp_path):
    """SIGKILL to the master 2 s into a 20 s run: the server (``--once --out``, watchdog
    0.5 s) stops its slave safely, writes the slave's part and exits 4."""
    server, port = start_server("--out", str(tmp_path / "slave_out"), "--timeout", "0.5")
    master = subprocess.Popen(cli("run", "imaida_sim_case2", "--set", "scenario.duration=20",
                                  "--remote", f"udp://127.0.0.1:{port}",
                                  "--out", str(tmp_path / "out"), "--quiet"),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_session(server)
    time.sleep(2.3)
    master.kill()
    master.wait(timeout=10)
    _, err = server.communicate(timeout=60)
    assert server.returncode == FAULT_EXIT, err
    assert "stopped safely" in err and "Traceback" not in err
    folder = tmp_path / "slave_out" / "imaida_sim_case2-slave"
    summary = json.loads((folder / "metrics.json").read_text())
    assert summary["transport"]["fault"] and summary["site"] == "slave"
    got = teleop_sim.load_run(folder)
    n = got["t"].shape[0]
    assert 500 < n < 20000 - 1000
    assert got["slave.q"].shape == (n, 1) and "master.q" not in got.arrays


def test_ctrl_c_on_the_master_ends_both_sides_and_writes_the_merged_run(tmp_path):
    """SIGINT to the master 2 s into a 20 s run: both sites stop (the master's ``finish``
    ends the slave's run), the master writes the merged record marked interrupted, exit 130;
    the server's session ends without a fault (exit 0)."""
    server, port = start_server()
    out = tmp_path / "out"
    master = subprocess.Popen(cli("run", "imaida_sim_case2", "--set", "scenario.duration=20",
                                  "--remote", f"udp://127.0.0.1:{port}", "--out", str(out),
                                  "--quiet"),
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_session(server)
    time.sleep(2.3)
    master.send_signal(signal.SIGINT)
    _, err = master.communicate(timeout=60)
    assert master.returncode == 130, err
    server.communicate(timeout=60)
    assert server.returncode == 0
    summary = json.loads((out / "imaida_sim_case2" / "metrics.json").read_text())
    assert summary["interrupted"] and not summary["completed"]
    assert "fault" not in summary["transport"]
    got = teleop_sim.load_run(out / "imaida_sim_case2")
    n = got["t"].shape[0]
    assert 500 < n < 19000
    assert got["master.q"].shape == (n, 1) and got["slave.q"].shape == (n, 1)


def test_a_bad_scenario_or_address_is_refused_with_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    text = (Path(teleop_sim.__file__).parent.parent / "scenarios" / "imaida_sim_case2.toml")
    bad.write_text(text.read_text().replace('kind = "pd"', 'kind = "pdq"'))
    for args in (["run", str(bad), "--remote", "local"],
                 ["run", "imaida_sim_case2", "--remote", "tcp://x:1"],
                 ["run", "imaida_peg_case2", "--remote", "local"],  # vision
                 ["run", "imaida_sim_case2", "--remote", "local", "--rerun", "save"],
                 ["run", "imaida_sim_case2", "--remote", "local", "--timeout", "-1"],
                 ["serve", "--bind", "0.0.0.0", "--once"]):
        proc = subprocess.run(cli(*args), capture_output=True, text=True, timeout=60)
        assert proc.returncode == 2, (args, proc.stderr)
        assert "Traceback" not in proc.stderr and proc.stderr.strip(), args


def test_a_server_refuses_what_it_cannot_validate(tmp_path):
    """A server refuses a scenario that fails its validation (here: a package whose text
    names a data file the package does not carry) with the reason; the master exits 2."""
    from teleop_sim.engine.session_protocol import (
        PROTOCOL,
        recv_json,
        send_json,
    )

    server, port = start_server("--quiet")
    text = (Path(teleop_sim.__file__).parent.parent / "scenarios" / "imaida_sim_case2.toml")
    scenario = text.read_text().replace(
        'forward = { kind = "constant", delay = 0.05 }',
        'forward = { kind = "trace", file = "/etc/hostname" }')
    with socket.create_connection(("127.0.0.1", port), timeout=30) as conn:
        send_json(conn, {"type": "hello", "protocol": PROTOCOL, "master_width": 2,
                         "scenario": scenario, "filename": "x.toml", "files": {}})
        answer = recv_json(conn, 30)
    assert answer["type"] == "refused"
    assert "did not carry" in answer["error"] or "not found" in answer["error"]
    assert server.wait(timeout=30) == 0


NS_A, NS_B = "tsim_split_a", "tsim_split_b"


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=30)


def _namespaces() -> str | None:
    """Two network namespaces joined by a veth pair (10.231.7.1 ↔ .2); the reason if not."""
    if shutil.which("ip") is None:
        return "no `ip` command (apt-get install iproute2)"
    if os.geteuid() != 0:
        return "needs root to create network namespaces"
    for ns in (NS_A, NS_B):
        _ip("netns", "del", ns)
    steps = [("netns", "add", NS_A), ("netns", "add", NS_B),
             ("link", "add", "tsimva", "type", "veth", "peer", "name", "tsimvb"),
             ("link", "set", "tsimva", "netns", NS_A), ("link", "set", "tsimvb", "netns", NS_B),
             ("-n", NS_A, "addr", "add", "10.231.7.1/24", "dev", "tsimva"),
             ("-n", NS_B, "addr", "add", "10.231.7.2/24", "dev", "tsimvb"),
             ("-n", NS_A, "link", "set", "tsimva", "up"),
             ("-n", NS_B, "link", "set", "tsimvb", "up"),
             ("-n", NS_A, "link", "set", "lo", "up"), ("-n", NS_B, "link", "set", "lo", "up")]
    for step in steps:
        r = _ip(*step)
        if r.returncode != 0:
            for ns in (NS_A, NS_B):
                _ip("netns", "del", ns)
            return f"`ip {' '.join(step)}` failed: {r.stderr.strip()}"
    return None


def test_across_two_network_namespaces(tmp_path):
    """Server and master in two network stacks (two namespaces, a veth pair; addresses that
    exist only there): the session goes over the veth like over a wire between two hosts. This
    kernel has no netem, so the only added delay is the emulation's."""
    why = _namespaces()
    if why is not None:
        pytest.skip(why)
    try:
        server = subprocess.Popen(["ip", "netns", "exec", NS_A, *cli(
            "serve", "--bind", "10.231.7.1", "--allow-remote", "--port", "47123", "--once",
            "--quiet")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert "listening on 10.231.7.1:47123" in server.stdout.readline()
        out = tmp_path / "out"
        proc = subprocess.run(["ip", "netns", "exec", NS_B, *cli(
            "run", "imaida_sim_case2", *sets(CASE2), "--remote", "udp://10.231.7.1:47123",
            "--out", str(out), "--quiet")], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 1, proc.stderr
        assert server.wait(timeout=30) == 0
        summary = json.loads((out / "imaida_sim_case2" / "metrics.json").read_text())
        t = summary["transport"]
        assert t["master_address"][0] == "10.231.7.2" and t["slave_address"][0] == "10.231.7.1"
        assert t["forward"]["received"] == 4000 and t["backward"]["received"] == 4000
        got = teleop_sim.load_run(out / "imaida_sim_case2")
        assert_replays(teleop_sim.load_scenario("imaida_sim_case2", CASE2), got)
        err = t["clock_rtt_s"] / 2  # the clock offset's error bound
        assert np.all(got["channel.fwd_delay"] >= 0.05 - err)  # emulation + the veth's delay
    finally:
        for ns in (NS_A, NS_B):
            _ip("netns", "del", ns)

