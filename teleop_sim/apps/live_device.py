"""The fake device: a separate program that plays a scripted handle motion over UDP.

``teleop-sim device udp://HOST:PORT`` is the other end of ``teleop-sim live --device
udp://HOST:PORT`` (the packet format: :mod:`teleop_sim.core.devices.udp`). It sends hello
packets until the first force packet arrives, handle packets at ``rate_hz`` on the wall clock
(paced by :class:`~teleop_sim.engine.pacing.Pacer`), and reads the forces the session sends
back. It ends at ``duration_s`` or when the session says bye, and returns a summary (packets,
forces, round trips) that ``--json`` prints.

Motions (position p(t) of the handle in the device frame, m; velocity its exact derivative):

- ``sine``: p = A sin(2π f t) along ``axis`` (x or y);
- ``circle``: p = A (sin 2π f t, 1 − cos 2π f t) in the xy plane (starts at the origin);
- ``hold``: p = 0 (the handle held still: the session feels only the master).
"""

from __future__ import annotations

import math
import socket
import time
from dataclasses import dataclass

import numpy as np

from teleop_sim.core.devices.udp import (
    BYE,
    FORCE,
    HANDLE,
    HELLO,
    MAX_DATAGRAM,
    DeviceError,
    decode,
    encode,
    parse_address,
)
from teleop_sim.engine.pacing import Pacer

MOTIONS = ("sine", "circle", "hold")


@dataclass(frozen=True)
class Motion:
    """A scripted handle motion (see the module doc); ``amplitude`` m, ``frequency`` Hz."""

    kind: str = "sine"
    amplitude: float = 0.02
    frequency: float = 0.5
    axis: int = 0

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,) m, velocity (3,) m/s) at time t (s)."""
        p, v = np.zeros(3), np.zeros(3)
        w = 2.0 * math.pi * self.frequency
        a = self.amplitude
        if self.kind == "sine":
            p[self.axis] = a * math.sin(w * t)
            v[self.axis] = a * w * math.cos(w * t)
        elif self.kind == "circle":
            p[0], p[1] = a * math.sin(w * t), a * (1.0 - math.cos(w * t))
            v[0], v[1] = a * w * math.cos(w * t), a * w * math.sin(w * t)
        return p, v


def play(url: str, motion: Motion, *, rate_hz: float = 1000.0, duration_s: float = math.inf,
         max_force: float = math.inf, wait_s: float = 30.0, stop=None) -> dict:
    """Play ``motion`` to the session at ``url`` until ``duration_s`` or its bye; a summary.

    ``wait_s``: give up when no force packet has come back after that long (exit of the fake
    device with an error: nothing listens). ``stop`` (a StopFlag): end early when requested.
    """
    host, port = parse_address(url)
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_DGRAM)
    sock.setblocking(False)
    target = (host, port)
    dt = 1.0 / rate_hz
    pacer = Pacer(dt)
    hello_body = (3, rate_hz, max_force, -math.inf, math.inf, -math.inf, math.inf,
                  -math.inf, math.inf)
    sent = forces = dropped = 0
    force_max = 0.0
    last_force = np.zeros(3)
    rtts: list[float] = []
    t_echo = math.nan
    heard = False
    bye = False
    seq = 0
    t_start = time.monotonic()
    pacer.start()
    k = 0
    try:
        while k * dt < duration_s and not (stop is not None and stop.requested):
            pacer.wait(k)
            now = time.monotonic()
            # every pending force packet (the newest counts)
            while True:
                try:
                    data, _ = sock.recvfrom(MAX_DATAGRAM)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break  # nothing listens yet (ICMP port unreachable): keep sending
                pkt = decode(data)
                if pkt is None or pkt.kind not in (FORCE, BYE):
                    dropped += 1
                    continue
                if pkt.kind == BYE:
                    bye = True
                    break
                heard = True
                forces += 1
                last_force[:] = pkt.body[1:4]
                force_max = max(force_max, float(np.linalg.norm(last_force)))
                t_echo = pkt.t_send
                if math.isfinite(pkt.t_echo) and len(rtts) < 100_000:
                    rtts.append(now - pkt.t_echo)
            if bye:
                break
            if not heard and now - t_start > wait_s:
                raise DeviceError(f"teleop-sim device {url}: no answer from a session within "
                                  f"{wait_s:g} s; start `teleop-sim live SCENARIO --device "
                                  f"{url}` (it binds the address)")
            try:
                if not heard and k % max(1, round(0.05 / dt)) == 0:
                    seq += 1
                    sock.sendto(encode(HELLO, seq, now, t_echo, hello_body), target)
                p, v = motion.at(k * dt)
                seq += 1
                sock.sendto(encode(HANDLE, seq, now, t_echo, (*p, *v, 0)), target)
                sent += 1
            except OSError:
                pass  # no listener yet: the session may start after the device
            k += 1
    finally:
        sock.close()
    timing = pacer.timing()
    return {
        "url": url, "motion": motion.kind, "handle_packets": sent, "force_packets": forces,
        "dropped": dropped, "bye": bye, "max_force_n": force_max,
        "last_force_n": last_force.tolist(),
        "rtt_p50_s": float(np.median(rtts)) if rtts else None,
        "rtt_max_s": float(np.max(rtts)) if rtts else None,
        "realtime_factor": timing["realtime_factor"],
    }
