"""``teleop-sim list``: the shipped scenarios, arms, environments and controller families."""

from __future__ import annotations

import argparse
from typing import Any

from teleop_sim.apps.exit_codes import EXIT_OK

NAME = "list"


def add_parser(sub: Any) -> None:
    sub.add_parser(NAME, help="list scenarios, arms, environments and controllers")


def run(args: argparse.Namespace) -> int:
    from teleop_sim.core.arms import list_arms
    from teleop_sim.core.controllers.registry import list_controllers
    from teleop_sim.core.environments import list_environments
    from teleop_sim.core.paths import shipped_scenarios
    from teleop_sim.core.scenario import read_toml

    print("scenarios:")
    for f in shipped_scenarios().values():  # paper cases and scenarios/examples/
        desc = read_toml(f).get("scenario", {}).get("description", "")
        print(f"  {f.stem:32s} {desc}")
    print("arms:\n  " + "\n  ".join(list_arms()))
    print("environments:\n  " + "\n  ".join(list_environments()))
    print("controllers:")
    for fam in list_controllers():
        print(f"  {fam.kind:24s} {fam.summary}")
    return EXIT_OK
