"""``teleop-sim validate SCENARIO ...``: check scenarios without running them."""

from __future__ import annotations

import argparse
from typing import Any

from teleop_sim.apps.exit_codes import EXIT_OK

NAME = "validate"


def add_parser(sub: Any) -> None:
    v = sub.add_parser(NAME, help="validate scenario files without running them")
    v.add_argument("scenarios", nargs="+", metavar="SCENARIO")
    v.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")


def run(args: argparse.Namespace) -> int:
    """Everything ``run`` checks before its first tick: the schema, then the world, the
    controllers, the channel and the operator are built (not stepped), the initial state and
    the delay ring's memory are checked."""
    from teleop_sim.core.scenario import load_scenario
    from teleop_sim.engine.system import System

    for name in args.scenarios:
        sc = load_scenario(name, args.overrides)
        System.build(sc)
        print(f"{sc.path}: ok ({sc.name}, {sc.scenario.n_ticks} ticks, controller "
              f"{sc.controller['kind']})")
    return EXIT_OK
