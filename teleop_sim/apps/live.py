"""Live mode: the run's own loop, paced to the wall clock, with a device at the master.

``teleop-sim live`` (:mod:`teleop_sim.apps.commands.live`) builds the scenario's
:class:`~teleop_sim.engine.system.System` and steps its :class:`~teleop_sim.engine.run.Run`
one tick at a time, each tick held until its deadline by a
:class:`~teleop_sim.engine.pacing.Pacer`. Nothing else differs from ``teleop-sim run``: the
physics, the controllers and the channel run on the simulation clock t_k = k·Δt, so with the
scenario's own operator (``--device scenario``) the record equals ``run``'s bit for bit
(tested). With a device the operator's muscle force τ_op of tick k comes from the device
instead of the scenario's profiles and task (the engine's operator-source hook,
:mod:`teleop_sim.engine.run` step 6): a handle device through the virtual coupling
(:class:`CouplingSource`, :mod:`teleop_sim.core.devices.coupling`), the viewer's mouse
through its perturbation (:mod:`teleop_sim.apps.live_viewer`).

A session becomes a scenario (:func:`session_files`): the recorded muscle force is written as a
CSV force profile, ``operator_force.csv``, and ``scenario.toml`` is the session's scenario with
that profile as its operator, so ``teleop-sim run OUT/<name>/scenario.toml`` replays the
session bit for bit, and ``--set controller...`` replays the same person against another
controller.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from teleop_sim.core.devices.base import Device
from teleop_sim.core.devices.coupling import VirtualCoupling
from teleop_sim.engine.pacing import Pacer

PROFILE_FILE = "operator_force.csv"
LIVE_CHUNK_TICKS = 512
"""Record chunk of a live run (ticks): a chunk is cut into signals and written when full, which
costs a few ms; a small chunk spreads that cost (and streams to Rerun every 0.5 s at 1 kHz)."""
VIEWER_HZ = 60.0


def device_scenario(scenario: Any) -> Any:
    """The scenario a device session runs: the operator's force profiles and task removed (the
    device's force is the muscle force), its ``[expect]`` claims too (they are about the
    scripted operator); the hand impedance and everything else kept."""
    from teleop_sim.core.scenario import scenario_from_dict

    raw = copy.deepcopy(scenario.raw)
    op = raw.setdefault("operator", {})
    op.pop("task", None)
    op["force"] = []
    raw.pop("expect", None)
    return scenario_from_dict(raw, file=str(scenario.path or "<scenario>"), path=scenario.path)


class CouplingSource:
    """The operator force of a handle device: each tick read the handle, compute the coupling
    force F_m on the master's hand, send the device its feedback, return τ_op.

    Task space: τ_op = F_m (x, y). Joint space: τ_op = Jᵀ (F_m, 0) at the tick's q.
    """

    def __init__(self, system: Any, device: Device, coupling: VirtualCoupling) -> None:
        world = system.world
        mv = world.master
        d = world.data
        self.device = device
        self.coupling = coupling
        self.view = mv
        self._tip = d.site_xpos[mv.tip_site]  # live view (world)
        self._base = mv.base[:2].copy()
        self._xd = d.sensordata[mv.vel_adr:mv.vel_adr + 2]  # live view of the tip velocity
        self._x = np.zeros(2)
        self._f3 = np.zeros(3)
        self.joint = system.scenario.operator.space == "joint"
        self.dim = mv.n if self.joint else 2
        self.handle = None

    def anchor(self) -> None:
        """Map the handle's first reading onto the master's initial tip (unless ``offset``)."""
        self.handle = self.device.read()
        np.subtract(self._tip[:2], self._base, out=self._x)
        self.coupling.anchor(self.handle, self._x)

    def __call__(self, k: int, t: float) -> np.ndarray:
        handle = self.handle = self.device.read()
        np.subtract(self._tip[:2], self._base, out=self._x)
        f = self.coupling.force(handle, self._x, self._xd)
        self.device.command(self.coupling.feedback, t_sim=t, saturated=self.coupling.saturated)
        if not self.joint:
            return f
        self._f3[0], self._f3[1] = f[0], f[1]
        return self.view.generalized(self._f3)


@dataclass
class LiveControls:
    """What a viewer (or a test) asks the loop between ticks; consumed by :func:`run_live`."""

    paused: bool = False
    quit: bool = False
    reset: bool = False
    delay_changes: list[tuple[str, float]] = field(default_factory=list)  # (line, delay s)


@dataclass
class LiveOutcome:
    """What a live session produced: the evaluated Result, the pacing figures, events."""

    result: Any
    timing: dict[str, float]
    delay_changes: list[dict]  # the session's events: delay changes, pauses, a reset
    ended_by: str  # "duration", "interrupt", "window", "diverged"


def run_live(system: Any, *, n_ticks: float, make_sink: Callable[[], Any], stop: Any = None,
             source: Callable | None = None, speed: float = 1.0,
             viewer: Any = None, controls: LiveControls | None = None) -> LiveOutcome:
    """Step ``system`` to ``n_ticks`` (inf: until a stop), a closed window or a divergence,
    each tick paced to its wall-clock deadline.

    ``make_sink()`` gives the record's sink (again after a reset, the previous one aborted).
    ``source``: the operator-source hook (None: the scenario's own operator); one with an
    ``anchor()`` is anchored after the Run's reset. ``viewer``: an object with
    ``sync(run, pacer)`` (called at ~60 Hz of wall time, never per tick), ``running()``,
    ``poll(controls)``; None: headless.
    """
    from teleop_sim.engine.evaluate import evaluated

    controls = controls or LiveControls()
    changes: list[dict] = []
    sink = make_sink()
    run = _start(system, sink, stop, source)
    pacer = Pacer(system.dt, speed=speed)
    ended_by = "duration"
    sync_every = 1.0 / VIEWER_HZ
    clock = pacer.clock
    if viewer is not None:  # the first frame (slow) and the keys pressed before the start
        viewer.sync(run, pacer)
        viewer.poll(controls)
        _apply_changes(system, run, controls, changes, viewer)
    pacer.start()
    next_sync = clock() + sync_every
    while run.k < n_ticks:
        if viewer is not None:
            now = clock()
            if now >= next_sync:
                next_sync = now + sync_every
                viewer.sync(run, pacer)
                if not viewer.running():
                    ended_by = "window"
                    break
                viewer.poll(controls)
                if controls.paused:
                    _hold(viewer, run, pacer, controls, changes, system.dt)
                if controls.quit or not viewer.running():
                    ended_by = "window"
                    break
                if controls.reset:
                    controls.reset = False
                    controls.delay_changes.clear()
                    dropped = run.k
                    changes.clear()
                    changes.append({"t": 0.0, "event": "reset", "level": "INFO",
                                    "detail": f"the session restarted from the initial state "
                                              f"after {dropped} ticks (dropped)"})
                    getattr(sink, "abort", lambda: None)()
                    sink = make_sink()
                    run = _start(system, sink, stop, source)
                    if hasattr(viewer, "delays"):
                        viewer.delays = {"forward": float(system.T1),
                                         "backward": float(system.T2)}
                    pacer.resume(0)
                    continue
                _apply_changes(system, run, controls, changes, viewer)
        pacer.wait(run.k)
        if not run.step() or run.diverged:
            ended_by = "diverged"
            break
        if run.interrupted:
            ended_by = "interrupt"
            break
    if viewer is not None and viewer.running():
        viewer.sync(run, pacer)
    result = evaluated(run.finish())
    if changes:  # delay changes, pauses, a reset join the run's events (metrics.json, Rerun)
        result.events = sorted(result.events + [{k: c[k] for k in ("t", "event", "detail",
                                                                   "level")} for c in changes],
                               key=lambda e: e["t"])
    return LiveOutcome(result=result, timing=pacer.timing(), delay_changes=changes,
                       ended_by=ended_by)


def _start(system: Any, sink: Any, stop: Any, source: Callable | None) -> Any:
    run = system.start(sink, stop, operator_source=source)
    if source is not None and hasattr(source, "anchor"):
        source.anchor()  # after the Run's reset: the handle maps onto the initial tip
    return run


def _hold(viewer, run, pacer, controls, changes: list[dict], dt: float) -> None:
    """Paused: keep the window alive at display rate; on resume re-anchor the deadlines (the
    paused wall time is neither lateness nor simulated time). A ``pause`` event says when and
    for how long."""
    import time

    wall0 = time.monotonic()
    while controls.paused and not controls.quit and not controls.reset and viewer.running():
        time.sleep(1.0 / VIEWER_HZ)
        viewer.sync(run, pacer)
        viewer.poll(controls)
    changes.append({"t": run.k * dt, "event": "pause", "level": "INFO",
                    "detail": f"paused at t = {run.k * dt:.3f} s for "
                              f"{time.monotonic() - wall0:.2f} s of wall time"})
    pacer.resume(run.k)


def _apply_changes(system, run, controls: LiveControls, changes: list[dict],
                   viewer: Any = None) -> None:
    """Delay changes asked for: from tick run.k on (recorded as events)."""
    while controls.delay_changes:
        line, delay = controls.delay_changes.pop(0)
        link = system.forward if line == "forward" else system.backward
        if not hasattr(link, "set_delay") or getattr(link, "timing", "packet") != "packet":
            note = (f"the {line} line cannot change its delay while running (a 0 s "
                    "same-sample link or theory timing; give it a delay > 0 under packet "
                    "timing)")
            if viewer is not None and hasattr(viewer, "messages"):
                viewer.messages.append(note)
            continue
        link.set_delay(delay)
        changes.append({"t": run.k * system.dt, "event": "delay_change",
                        "detail": f"{line} delay {delay * 1e3:.0f} ms from t = "
                                  f"{run.k * system.dt:.3f} s", "level": "INFO",
                        "line": line, "delay": delay, "tick": run.k})


# --------------------------------------------------------------------------------------------
# the session as a scenario
def write_profile(arrays: Any, path: Path) -> int:
    """``operator.muscle`` of a record as a CSV force profile (t, τ_0, …); returns the rows.

    Values are written with ``repr`` (17 significant digits), so they read back exactly, and
    the profile's times are the record's t_k = k·Δt: a ``csv`` profile evaluated at t_k gives
    back exactly the recorded value (np.interp at a knot returns the knot's value).
    """
    t_ds = arrays.dataset("t") if hasattr(arrays, "dataset") else arrays["t"]
    m_ds = arrays.dataset("operator.muscle") if hasattr(arrays, "dataset") else \
        arrays["operator.muscle"]
    n = int(t_ds.shape[0])
    step = 65536
    with open(path, "w", encoding="utf-8") as fh:
        dim = int(np.prod(m_ds.shape[1:])) if len(m_ds.shape) > 1 else 1
        fh.write("t," + ",".join(f"f{i}" for i in range(dim)) + "\n")
        for a0 in range(0, n, step):
            t = np.asarray(t_ds[a0:a0 + step], dtype=float)
            m = np.asarray(m_ds[a0:a0 + step], dtype=float).reshape(len(t), dim)
            fh.write("".join(
                repr(float(ti)) + "," + ",".join(repr(float(v)) for v in row) + "\n"
                for ti, row in zip(t, m, strict=True)))
    return n


def delay_traces(scenario: Any, changes: list[dict], dt: float) -> dict[str, list]:
    """Rows (send time s, delay s) of a ``trace`` line per line whose delay was changed while
    running: the line's own constant delay from 0, then each change from its tick (held
    between rows: ``interpolation = "previous"``). Only constant lines can be replayed so."""
    out: dict[str, list] = {}
    for line in ("forward", "backward"):
        mine = [c for c in changes if c.get("line") == line]
        if not mine:
            continue
        cfg = getattr(scenario.channel, line)
        if getattr(cfg, "kind", None) != "constant":
            continue
        rows = [[0.0, float(cfg.delay)]]
        for c in mine:
            t = c["tick"] * dt
            if rows and rows[-1][0] == t:
                rows[-1][1] = float(c["delay"])
            else:
                rows.append([t, float(c["delay"])])
        out[line] = rows
    return out


def replay_raw(scenario: Any, *, ticks: int, dt: float, with_profile: bool,
               traces: dict[str, list] | None = None) -> dict:
    """The raw scenario (TOML dict) that replays a session of ``ticks`` ticks.

    ``with_profile``: the operator is the recorded muscle force (``operator_force.csv``) and
    the name gets ``_replay`` (so a replay does not overwrite the session's folder).
    ``traces``: lines whose delay was changed while running become ``trace`` lines reading
    ``<line>_delay.csv`` (:func:`delay_traces`).
    """
    raw = copy.deepcopy(scenario.raw)
    meta = raw.setdefault("scenario", {})
    meta["duration"] = ticks * dt
    if traces:
        meta["name"] = f"{scenario.name}_replay"
        channel = raw.setdefault("channel", {})
        for line in traces:
            loss = (channel.get(line) or {}).get("loss")
            channel[line] = {"kind": "trace", "file": f"{line}_delay.csv",
                             "interpolation": "previous", "beyond": "hold"}
            if loss is not None:
                channel[line]["loss"] = loss
    if with_profile:
        meta["name"] = f"{scenario.name}_replay"
        meta["description"] = (f"replay of a live session of {scenario.name}: the operator's "
                               f"recorded force ({PROFILE_FILE}); " + meta.get("description", ""))
        op = raw.setdefault("operator", {})
        op.pop("task", None)
        op["force"] = [{"kind": "csv", "file": PROFILE_FILE}]
    return raw


def session_files(outcome: LiveOutcome, folder: Path, *, with_profile: bool,
                  device: dict | None = None) -> None:
    """Write the session's replay files into ``folder`` (after ``result.save``): the timing in
    ``metrics.json``, ``operator_force.csv`` (with a device) and the replay ``scenario.toml``.
    ``device``: what the device was (``--device``, its info, packet counts), for ``live``."""
    import json

    from teleop_sim.core.scenario import dump_toml
    from teleop_sim.engine.outputs import write_atomic

    result = outcome.result
    dt = float(result.info["dt"])
    ticks = int(np.asarray(result.arrays["t"]).shape[0]) if "t" in result.arrays else 0
    if with_profile:
        write_profile(result.arrays, folder / PROFILE_FILE)
    traces = delay_traces(result.scenario, outcome.delay_changes, dt)
    for line, rows in traces.items():
        write_atomic(folder / f"{line}_delay.csv", "send_time,delay\n" + "".join(
            f"{t!r},{d!r}\n" for t, d in rows))
    raw = replay_raw(result.scenario, ticks=ticks, dt=dt, with_profile=with_profile,
                     traces=traces)
    write_atomic(folder / "scenario.toml", dump_toml(raw))
    summary = result.summary()
    summary["timing"] = {k: (v if math.isfinite(v) else None) for k, v in outcome.timing.items()}
    summary["live"] = {"ended_by": outcome.ended_by, "replay": "scenario.toml",
                       "delay_changes": [c for c in outcome.delay_changes
                                         if c["event"] == "delay_change"],
                       "device": device or {}}
    write_atomic(folder / "metrics.json", json.dumps(summary, indent=2) + "\n")
