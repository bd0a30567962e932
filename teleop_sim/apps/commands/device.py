"""``teleop-sim device udp://HOST:PORT``: the fake device, a scripted handle over UDP.

A separate program for ``teleop-sim live SCENARIO --device udp://HOST:PORT``: it plays a
scripted motion of the handle and reads the forces the session sends back
(:mod:`teleop_sim.apps.live_device`; packet format :mod:`teleop_sim.core.devices.udp`).
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

NAME = "device"


def add_parser(sub: Any) -> None:
    p = sub.add_parser(NAME, help="fake haptic device: play a scripted handle motion over UDP "
                                  "to a `teleop-sim live --device udp://...` session")
    p.add_argument("url", metavar="udp://HOST:PORT", help="the session's address")
    p.add_argument("--motion", choices=["sine", "circle", "hold"], default="sine",
                   help="handle motion (default: sine)")
    p.add_argument("--amplitude", type=float, default=0.02, help="m (default 0.02)")
    p.add_argument("--frequency", type=float, default=0.5, help="Hz (default 0.5)")
    p.add_argument("--axis", choices=["x", "y"], default="x", help="sine axis (default x)")
    p.add_argument("--rate", type=float, default=1000.0, help="packets per second (default 1000)")
    p.add_argument("--duration", type=float, default=math.inf,
                   help="s (default: until the session says bye)")
    p.add_argument("--max-force", type=float, default=math.inf,
                   help="the device's force limit it announces, N (default: none)")
    p.add_argument("--wait", type=float, default=30.0,
                   help="give up when no session answers within this many s (default 30)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args: argparse.Namespace) -> int:
    from teleop_sim.apps.live_device import Motion, play
    from teleop_sim.core.devices.udp import DeviceError
    from teleop_sim.engine.interrupt import catch_signals

    for name, value, low in (("--amplitude", args.amplitude, 0.0), ("--frequency",
                             args.frequency, 0.0), ("--rate", args.rate, 0.0),
                             ("--duration", args.duration, 0.0), ("--wait", args.wait, 0.0),
                             ("--max-force", args.max_force, 0.0)):
        if not (value > low) or math.isnan(value) or (name != "--duration" and
                                                      name != "--max-force" and
                                                      not math.isfinite(value)):
            raise DeviceError(f"{name}: found {value}; expected a finite number > {low:g}")
    motion = Motion(args.motion, args.amplitude, args.frequency, 0 if args.axis == "x" else 1)
    with catch_signals() as stop:
        summary = play(args.url, motion, rate_hz=args.rate, duration_s=args.duration,
                       max_force=args.max_force, wait_s=args.wait, stop=stop)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"teleop-sim device: {summary['handle_packets']} handle packets sent, "
              f"{summary['force_packets']} forces received (max {summary['max_force_n']:.3g} N)"
              f"{', session ended' if summary['bye'] else ''}")
    return 0
