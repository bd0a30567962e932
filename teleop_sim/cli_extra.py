"""Sub-commands beyond run/list/validate, one module each in :mod:`teleop_sim.commands`.

Each module defines ``NAME`` (the sub-command), ``add_parser(subparsers)`` and
``run(args) -> int`` (an exit code). Modules are discovered, so adding a command touches no
shared file.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from typing import Any

from . import commands

COMMANDS: dict[str, Callable[[Any], int]] = {}


def add_commands(sub: Any) -> None:
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.add_parser(sub)
        COMMANDS[module.NAME] = module.run
