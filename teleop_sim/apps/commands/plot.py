"""``teleop-sim plot RUN_DIR [--out DIR]``: paper-style PNG figures of a finished run.

Reads the run folder through :func:`teleop_sim.engine.run_dir.read_run_dir` (``record.h5``,
``metrics.json``, ``scenario.toml``, written by every run), so it works on any run folder, also
one copied from another machine. See :mod:`teleop_sim.apps.plotting`.
"""

from __future__ import annotations

import argparse
from typing import Any

NAME = "plot"


def add_parser(sub: Any) -> None:
    p = sub.add_parser(NAME, help="write paper-style PNG figures of a finished run",
                       description="Write positions/forces, motor command, channel, energy "
                                   "and (for task scenarios) tip-trajectory figures of a run "
                                   "folder as PNG.")
    p.add_argument("run_dir", metavar="RUN_DIR",
                   help="a run folder (OUT/<scenario>/ holding record.h5 and metrics.json)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="folder for the PNG files (default: RUN_DIR)")


def run(args: argparse.Namespace) -> int:
    from teleop_sim.apps.plotting import plot_run

    for path in plot_run(args.run_dir, args.out):
        print(path)
    return 0
