"""Rerun recordings of a finished run: batched ``send_columns``, a default blueprint, readback.

:func:`record_result` is the whole API the CLI needs: it turns a
:class:`~teleop_sim.engine.result.Result`
into a Rerun recording on the ``sim_time`` timeline (a duration timeline, t_k = k·Δt, stored as
integer nanoseconds ``round(t_k·1e9)``) and sends it to a file (``save``), a viewer it starts
(``spawn``) or a running viewer (``connect``).

Entity layout (the named signals of :mod:`teleop_sim.engine.result` map one-to-one, ``.`` → ``/``):

=========================  =========================================================  ========
entity                     content                                                    rows
=========================  =========================================================  ========
``/master/q`` …            ``Scalars``, one row per tick, one scalar per column        N
``/slave/received/q`` …    what arrived over the channel                              N
``/channel/fwd_delay`` …   delays (NaN when lost), losses, ages                       N
``/master/ctrl/<name>``    controller traces (variable damping, PO energy …)          N
``/world/...``             the 3D scene (:mod:`teleop_sim.apps.recording_scene`)           G
``/events``                ``TextLog``: run events, contact begins/ends, divergence    –
``/info/run``              ``TextDocument`` (static): scenario, status, metrics       1
``/info/signals``          ``TextDocument`` (static, JSON): signal name → entity      1
=========================  =========================================================  ========

Every time series is sent with one ``send_columns`` call (one chunk), never ``rr.log`` per
sample: per-sample logging costs 60-75 µs a call, more than a physics step. A
:class:`rerun.RecordingStream` object is used (never the global recording), so two runs in one
process never mix.

Reading a recording back as plain arrays: :func:`load_recording` (or Rerun's
``rr.chunk.RrdReader(path).stream()``, one pyarrow record batch per chunk); ``record.h5``
holds the same arrays.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import sys
import uuid
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from teleop_sim.apps.recording_scene import TIMELINE, WORLD, log_scene, safe_part, time_column
from teleop_sim.core.errors import TeleopSimError
from teleop_sim.engine.events import (  # noqa: F401  (re-exported: the recording's events live in events.py)
    CONTACT_HYSTERESIS,
    CONTACT_MIN_FORCE,
    CONTACT_REL_THRESHOLD,
    CONTACT_RELEASE_S,
    MAX_CONTACT_EVENTS,
    collect_events,
    contact_events,
)

APP_ID = "teleop-sim"
RECORDING_FILE = "recording.rrd"
DEFAULT_PORT = 9876
DEFAULT_URL = f"rerun+http://127.0.0.1:{DEFAULT_PORT}/proxy"
MODES = ("save", "spawn", "connect")
EVENTS = "events"
INFO = "info"
CONNECT_TIMEOUT_S = 2.0  # reachability probe of a viewer; a local one answers in < 1 ms
FLUSH_TIMEOUT_S = 60.0  # a 40 s run is ~21 MB; a local viewer ingests it in well under this

GROUPS = ("positions", "velocities", "forces", "torques", "channel", "controller", "other")
_GROUP_TITLES = {"positions": "Positions (m, rad)", "velocities": "Velocities, accelerations",
                 "forces": "Forces (N, N·m)", "torques": "Torques τ (N·m, N)",
                 "channel": "Channel: delays (s), losses, ages (s)",
                 "controller": "Controller traces", "other": "Other signals"}
_SIDE_RGB = {"master": (40, 110, 220), "slave": (230, 120, 30), "channel": (120, 120, 120),
             "operator": (40, 170, 80), "env": (150, 90, 200)}


class RecordingError(TeleopSimError):
    """A recording could not be made: no viewer to spawn or reach, bad URL, Rerun disabled."""


# ---------------------------------------------------------------------------------------------
# names, groups, time
def entity_path(name: str) -> str:
    """Entity path of a named signal: ``slave.received.q`` → ``/slave/received/q``."""
    return "/" + "/".join(safe_part(p) for p in name.split("."))


def signal_group(name: str) -> str:
    """Which plot of the default blueprint a signal goes to (one of :data:`GROUPS`)."""
    parts = name.split(".")
    last = parts[-1]
    if parts[0] == "channel":
        return "channel"
    if "ctrl" in parts[1:-1]:
        return "controller"
    if last in ("q", "x") or last.startswith(("q_", "x_")):
        return "positions"
    if last in ("qd", "xd", "qdd", "xdd") or last.startswith(("qd_", "xd_")):
        return "velocities"
    if last.startswith("tau"):
        return "torques"
    if last.startswith("f") or last in ("muscle", "hand_force", "external_force"):
        return "forces"
    return "other"


def series_signals(arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The logged time series: every numeric array with one row per tick, as float (N, k)."""
    t = arrays["t"]
    n = len(t)
    out: dict[str, np.ndarray] = {}
    for name, arr in arrays.items():
        if name == "t":
            continue
        a = np.asarray(arr)
        if a.ndim == 0 or a.shape[0] != n or a.dtype.kind not in "biuf":
            continue
        a = np.ascontiguousarray(a.reshape(n, -1), dtype=float)
        if a.shape[1] == 0:
            continue
        out[name] = a
    return out


def _component_names(name: str, k: int, joints: dict[str, list[str]]) -> list[str]:
    parts = name.split(".")
    last = parts[-1]
    side = parts[0]
    if side in joints and last in ("q", "qd", "qdd", "tau", "f_joint") and len(joints[side]) == k:
        return [f"{name} {j}" for j in joints[side]]
    if k in (2, 3) and (last in ("x", "xd", "f", "hand_force", "external_force")
                        or last.startswith("f")):
        return [f"{name} {c}" for c in "xyz"[:k]]
    if k == 1:
        return [name]
    return [f"{name}[{i}]" for i in range(k)]


def _colors(name: str, k: int) -> list[tuple[int, int, int]]:
    base = np.array(_SIDE_RGB.get(name.split(".")[0], (90, 90, 90)), dtype=float)
    if ".received." in name:
        base = 0.55 * base + 0.45 * 255.0  # paler: the same signal, delayed
    shades = np.linspace(1.0, 0.55, k) if k > 1 else np.ones(1)
    return [tuple(int(c) for c in np.clip(base * s, 0, 255)) for s in shades]


def _joint_names(result: Any) -> dict[str, list[str]]:
    world = getattr(result, "world", None)
    out = {}
    for side in ("master", "slave"):
        info = getattr(world, f"{side}_info", None)
        joints = getattr(info, "joints", None)
        if joints:
            out[side] = list(joints)
    return out


def _event_text(e: dict) -> str:
    detail = e.get("detail")
    return f"{e.get('event', '')}: {detail}" if detail not in (None, "") else str(e["event"])


# ---------------------------------------------------------------------------------------------
# logging
SEND_ROWS = 1 << 16
"""Ticks per ``send_columns`` call: a long run is sent in chunks of this many rows, each read
from the record (memory stays one chunk's worth, the recording keeps every tick)."""


def series_shapes(arrays: Any) -> dict[str, tuple[int, ...]]:
    """Per-row shape of every logged time series (as :func:`series_signals` selects them),
    read from the record's metadata without loading the arrays when the record is on disk."""
    shape_of = getattr(arrays, "shape", None)
    n = shape_of("t")[0] if callable(shape_of) else len(arrays["t"])
    out: dict[str, tuple[int, ...]] = {}
    for name in arrays:
        if name == "t":
            continue
        if callable(shape_of):
            shape = shape_of(name)
        else:
            a = np.asarray(arrays[name])
            if a.dtype.kind not in "biuf":
                continue
            shape = a.shape
        if len(shape) == 0 or shape[0] != n or int(np.prod(shape[1:], dtype=int)) == 0:
            continue
        out[name] = tuple(shape[1:])
    return out


def _rows(arrays: Any, name: str, a0: int, a1: int) -> np.ndarray:
    source = arrays.dataset(name) if hasattr(arrays, "dataset") else arrays[name]
    return np.asarray(source[a0:a1])


def log_series(rec: rr.RecordingStream, result: Any) -> dict[str, str]:
    """Every signal at full rate, ``send_columns`` per chunk of :data:`SEND_ROWS` ticks;
    returns {signal name: entity path}."""
    arrays = result.arrays
    t = np.asarray(arrays["t"])
    n = len(t)
    joints = _joint_names(result)
    logged = {}
    blocks = [(a0, min(n, a0 + SEND_ROWS)) for a0 in range(0, n, SEND_ROWS)] or [(0, 0)]
    times = [time_column(t[a0:a1]) for a0, a1 in blocks]
    for name, shape in series_shapes(arrays).items():
        path = entity_path(name)
        k = int(np.prod(shape, dtype=int)) if shape else 1
        rec.log(path, rr.SeriesLines(names=_component_names(name, k, joints),
                                     colors=_colors(name, k)), static=True)
        for (a0, a1), idx in zip(blocks, times, strict=True):
            a = np.ascontiguousarray(_rows(arrays, name, a0, a1).reshape(a1 - a0, k),
                                     dtype=float)
            rec.send_columns(path, indexes=[idx], columns=rr.Scalars.columns(scalars=a),
                             strict=True)
        logged[name] = path
    return logged


def log_events(rec: rr.RecordingStream, events: list[dict]) -> None:
    if not events:
        return
    rec.send_columns(f"/{EVENTS}", indexes=[time_column([e["t"] for e in events])],
                     columns=rr.TextLog.columns(text=[_event_text(e) for e in events],
                                                level=[e["level"] for e in events]),
                     strict=True)


def run_document(result: Any, force_scale: float | None) -> str:
    """Markdown of the run: scenario, status, metrics, expectations and the scenario TOML."""
    sc = result.scenario
    meta = getattr(sc, "scenario", None)
    lines = [f"# {result.name}", ""]
    for label, value in (("description", getattr(meta, "description", "")),
                         ("source", getattr(meta, "source", ""))):
        if value:
            lines.append(f"- {label}: {value}")
    status = ("diverged: " + result.diverged_reason) if result.diverged else (
        "completed" if result.completed else "stopped")
    lines += [f"- status: {status}", f"- simulated: {result.sim_time_s:g} s, "
              f"wall: {result.wall_time_s:.3g} s"]
    if force_scale is not None:
        lines.append(f"- 3D force arrows: 1 N = {force_scale:g} m "
                     "(green: operator on master, red: slave tip on environment)")
    lines += ["", "## Metrics", "", "| metric | value |", "|---|---|"]
    lines += [f"| {k} | {_fmt(v)} |" for k, v in result.metrics.items()]
    if result.expectations:
        lines += ["", "## Expectations", "", "| quantity | value | passed |", "|---|---|---|"]
        for e in result.expectations:
            passed = "yes" if e.get("passed") else (
                "known deviation" if e.get("known_deviation") else "NO")
            lines.append(f"| {e.get('quantity')} | {_fmt(e.get('value'))} | {passed} |")
    raw = getattr(sc, "raw", None)
    if raw:
        from teleop_sim.core.scenario import dump_toml

        lines += ["", "## Scenario", "", "```toml", dump_toml(raw).rstrip(), "```"]
    return "\n".join(lines) + "\n"


def _fmt(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.6g}"
    return str(v)


def log_info(rec: rr.RecordingStream, result: Any, signals: dict[str, str],
             force_scale: float | None) -> None:
    """Static run document, the signal → entity table, and recording properties."""
    rec.send_recording_name(result.name)
    rec.log(f"/{INFO}/run", rr.TextDocument(run_document(result, force_scale),
                                            media_type=rr.MediaType.MARKDOWN), static=True)
    all_shapes = series_shapes(result.arrays)
    shapes = {name: list(all_shapes[name]) for name in signals}
    table = {name: {"entity": path, "shape": shapes[name]} for name, path in signals.items()}
    rec.log(f"/{INFO}/signals", rr.TextDocument(json.dumps(table, indent=1)), static=True)
    meta = getattr(result.scenario, "scenario", None)
    rec.send_property("run", rr.AnyValues(
        scenario=result.name, description=getattr(meta, "description", "") or "",
        source=getattr(meta, "source", "") or "",
        status="diverged" if result.diverged else ("completed" if result.completed else "stopped"),
        sim_time_s=float(result.sim_time_s)))
    metrics = {k: float(v) for k, v in result.metrics.items()
               if isinstance(v, (int, float, np.integer, np.floating))}
    if metrics:
        rec.send_property("metrics", rr.AnyValues(**metrics))


def build_blueprint(signals: list[str], *, has_scene: bool = True) -> rrb.Blueprint:
    """3D view (scene, and a tab with tip trails) beside grouped plots; events and info below."""
    groups: dict[str, list[str]] = {g: [] for g in GROUPS}
    for name in signals:
        groups[signal_group(name)].append(entity_path(name))
    plots = {g: rrb.TimeSeriesView(name=_GROUP_TITLES[g], origin="/",
                                   contents=[f"+ {p}" for p in paths])
             for g, paths in groups.items() if paths}
    right: list[Any] = []
    motion = [plots[g] for g in ("positions", "velocities") if g in plots]
    if motion:
        right.append(rrb.Tabs(*motion) if len(motion) > 1 else motion[0])
    right += [plots[g] for g in ("forces", "torques") if g in plots]
    rest = [plots[g] for g in ("channel", "controller", "other") if g in plots]
    if rest:
        right.append(rrb.Tabs(*rest) if len(rest) > 1 else rest[0])
    scene = rrb.Tabs(
        rrb.Spatial3DView(name="Scene", origin=f"/{WORLD}"),
        rrb.Spatial3DView(
            name="Tip trails", origin=f"/{WORLD}",
            contents=[f"+ /{WORLD}/bodies/**", f"+ /{WORLD}/tips/**"],
            time_ranges=rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                             end=rrb.TimeRangeBoundary.cursor_relative())),
    )
    bottom = rrb.Horizontal(rrb.TextLogView(name="Events", origin=f"/{EVENTS}"),
                            rrb.TextDocumentView(name="Run", origin=f"/{INFO}/run"))
    top_items: list[Any] = [scene] if has_scene else []
    top_items.append(rrb.Vertical(*right) if right else rrb.TextDocumentView(origin=f"/{INFO}"))
    top = rrb.Horizontal(*top_items)
    return rrb.Blueprint(rrb.Vertical(top, bottom, row_shares=[4, 1]), collapse_panels=False)


def log_result(rec: rr.RecordingStream, result: Any) -> dict[str, Any]:
    """Log everything of ``result`` into ``rec``; returns what was logged (entity paths)."""
    signals = log_series(rec, result)
    scene = log_scene(rec, result)
    events = collect_events(result)
    log_events(rec, events)
    log_info(rec, result, signals, scene["force_scale"])
    return {"signals": signals, "scene": scene["paths"], "events": events,
            "force_scale": scene["force_scale"]}


# ---------------------------------------------------------------------------------------------
# sinks
def record_result(result: Any, out_dir: str | Path, *, mode: str = "save",
                  url: str | None = None) -> Path | None:
    """Record ``result`` to Rerun; returns ``out_dir/recording.rrd`` for ``save``, else None.

    ``mode``: ``save`` writes the file; ``spawn`` starts a viewer (the ``rerun`` on PATH, else
    the one inside the rerun-sdk wheel) and streams to it; ``connect`` streams to a running
    viewer at ``url`` (default ``rerun+http://127.0.0.1:9876/proxy``; ``host:port`` is
    accepted). Raises :class:`RecordingError` when no viewer can be started or reached; the
    run's other outputs are unaffected.
    """
    if mode not in MODES:
        raise RecordingError(f"rerun mode '{mode}' is unknown; expected one of {', '.join(MODES)}")
    signals = list(series_shapes(result.arrays))
    has_scene = getattr(result, "world", None) is not None and bool(getattr(result, "geometry",
                                                                            None))
    blueprint = build_blueprint(signals, has_scene=has_scene)
    rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4())
    if not rec.is_enabled():
        raise RecordingError("Rerun logging is disabled in this environment (RERUN=off); "
                             "unset RERUN or use --rerun off")
    path = None
    if mode == "save":
        path = Path(out_dir) / RECORDING_FILE
        path.parent.mkdir(parents=True, exist_ok=True)
        rec.save(path, default_blueprint=blueprint)
    elif mode == "connect":
        target = normalize_url(url)
        host, port = _host_port(target)
        if not port_open(host, port):
            raise RecordingError(f"no Rerun viewer is reachable at {target} (nothing listens on "
                                 f"{host}:{port}); start one with `rerun` or use --rerun save")
        rec.connect_grpc(target, default_blueprint=blueprint)
    else:
        target = spawn_viewer(rec)
        rec.connect_grpc(target, default_blueprint=blueprint)
    try:
        log_result(rec, result)
        rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
    except RuntimeError as exc:  # the gRPC sink reports a lost viewer this way
        raise RecordingError(f"streaming the recording failed: {exc}") from exc
    finally:
        rec.disconnect()
    return path


def normalize_url(url: str | None) -> str:
    """A viewer gRPC URL ``rerun+http://host:port/proxy`` from a URL or ``host:port``."""
    if not url:
        return DEFAULT_URL
    text = url.strip()
    if "://" not in text:
        text = "rerun+http://" + text
    parts = urlsplit(text)
    scheme = parts.scheme
    if scheme in ("http", "https"):
        scheme = "rerun+" + scheme
    if scheme not in ("rerun", "rerun+http", "rerun+https"):
        raise RecordingError(f"viewer URL '{url}' has scheme '{parts.scheme}'; expected "
                             "rerun+http://HOST:PORT/proxy (or rerun://, rerun+https://)")
    path = parts.path or "/proxy"
    if path.rstrip("/") != "/proxy":
        raise RecordingError(f"viewer URL '{url}' has path '{parts.path}'; expected /proxy")
    try:
        port = parts.port or DEFAULT_PORT
    except ValueError as exc:
        raise RecordingError(f"viewer URL '{url}' has a bad port: {exc}") from None
    if not parts.hostname:
        raise RecordingError(f"viewer URL '{url}' has no host; expected e.g. {DEFAULT_URL}")
    host = f"[{parts.hostname}]" if ":" in parts.hostname else parts.hostname
    return f"{scheme}://{host}:{port}/proxy"


def _host_port(url: str) -> tuple[str, int]:
    parts = urlsplit(url)
    return parts.hostname or "127.0.0.1", parts.port or DEFAULT_PORT


def port_open(host: str, port: int, timeout: float = CONNECT_TIMEOUT_S) -> bool:
    """True if a TCP connection to ``host:port`` succeeds within ``timeout`` seconds."""
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


def rerun_cli_binary() -> Path:
    """The ``rerun`` executable shipped inside the rerun-sdk wheel (package ``rerun_cli``)."""
    try:
        import rerun_cli
    except ImportError as exc:
        raise RecordingError("the rerun_cli package (part of rerun-sdk) is not installed") from exc
    exe = Path(rerun_cli.__file__).parent / ("rerun.exe" if sys.platform == "win32" else "rerun")
    if not exe.is_file():
        raise RecordingError(f"the rerun-sdk wheel has no viewer binary at {exe}")
    return exe


def find_viewer() -> str | None:
    """The viewer to spawn: ``rerun`` on PATH, else the wheel's binary; None if neither."""
    found = shutil.which("rerun")
    if found:
        return found
    try:
        return str(rerun_cli_binary())
    except RecordingError:
        return None


def has_display() -> bool:
    """Whether a native window can open (Linux/BSD need X11 or Wayland; others always can)."""
    if sys.platform in ("win32", "darwin"):
        return True
    return any(os.environ.get(v) for v in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET"))


def spawn_viewer(rec: rr.RecordingStream, port: int | None = None) -> str:
    """Start (or reuse) a local viewer listening on ``port``; returns its gRPC URL.

    ``rec`` is only used for Rerun's "is logging enabled" check (it refuses to spawn for a
    disabled recording); the caller connects it afterwards.
    """
    port = DEFAULT_PORT if port is None else port
    url = f"rerun+http://127.0.0.1:{port}/proxy"
    if port_open("127.0.0.1", port):
        return url  # a viewer already runs there (rerun's spawn would reuse it as well)
    if not has_display():
        raise RecordingError("cannot spawn the Rerun viewer: no display (DISPLAY / "
                             "WAYLAND_DISPLAY are unset); use --rerun save and open the file "
                             "where a display is available, or --rerun connect URL")
    exe = find_viewer()
    if exe is None:
        raise RecordingError("cannot spawn the Rerun viewer: no `rerun` executable on PATH and "
                             "none in the rerun-sdk wheel; install rerun-sdk or use --rerun save")
    try:
        rr.spawn(port=port, connect=False, executable_path=exe, hide_welcome_screen=True,
                 recording=rec)
    except RuntimeError as exc:
        raise RecordingError(f"cannot spawn the Rerun viewer ({exe}): {exc}") from exc
    if not port_open("127.0.0.1", port):
        raise RecordingError(f"the Rerun viewer ({exe}) started but does not listen on port "
                             f"{port} (see its messages above); use --rerun save instead")
    return url


# ---------------------------------------------------------------------------------------------
# readback
def load_recording(path: str | Path) -> dict[str, np.ndarray]:
    """Read a ``recording.rrd`` back into named arrays, like ``record.h5``.

    Returns ``{"t": (N,) s, "<signal>": (N,) or (N, k) ...}`` for every time series listed in
    ``/info/signals``; ``t`` is ``sim_time`` in seconds (ns / 1e9). Uses only Rerun's reader.
    """
    import pyarrow as pa

    table: dict[str, Any] = {}
    series: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for chunk in rr.chunk.RrdReader(path).stream():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if chunk.entity_path == f"/{INFO}/signals" and "TextDocument:text" in names:
            table = json.loads(batch.column("TextDocument:text")[0][0].as_py())
        if "Scalars:scalars" not in names or TIMELINE not in names:
            continue
        times = batch.column(TIMELINE).cast(pa.int64()).to_numpy()
        col = batch.column("Scalars:scalars")
        values = col.flatten().to_numpy(zero_copy_only=False).reshape(len(col), -1)
        series.setdefault(chunk.entity_path, []).append((times, values))
    out: dict[str, np.ndarray] = {}
    t_ns: np.ndarray | None = None
    for name, entry in table.items():
        parts = series.get(entry["entity"])
        if not parts:
            continue
        times = np.concatenate([p[0] for p in parts])
        values = np.concatenate([p[1] for p in parts])
        order = np.argsort(times, kind="stable")
        shape = tuple(entry["shape"])
        out[name] = values[order].reshape((len(order), *shape))
        if t_ns is None:
            t_ns = times[order]
    if t_ns is not None:
        out = {"t": t_ns / 1e9, **out}
    return out


def recording_size_mb(path: str | Path) -> float:
    """File size in MB (1e6 bytes)."""
    return os.path.getsize(path) / 1e6


__all__ = [
    "APP_ID", "DEFAULT_URL", "MODES", "RECORDING_FILE", "TIMELINE", "RecordingError",
    "build_blueprint", "collect_events", "contact_events", "entity_path", "find_viewer",
    "load_recording", "log_result", "normalize_url", "record_result", "rerun_cli_binary",
    "series_shapes", "series_signals", "signal_group", "spawn_viewer", "time_column",
]

