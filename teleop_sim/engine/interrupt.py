"""Stop a run cleanly on SIGINT / SIGTERM: the loop ends at its next check, results are kept.

:func:`catch_signals` installs handlers that only set a :class:`StopFlag`; the loop polls
``flag.requested`` where it already checks divergence (every 16 ticks), ends there, and the
:class:`~teleop_sim.engine.result.Result` is built from the ticks done and marked ``interrupted``.
The CLI then writes everything (write, then rename) and exits 128 + the signal number
(130 for SIGINT, 143 for SIGTERM), the shell's convention for "killed by a signal".

A second signal while the first is being handled restores Python's default behaviour (a
``KeyboardInterrupt`` for SIGINT, termination for SIGTERM): a user who presses Ctrl-C twice
wants out now. Output files are renamed into place only when complete, so even that never
leaves a half-written file that looks finished.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from types import FrameType

SIGNALS = (signal.SIGINT, signal.SIGTERM)


@dataclass
class StopFlag:
    """Set by a signal handler, polled by the loop. ``signum`` is the first signal received."""

    requested: bool = False
    signum: int = 0

    @property
    def exit_code(self) -> int:
        """128 + signal number (130 SIGINT, 143 SIGTERM), 0 when no signal arrived."""
        return 128 + self.signum if self.requested else 0

    @property
    def signal_name(self) -> str:
        return signal.Signals(self.signum).name if self.requested else ""

    def request(self, signum: int) -> None:
        if not self.requested:
            self.requested, self.signum = True, int(signum)


@contextmanager
def catch_signals(flag: StopFlag | None = None) -> Iterator[StopFlag]:
    """Within the block, SIGINT/SIGTERM set ``flag`` instead of killing the process.

    Only the main thread can install handlers; elsewhere (a worker thread) the block runs with
    the handlers as they are and the flag is never set.
    """
    flag = flag if flag is not None else StopFlag()
    previous: dict[int, object] = {}

    def handler(signum: int, frame: FrameType | None) -> None:
        if flag.requested:  # second signal: give the default behaviour back and apply it
            for s, h in previous.items():
                signal.signal(s, h)  # type: ignore[arg-type]
            signal.raise_signal(signum)
            return
        flag.request(signum)

    try:
        for s in SIGNALS:
            previous[s] = signal.signal(s, handler)
    except ValueError:  # not the main thread
        previous.clear()
    try:
        yield flag
    finally:
        for s, h in previous.items():
            signal.signal(s, h)  # type: ignore[arg-type]
