"""``teleop-sim compare RUN_DIR ... [--out DIR]``: overlay figures and one metrics table.

Reads each run folder (``record.h5``, ``metrics.json``, ``scenario.toml``, as written by
``teleop-sim run``), writes ``metrics.csv``, ``metrics.md`` and the ``compare_*.png`` figures
into ``--out`` (default ``out/compare``) and prints the Markdown table. See
:mod:`teleop_sim.apps.compare`.
"""

from __future__ import annotations

import argparse
from typing import Any

NAME = "compare"


def add_parser(sub: Any) -> None:
    p = sub.add_parser(NAME, help="overlay figures and a metrics table of several runs",
                       description="Overlay positions, forces, tracking errors and energy of "
                                   "several run folders and tabulate their metrics (CSV and "
                                   "Markdown).")
    p.add_argument("run_dirs", metavar="RUN_DIR", nargs="+",
                   help="run folders (OUT/<scenario>/ holding record.h5 and metrics.json)")
    p.add_argument("--out", default="out/compare", metavar="DIR",
                   help="folder for metrics.csv, metrics.md and the PNG figures "
                        "(default: out/compare)")
    p.add_argument("--quiet", action="store_true", help="print only the written files")


def run(args: argparse.Namespace) -> int:
    from teleop_sim.apps.compare import compare_runs, table_markdown, written_files

    rows = compare_runs(args.run_dirs, args.out)
    if not args.quiet:
        print(table_markdown(rows))
    for path in written_files(args.out):
        print(path)
    return 0
