"""``udp://HOST:PORT``: a device that is another program, talking UDP datagrams.

teleop-sim binds HOST:PORT; the device program (a driver, a bridge, another simulator, or the
shipped fake device ``teleop-sim device udp://HOST:PORT``) sends it the handle's state and gets
back the force to display, at the address its packets came from. One datagram = one packet,
little-endian, version 1:

=============  ======  ======================================================================
field          type    meaning
=============  ======  ======================================================================
magic          4 s     ``b"TLOP"``
version        u8      1 (a receiver drops packets of another version and counts them)
kind           u8      1 hello (device → sim), 2 handle (device → sim), 3 force (sim → device),
                       4 bye (sim → device: the session ended)
flags          u16     force: bit 0 = the force was saturated; else 0
seq            u32     sender's sequence number (+1 per packet; a receiver keeps the newest)
t_send         f64     sender's clock when sent (s; its own clock, e.g. CLOCK_MONOTONIC)
t_echo         f64     the t_send of the newest packet received from the other side (NaN if
                       none): round trip = now − t_echo, on the sender's own clock
=============  ======  ======================================================================

then, by kind (all f64 unless said):

- hello (1): ``dof`` u32, ``rate_hz``, ``max_force`` (N; inf = no limit), ``workspace`` 6 ×
  (x_min, x_max, y_min, y_max, z_min, z_max; m) — what the device is (:class:`DeviceInfo`);
- handle (2): ``position`` 3 (m), ``velocity`` 3 (m/s) in the device frame (x right, y away
  from the operator, z up), ``buttons`` u32 (bit mask);
- force (3): ``t_sim`` (the simulation time of the tick, s), ``force`` 3 (N, device frame);
- bye (4): no body.

A device sends hello until it receives a force packet (UDP may lose the first ones; the sim
may start after it), then handle packets at its rate. The sim waits for the first hello or
handle packet when it opens the device (``timeout_s``), reads every pending datagram each
tick (keeping the newest handle by ``seq``), answers each tick with a force packet, and sends
bye when the session ends.
"""

from __future__ import annotations

import math
import socket
import struct
import time
from dataclasses import dataclass
from urllib.parse import urlsplit

import numpy as np

from teleop_sim.core.devices.base import DeviceError, DeviceInfo, HandleState

MAGIC = b"TLOP"
VERSION = 1
HELLO, HANDLE, FORCE, BYE = 1, 2, 3, 4
HEADER = struct.Struct("<4sBBHIdd")
HELLO_BODY = struct.Struct("<Idd6d")
HANDLE_BODY = struct.Struct("<6dI")
FORCE_BODY = struct.Struct("<d3d")
FLAG_SATURATED = 1
MAX_DATAGRAM = 512


@dataclass
class Packet:
    """A decoded packet: header fields plus the body's values by kind."""

    kind: int
    flags: int
    seq: int
    t_send: float
    t_echo: float
    body: tuple


def encode(kind: int, seq: int, t_send: float, t_echo: float, body: tuple = (),
           flags: int = 0) -> bytes:
    """One datagram of ``kind`` with its body values (see the module doc for the layout)."""
    head = HEADER.pack(MAGIC, VERSION, kind, flags, seq & 0xFFFFFFFF, t_send, t_echo)
    if kind == HELLO:
        return head + HELLO_BODY.pack(*body)
    if kind == HANDLE:
        return head + HANDLE_BODY.pack(*body)
    if kind == FORCE:
        return head + FORCE_BODY.pack(*body)
    if kind == BYE:
        return head
    raise ValueError(f"packet kind {kind}; expected 1-4")


_BODIES = {HELLO: HELLO_BODY, HANDLE: HANDLE_BODY, FORCE: FORCE_BODY}


def decode(data: bytes) -> Packet | None:
    """The packet in ``data``, or None if it is not a version-1 teleop-sim packet (wrong
    magic, version, kind or length)."""
    if len(data) < HEADER.size:
        return None
    magic, version, kind, flags, seq, t_send, t_echo = HEADER.unpack_from(data)
    if magic != MAGIC or version != VERSION:
        return None
    body_struct = _BODIES.get(kind)
    size = HEADER.size + (body_struct.size if body_struct is not None else 0)
    if kind not in (HELLO, HANDLE, FORCE, BYE) or len(data) != size:
        return None
    body = body_struct.unpack_from(data, HEADER.size) if body_struct is not None else ()
    return Packet(kind, flags, seq, t_send, t_echo, body)


def parse_address(url: str) -> tuple[str, int]:
    """(host, port) of ``udp://HOST:PORT``; DeviceError naming what is wrong otherwise."""
    parts = urlsplit(url)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme != "udp" or not parts.hostname or port is None or parts.path not in ("", "/"):
        raise DeviceError(f"--device: found '{url}'; expected udp://HOST:PORT, e.g. "
                          "udp://127.0.0.1:47000")
    return parts.hostname, port


class UdpDevice:
    """The sim's side of a UDP device at ``udp://HOST:PORT`` (see the module doc).

    ``clock`` (s) stamps outgoing packets. ``stats`` counts packets received, dropped (not
    ours, other version, older than the newest), and the last round trip (s).
    """

    def __init__(self, url: str, *, timeout_s: float = 10.0, clock=time.monotonic) -> None:
        self.url = url
        self.host, self.port = parse_address(url)
        self.timeout_s = float(timeout_s)
        self.clock = clock
        self.info = DeviceInfo(name=f"udp device at {url}")
        self.state = HandleState()
        self.sock: socket.socket | None = None
        self.peer: tuple | None = None
        self.seq = 0
        self._t_echo = math.nan  # the device's newest t_send
        self.stats = {"received": 0, "dropped": 0, "sent": 0, "rtt_s": math.nan}

    def open(self) -> None:
        """Bind HOST:PORT and wait up to ``timeout_s`` for the device's first handle packet."""
        try:
            family = socket.AF_INET6 if ":" in self.host else socket.AF_INET
            self.sock = socket.socket(family, socket.SOCK_DGRAM)
            self.sock.bind((self.host, self.port))
        except OSError as exc:
            self.close()
            raise DeviceError(f"--device {self.url}: cannot bind {self.host}:{self.port}: "
                              f"{exc.strerror or exc}") from None
        self.sock.settimeout(0.2)
        deadline = time.monotonic() + self.timeout_s
        while self.state.seq < 0:  # the first handle reading (a hello alone is not enough)
            if time.monotonic() > deadline:
                self.close()
                raise DeviceError(
                    f"--device {self.url}: no packet from a device within {self.timeout_s:g} s; "
                    f"start one, e.g. `teleop-sim device {self.url}` (the fake device), or "
                    "check the address")
            try:
                data, addr = self.sock.recvfrom(MAX_DATAGRAM)
            except (TimeoutError, BlockingIOError):
                continue
            self._take(data, addr)
        self.sock.setblocking(False)

    def _take(self, data: bytes, addr) -> None:
        pkt = decode(data)
        if pkt is None or pkt.kind not in (HELLO, HANDLE):
            self.stats["dropped"] += 1
            return
        self.stats["received"] += 1
        self.peer = addr
        if pkt.kind == HELLO:
            dof, rate, fmax, *ws = pkt.body
            self.info = DeviceInfo(name=f"udp device at {self.url}", dof=int(dof),
                                   rate_hz=float(rate), max_force=float(fmax),
                                   workspace=((ws[0], ws[1]), (ws[2], ws[3]), (ws[4], ws[5])))
            return
        if pkt.seq <= self.state.seq:
            self.stats["dropped"] += 1  # older than the one held (reordered)
            return
        st = self.state
        st.position[:] = pkt.body[0:3]
        st.velocity[:] = pkt.body[3:6]
        st.buttons = int(pkt.body[6])
        st.t = pkt.t_send
        st.seq = pkt.seq
        self._t_echo = pkt.t_send
        if math.isfinite(pkt.t_echo):
            self.stats["rtt_s"] = self.clock() - pkt.t_echo

    def read(self) -> HandleState:
        """Take every pending datagram; the newest handle state (updated in place)."""
        sock = self.sock
        if sock is None:
            raise DeviceError(f"--device {self.url}: read before open")
        while True:
            try:
                data, addr = sock.recvfrom(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break  # e.g. ICMP port unreachable reported by a previous send: nothing to read
            self._take(data, addr)
        return self.state

    def command(self, force: np.ndarray, *, t_sim: float = math.nan,
                saturated: bool = False) -> None:
        """Send ``force`` (3,) N to the device (the address its packets came from)."""
        if self.sock is None or self.peer is None:
            return
        self.seq += 1
        data = encode(FORCE, self.seq, self.clock(), self._t_echo,
                      (t_sim, float(force[0]), float(force[1]), float(force[2])),
                      flags=FLAG_SATURATED if saturated else 0)
        try:
            self.sock.sendto(data, self.peer)
            self.stats["sent"] += 1
        except OSError:
            pass  # the device went away: its handle holds its last reading

    def close(self) -> None:
        """Send bye (the device program may exit) and close the socket."""
        if self.sock is None:
            return
        if self.peer is not None:
            try:
                self.sock.sendto(encode(BYE, self.seq + 1, self.clock(), self._t_echo),
                                 self.peer)
            except OSError:
                pass
        self.sock.close()
        self.sock = None
