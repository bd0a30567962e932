"""``teleop-sim`` command line: thin — parse, call the command, map errors to exit codes.

The sub-commands are the modules listed once in :data:`teleop_sim.apps.commands.COMMANDS`;
exit codes are :mod:`teleop_sim.apps.exit_codes`.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from teleop_sim.apps.commands import COMMANDS
from teleop_sim.apps.exit_codes import EXIT_BAD_INPUT, EXIT_BROKEN_PIPE, EXIT_SIGINT
from teleop_sim.core.errors import TeleopSimError


class _Parser(argparse.ArgumentParser):
    """argparse that exits with code 2 and a one-line hint (its default is also 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.print_usage(sys.stderr)
        sys.stderr.write(f"teleop-sim: error: {message}\n")
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="teleop-sim",
                     description="Bilateral teleoperation under delay: MuJoCo + Pinocchio.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``teleop-sim`` script; returns the exit code (see the module doc)."""
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return EXIT_BAD_INPUT
        handler = {command.NAME: command.run for command in COMMANDS}[args.command]
        try:
            code = handler(args)
        except TeleopSimError as exc:
            print(f"teleop-sim: error: {exc}", file=sys.stderr)
            code = EXIT_BAD_INPUT
        except KeyboardInterrupt:
            print("teleop-sim: interrupted", file=sys.stderr)
            code = EXIT_SIGINT
        sys.stdout.flush()  # a closed pipe fails here, inside the handler below
        return code
    except BrokenPipeError:
        # stdout closed early (`teleop-sim list | head`): not an error of ours. Point stdout at
        # /dev/null so the interpreter's final flush does not complain, and exit as a process
        # killed by SIGPIPE would (128 + 13)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
