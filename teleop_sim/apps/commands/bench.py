"""``teleop-sim bench [--json] [--quick]``: loop cost against the bare MuJoCo floor.

See :mod:`teleop_sim.apps.bench` for what is measured and the JSON keys. Always exits 0 when it
could measure (an OVER budget is information, not a failure); 2 for bad options.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

NAME = "bench"


def add_parser(sub: Any) -> None:
    p = sub.add_parser(NAME, help="benchmark the loop against bare MuJoCo stepping",
                       description="Side-by-side timing of the loop, the bare MuJoCo floor, "
                                   "Rerun recording and long delays; budget lines PASS/OVER.")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true",
                   help="short runs (0.5 s simulated, best of 5): a few seconds, for CI")
    p.add_argument("--duration", type=float, default=None,
                   help="simulated seconds per run (default: each scenario's, at most 20 s)")
    p.add_argument("--repeat", type=int, default=None, help="repetitions, best of (default 5)")
    p.add_argument("--case", dest="cases", action="append", default=None,
                   metavar="CASE", help="only this case (repeatable; an unknown name lists "
                                        "the cases)")
    p.add_argument("--profile", action="store_true",
                   help="also cProfile one run per case and list the top functions")


def run(args: argparse.Namespace) -> int:
    from teleop_sim.apps.bench import format_report, progress_to_stderr, run_bench

    report = run_bench(quick=args.quick, duration=args.duration, repeat=args.repeat,
                       cases=args.cases, profile=args.profile,
                       progress=None if args.json else progress_to_stderr)
    if args.json:
        print(json.dumps(_finite(report), indent=2))
    else:
        print(format_report(report))
    return 0


def _finite(v: Any) -> Any:
    """JSON has no NaN/inf: write them as null."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_finite(x) for x in v]
    return v
