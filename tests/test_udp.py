"""The UDP packet and the receiving end of a UDP line, on real loopback sockets.

The two-process behaviour (sessions, faults) is in ``tests/test_split.py``; here one process
holds both sockets so that the receiver's rules can be driven tick by tick: what is accepted,
what is rejected and why, when a packet is released (the emulated delay on top of the real
one), and which packet is held (the newest by send time).
"""

from __future__ import annotations

import math
import os
import socket
import time

import numpy as np
import pytest

from teleop_sim.core.channel.loss import BernoulliLoss
from teleop_sim.core.channel.profiles import ConstantDelay
from teleop_sim.core.channel.schedule import LineSchedule
from teleop_sim.core.channel.udp_link import UdpReceiver, UdpSender
from teleop_sim.core.channel.udp_packet import (
    HEADER_SIZE,
    KIND_BACKWARD,
    KIND_FORWARD,
    MAX_PACKET,
    MAX_WIDTH,
    RejectedError,
    check_width,
    pack,
    packet_size,
    unpack,
)

TOKEN = 0x1234_5678_9ABC_DEF0
DT = 0.001


def test_packet_round_trip_is_exact_and_sized():
    payload = np.array([1.0, -2.5e-300, math.pi, np.inf, -0.0])
    data = pack(KIND_FORWARD, TOKEN, 123456789, 42.125, payload)
    assert len(data) == HEADER_SIZE + 8 * 5 == packet_size(5) == 72
    seq, sent, got = unpack(memoryview(data), len(data), kind=KIND_FORWARD, token=TOKEN,
                            width=5)
    assert (seq, sent) == (123456789, 42.125)
    assert got.tobytes() == payload.astype(float).tobytes()  # bit for bit, -0.0 included
    assert packet_size(MAX_WIDTH) <= MAX_PACKET < packet_size(MAX_WIDTH + 1)
    with pytest.raises(ValueError):
        check_width(MAX_WIDTH + 1, "the master's packet")


@pytest.mark.parametrize("damage, reason", [
    (lambda b: b[:-1], "size"),
    (lambda b: b"XSIM" + b[4:], "magic"),
    (lambda b: b[:4] + bytes([2]) + b[5:], "version"),
    (lambda b: b[:5] + bytes([KIND_BACKWARD]) + b[6:], "kind"),
    (lambda b: b[:8] + bytes(8) + b[16:], "token"),
    (lambda b: b[:24] + np.array([np.nan], dtype=">f8").tobytes() + b[32:], "time"),
])
def test_a_damaged_packet_is_rejected_with_its_reason(damage, reason):
    data = damage(pack(KIND_FORWARD, TOKEN, 7, 1.0, np.zeros(3)))
    with pytest.raises(RejectedError, match=reason):
        unpack(memoryview(bytearray(data)), len(data), kind=KIND_FORWARD, token=TOKEN,
               width=3)


@pytest.fixture
def pair():
    """Two loopback UDP sockets: (receiver's, sender's)."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    tx.bind(("127.0.0.1", 0))
    rx.setblocking(False)
    yield rx, tx
    rx.close()
    tx.close()


def receiver(rx, tx, *, delay=0.05, loss=None, width=2) -> UdpReceiver:
    cfg = ConstantDelay(delay=delay, loss=loss)
    sched = LineSchedule(cfg, dt=DT, timing="packet", entropy=[1, 2, 3, 4], base_dir=None)
    return UdpReceiver(rx, tx.getsockname(), kind=KIND_FORWARD, token=TOKEN, width=width,
                       initial=np.full(width, -1.0), schedule=sched, dt=DT)


def settle(r: UdpReceiver, expect: int, until=None) -> None:
    """Drain until ``expect`` packets were accepted (and ``until(r)`` holds): loopback
    delivers in µs, a second at most on a loaded machine."""
    t_end = time.monotonic() + 2.0
    while ((r.received < expect or (until is not None and not until(r)))
           and time.monotonic() < t_end):
        r.drain()
        time.sleep(0.001)


def test_release_is_arrival_plus_the_emulated_delay_and_the_newest_is_held(pair):
    rx, tx = pair
    r = receiver(rx, tx)
    send = UdpSender(tx, rx.getsockname(), kind=KIND_FORWARD, token=TOKEN, width=2)
    now = time.perf_counter()
    # tick k's nominal time is start + k·Δt: put tick 1000 at now, so the packets sent now
    # (stamped as ticks 0..9) are released 50 ms later, at tick ≈ 1050
    r.set_clock(start=now - 1000 * DT, peer_to_own=0.0)
    assert r.receive(999).tolist() == [-1.0, -1.0]  # the initial payload is held
    for j in range(10):
        send.send(j, np.array([j, 10.0 * j]))
    settle(r, 10)
    assert r.receive(1000).tolist() == [-1.0, -1.0]  # the initial payload: nothing released
    assert r.receive(1040).tolist() == [-1.0, -1.0]  # 40 ms after arrival
    held = r.receive(1060)  # 60 ms after arrival: all ten released, the newest held
    assert held.tolist() == [9.0, 90.0]
    assert r.held_age(1060) == pytest.approx(1051 * DT)
    delay, lost = r.packet_log(10)
    assert not lost.any()
    # measured = 50 ms emulated + the real one-way delay (send stamp to kernel arrival)
    assert np.all(delay > 0.05) and np.all(delay < 0.05 + 0.5)
    # an older packet arriving later never replaces the held one
    send.send(3, np.array([3.0, 30.0]))
    settle(r, 10, until=lambda r: r.duplicates)
    assert r.duplicates == 1  # tick 3 was already received: not taken twice
    send.send(11, np.array([11.0, 110.0]))
    send.send(10, np.array([10.0, 100.0]))  # older than 11, arrives after it
    settle(r, 12)
    assert r.receive(2000).tolist() == [11.0, 110.0]
    assert r.late == 1


def test_an_emulated_loss_never_arrives(pair):
    rx, tx = pair
    r = receiver(rx, tx, loss=BernoulliLoss(p=1.0))
    send = UdpSender(tx, rx.getsockname(), kind=KIND_FORWARD, token=TOKEN, width=2)
    r.set_clock(start=time.perf_counter(), peer_to_own=0.0)
    for j in range(5):
        send.send(j, np.ones(2))
    settle(r, 5)
    assert r.receive(5000).tolist() == [-1.0, -1.0]
    delay, lost = r.packet_log(5)
    assert np.all(np.isnan(delay)) and np.all(lost == 1)
    assert r.transport(5)["emulated_lost"] == 5 and r.transport(5)["network_lost"] == 0


def test_garbage_and_strangers_are_counted_never_taken(pair):
    rx, tx = pair
    r = receiver(rx, tx)
    r.set_clock(start=time.perf_counter(), peer_to_own=0.0)
    stranger = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    stranger.bind(("127.0.0.1", 0))
    try:
        dest = rx.getsockname()
        for n in (1, 31, 48, 700, MAX_PACKET + 1):
            tx.sendto(os.urandom(n), dest)
        tx.sendto(pack(KIND_FORWARD, TOKEN ^ 1, 0, 0.0, np.zeros(2)), dest)  # wrong token
        tx.sendto(pack(KIND_FORWARD, TOKEN, 10**9, 0.0, np.zeros(2)), dest)  # far ahead
        # the right token from another address: a stray or spoofing sender
        stranger.sendto(pack(KIND_FORWARD, TOKEN, 0, 0.0, np.zeros(2)), dest)
        t_end = time.monotonic() + 2.0
        while sum(r.rejected.values()) < 8 and time.monotonic() < t_end:
            r.drain()
            time.sleep(0.001)
    finally:
        stranger.close()
    assert r.received == 0
    assert sum(r.rejected.values()) == 8
    assert r.rejected["token"] == 1 and r.rejected["sequence"] == 1
    assert r.rejected["source"] == 1
    assert r.rejected.get("size", 0) + r.rejected.get("magic", 0) == 5
    assert r.receive(0).tolist() == [-1.0, -1.0]


def test_the_queue_of_packets_waiting_for_release_is_bounded(pair):
    rx, tx = pair
    r = receiver(rx, tx, delay=0.005)  # a 5-tick line: at most 5 + 64 packets wait
    send = UdpSender(tx, rx.getsockname(), kind=KIND_FORWARD, token=TOKEN, width=2)
    r.set_clock(start=time.perf_counter(), peer_to_own=0.0)
    for j in range(200):
        send.send(j, np.zeros(2))
    settle(r, 200)
    assert r.max_pending == 5 + 64
    assert len(r._pending) == r.max_pending and r.overflow == 200 - r.max_pending
