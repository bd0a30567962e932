"""Will a run fit? Memory and disk estimates checked before the first tick.

The engine no longer keeps the run in memory: the record is streamed to ``record.h5`` in
chunks and the channel's links keep no history, so memory does not grow with the duration (the
channel-memory check below bounds the one buffer that grows with the longest delay).
:func:`check_disk` refuses a run whose outputs cannot fit on the output folder's
file system, with the estimate, what is available and what to change.

The disk estimate is the named signals written to ``record.h5``, in 8-byte floats per control
tick: per side 5n + 9 columns (q, q̇, q̈, τ, Jᵀf, tip x, ẋ, f, f3), the received payloads,
6 channel statistics, muscle, hand and environment forces, and the environment's joints;
× 2.5 when a Rerun recording is written too.
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path
from typing import Any

from teleop_sim.core.errors import ScenarioError

MEMORY_FRACTION = 0.8  # of the memory available now: leave room for everything else
RRD_PER_ARRAY_BYTE = 1.5  # Rerun's per-row storage vs the raw float64 arrays (measured ~1.3)


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux MemAvailable), or None."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def output_bytes(world: Any, n_ticks: int, widths: tuple[int, int], operator_dim: int) -> int:
    """Bytes of the uncompressed named signals of a run of ``n_ticks`` (see the module doc)."""
    m = world.model
    n_m, n_s = world.master.n, world.slave.n
    signals = (5 * n_m + 9) + (5 * n_s + 9) + sum(widths) + 6 + operator_dim + 3 + 2 + (
        m.nq - n_m - n_s)
    return 8 * n_ticks * signals


def _gb(b: float) -> str:
    return f"{b / 1e9:.3g} GB"


def check_disk(scenario: Any, world: Any, out_dir: str | Path, recording: bool,
               widths: tuple[int, int] = (8, 8), operator_dim: int = 2) -> None:
    """Refuse a run whose outputs cannot fit on the output folder's file system."""
    meta = scenario.scenario
    arrays = output_bytes(world, meta.n_ticks, widths, operator_dim)
    need = arrays * (1.0 + (RRD_PER_ARRAY_BYTE if recording else 0.0))
    probe = Path(out_dir)
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        free = shutil.disk_usage(probe).free
    except OSError:
        return
    if need <= free:
        return
    raise ScenarioError(
        f"found duration = {meta.duration:g} s ({meta.n_ticks} ticks): its outputs need up to "
        f"{_gb(need)} (record.h5{' + recording.rrd' if recording else ''}) "
        f"and {probe} has {_gb(free)} free; expected outputs that fit — free space, choose "
        "another --out, shorten the run or use --rerun off",
        file=str(scenario.path or "<scenario>"), key="scenario.duration")


def check_channel_memory(scenario: Any, delays: tuple[float, float]) -> None:
    """Refuse a delay whose packet ring cannot fit: each line keeps a ring of (delay / Δt)
    rows (three Python references a row, ~24 B) for the packets in flight."""
    have = available_memory()
    dt = scenario.scenario.control_period
    for line, delay in zip(("forward", "backward"), delays, strict=True):
        rows = delay / dt if math.isfinite(delay) else math.inf
        need = 24.0 * rows
        if have is not None and not need <= MEMORY_FRACTION * have:
            raise ScenarioError(
                f"found a delay of {delay:g} s = {rows:.3g} control ticks in flight: its packet "
                f"ring needs about {_gb(need)} of memory and {_gb(have)} is available; expected "
                "a delay that fits (a delay longer than the run delivers nothing anyway)",
                file=str(scenario.path or "<scenario>"), key=f"channel.{line}")
