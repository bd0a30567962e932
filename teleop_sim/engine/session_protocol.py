"""The control connection of a split run: framing, the scenario's package, the clock offset.

A session has one TCP connection (the control: handshake, clock pings, start, stop, the
slave's record at the end) beside the UDP link of the ticks
(:mod:`teleop_sim.core.channel.udp_link`).

**Framing.** Every message is one frame: a 1-byte type (``J`` a JSON object in UTF-8, ``B`` a
binary blob), a 4-byte big-endian length, the body. A frame longer than :data:`MAX_FRAME` or of
another type ends the session. Nothing received is ever evaluated: JSON is parsed as data, the
slave's record travels as an ``.npz`` read with ``allow_pickle=False``.

**The scenario's package** (:func:`package_scenario`): the scenario as TOML text (as resolved
after ``--set``, :func:`teleop_sim.core.scenario.dump_toml`) and the content of every data file it
references (CSV force profiles, delay traces), each under a new name ``data/<i>_<name>`` that
the text is rewritten to use. The server writes them into a private temporary folder and
validates the scenario like any file (:func:`unpack_scenario`); it never opens a path the peer
named. A name that is not of that form is refused.

**Clock offset** (:func:`estimate_offset`): NTP's estimate from ping exchanges — client send
t0, server receive t1, server send t2, client receive t3 (each on its own clock): offset θ =
((t1 − t0) + (t2 − t3)) / 2 (server clock − client clock), round trip δ = (t3 − t0) − (t2 − t1);
the sample of the smallest δ is kept (its error is at most δ/2 — the asymmetry of that
exchange's two directions).
"""

from __future__ import annotations

import base64
import copy
import json
import re
import select
import socket
import struct
import tomllib
from pathlib import Path
from typing import Any

from teleop_sim.core.errors import ScenarioError

PROTOCOL = 1
MAX_FRAME = 256 * 2**20
"""Bytes of a frame at most: a scenario with its data files (each at most 100 MB) or a record."""
_FRAME = struct.Struct("!cI")
_DATA_NAME = re.compile(r"^data/[0-9]+_[A-Za-z0-9._-]{1,100}$")


class SessionError(Exception):
    """The control connection broke or carried something that is not this protocol."""


# ----------------------------------------------------------------------------------------------
def send_json(sock: socket.socket, obj: dict) -> None:
    body = json.dumps(obj, allow_nan=True).encode()
    sock.sendall(_FRAME.pack(b"J", len(body)) + body)


def send_blob(sock: socket.socket, data: bytes) -> None:
    sock.sendall(_FRAME.pack(b"B", len(data)) + data)


def _read(sock: socket.socket, n: int) -> bytes:
    parts, got = [], 0
    while got < n:
        part = sock.recv(min(n - got, 1 << 20))
        if not part:
            raise SessionError("the peer closed the control connection")
        parts.append(part)
        got += len(part)
    return b"".join(parts)


def recv_frame(sock: socket.socket, timeout: float | None) -> tuple[bytes, bytes]:
    """(type, body) of the next frame; SessionError on a timeout, a close or a bad frame."""
    sock.settimeout(timeout)
    try:
        kind, n = _FRAME.unpack(_read(sock, _FRAME.size))
        if kind not in (b"J", b"B") or n > MAX_FRAME:
            raise SessionError(f"not a frame of this protocol (type {kind!r}, {n} bytes)")
        return kind, _read(sock, n)
    except TimeoutError:
        raise SessionError(f"no message from the peer within {timeout:g} s") from None
    except OSError as exc:
        raise SessionError(f"the control connection failed: {exc.strerror or exc}") from None


def recv_json(sock: socket.socket, timeout: float | None, expect: str | None = None) -> dict:
    """The next frame as a JSON object (of ``type`` ``expect`` if given)."""
    kind, body = recv_frame(sock, timeout)
    if kind != b"J":
        raise SessionError("expected a message, got a binary frame")
    try:
        obj = json.loads(body.decode())
    except (UnicodeDecodeError, ValueError):
        raise SessionError("a message that is not JSON") from None
    if not isinstance(obj, dict) or not isinstance(obj.get("type"), str):
        raise SessionError("a message without a type")
    if expect is not None and obj["type"] != expect:
        if obj["type"] == "refused":
            raise SessionError(str(obj.get("error", "refused")))
        raise SessionError(f"expected '{expect}', got '{obj['type']}'")
    return obj


def recv_blob(sock: socket.socket, timeout: float | None) -> bytes:
    kind, body = recv_frame(sock, timeout)
    if kind != b"B":
        raise SessionError("expected a binary frame")
    return body


def poll_json(sock: socket.socket) -> dict | None:
    """A message if one is waiting (never blocks); SessionError if the peer closed."""
    ready, _, _ = select.select([sock], [], [], 0)
    if not ready:
        return None
    return recv_json(sock, timeout=5.0)


# ----------------------------------------------------------------------------------------------
def _data_refs(node: Any, out: list[dict]) -> None:
    """Tables of the raw scenario that name a data file (``csv`` profiles, ``trace`` lines)."""
    if isinstance(node, dict):
        if node.get("kind") in ("csv", "trace") and isinstance(node.get("file"), str):
            out.append(node)
        for v in node.values():
            _data_refs(v, out)
    elif isinstance(node, list):
        for v in node:
            _data_refs(v, out)


def package_scenario(scenario) -> dict:
    """The ``hello`` message's scenario part: TOML text and the data files (module doc)."""
    from teleop_sim.core.channel.tables import resolve_data_file
    from teleop_sim.core.scenario import dump_toml

    raw = copy.deepcopy(scenario.raw)
    refs: list[dict] = []
    _data_refs(raw, refs)
    files = {}
    for i, node in enumerate(refs):
        src = resolve_data_file(node["file"], scenario.base_dir, what=f"data file '{node['file']}'")
        stem = re.sub(r"[^A-Za-z0-9._-]", "_", Path(node["file"]).name)[:100] or "file"
        name = f"data/{i}_{stem}"
        files[name] = base64.b64encode(Path(src).read_bytes()).decode()
        node["file"] = name
    return {"scenario": dump_toml(raw), "filename": f"{scenario.name}.toml", "files": files}


def unpack_scenario(hello: dict, folder: Path):
    """Write the package into ``folder`` (a fresh private folder) and load the scenario from
    it, validated like any file; ScenarioError naming what is wrong otherwise."""
    from teleop_sim.core.scenario import load_scenario

    text, files = hello.get("scenario"), hello.get("files", {})
    if not isinstance(text, str) or not isinstance(files, dict):
        raise ScenarioError("the session's hello carries no scenario text")
    for name, content in files.items():
        if not (isinstance(name, str) and _DATA_NAME.match(name) and ".." not in name
                and isinstance(content, str)):
            raise ScenarioError(f"the session's data file name {name!r} is not of the form "
                                "data/<i>_<name>; the session is refused (no peer path is opened)")
    # every data file the text names must be one the package carries — checked on the text
    # itself, before the scenario is loaded (loading reads the files it names)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"the session's scenario is not TOML: {exc}") from None
    refs: list[dict] = []
    _data_refs(raw, refs)
    for node in refs:
        if node["file"] not in files:
            raise ScenarioError(f"the scenario names the data file {node['file']!r}, which the "
                                "session did not carry; the session is refused (no peer path "
                                "is opened)")
    (folder / "data").mkdir(parents=True, exist_ok=True)
    for name, content in files.items():
        try:
            data = base64.b64decode(content, validate=True)
        except ValueError:
            raise ScenarioError(f"the session's data file {name} is not base64") from None
        (folder / name).write_bytes(data)
    stem = re.sub(r"[^A-Za-z0-9_-]", "_", str(hello.get("filename", "scenario")))[:100]
    path = folder / f"{stem.removesuffix('_toml') or 'scenario'}.toml"
    path.write_text(text, encoding="utf-8")
    return load_scenario(path)


# ----------------------------------------------------------------------------------------------
def estimate_offset(samples: list[tuple[float, float, float, float]]) -> dict:
    """θ (server − client, s) and its round trip from (t0, t1, t2, t3) samples (module doc)."""
    best = min(samples, key=lambda s: (s[3] - s[0]) - (s[2] - s[1]))
    t0, t1, t2, t3 = best
    rtts = sorted((s[3] - s[0]) - (s[2] - s[1]) for s in samples)
    return {"offset_s": ((t1 - t0) + (t2 - t3)) / 2.0, "rtt_s": (t3 - t0) - (t2 - t1),
            "rtt_median_s": rtts[len(rtts) // 2], "pings": len(samples)}
