"""``teleop-sim serve``: host the slave site of split runs, one session at a time.

The server listens on one port number P for both protocols: TCP P (the control connection,
:mod:`teleop_sim.engine.session_protocol`) and UDP P (the ticks,
:mod:`teleop_sim.core.channel.udp_link`). A
session, from the server's side:

1. ``hello``: the scenario package (TOML text and data files) and the master's packet width.
   The scenario is written into a private temporary folder and validated like any file
   (``load_scenario``, then the slave site is built: :class:`~teleop_sim.engine.site.SiteSystem`);
   anything wrong → ``refused`` with the message, and the next session;
2. ``welcome``: a random 64-bit session token (:func:`secrets.randbits`) and the slave's
   packet width; the master answers with its UDP port (``udp``);
3. ``ping`` / ``pong`` until ``start`` (tick 0's time on this host's clock and the clock
   offset the master estimated);
4. the run (:func:`teleop_sim.engine.session.run_site`); a ``finish`` from the master that says it
   ended early ends this side too; this side ending early (divergence, a signal) sends
   ``stopped``;
5. ``result``: how the slave site ended, its line's transport figures and its pacing, then its
   record as an ``.npz`` blob. With ``--out DIR`` the slave's part is also written to
   ``DIR/<name>-slave/`` (``record.h5``, ``metrics.json`` with the transport).

While a session runs the server accepts no other: a second master's connection waits in the
listen queue (its handshake times out if the session outlasts it).
"""

from __future__ import annotations

import io
import ipaddress
import json
import secrets
import socket
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from teleop_sim.core.errors import TeleopSimError
from teleop_sim.engine.session import DEFAULT_TIMEOUT, FAULT_EXIT, build_links, run_site
from teleop_sim.engine.session_protocol import (
    PROTOCOL,
    SessionError,
    recv_json,
    send_blob,
    send_json,
    unpack_scenario,
)
from teleop_sim.engine.site import SiteSystem

HANDSHAKE_TIMEOUT = 30.0  # s the server waits for each handshake message
RESULT_TIMEOUT = 60.0  # s it waits for the master's finish after its own run


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def open_sockets(bind: str, port: int) -> tuple[socket.socket, socket.socket, int]:
    """(TCP listener, UDP socket, port) on ``bind``: the same port number for both (with port
    0 an ephemeral TCP port whose number UDP can also bind, tried a few times)."""
    family = socket.AF_INET6 if ":" in bind else socket.AF_INET
    for _ in range(20):
        tcp = socket.socket(family, socket.SOCK_STREAM)
        tcp.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            tcp.bind((bind, port))
            chosen = tcp.getsockname()[1]
            udp = socket.socket(family, socket.SOCK_DGRAM)
            try:
                udp.bind((bind, chosen))
            except OSError:
                udp.close()
                tcp.close()
                if port:
                    raise
                continue
        except OSError:
            tcp.close()
            raise
        tcp.listen(1)
        udp.setblocking(False)
        return tcp, udp, chosen
    raise OSError("no port free for both TCP and UDP")


def _flush(udp: socket.socket) -> None:
    """Discard datagrams left from before this session."""
    while True:
        try:
            udp.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            continue


def _write_slave(out: Path, sc, part, transport: dict) -> Path:
    """``out/<name>-slave/``: the slave site's record and metrics.json (not evaluated)."""
    from teleop_sim.engine.outputs import commit, discard, stage, write_atomic
    from teleop_sim.engine.result import Result

    final = out / f"{sc.name}-slave"
    staged = stage(final)
    try:
        res = Result(scenario=sc, arrays=part.arrays, completed=False,
                     diverged=part.diverged, diverged_reason=part.diverged_reason,
                     sim_time_s=part.ticks * sc.scenario.control_period,
                     wall_time_s=part.wall_time_s, events=part.events,
                     info={"dt": sc.scenario.control_period}, interrupted=part.interrupted)
        res.save(staged)
        summary = res.summary()
        summary["site"] = "slave"
        summary["transport"] = transport
        write_atomic(staged / "metrics.json", json.dumps(summary, indent=2) + "\n")
    except BaseException:
        discard(staged)
        raise
    return commit(staged, final)


def handle_session(conn: socket.socket, udp: socket.socket, *, out: Path | None,
                   timeout: float, stop, log) -> str:
    """One session on an accepted connection; returns the fault ("" if none; see module doc)."""
    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    peer_host = conn.getpeername()[0]
    hello = recv_json(conn, HANDSHAKE_TIMEOUT, expect="hello")
    with tempfile.TemporaryDirectory(prefix="teleop-serve-") as tmp:
        try:
            if hello.get("protocol") != PROTOCOL:
                raise SessionError(f"protocol {hello.get('protocol')!r}; this server speaks "
                                   f"{PROTOCOL}")
            sc = unpack_scenario(hello, Path(tmp))
            system = SiteSystem.build(sc, "slave")
            if int(hello.get("master_width", -1)) != system.inbound_width:
                raise SessionError(f"the master sends {hello.get('master_width')} floats a "
                                   f"packet; this build of the scenario expects "
                                   f"{system.inbound_width}")
            token = secrets.randbits(64)
            peer_port = None
            send_json(conn, {"type": "welcome", "token": str(token),
                             "slave_width": system.outbound_width,
                             "udp_port": udp.getsockname()[1]})
        except (TeleopSimError, SessionError, ValueError) as exc:
            log(f"refused a session from {peer_host}: {exc}")
            try:
                send_json(conn, {"type": "refused", "error": str(exc)})
            except OSError:
                pass
            return ""
        peer_port = int(recv_json(conn, HANDSHAKE_TIMEOUT, expect="udp")["port"])
        from teleop_sim.engine.session import clock

        while True:
            msg = recv_json(conn, HANDSHAKE_TIMEOUT)
            t1 = clock()
            if msg["type"] == "ping":
                send_json(conn, {"type": "pong", "t0": msg["t0"], "t1": t1, "t2": clock()})
            elif msg["type"] == "start":
                break
            else:
                raise SessionError(f"expected 'ping' or 'start', got '{msg['type']}'")
        offset = float(msg["offset"])  # server clock − master clock
        if timeout is None:
            timeout = float(msg.get("timeout", DEFAULT_TIMEOUT))
        _flush(udp)
        log(f"session from {peer_host}: {sc.name}, {sc.scenario.n_ticks} ticks, clock offset "
            f"{offset * 1e3:.3f} ms")
        receiver, sender = build_links(system, udp, (peer_host, peer_port), token)
        finish: list[dict] = []

        def on_message(m: dict) -> str | None:
            if m["type"] == "finish":
                finish.append(m)
                if int(m.get("ticks", 0)) < system.n_ticks:
                    return f"the master ended at tick {m.get('ticks')}: {m.get('reason', '')}"
            return None

        outcome = run_site(system, receiver, sender, start=float(msg["start"]),
                           peer_to_own=-offset, control=conn, timeout=timeout, stop=stop,
                           on_message=on_message)
        part = outcome.part
        n = part.ticks
        transport = {"line": "forward", "master_address": [peer_host, peer_port],
                     "slave_address": list(udp.getsockname()[:2]), "clock_offset_s": offset,
                     "sent": sender.sent, "send_errors": sender.send_errors,
                     "timing": outcome.timing, **receiver.transport(n)}
        if outcome.fault:
            transport["fault"] = outcome.fault
            log(f"session {sc.name}: {outcome.fault}; the slave stopped safely")
        else:
            try:
                if part.diverged or part.interrupted:
                    send_json(conn, {"type": "stopped", "ticks": n,
                                     "reason": part.diverged_reason or "interrupted"})
                if not finish:
                    recv_json(conn, RESULT_TIMEOUT, expect="finish")
                buf = io.BytesIO()
                np.savez(buf, **part.arrays)
                send_json(conn, {"type": "result", "ticks": n, "diverged": part.diverged,
                                 "diverged_reason": part.diverged_reason,
                                 "interrupted": part.interrupted,
                                 "stopped_by_peer": part.stopped_by_peer,
                                 "events": part.events, "wall_time_s": part.wall_time_s,
                                 "transport": transport})
                send_blob(conn, buf.getvalue())
                log(f"session {sc.name}: done ({n} ticks, "
                    f"{transport['rejected_total']} datagrams rejected)")
            except (SessionError, OSError) as exc:
                outcome.fault = f"the master's control connection ended ({exc})"
                transport["fault"] = outcome.fault
                log(f"session {sc.name}: {outcome.fault}")
        if out is not None:
            folder = _write_slave(out, sc, part, transport)
            log(f"session {sc.name}: the slave's record is in {folder}")
        return outcome.fault


def serve(*, bind: str, port: int, out: str | None, once: bool, timeout: float | None,
          allow_remote: bool, quiet: bool) -> int:
    """The ``serve`` command (see the module doc); returns the exit code."""
    from teleop_sim.engine.interrupt import catch_signals
    from teleop_sim.engine.outputs import OutputError

    if not is_loopback(bind) and not allow_remote:
        raise TeleopSimError(
            f"--bind {bind}: found a non-loopback address; binding it lets every host that "
            "can reach it start sessions (run scenarios here, send packets to this port) — "
            "expected 127.0.0.1, or add --allow-remote to confirm")
    if timeout is not None and not 0 < timeout < 1e6:
        raise TeleopSimError(f"--timeout {timeout}: expected a watchdog of seconds > 0")
    out_dir = Path(out) if out is not None else None
    if out_dir is not None:
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"--out {out}: cannot create the folder: "
                              f"{exc.strerror or exc}") from None
    try:
        tcp, udp, chosen = open_sockets(bind, port)
    except OSError as exc:
        raise TeleopSimError(f"--bind {bind} --port {port}: cannot listen: "
                             f"{exc.strerror or exc}") from None

    def log(text: str) -> None:
        if not quiet:
            print(f"teleop-sim serve: {text}", file=sys.stderr, flush=True)

    # the one line a script (or `run --remote local`) reads to learn the port
    print(f"teleop-sim serve: listening on {bind}:{chosen} (TCP control, UDP ticks)",
          flush=True)
    code = 0
    with catch_signals() as stop, tcp, udp:
        tcp.settimeout(0.2)
        while not stop.requested:
            try:
                conn, _ = tcp.accept()
            except TimeoutError:
                continue
            with conn:
                try:
                    fault = handle_session(conn, udp, out=out_dir, timeout=timeout, stop=stop,
                                           log=log)
                except SessionError as exc:
                    fault = ""
                    log(f"session ended: {exc}")
            if once:
                code = FAULT_EXIT if fault else 0
                break
            time.sleep(0)
        if stop.requested:
            return stop.exit_code
    return code
