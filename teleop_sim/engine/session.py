"""One site of a split run, in real time over UDP: the links, the start, the watchdog.

Both processes of a session run :func:`run_site` on their own
:class:`~teleop_sim.engine.site.SiteSystem`
once the handshake is done (:mod:`teleop_sim.engine.session_client`,
:mod:`teleop_sim.engine.session_server`):

- the **links**: a :class:`~teleop_sim.core.channel.udp_link.UdpSender` for this side's line and a
  :class:`~teleop_sim.core.channel.udp_link.UdpReceiver` for the peer's, whose emulation is the
  scenario's
  delay model of that line (packet timing, the scenario's seed: the delays and losses of the
  in-process run);
- the **start**: both sides agreed on tick 0's instant (the client's clock, and the server's
  through the measured clock offset); each sleeps until it, starts its pacer
  (:class:`teleop_sim.engine.pacing.Pacer`: absolute deadlines t0 + k·Δt) with t0 that
  instant — a process descheduled past it catches up like after any stall, instead of running
  the whole session late (which would age every packet the peer receives by the slip) — and
  steps its :class:`~teleop_sim.engine.site_run.SiteRun`;
- the **watchdog**, at every 16-tick check: no accepted packet for ``timeout`` seconds, a
  closed control connection, or the peer's ``stopped`` message ends the run at that tick.
  The site then stops safely (its motor commands zeroed, the last packet held) and returns
  what it recorded; the caller writes it and reports the fault (exit code 4).
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from teleop_sim.core.channel.udp_link import UdpReceiver, UdpSender
from teleop_sim.core.channel.udp_packet import KIND_BACKWARD, KIND_FORWARD, check_width
from teleop_sim.engine.site import SiteSystem
from teleop_sim.engine.site_run import SitePart, SiteRun

clock = time.perf_counter
"""Every time of a session (send times, arrivals, deadlines) is on this clock of each host."""
DEFAULT_TIMEOUT = 2.0
"""s of silence from the peer (no accepted packet) before the watchdog ends a run."""
FAULT_EXIT = 4
"""Exit code of a session ended by a dead or silent peer (README's exit-code table)."""


def build_links(system: SiteSystem, sock: socket.socket, peer: tuple,
                token: int) -> tuple[UdpReceiver, UdpSender]:
    """(inbound receiver, outbound sender) of this site on ``sock``, to and from ``peer``."""
    check_width(system.outbound_width, f"the {system.side}'s packet")
    check_width(system.inbound_width, f"the {system.peer_side}'s packet")
    master = system.side == "master"
    out_kind, in_kind = (KIND_FORWARD, KIND_BACKWARD) if master else (KIND_BACKWARD,
                                                                      KIND_FORWARD)
    sender = UdpSender(sock, peer, kind=out_kind, token=token, width=system.outbound_width)
    receiver = UdpReceiver(sock, peer, kind=in_kind, token=token, width=system.inbound_width,
                           initial=system.peer_initial,
                           schedule=system.inbound_schedule,
                           dt=system.dt)
    return receiver, sender


def make_pacer(dt: float):
    """The wall-clock pacer of the live mode (one pacer in the code base)."""
    from teleop_sim.engine.pacing import Pacer

    return Pacer(dt)


def sleep_until(t: float) -> None:
    """Sleep until ``clock() >= t`` (the last 2 ms by polling: a sleep overshoots)."""
    while True:
        left = t - clock()
        if left <= 0:
            return
        if left > 0.003:
            time.sleep(left - 0.002)


@dataclass
class SiteOutcome:
    """What :func:`run_site` returns: the site's part, its links and pacer, the fault if any."""

    part: SitePart
    receiver: UdpReceiver
    sender: UdpSender
    timing: dict = field(default_factory=dict)
    fault: str = ""  # why the run ended early because of the peer ("" otherwise)


def run_site(system: SiteSystem, receiver: UdpReceiver, sender: UdpSender, *,
             start: float, peer_to_own: float, control: socket.socket | None,
             timeout: float, stop: Any = None,
             on_message: Callable[[dict], str | None] | None = None) -> SiteOutcome:
    """Run ``system`` from tick 0 at ``start`` (this host's clock) to its duration, or until
    it diverges, is interrupted or the watchdog trips (module doc)."""
    from teleop_sim.engine.session_protocol import SessionError, poll_json

    receiver.set_clock(start, peer_to_own)
    fault: list[str] = []

    def poll(k: int) -> str | None:
        if receiver.silent_for() > timeout:
            why = (f"no packet from the {system.peer_side} for {receiver.silent_for():.2f} s "
                   f"(watchdog {timeout:g} s) at t = {k * system.dt:.3f} s")
            fault.append(why)
            return why
        if control is None:
            return None
        try:
            msg = poll_json(control)
        except SessionError as exc:
            why = f"the {system.peer_side}'s control connection ended ({exc}) at t = " \
                  f"{k * system.dt:.3f} s"
            fault.append(why)
            return why
        if msg is not None and on_message is not None:
            return on_message(msg)
        return None

    pacer = make_pacer(system.dt)
    sleep_until(start)
    pacer.start()
    slip = pacer.t0 - start  # a descheduled process reaches the start late ...
    pacer.t0 = start  # ... and still keeps the session's grid: tick k due at start + k·Δt
    receiver.last_valid = clock()  # the watchdog counts from tick 0
    run = SiteRun(system, inbound=receiver, outbound=sender, pacer=pacer, stop=stop, poll=poll)
    run.advance(system.n_ticks)
    if run.ended:
        run.halt()
    # the packets still on the wire at the end are logged too (their delays are known)
    time.sleep(0.05)
    while receiver.drain():
        pass
    part = run.finish()
    timing = {**pacer.timing(), "start_slip_s": slip}
    return SiteOutcome(part=part, receiver=receiver, sender=sender, timing=timing,
                       fault=fault[0] if fault else "")
