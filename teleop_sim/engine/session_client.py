"""``teleop-sim run SCENARIO --remote udp://HOST:PORT | local``: the master site here, the slave
site in a ``teleop-sim serve`` process.

From the master's side a session is (the server's side: :mod:`teleop_sim.engine.session_server`):

1. the master site is built here first (a bad scenario fails before any connection, exit 2);
2. ``hello`` over TCP with the scenario package (:func:`~teleop_sim.engine.session_protocol.
   package_scenario`); ``refused`` → exit 2 with the server's message; ``welcome`` carries the
   session token; this side binds its UDP socket (on the address its TCP connection uses)
   and tells the server its port;
3. :data:`PINGS` ping exchanges estimate the clock offset
   (:func:`~teleop_sim.engine.session_protocol.estimate_offset`); ``start`` fixes tick 0 at
   :data:`START_DELAY` s from now on both clocks;
4. the run (:func:`teleop_sim.engine.session.run_site`); then ``finish``, and the server answers
with
   ``result`` and the slave's record, merged with the master's
   (:func:`teleop_sim.engine.site_merge.merge_sites`), evaluated and written to ``OUT/<name>/`` like
   any run, with a ``transport`` object in ``metrics.json``;
5. a dead or silent server (the watchdog, a closed connection, no result): the master stops
   safely, writes what it recorded (its own signals, not evaluated, ``transport.fault`` says
   why) and exits 4.

``--remote local`` starts ``teleop-sim serve --bind 127.0.0.1 --port 0 --once`` as a child
process and connects to the port it prints.
"""

from __future__ import annotations

import io
import json
import select
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np

from teleop_sim.core.errors import TeleopSimError
from teleop_sim.engine.session import DEFAULT_TIMEOUT, FAULT_EXIT, build_links, clock, run_site
from teleop_sim.engine.session_protocol import (
    PROTOCOL,
    SessionError,
    estimate_offset,
    package_scenario,
    recv_blob,
    recv_json,
    send_json,
)
from teleop_sim.engine.site import SiteSystem
from teleop_sim.engine.site_run import SitePart

PINGS = 32
START_DELAY = 0.3  # s from the start message to tick 0: the message's trip and both set-ups
HANDSHAKE_TIMEOUT = 30.0
RESULT_TIMEOUT = 60.0


def parse_remote(text: str) -> tuple[str, int] | None:
    """(host, port) of ``udp://HOST:PORT``, None for ``local``; TeleopSimError otherwise."""
    if text == "local":
        return None
    parts = urlsplit(text)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme != "udp" or not parts.hostname or port is None or parts.path not in ("",
                                                                                     "/"):
        raise TeleopSimError(f"--remote {text!r}: expected udp://HOST:PORT (e.g. "
                             "udp://192.168.1.20:47000) or local")
    return parts.hostname, port


def start_local_server(timeout: float) -> tuple[subprocess.Popen, tuple[str, int]]:
    """A ``serve --once`` child on loopback and the address it listens on."""
    cmd = [sys.executable, "-m", "teleop_sim.apps.cli", "serve", "--bind", "127.0.0.1", "--port",
           "0", "--once", "--quiet", "--timeout", repr(timeout)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=None, text=True)
    ready, _, _ = select.select([proc.stdout], [], [], HANDSHAKE_TIMEOUT)
    line = proc.stdout.readline() if ready else ""
    if "listening on" not in line:
        proc.kill()
        raise TeleopSimError(f"--remote local: the server did not start (it printed "
                             f"{line.strip()!r})")
    port = int(line.split("listening on ", 1)[1].split()[0].rsplit(":", 1)[1])
    return proc, ("127.0.0.1", port)


class RemoteSession:
    """One session with a server, from the master's side (see the module doc)."""

    def __init__(self, scenario, *, timeout: float) -> None:
        self.scenario = scenario
        self.timeout = timeout
        self.system = SiteSystem.build(scenario, "master")  # a bad scenario fails here, first
        self.transport: dict[str, Any] = {}

    def connect(self, address: tuple[str, int]) -> None:
        self.address = address
        self.transport["remote"] = f"udp://{address[0]}:{address[1]}"
        try:
            self.conn = socket.create_connection(self.address, timeout=HANDSHAKE_TIMEOUT)
        except OSError as exc:
            raise TeleopSimError(f"--remote udp://{self.address[0]}:{self.address[1]}: cannot "
                                 f"connect: {exc.strerror or exc}") from None
        self.conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        hello = {"type": "hello", "protocol": PROTOCOL,
                 "master_width": self.system.outbound_width, "timeout": self.timeout,
                 **package_scenario(self.scenario)}
        send_json(self.conn, hello)
        try:
            welcome = recv_json(self.conn, HANDSHAKE_TIMEOUT, expect="welcome")
        except SessionError as exc:
            raise TeleopSimError(f"the server at {self.address[0]}:{self.address[1]} refused "
                                 f"the session: {exc}") from None
        if int(welcome["slave_width"]) != self.system.inbound_width:
            raise TeleopSimError(f"the server's slave sends {welcome['slave_width']} floats a "
                                 f"packet; this build expects {self.system.inbound_width}")
        self.token = int(welcome["token"])
        local_host = self.conn.getsockname()[0]
        family = socket.AF_INET6 if ":" in local_host else socket.AF_INET
        self.udp = socket.socket(family, socket.SOCK_DGRAM)
        self.udp.bind((local_host, 0))
        self.udp.setblocking(False)
        send_json(self.conn, {"type": "udp", "port": self.udp.getsockname()[1]})
        samples = []
        for _ in range(PINGS):
            t0 = clock()
            send_json(self.conn, {"type": "ping", "t0": t0})
            pong = recv_json(self.conn, HANDSHAKE_TIMEOUT, expect="pong")
            samples.append((t0, float(pong["t1"]), float(pong["t2"]), clock()))
        self.offset = estimate_offset(samples)
        peer = (self.address[0], int(welcome["udp_port"]))
        self.receiver, self.sender = build_links(self.system, self.udp, peer, self.token)
        self.transport.update({"master_address": list(self.udp.getsockname()[:2]),
                               "slave_address": list(peer), "token_bits": 64,
                               "clock_offset_s": self.offset["offset_s"],
                               "clock_rtt_s": self.offset["rtt_s"],
                               "clock_rtt_median_s": self.offset["rtt_median_s"],
                               "timing": "packet"})
        if self.scenario.channel.timing != "packet":
            self.transport["timing_note"] = (
                f"[channel] timing = '{self.scenario.channel.timing}' is applied with packet "
                "timing over a real link (a network delays each packet)")

    def run(self, stop) -> tuple[SitePart, SitePart | None, dict | None]:
        """The run; returns (master part, slave part or None, slave's result message)."""
        start = clock() + START_DELAY
        send_json(self.conn, {"type": "start", "start": start + self.offset["offset_s"],
                              "offset": self.offset["offset_s"], "timeout": self.timeout})
        stopped: list[dict] = []

        def on_message(m: dict) -> str | None:
            if m["type"] == "stopped":
                stopped.append(m)
                return f"the slave stopped at tick {m.get('ticks')}: {m.get('reason', '')}"
            return None

        outcome = run_site(self.system, self.receiver, self.sender, start=start,
                           peer_to_own=self.offset["offset_s"], control=self.conn,
                           timeout=self.timeout, stop=stop, on_message=on_message)
        part = outcome.part
        self.transport["backward"] = {"sent_forward": self.sender.sent,
                                      "send_errors": self.sender.send_errors,
                                      **self.receiver.transport(part.ticks)}
        self.transport["master_timing"] = outcome.timing
        if outcome.fault:
            self.transport["fault"] = outcome.fault
            return part, None, None
        try:
            send_json(self.conn, {"type": "finish", "ticks": part.ticks,
                                  "reason": part.diverged_reason or part.stopped_by_peer
                                  or ("interrupted" if part.interrupted else "")})
            meta = recv_json(self.conn, RESULT_TIMEOUT, expect="result")
            blob = recv_blob(self.conn, RESULT_TIMEOUT)
            with np.load(io.BytesIO(blob), allow_pickle=False) as npz:
                arrays = {name: npz[name] for name in npz.files}
        except (SessionError, OSError, ValueError) as exc:
            self.transport["fault"] = f"no result from the slave ({exc})"
            return part, None, None
        slave = SitePart(side="slave", arrays=arrays, ticks=int(meta["ticks"]),
                         diverged=bool(meta["diverged"]),
                         diverged_reason=str(meta["diverged_reason"]),
                         interrupted=bool(meta["interrupted"]),
                         stopped_by_peer=str(meta["stopped_by_peer"]),
                         wall_time_s=float(meta["wall_time_s"]), events=list(meta["events"]))
        self.transport["forward"] = meta["transport"]
        self.transport["rejected_total"] = (meta["transport"].get("rejected_total", 0)
                                            + self.transport["backward"]["rejected_total"])
        return part, slave, meta

    def close(self) -> None:
        for s in (getattr(self, "udp", None), getattr(self, "conn", None)):
            if s is not None:
                s.close()


def run_remote(scenario, remote: str, *, timeout: float = DEFAULT_TIMEOUT, stop=None):
    """One split run of ``scenario``: (Result, transport dict, fault "" or why)."""
    from teleop_sim.engine.evaluate import evaluated
    from teleop_sim.engine.site_merge import merge_sites

    address = parse_remote(remote)
    proc = None
    session = None
    try:
        session = RemoteSession(scenario, timeout=timeout)
        if address is None:
            proc, address = start_local_server(timeout)
        session.connect(address)
        master, slave, _ = session.run(stop)
        ms = session.system
        res = merge_sites(scenario, master, slave, dt=ms.dt, T1=ms.T1, T2=ms.T2,
                          position_scale=ms.position_scale, force_scale=ms.force_scale)
        if slave is not None:
            res = evaluated(res)
        return res, session.transport, session.transport.get("fault", "")
    finally:
        if session is not None:
            session.close()
        if proc is not None:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def run_command(args, scenarios: list) -> int:
    """``teleop-sim run ... --remote R``: each scenario split, written like any run."""
    from teleop_sim.engine import outputs
    from teleop_sim.engine.interrupt import catch_signals
    from teleop_sim.engine.outputs import write_atomic

    out_root = Path(args.out)
    timeout = DEFAULT_TIMEOUT if getattr(args, "timeout", None) is None else args.timeout
    if not (timeout > 0 and timeout < 1e6):
        raise TeleopSimError(f"--timeout {args.timeout}: expected a watchdog of seconds > 0")
    if getattr(args, "rerun", None) not in (None, "off"):
        raise TeleopSimError(f"--rerun {args.rerun} with --remote: found a Rerun recording "
                             "asked of a split run, whose two sites have no common 3D world; "
                             "expected --rerun off (the record is written as for any run: "
                             "`teleop-sim plot OUT/<name>` draws it)")
    code = 0
    summaries = []
    with catch_signals() as stop:
        for sc in scenarios:
            if stop.requested:
                break
            final = out_root / sc.name
            staged = outputs.stage(final)
            try:
                if not args.quiet and not args.json:
                    print(f"teleop-sim: running {sc.name} split ({sc.scenario.n_ticks} ticks "
                          f"in real time, slave at {args.remote})", file=sys.stderr,
                          flush=True)
                res, transport, fault = run_remote(sc, args.remote, timeout=timeout,
                                                   stop=stop)
                res.save(staged)
                summary = res.summary()
                summary["transport"] = transport
                write_atomic(staged / "metrics.json", json.dumps(summary, indent=2) + "\n")
            except BaseException:
                outputs.discard(staged)
                raise
            out_dir = outputs.commit(staged, final)
            summary["output_dir"] = str(out_dir)
            summaries.append(summary)
            if fault:
                print(f"teleop-sim: {sc.name}: {fault}; the master stopped safely and wrote "
                      f"what it recorded to {out_dir}", file=sys.stderr)
                code = FAULT_EXIT
            elif res.diverged and not _expects_divergence(sc):
                code = max(code, 3)
            elif not res.passed and not res.interrupted:
                code = max(code, 1)
            elif not args.quiet and not args.json:
                fwd = transport.get("forward", {}).get("network_delay", {})
                print(f"teleop-sim: {sc.name}: done in {out_dir} (network delay forward p50 "
                      f"{_ms(fwd.get('p50_s'))}, {transport.get('rejected_total', 0)} "
                      "datagrams rejected)", file=sys.stderr)
    if args.json:
        print(json.dumps(summaries[0] if len(summaries) == 1 else summaries, indent=2))
    if stop.requested:
        return stop.exit_code
    return code


def _ms(v: float | None) -> str:
    return "n/a" if v is None else f"{v * 1e3:.3f} ms"


def _expects_divergence(scenario: Any) -> bool:
    check = scenario.expect.get("diverged")
    return isinstance(check, dict) and check.get("equals") is True


__all__ = ["RemoteSession", "parse_remote", "run_command", "run_remote"]
