"""The UDP packet of a split run: one tick's payload of one line, with what checks it.

Layout (network byte order, 32-byte header then the payload)::

    offset  size  field
    0       4     magic      b"TSIM"
    4       1     version    1
    5       1     kind       1 = forward (master → slave), 2 = backward (slave → master)
    6       2     width      floats in the payload (the sender's packet layout)
    8       8     token      the session's random token (unsigned 64-bit)
    16      8     sequence   the tick the packet was sent at (unsigned 64-bit)
    24      8     send time  the sender's clock when it sent, s (float64)
    32      8·w   payload    the sender's outbox, w float64

A datagram is accepted only if it has exactly ``32 + 8·width`` bytes (the width agreed in the
session's handshake), at most :data:`MAX_PACKET` bytes, the magic, the version, the kind the
receiver listens for, the width, the session's token and a finite send time; anything else is
rejected with a reason (:class:`RejectedError`) that the receiver counts. Nothing is ever evaluated
from a packet: the payload is read as floats.
"""

from __future__ import annotations

import math
import struct

import numpy as np

MAGIC = b"TSIM"
VERSION = 1
KIND_FORWARD = 1
KIND_BACKWARD = 2
HEADER = struct.Struct("!4sBBHQQd")
HEADER_SIZE = HEADER.size  # 32
MAX_PACKET = 1472
"""Largest datagram (bytes): one Ethernet frame of 1500 bytes minus the IPv4 and UDP headers,
so a packet is never fragmented; it bounds the payload to 180 floats."""
MAX_WIDTH = (MAX_PACKET - HEADER_SIZE) // 8


class RejectedError(Exception):
    """A datagram that is not a packet of this session (the reason is the message)."""


def packet_size(width: int) -> int:
    """Bytes of a packet carrying ``width`` floats."""
    return HEADER_SIZE + 8 * width


def check_width(width: int, what: str) -> None:
    """ValueError if a payload of ``width`` floats cannot fit one datagram."""
    if not 1 <= width <= MAX_WIDTH:
        raise ValueError(f"{what}: the packet carries {width} floats; a datagram of at most "
                         f"{MAX_PACKET} bytes holds 1 to {MAX_WIDTH}")


def pack(kind: int, token: int, sequence: int, send_time: float,
         payload: np.ndarray) -> bytes:
    """The datagram of one packet (see the module doc)."""
    width = int(payload.shape[0])
    return (HEADER.pack(MAGIC, VERSION, kind, width, token, sequence, send_time)
            + np.asarray(payload, dtype=">f8").tobytes())


def unpack(buf: memoryview, n: int, *, kind: int, token: int,
           width: int) -> tuple[int, float, np.ndarray]:
    """(sequence, send time, payload (width,) float64) of a received datagram of ``n`` bytes
    in ``buf``; :class:`RejectedError` with the reason otherwise."""
    if n != HEADER_SIZE + 8 * width:
        raise RejectedError("size")
    magic, version, got_kind, got_width, got_token, seq, sent = HEADER.unpack_from(buf, 0)
    if magic != MAGIC:
        raise RejectedError("magic")
    if version != VERSION:
        raise RejectedError("version")
    if got_kind != kind or got_width != width:
        raise RejectedError("kind")
    if got_token != token:
        raise RejectedError("token")
    if not math.isfinite(sent):
        raise RejectedError("time")
    payload = np.frombuffer(buf, dtype=">f8", count=width, offset=HEADER_SIZE).astype(float)
    return seq, sent, payload
