"""The sub-commands of ``teleop-sim``, one module each, listed once in :data:`COMMANDS`.

Each module defines ``NAME`` (the sub-command), ``add_parser(subparsers)`` and
``run(args) -> int`` (an exit code, :mod:`teleop_sim.apps.exit_codes`). A module imports at its
top only what building its parser needs; everything else is imported inside ``run``, so that
start-up loads only what the command that runs uses.
"""

from teleop_sim.apps.commands import (
    analyze,
    bench,
    compare,
    device,
    listing,
    live,
    plot,
    run,
    serve,
    sweep,
    validate,
)

COMMANDS = (run, serve, live, device, validate, listing, analyze, plot, compare, sweep, bench)
"""The order ``teleop-sim --help`` lists them in."""
