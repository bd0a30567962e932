"""``teleop-sim serve``: host the slave site of split runs
(:mod:`teleop_sim.engine.session_server`)."""

from __future__ import annotations

import argparse
from typing import Any

NAME = "serve"


def add_parser(sub: Any) -> None:
    p = sub.add_parser(NAME, help="host the slave site of split runs (run --remote)")
    p.add_argument("--bind", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1: loopback only)")
    p.add_argument("--port", type=int, default=47000,
                   help="TCP (control) and UDP (ticks) port; 0 picks a free one (default 47000)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="also write each session's slave record to DIR/<name>-slave/")
    p.add_argument("--once", action="store_true", help="exit after one session")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="watchdog: seconds of silence from the master (default: the master's)")
    p.add_argument("--allow-remote", action="store_true",
                   help="confirm a non-loopback --bind (see the README, Two processes)")
    p.add_argument("--quiet", action="store_true", help="no session log on stderr")


def run(args: argparse.Namespace) -> int:
    from teleop_sim.engine.session_server import serve

    return serve(bind=args.bind, port=args.port, out=args.out, once=args.once,
                 timeout=args.timeout, allow_remote=args.allow_remote, quiet=args.quiet)
