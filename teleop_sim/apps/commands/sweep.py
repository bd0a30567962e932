"""``teleop-sim sweep SCENARIO --grid KEY=... [--grid ...]``: a parameter grid, one run a point.

Writes OUT/<scenario name>_sweep/results.csv and results.json (every override value, every
metric, status, verdict, wall time), and for a 2-D grid heatmap.png (``--metric NAME``, default
the stability verdict; with Imaida's (24) boundary for a D1–D2 sweep of a symmetric 1-DOF PD).

Exit codes: 0 every point ran (diverged points are results, not failures); 2 bad input, or some
points failed with an error (their messages are in the table and the summary); 130 / 143
interrupted by SIGINT / SIGTERM (the finished points are written).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Any

NAME = "sweep"
_MAX_MESSAGES = 5


def add_parser(sub: Any) -> None:
    p = sub.add_parser(NAME, help="run a scenario over a grid of --set overrides",
                       description="Cartesian grid of --set overrides, one full run per point.")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file or shipped name")
    p.add_argument("--grid", action="append", required=True, metavar="KEY=V1,V2,...",
                   help="grid axis: KEY=V1,V2,... or KEY=START:STOP:N (N values, inclusive); "
                        "repeat for more axes (first axis = heatmap x)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="fixed override applied to every point (repeatable)")
    p.add_argument("--jobs", type=int, default=None,
                   help="parallel workers (default: the CPUs available; 1 = in this process)")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster: tcp://host:8786, or 'local' for a LocalCluster "
                        "of --jobs workers (needs the [distributed] extra)")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--metric", default=None,
                   help="heatmap quantity for 2-D grids: a metric name (rms_position_error), "
                        "growth_ratio or wall_time_s (default: the stability verdict)")
    p.add_argument("--growth-threshold", type=float, default=None,
                   help="verdict: stable iff not diverged and late/early RMS < this "
                        "(default: the scenario's [sweep.verdict] threshold, else 1.0)")
    p.add_argument("--verdict", action="append", default=[], metavar="KEY=VALUE",
                   help="stability verdict setting, over the scenario's [sweep.verdict]: "
                        "signal=speed|SIGNAL, early=T0:T1, late=T0:T1 (s), threshold=G, "
                        "max.SIGNAL=BOUND (repeatable; README 'Sweeps')")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")


def run(args: argparse.Namespace) -> int:
    from teleop_sim.apps.sweep import as_axes, make_tasks, run_sweep
    from teleop_sim.core.sweep_verdict import parse_verdict_items

    axes = as_axes(args.grid)
    changes = parse_verdict_items(args.verdict)
    # validate the scenario, the fixed overrides and the verdict before any worker starts
    base, _ = make_tasks(args.scenario, axes, args.overrides, args.growth_threshold, changes)
    show = not args.quiet and sys.stderr.isatty()
    bar = _Bar(base.name, _n_points(axes)) if show else None
    try:
        with _sigterm_as_interrupt() as terminated:
            result = run_sweep(args.scenario, axes, fixed=args.overrides, jobs=args.jobs,
                               dask=args.dask, growth_threshold=args.growth_threshold,
                               verdict=changes,
                               on_row=bar.update if bar else None)
    finally:
        if bar is not None:
            bar.close()
    out_dir = Path(args.out) / f"{base.name}_sweep"
    out_dir.mkdir(parents=True, exist_ok=True)
    csv_path, json_path = out_dir / "results.csv", out_dir / "results.json"
    result.to_csv(csv_path)
    result.to_json(json_path)
    written = [csv_path, json_path]
    plot_error = None
    if len(axes) == 2 and result.rows:
        from teleop_sim.apps.sweep_plot import plot_heatmap
        from teleop_sim.core.errors import TeleopSimError

        try:
            written.append(plot_heatmap(result, out_dir / "heatmap.png", metric=args.metric,
                                        scenario=base))
        except TeleopSimError as exc:
            plot_error = str(exc)
    counts = result.counts()
    if not args.quiet:
        _print_summary(result, counts, written)
    if plot_error:
        print(f"teleop-sim: error: {plot_error}", file=sys.stderr)
    if result.interrupted:
        by = "SIGTERM" if terminated else "SIGINT"
        print(f"teleop-sim: interrupted by {by}: {counts['done']} of {counts['points']} points "
              f"finished; partial results written to {out_dir}", file=sys.stderr)
        return 128 + (signal.SIGTERM if terminated else signal.SIGINT)
    return 2 if counts["error"] or plot_error else 0


@contextmanager
def _sigterm_as_interrupt() -> Iterator[list[int]]:
    """Within the block, SIGTERM to this process ends the sweep as Ctrl-C does (the finished
    points are kept and written); the list it yields gets the signal number when it came.

    The sweep already stops cleanly on ``KeyboardInterrupt`` (its backends cancel what is
    queued and end their own workers), so SIGTERM raises that. Forked pool workers inherit the
    handler: in them it restores the default and re-raises, so a worker still dies as the pool
    expects when terminated.
    """
    parent = os.getpid()
    got: list[int] = []

    def handler(signum: int, frame: FrameType | None) -> None:
        if os.getpid() != parent:
            signal.signal(signum, signal.SIG_DFL)
            signal.raise_signal(signum)
            return
        if not got:
            got.append(signum)
            raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield got
    finally:
        signal.signal(signal.SIGTERM, previous)


def _n_points(axes: list[Any]) -> int:
    n = 1
    for a in axes:
        n *= len(a.values)
    return n


class _Bar:
    """rich progress bar on stderr, refreshed per finished point (no refresh thread, so the
    fork pool never forks while a rich thread holds a lock)."""

    def __init__(self, name: str, total: int) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeRemainingColumn,
        )

        self.progress = Progress(TextColumn("{task.description}"), BarColumn(),
                                 MofNCompleteColumn(), TextColumn("{task.fields[status]}"),
                                 TimeRemainingColumn(), console=Console(stderr=True),
                                 auto_refresh=False, transient=True)
        self.task = self.progress.add_task(f"sweep {name}", total=total, status="")
        self.counts = {"ok": 0, "diverged": 0, "error": 0}
        self.progress.start()
        self.progress.refresh()

    def update(self, row: dict[str, Any], done: int, total: int) -> None:
        self.counts[row["status"]] += 1
        c = self.counts
        self.progress.update(self.task, completed=done,
                             status=f"ok {c['ok']} diverged {c['diverged']} error {c['error']}")
        self.progress.refresh()

    def close(self) -> None:
        self.progress.stop()


def _print_summary(result: Any, counts: dict[str, int], written: list[Path]) -> None:
    shape = " x ".join(str(len(a.values)) for a in result.axes)
    print(f"sweep {result.scenario}: {counts['done']}/{counts['points']} points ({shape}) in "
          f"{result.wall_time_s:.1f} s on {result.backend}")
    print(f"  ok {counts['ok']}, diverged {counts['diverged']}, error {counts['error']}; "
          f"stable {counts['stable']}, not stable {counts['unstable']}")
    print(f"  verdict: {result.verdict.describe()}")
    messages: dict[str, int] = {}
    for r in result.rows:
        if r["status"] == "error":
            messages[r["message"]] = messages.get(r["message"], 0) + 1
    for msg, n in list(messages.items())[:_MAX_MESSAGES]:
        print(f"  error x{n}: {msg}")
    if len(messages) > _MAX_MESSAGES:
        print(f"  ... {len(messages) - _MAX_MESSAGES} more distinct errors in results.csv")
    print("  wrote " + ", ".join(str(p) for p in written))
