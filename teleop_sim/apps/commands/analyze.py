"""``teleop-sim analyze SCENARIO``: frequency-domain verdicts of a scenario's linear model.

Prints the verdicts and margins (:func:`teleop_sim.core.analysis.format_report`), with ``--json``
one JSON object (keys in the README's "Analysis" section; keys that do not apply are omitted), and
with ``--out DIR`` writes the family's figures there. Families with a linear model: ``pd``,
``impedance_loopback``, ``four_channel``, ``yokokohji`` on 1-DOF rigs.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

NAME = "analyze"


def add_parser(sub: Any) -> None:
    p = sub.add_parser(NAME, help="frequency-domain stability / transparency analysis")
    p.add_argument("scenario", metavar="SCENARIO")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--out", default=None, help="write the analysis figures (PNG) here")


def run(args: argparse.Namespace) -> int:
    from teleop_sim.apps.figures import write_scenario_figures
    from teleop_sim.core.analysis import format_report
    from teleop_sim.core.errors import ConfigError, ScenarioError
    from teleop_sim.core.scenario import load_scenario
    from teleop_sim.engine.linear_model import analyze_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    kwargs = scenario.analysis.kwargs()
    try:
        report = analyze_scenario(scenario, **kwargs)
        figures = []
        if args.out:
            fig_kwargs = {k: v for k, v in kwargs.items() if k in ("h_max", "d")}
            figures = write_scenario_figures(scenario, Path(args.out), **fig_kwargs)
    except ConfigError as exc:
        raise ScenarioError(f"cannot analyze: {exc}", file=str(scenario.path)) from None
    if args.json:
        print(json.dumps(report, indent=2, allow_nan=False))
    else:
        print(format_report(report))
        for fig in figures:
            print(f"figure: {fig}")
    return 0
