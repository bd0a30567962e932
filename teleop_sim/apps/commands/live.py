"""``teleop-sim live SCENARIO``: the scenario in real time, with a person or a device at the master.

The run's own loop paced to the wall clock (:mod:`teleop_sim.apps.live`), optionally in MuJoCo's
viewer (:mod:`teleop_sim.apps.live_viewer`); the session is written like ``run`` writes a run
(staged, renamed when complete) plus ``timing`` in ``metrics.json`` and, with a device, the
replay files (``operator_force.csv`` and a ``scenario.toml`` that uses it).

Exit codes: 0 the session ended (duration, Ctrl-C, window closed — Ctrl-C is the ordinary way
to end an open-ended session); 1 an expectation failed (``--device scenario`` only: a device
session has no claims); 2 bad input or usage (unknown device, no display without
``--headless``, a device that does not answer, unwritable ``--out``); 3 the simulation
diverged.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from teleop_sim.apps.exit_codes import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_EXPECTATION, EXIT_OK

NAME = "live"
DEVICES = ("scenario", "mouse", "udp://HOST:PORT", "touch", "forcedimension")


def add_parser(sub: Any) -> None:
    p = sub.add_parser(NAME, help="run a scenario in real time with a device or the mouse at "
                                  "the master (MuJoCo viewer, or --headless)")
    p.add_argument("scenario", metavar="SCENARIO", help="a scenario file or shipped name")
    p.add_argument("--device", default="scenario", metavar="DEVICE",
                   help="who drives the master: " + " | ".join(DEVICES) +
                        " (default: scenario, the scenario's own operator)")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="session length in s (default: the scenario's duration; inf: until "
                        "Ctrl-C or the window is closed)")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--rerun", choices=["off", "save", "spawn", "connect"], default="off",
                   help="Rerun: save OUT/<name>/recording.rrd at the end, or stream while "
                        "running to a spawned / running viewer (default: off)")
    p.add_argument("--rerun-url", default=None, help="viewer URL for --rerun connect")
    p.add_argument("--headless", action="store_true", help="no window (devices, tests)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="wall-clock pace: 1 = real time (default), 0.5 = half speed")
    p.add_argument("--device-timeout", type=float, default=10.0, metavar="S",
                   help="wait this long for a udp device's first packet (default 10)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key (repeatable)")
    p.add_argument("--quiet", action="store_true", help="no summary")
    p.add_argument("--json", action="store_true", help="print the session summary as JSON")


def _usage(message: str) -> Exception:
    from teleop_sim.core.errors import TeleopSimError

    return TeleopSimError(message)


def _check_args(args: argparse.Namespace) -> str:
    """The device kind (scenario, mouse, udp, touch, forcedimension); usage errors raised."""
    dev = args.device
    if dev.startswith("udp:"):
        from teleop_sim.core.devices.udp import parse_address

        parse_address(dev)
        kind = "udp"
    elif dev in ("scenario", "mouse", "touch", "forcedimension"):
        kind = dev
    else:
        raise _usage(f"--device: found '{dev}'; expected one of {', '.join(DEVICES)}")
    if args.duration is not None and not (args.duration > 0):
        raise _usage(f"--duration: found {args.duration}; expected a time > 0 (s), or inf")
    if not (math.isfinite(args.speed) and args.speed > 0):
        raise _usage(f"--speed: found {args.speed}; expected a finite factor > 0")
    if not (math.isfinite(args.device_timeout) and args.device_timeout > 0):
        raise _usage(f"--device-timeout: found {args.device_timeout}; expected a time > 0 (s)")
    if kind == "mouse" and args.headless:
        raise _usage("--device mouse drives the master with the viewer's mouse perturbation; "
                     "it needs the window: drop --headless")
    if not args.headless:
        from teleop_sim.apps.recording import has_display

        if not has_display():
            raise _usage("live: no display to open the viewer on (DISPLAY / WAYLAND_DISPLAY "
                         "are unset); run with --headless (no window: --device scenario, "
                         "udp://..., touch, forcedimension), or where a display is available")
    return kind


def _open_device(kind: str, args: argparse.Namespace):
    if kind == "udp":
        from teleop_sim.core.devices.udp import UdpDevice

        device = UdpDevice(args.device, timeout_s=args.device_timeout)
    elif kind == "touch":
        from teleop_sim.core.devices.touch import TouchDevice

        device = TouchDevice()
    else:
        from teleop_sim.core.devices.forcedimension import ForceDimensionDevice

        device = ForceDimensionDevice()
    if not args.quiet and not args.json:
        print(f"teleop-sim live: waiting for {args.device} ...", file=sys.stderr, flush=True)
    device.open()
    return device


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def run(args: argparse.Namespace) -> int:
    from teleop_sim.apps import live
    from teleop_sim.core.devices.coupling import VirtualCoupling
    from teleop_sim.core.scenario import load_scenario
    from teleop_sim.engine import outputs
    from teleop_sim.engine.interrupt import catch_signals
    from teleop_sim.engine.store import RECORD_FILE, H5Sink
    from teleop_sim.engine.system import System

    kind = _check_args(args)
    scenario = load_scenario(args.scenario, args.overrides)
    if kind != "scenario":
        scenario = live.device_scenario(scenario)
    duration = scenario.scenario.duration if args.duration is None else args.duration
    system = System.build(scenario, chunk_ticks=live.LIVE_CHUNK_TICKS)
    dt = system.dt
    n_ticks = math.inf if math.isinf(duration) else max(1, math.ceil(duration / dt - 1e-9))
    final = Path(args.out) / scenario.name
    staged = outputs.stage(final)  # an unwritable --out fails here, before the session
    device = viewer = stream = None
    try:
        if args.rerun in ("spawn", "connect"):
            from teleop_sim.apps.live_rerun import RerunStream

            stream = RerunStream(system, mode=args.rerun, url=args.rerun_url)

        def make_sink():
            sink = H5Sink(staged / RECORD_FILE, chunk_ticks=system.chunk_ticks,
                          attrs={"scenario": scenario.name, "dt": dt})
            return sink if stream is None else stream.wrap(sink)

        source = None
        if kind in ("udp", "touch", "forcedimension"):
            device = _open_device(kind, args)
            coupling = VirtualCoupling(scenario.device, device.info.max_force)
            source = live.CouplingSource(system, device, coupling)
        if not args.headless:
            from teleop_sim.apps.live_viewer import LiveViewer

            viewer = LiveViewer(system, mouse=kind == "mouse")
            if kind == "mouse":
                source = viewer.mouse_source()
        with catch_signals() as stop:
            outcome = live.run_live(system, n_ticks=n_ticks, make_sink=make_sink, stop=stop,
                                    source=source, speed=args.speed, viewer=viewer)
        if viewer is not None:
            viewer.close()
            viewer = None
        device_summary = {"device": args.device}
        if device is not None:
            info = device.info
            device_summary.update(name=info.name, dof=info.dof, rate_hz=_finite(info.rate_hz),
                                  max_force_n=_finite(info.max_force),
                                  **{k: _finite(v) for k, v in
                                     getattr(device, "stats", {}).items()})
            device.close()
            device = None
        result = outcome.result
        try:
            result.save(staged)
            live.session_files(outcome, staged, with_profile=kind != "scenario",
                               device=device_summary)
        except OSError as exc:
            raise outputs.OutputError(f"--out: writing the session into {staged.parent} "
                                      f"failed: {outputs.os_reason(exc)}") from None
        recording_error = None
        if stream is not None:
            recording_error = stream.finish(result)
        elif args.rerun == "save":
            from teleop_sim.apps.recording import RecordingError, record_result

            try:
                record_result(result, staged, mode="save")
            except RecordingError as exc:
                recording_error = str(exc)
    except BaseException:
        if viewer is not None:
            viewer.close()
        if device is not None:
            device.close()
        outputs.discard(staged)
        raise
    out_dir = outputs.commit(staged, final)
    summary = {"scenario": scenario.name, "output_dir": str(out_dir), "device": args.device,
               "ended_by": outcome.ended_by, "sim_time_s": result.sim_time_s,
               "timing": outcome.timing, "replay": str(out_dir / "scenario.toml")}
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
    elif not args.quiet:
        t = outcome.timing
        print(f"teleop-sim live: {scenario.name}: {result.sim_time_s:.3f} s simulated "
              f"({outcome.ended_by}), real-time factor {t['realtime_factor']:.3f}, lateness "
              f"p50 {t['lateness_p50_s'] * 1e3:.3f} ms, p99 {t['lateness_p99_s'] * 1e3:.3f} ms, "
              f"max {t['lateness_max_s'] * 1e3:.3f} ms, {int(t['overruns'])} overruns\n"
              f"  written: {out_dir}  (replay: teleop-sim run {out_dir / 'scenario.toml'})")
    if recording_error:
        print(f"teleop-sim: {recording_error}", file=sys.stderr)
    if result.diverged:
        return EXIT_DIVERGED
    if recording_error:
        return EXIT_BAD_INPUT
    if not result.passed and result.completed:  # a shortened session's claims are not tested
        return EXIT_EXPECTATION
    return EXIT_OK
