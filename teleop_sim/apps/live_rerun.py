"""Rerun while a live session runs: each record chunk is streamed as it is recorded.

``teleop-sim live --rerun spawn|connect``: :class:`RerunStream` connects a recording to a
viewer (spawned, or running at ``--rerun-url``) before the session starts, and
:meth:`RerunStream.wrap` puts it in front of the record's sink, so that every chunk
(:data:`teleop_sim.apps.live.LIVE_CHUNK_TICKS` ticks, 0.5 s at 1 kHz) is written to
``record.h5`` and sent to the viewer with one ``send_columns`` per signal — the same entities,
names and colours as a finished run's recording (:mod:`teleop_sim.apps.recording`). At the end
:meth:`RerunStream.finish` adds what needs the whole run: the 3D scene, the events, the run
document and the blueprint. ``--rerun save`` writes the same file ``run`` writes, at the end.
"""

from __future__ import annotations

import uuid
from typing import Any

import numpy as np
import rerun as rr

from teleop_sim.apps import recording as rec_mod


class RerunStream:
    """A Rerun recording streamed to a viewer chunk by chunk (see the module doc)."""

    def __init__(self, system: Any, *, mode: str, url: str | None = None) -> None:
        self.system = system
        rec = rr.RecordingStream(rec_mod.APP_ID, recording_id=uuid.uuid4())
        if not rec.is_enabled():
            raise rec_mod.RecordingError("Rerun logging is disabled in this environment "
                                         "(RERUN=off); unset RERUN or use --rerun off")
        if mode == "connect":
            target = rec_mod.normalize_url(url)
            host, port = rec_mod._host_port(target)
            if not rec_mod.port_open(host, port):
                raise rec_mod.RecordingError(
                    f"no Rerun viewer is reachable at {target} (nothing listens on "
                    f"{host}:{port}); start one with `rerun` or use --rerun save")
        else:
            target = rec_mod.spawn_viewer(rec)
        rec.connect_grpc(target)
        rec.send_recording_name(system.scenario.name)
        self.rec = rec
        self.logged: dict[str, str] = {}
        self.chunks = 0
        joints = {side: list(getattr(system.world, f"{side}_info").joints)
                  for side in ("master", "slave")}
        self._joints = joints

    def wrap(self, sink: Any) -> _Tee:
        """A sink that writes to ``sink`` and streams each chunk."""
        return _Tee(sink, self)

    def send(self, signals: dict[str, np.ndarray]) -> None:
        """One chunk's time series (``send_columns`` per signal)."""
        rec = self.rec
        series = rec_mod.series_signals(signals)
        idx = rec_mod.time_column(signals["t"])
        for name, a in series.items():
            path = self.logged.get(name)
            if path is None:
                path = self.logged[name] = rec_mod.entity_path(name)
                k = a.shape[1]
                rec.log(path, rr.SeriesLines(names=rec_mod._component_names(name, k,
                                                                            self._joints),
                                             colors=rec_mod._colors(name, k)), static=True)
            rec.send_columns(path, indexes=[idx], columns=rr.Scalars.columns(scalars=a),
                             strict=True)
        self.chunks += 1

    def finish(self, result: Any) -> str | None:
        """Scene, events, run document and blueprint; flush and disconnect. Returns an error
        message if the viewer went away (the session's files are written regardless)."""
        from teleop_sim.apps.recording_scene import log_scene

        rec = self.rec
        try:
            scene = log_scene(rec, result)
            rec_mod.log_events(rec, rec_mod.collect_events(result))
            rec_mod.log_info(rec, result, self.logged, scene["force_scale"])
            rr.send_blueprint(rec_mod.build_blueprint(list(self.logged)), recording=rec)
            rec.flush(timeout_sec=rec_mod.FLUSH_TIMEOUT_S)
        except RuntimeError as exc:
            return f"streaming the recording failed: {exc}"
        finally:
            rec.disconnect()
        return None


class _Tee:
    """The record's sink, streaming each appended chunk to Rerun too."""

    def __init__(self, sink: Any, stream: RerunStream) -> None:
        self.sink = sink
        self.stream = stream

    def append(self, signals: dict[str, np.ndarray], geometry: dict[str, np.ndarray]) -> None:
        self.sink.append(signals, geometry)
        try:
            self.stream.send(signals)
        except RuntimeError:
            pass  # a lost viewer is reported by finish(); the record goes on

    def __getattr__(self, name: str) -> Any:
        return getattr(self.sink, name)  # truncate, close, arrays, geometry, abort
