"""The UDP link of a split run: one line's sending end and receiving end, in two processes.

Each process of a split run owns one UDP socket; it sends its own line's packets to the peer
(:class:`UdpSender`) and receives the peer's line (:class:`UdpReceiver`). Both ends implement
the :class:`~teleop_sim.core.channel.link.Link` protocol for the calls their side makes (a sender
does not receive, a receiver does not send) and never claim ``same_tick``: across processes
nothing is exchanged within a tick, so a zero-delay line is seen one tick later at the earliest.

The receiver, tick by tick (``receive(k)``):

1. **drains** the socket (non-blocking, at most :data:`MAX_BATCH` datagrams a call, so a flood
   cannot stall a tick); each datagram is checked (:mod:`teleop_sim.core.channel.udp_packet`: size,
   magic,
   version, kind, token, a finite send time; then the source address, and a sequence no more
   than :data:`AHEAD_S` ahead of the receiver's tick) — a rejected one is counted by reason and
   dropped, never raised. Its **arrival time** is the kernel's receive timestamp
   (``SO_TIMESTAMPNS``; the time of the drain where the kernel gives none);
2. applies the **emulation**: the scenario's delay model of this line (its
   :class:`~teleop_sim.core.channel.schedule.LineSchedule`, packet timing, the same seed and
   therefore the same delays and losses as in-process) gives the packet sent at tick j an
   emulated delay τ_e(j) or a loss; a packet is **released** at arrival + τ_e(j) — the emulated
   delay on top of what the network did. The measured delay of packet j is
   τ_e(j) + (arrival − send time mapped to this host's clock by the session's clock offset);
3. keeps the receiver's rule: the held packet is the newest **by send time** among the packets
   released by tick k's nominal time (start + k·Δt on this host's clock, from the session);
   a released packet older than the held one is dropped (late), a lost one never arrives.
   Before any is released it holds the sender's initial outbox.

Queues are bounded: packets waiting for their release are at most the emulation's lag bound
plus :data:`PENDING_SLACK` (more are dropped and counted as ``overflow``); the socket's own
buffer is the kernel's. Timing (``[channel] timing = "theory"``) cannot be realised by a
network, whose delay belongs to each packet: a split run applies the delay model with packet
timing (what the session reports).

Memory: the per-packet log (delay, loss) grows with the run (16 bytes a tick; the record of a
split run is kept in memory anyway, :mod:`teleop_sim.engine.site_run`).
"""

from __future__ import annotations

import heapq
import math
import socket
import struct
import sys
import time
from collections.abc import Callable

import numpy as np

from teleop_sim.core.channel.schedule import Block, LineSchedule
from teleop_sim.core.channel.udp_packet import MAX_PACKET, RejectedError, pack, unpack

MAX_BATCH = 256
"""Datagrams read per receive call at most (the rest wait for the next tick)."""
AHEAD_S = 1.0
"""A packet more than this far (s of ticks) ahead of the receiver's tick is rejected
(``sequence``): both sides start together, so a real peer is never that far ahead."""
PENDING_SLACK = 64
"""Packets waiting for release beyond the emulation's lag bound before ``overflow`` drops."""
STALE_BLOCKS = 4
"""Schedule blocks kept: a packet older than them (about 3 s at 1 ms) is rejected ``stale``."""

# SO_TIMESTAMPNS: Python's socket module names it on some builds only; Linux's value is 35
_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35 if sys.platform == "linux" else None)
_TS = struct.Struct("@qq")  # struct timespec: seconds, nanoseconds


def enable_timestamps(sock: socket.socket) -> bool:
    """Ask the kernel for receive timestamps on ``sock``; False where it has none."""
    if _TIMESTAMPNS is None:
        return False
    try:
        sock.setsockopt(socket.SOL_SOCKET, _TIMESTAMPNS, 1)
    except OSError:
        return False
    return True


class UdpSender:
    """The sending end of a line: ``send(k, payload)`` puts tick k's packet on the wire."""

    same_tick = False

    def __init__(self, sock: socket.socket, peer: tuple, *, kind: int, token: int, width: int,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.sock, self.peer = sock, peer
        self.kind, self.token, self.width = kind, token, int(width)
        self.clock = clock
        self.reset()

    def reset(self) -> None:
        self.sent = 0
        self.send_errors = 0

    def send(self, k: int, payload: np.ndarray) -> None:
        data = pack(self.kind, self.token, k, self.clock(), payload)
        try:
            self.sock.sendto(data, self.peer)
            self.sent += 1
        except OSError:  # a full buffer, an unreachable peer (ICMP): the packet is lost
            self.send_errors += 1

    def receive(self, k: int) -> np.ndarray:
        raise RuntimeError("the sending end of a UDP line does not receive")

    def stats(self, k: int) -> tuple[float, bool, float]:
        return math.nan, False, math.nan

    def held_age(self, k: int) -> float:
        return math.nan

    def packet_log(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        return np.full(n, math.nan), np.zeros(n)


class UdpReceiver:
    """The receiving end of a line, with the scenario's delay model as emulation (module doc).

    ``start``: tick 0's nominal time on this host's clock; ``peer_to_own``: the peer's clock
    minus this host's, subtracted from a send time to put it on this clock (s).
    """

    same_tick = False

    def __init__(self, sock: socket.socket, peer: tuple, *, kind: int, token: int, width: int,
                 initial: np.ndarray, schedule: LineSchedule, dt: float,
                 clock: Callable[[], float] = time.perf_counter) -> None:
        self.sock, self.peer = sock, peer
        self.kind, self.token, self.width = kind, token, int(width)
        self.initial = np.asarray(initial, dtype=float).copy()
        self.schedule, self.dt, self.clock = schedule, float(dt), clock
        self.timestamps = enable_timestamps(sock)
        bound = schedule.lag_bound
        self.max_pending = (bound if bound is not None else int(10.0 / dt)) + PENDING_SLACK
        self.ahead = max(16, int(AHEAD_S / dt))
        self._buf = bytearray(MAX_PACKET + 1)  # one more byte: an oversized datagram shows
        self._view = memoryview(self._buf)
        self.start = 0.0
        self.peer_to_own = 0.0
        self.reset()

    def set_clock(self, start: float, peer_to_own: float) -> None:
        """The session's tick-0 time on this clock and the peer's clock offset (s)."""
        self.start, self.peer_to_own = float(start), float(peer_to_own)
        self.last_valid = self.clock()

    def reset(self) -> None:
        self.schedule.reset()
        self._blocks: list[Block] = []
        self._sched_end = 0
        self._pending: list[tuple[float, int, np.ndarray]] = []
        self._held = self.initial.copy()
        self._current = -1
        self._k = -1
        size = 1024
        self._delay = np.full(size, math.nan)  # measured delay of packet j (s)
        self._real = np.full(size, math.nan)  # its network part (s)
        self._elost = np.zeros(size, dtype=bool)  # lost by the emulation
        self._arrived = np.zeros(size, dtype=bool)
        self.received = 0  # accepted datagrams
        self.rejected: dict[str, int] = {}
        self.late = 0  # released after a newer packet
        self.overflow = 0
        self.duplicates = 0
        self.last_valid = self.clock()

    # ------------------------------------------------------------------------------------
    def _grow(self, j: int) -> None:
        size = self._delay.shape[0]
        while size <= j:
            size *= 2
        for name, fill in (("_delay", math.nan), ("_real", math.nan), ("_elost", False),
                           ("_arrived", False)):
            old = getattr(self, name)
            new = np.full(size, fill, dtype=old.dtype)
            new[:old.shape[0]] = old
            setattr(self, name, new)

    def _block_of(self, j: int) -> Block | None:
        """The emulation's schedule block holding send tick j (None: older than kept)."""
        while j >= self._sched_end:
            block = self.schedule.block(self._sched_end)
            self._sched_end = block.end
            if block.end > self._elost.shape[0]:
                self._grow(block.end)
            self._elost[block.start:block.end] = block.lost
            self._blocks.append(block)
            if len(self._blocks) > STALE_BLOCKS:
                self._blocks.pop(0)
        for block in self._blocks:
            if block.start <= j < block.end:
                return block
        return None

    def _reject(self, reason: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1

    def _recv(self) -> tuple[int, tuple, float] | None:
        """One datagram: (bytes, source, arrival on this clock), or None if none waits."""
        try:
            if self.timestamps:
                n, anc, _flags, addr = self.sock.recvmsg_into([self._buf], 64)
                for level, kind, data in anc:
                    if level == socket.SOL_SOCKET and kind == _TIMESTAMPNS:
                        sec, ns = _TS.unpack_from(data)
                        return n, addr, sec + ns * 1e-9 - self._realtime_minus_clock
                return n, addr, self.clock()
            n, addr = self.sock.recvfrom_into(self._buf)
            return n, addr, self.clock()
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:  # e.g. ICMP port unreachable reported on the socket: not a packet
            self._reject("error")
            return 0, (), 0.0

    def drain(self) -> int:
        """Read and check what waits on the socket (at most MAX_BATCH); returns the count."""
        self._realtime_minus_clock = time.time() - self.clock()
        count = 0
        while count < MAX_BATCH:
            got = self._recv()
            if got is None:
                break
            count += 1
            n, addr, arrival = got
            if n == 0 and not addr:
                continue
            if n > MAX_PACKET:
                self._reject("size")
                continue
            try:
                seq, sent, payload = unpack(self._view, n, kind=self.kind, token=self.token,
                                            width=self.width)
            except RejectedError as why:
                self._reject(str(why))
                continue
            if addr[:2] != self.peer[:2]:
                self._reject("source")
                continue
            if seq > max(self._k, 0) + self.ahead:
                self._reject("sequence")
                continue
            block = self._block_of(seq)
            if block is None:
                self._reject("stale")
                continue
            if self._arrived[seq]:
                self.duplicates += 1
                continue
            self.received += 1
            self.last_valid = arrival
            self._arrived[seq] = True
            real = arrival - (sent - self.peer_to_own)
            self._real[seq] = real
            i = seq - block.start
            if block.lost[i]:
                continue  # lost by the emulation: it never arrives
            tau = block.delay[i]
            self._delay[seq] = tau + real
            if seq <= self._current:
                self.late += 1
                continue
            if len(self._pending) >= self.max_pending:
                self.overflow += 1
                continue
            # released at arrival + τ_e, and never in the tick it was sent
            release = max(arrival + tau, self.start + (seq + 1) * self.dt)
            heapq.heappush(self._pending, (release, seq, payload))
        return count

    def receive(self, k: int) -> np.ndarray:
        """The held payload after tick k's reception (see the module doc)."""
        self._k = k
        self.drain()
        now = self.start + k * self.dt + 1e-9  # tick k's nominal time on this clock
        pending = self._pending
        while pending and pending[0][0] <= now:
            _, seq, payload = heapq.heappop(pending)
            if seq > self._current:
                self._held = payload
                self._current = seq
            else:
                self.late += 1
        return self._held

    def send(self, k: int, payload: np.ndarray) -> None:
        raise RuntimeError("the receiving end of a UDP line does not send")

    def held_age(self, k: int) -> float:
        j = self._current
        return (k - j) * self.dt if j >= 0 else math.nan

    def stats(self, k: int) -> tuple[float, bool, float]:
        """(NaN, False, age): a packet's delay is known on arrival — see :meth:`packet_log`."""
        return math.nan, False, self.held_age(k)

    def silent_for(self, now: float | None = None) -> float:
        """Seconds since the last accepted packet (or since :meth:`set_clock`)."""
        return (self.clock() if now is None else now) - self.last_valid

    def packet_log(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(delay s, lost 0/1) of the packets sent at ticks 0 … n − 1: measured delay, NaN
        and lost = 1 for a packet the emulation lost or that never arrived."""
        if n > self._delay.shape[0]:
            self._grow(n)
        if n:
            self._block_of(n - 1)  # the emulation's losses up to n − 1
        delay = self._delay[:n].copy()
        lost = (self._elost[:n] | ~self._arrived[:n]).astype(float)
        delay[lost > 0] = math.nan
        return delay, lost

    def transport(self, n: int) -> dict:
        """This line's figures for metrics.json (packets, rejections, delays in s)."""
        real = self._real[:n][self._arrived[:n]]
        delay, lost = self.packet_log(n)
        measured = delay[np.isfinite(delay)]

        def summary(x: np.ndarray) -> dict:
            if x.size == 0:
                return {"p50_s": None, "p99_s": None, "max_s": None, "mean_s": None}
            return {"p50_s": float(np.percentile(x, 50)), "p99_s": float(np.percentile(x, 99)),
                    "max_s": float(x.max()), "mean_s": float(x.mean())}

        return {
            "received": int(self.received), "rejected": dict(sorted(self.rejected.items())),
            "rejected_total": int(sum(self.rejected.values())), "late": int(self.late),
            "duplicates": int(self.duplicates), "overflow": int(self.overflow),
            "network_lost": int(np.count_nonzero(~self._arrived[:n])),
            "emulated_lost": int(np.count_nonzero(self._elost[:n])),
            "lost": int(lost.sum()),
            "network_delay": summary(real), "delay": summary(measured),
            "kernel_timestamps": bool(self.timestamps),
        }
