"""``teleop-sim run [SCENARIO ...]``: run scenarios and write ``OUT/<name>/`` for each.

Each folder is staged and renamed when complete (:mod:`teleop_sim.engine.outputs`): the record
streams into ``record.h5`` while the run goes, then ``metrics.json``, ``scenario.toml`` and the
Rerun recording. Exit codes: :mod:`teleop_sim.apps.exit_codes`.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from teleop_sim.apps.exit_codes import EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_EXPECTATION, EXIT_OK
from teleop_sim.engine import outputs

NAME = "run"
DEFAULT_SCENARIO = "default"


def add_parser(sub: Any) -> None:
    p = sub.add_parser(NAME, help="run scenarios (default: the demo scenario)")
    p.add_argument("scenarios", nargs="*", metavar="SCENARIO",
                   help="scenario files or shipped scenario names")
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key, e.g. --set controller.K=20 (repeatable)")
    p.add_argument("--rerun", choices=["off", "save", "spawn", "connect"], default=None,
                   help="Rerun recording: off, save OUT/<name>/recording.rrd, spawn a viewer, "
                        "connect to a running viewer (default: save for the demo, else off)")
    p.add_argument("--rerun-url", default=None, help="viewer URL for --rerun connect")
    p.add_argument("--quiet", action="store_true", help="no progress bar or table")
    p.add_argument("--json", action="store_true", help="print the run summaries as JSON")
    # split runs (teleop_sim.engine.session_client): the slave site in a `teleop-sim serve` process
    p.add_argument("--remote", default=None, metavar="udp://HOST:PORT|local",
                   help="run the master site here and the slave site in a server")
    p.add_argument("--timeout", type=float, default=None, metavar="S",
                   help="--remote: watchdog, seconds of silence from the peer (default 2)")


def _expects_divergence(scenario: Any) -> bool:
    check = scenario.expect.get("diverged")
    return isinstance(check, dict) and check.get("equals") is True


def run(args: argparse.Namespace) -> int:
    """Run each scenario, write ``OUT/<name>/`` (staged, then renamed) and map the outcome to
    an exit code. SIGINT/SIGTERM stop the current run at its next check: what it recorded is
    written, marked interrupted, later scenarios are skipped, exit 130 / 143."""
    from teleop_sim.core.scenario import load_scenario
    from teleop_sim.engine.interrupt import catch_signals
    from teleop_sim.engine.system import System

    names = args.scenarios or [DEFAULT_SCENARIO]
    scenarios = [load_scenario(n, args.overrides) for n in names]  # validate all first
    if args.remote is not None:  # split runs: teleop_sim.engine.session_client
        from teleop_sim.engine.session_client import run_command

        return run_command(args, scenarios)
    rerun_mode = args.rerun or ("save" if not args.scenarios else "off")
    out_root = Path(args.out)
    summaries = []
    code = EXIT_OK
    show = not args.quiet and not args.json and sys.stderr.isatty()
    with catch_signals() as stop:
        for sc in scenarios:
            if stop.requested:
                break
            final = out_root / sc.name
            staged = outputs.stage(final)  # an unwritable --out fails here, before the run
            try:
                sim = System.build(sc)
                from teleop_sim.engine.resources import check_disk

                check_disk(sc, sim.world, out_root, rerun_mode == "save")
                if not args.quiet and not args.json and not show:
                    print(f"teleop-sim: running {sc.name} ({sc.scenario.n_ticks} ticks)",
                          file=sys.stderr, flush=True)
                result = _run_with_progress(sim, sc, show, stop, staged)
                recording_error = _write_outputs(result, staged, rerun_mode, args)
            except BaseException:
                outputs.discard(staged)
                raise
            out_dir = outputs.commit(staged, final)
            if recording_error is None and rerun_mode == "save" and not args.json \
                    and not args.quiet:
                rrd = out_dir / "recording.rrd"
                print(f"recording: {rrd}  (open it with: rerun {rrd})")
            summary = result.summary()
            summary["output_dir"] = str(out_dir)
            summaries.append(summary)
            if result.diverged and not _expects_divergence(sc):
                code = max(code, EXIT_DIVERGED)
            elif not result.passed and not result.interrupted:
                code = max(code, EXIT_EXPECTATION)
            if recording_error:
                print(f"teleop-sim: {recording_error}", file=sys.stderr)
                code = EXIT_BAD_INPUT if code == EXIT_OK else code
    if args.json:
        print(json.dumps(summaries[0] if len(summaries) == 1 else summaries, indent=2))
    elif not args.quiet:
        _print_summary(summaries)
    if stop.requested:
        done = ", ".join(s["scenario"] for s in summaries) or "nothing"
        print(f"teleop-sim: interrupted by {stop.signal_name}; written: {done}",
              file=sys.stderr)
        return stop.exit_code
    return code


def _write_outputs(result: Any, folder: Path, rerun_mode: str,
                   args: argparse.Namespace) -> str | None:
    """metrics.json, scenario.toml (record.h5 was streamed there) and the recording into
    ``folder``; returns the recording error message (the other files are written regardless),
    or None."""
    try:
        result.save(folder)
        if rerun_mode == "off":
            return None
        from teleop_sim.apps.recording import RecordingError, record_result

        try:
            record_result(result, folder, mode=rerun_mode, url=args.rerun_url)
        except RecordingError as exc:
            return str(exc)
    except OSError as exc:
        raise outputs.OutputError(
            f"--out: writing the outputs of {result.name} into {folder.parent} failed: "
            f"{outputs.os_reason(exc)}; the previous outputs (if any) are unchanged") from None
    return None


def _run_with_progress(sim: Any, scenario: Any, show: bool, stop: Any, folder: Path) -> Any:
    """Run ``sim`` with its record streamed into ``folder/record.h5`` (memory stays one
    chunk's worth); with ``show``, a progress bar with the time remaining."""
    from teleop_sim.engine.store import RECORD_FILE, H5Sink

    try:
        sink = H5Sink(folder / RECORD_FILE, chunk_ticks=sim.chunk_ticks,
                      attrs={"scenario": scenario.name, "dt": sim.dt})
        return _run_shown(sim, scenario, show, stop, sink)
    except OSError as exc:  # the record is written while the run goes
        raise outputs.OutputError(
            f"--out: writing the record of {scenario.name} into {folder.parent} failed: "
            f"{outputs.os_reason(exc)}; the previous outputs (if any) are unchanged") from None


def _run_shown(sim: Any, scenario: Any, show: bool, stop: Any, sink: Any) -> Any:
    if not show:
        return sim.run(stop=stop, sink=sink)
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), TimeRemainingColumn(),
                  transient=True) as bar:
        task = bar.add_task(scenario.name, total=scenario.scenario.n_ticks)

        def update(k: int, n: int) -> None:
            bar.update(task, completed=k)

        return sim.run(progress=update, stop=stop, sink=sink)


def _print_summary(summaries: list[dict]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="teleop-sim runs")
    for col in ("scenario", "status", "sim s", "wall s", "expectations", "output"):
        table.add_column(col)
    for s in summaries:
        exp = s["expectations"]
        n_ok = sum(1 for e in exp if e["passed"])
        n_dev = sum(1 for e in exp if not e["passed"] and e.get("known_deviation"))
        status = "diverged" if s["diverged"] else ("completed" if s["completed"] else (
            "interrupted" if s.get("interrupted") else "stopped"))
        exp_text = f"{n_ok}/{len(exp)} passed" + (f", {n_dev} known deviation" if n_dev else "")
        table.add_row(s["scenario"], status, f"{s['sim_time_s']:.2f}", f"{s['wall_time_s']:.2f}",
                      exp_text if exp else "-", s["output_dir"])
    Console().print(table)
    for s in summaries:
        for e in s["expectations"]:
            if not e["passed"]:
                tag = "known deviation" if e.get("known_deviation") else "FAILED"
                print(f"  {s['scenario']}: {tag}: {e['quantity']} = {e['value']} "
                      f"(check {_check_text(e)}){' - ' + e['error'] if 'error' in e else ''}")


def _check_text(e: dict) -> str:
    skip = {"quantity", "value", "passed", "note", "known_deviation", "error"}
    return ", ".join(f"{k}={v}" for k, v in e.items() if k not in skip)
