"""Output folders written whole or not at all: stage, write, then rename into place.

A run's files (metrics.json, record.h5, scenario.toml, recording.rrd) are written into a
hidden staging folder beside the final one (``OUT/.<name>.partial-<pid>``); only when every file
is complete is the staging folder renamed to ``OUT/<name>`` (the previous run's folder is
moved aside first and then deleted). So:

- an existing ``OUT/<name>`` never keeps stale files of an earlier run (an old
  ``recording.rrd``, old PNGs): the folder is replaced, not merged into;
- a full disk, a killed process or a crash never leaves a half-written file that looks
  complete: the final folder is the old one or the new one, never a mixture;
- an unwritable ``--out`` (a path through a regular file, a read-only file system, no space)
  is an :class:`OutputError` (exit 2) naming the folder and the OS's reason, checked before the
  run starts where possible.

Single files outside a run folder use :func:`write_atomic` (temporary file + ``os.replace``).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from pathlib import Path

from teleop_sim.core.errors import TeleopSimError

STAGE_PREFIX = "."
STAGE_SUFFIX = ".partial-"
OLD_SUFFIX = ".old-"
# files a run folder can hold (teleop-sim run, plot); a folder with anything else is not
# replaced wholesale (it may be the user's)
RUN_FILES = ("metrics.json", "record.h5", "trajectory.npz", "scenario.toml", "recording.rrd",
             # a live session (apps/live.py): its replay files
             "operator_force.csv", "forward_delay.csv", "backward_delay.csv")
RUN_FILE_SUFFIXES = (".png",)


class OutputError(TeleopSimError):
    """An output folder or file cannot be written (exit 2)."""


def os_reason(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def _is_run_folder(path: Path) -> bool:
    try:
        entries = list(path.iterdir())
    except OSError:
        return False
    return all(e.is_file() and (e.name in RUN_FILES or e.suffix in RUN_FILE_SUFFIXES)
               for e in entries)


def stage(final: str | Path) -> Path:
    """Create and return a fresh staging folder for ``final``; check it can be replaced.

    Raises :class:`OutputError` when the parent cannot be created or written, or when
    ``final`` exists and is not a run folder (a file, or a folder with other files in it).
    """
    final = Path(final)
    if final.exists() and not final.is_dir():
        raise OutputError(f"--out: {final} exists and is a file; expected a folder for the "
                          "run's outputs")
    if final.is_dir() and not _is_run_folder(final):
        raise OutputError(f"--out: {final} holds files that are not outputs of a run (found "
                          f"{', '.join(sorted(e.name for e in final.iterdir())[:5])}); expected "
                          "an empty or earlier run folder — choose another --out")
    parent = final.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        path = parent / f"{STAGE_PREFIX}{final.name}{STAGE_SUFFIX}{os.getpid()}"
        if path.exists():
            shutil.rmtree(path)
        path.mkdir()
        probe = path / ".write-test"
        probe.write_bytes(b"ok")
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"--out: cannot write the output folder {parent}: "
                          f"{os_reason(exc)}") from None
    return path


def commit(staged: Path, final: str | Path) -> Path:
    """Move the complete staging folder to ``final``, replacing an earlier run's folder."""
    final = Path(final)
    old = None
    try:
        if final.exists():
            old = final.parent / f"{STAGE_PREFIX}{final.name}{OLD_SUFFIX}{os.getpid()}"
            if old.exists():
                shutil.rmtree(old)
            os.replace(final, old)
        os.replace(staged, final)
    except OSError as exc:
        if old is not None and old.exists() and not final.exists():
            os.replace(old, final)  # put the earlier run back
        raise OutputError(f"--out: cannot move the finished outputs into {final}: "
                          f"{os_reason(exc)}") from None
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return final


def discard(staged: Path) -> None:
    """Remove a staging folder after a failed write."""
    shutil.rmtree(staged, ignore_errors=True)


def write_staged(final: str | Path, write: Callable[[Path], object]) -> Path:
    """``write(folder)`` into a staging folder, then :func:`commit`; OSError → OutputError."""
    staged = stage(final)
    try:
        write(staged)
    except OSError as exc:
        discard(staged)
        raise OutputError(f"--out: writing the outputs of {Path(final).name} into "
                          f"{Path(final).parent} failed: {os_reason(exc)}; nothing was "
                          "replaced") from None
    except BaseException:
        discard(staged)
        raise
    return commit(staged, final)


def write_atomic(path: str | Path, data: bytes | str) -> Path:
    """Write one file through a temporary file in the same folder and ``os.replace``."""
    path = Path(path)
    tmp = path.with_name(f"{STAGE_PREFIX}{path.name}{STAGE_SUFFIX}{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data.encode() if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"cannot write {path}: {os_reason(exc)}") from None
    return path
