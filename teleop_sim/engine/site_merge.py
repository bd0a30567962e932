"""Join the two sites' records of a split run into one :class:`~teleop_sim.engine.result.Result`.

Each process records its own signals (:class:`teleop_sim.engine.site_run.SitePart`); the master
receives the slave's part at the end of the session and :func:`merge_sites` makes the run's
Result: every signal an in-process run records (``t``, both arms, what each side received, the
channel's per-packet delay, loss and age, the operator, the programmed force, ``env.q``, the
controller traces), cut to the ticks both sites ran, with the run's info for the evaluation
(Δt, nominal delays, the pair's scales, the task's completion time). No 3D geometry: each site
keeps its own bodies and the recording's scene needs one world.

A part missing (the peer died before it could send it) gives a Result of the master's signals
alone, not evaluated (:func:`teleop_sim.engine.session` writes it with the fault).
"""

from __future__ import annotations

import numpy as np

from teleop_sim.engine.events import collect_events
from teleop_sim.engine.result import Result
from teleop_sim.engine.site_run import SitePart


def merge_sites(scenario, master: SitePart, slave: SitePart | None, *, dt: float, T1: float,
                T2: float, position_scale: float, force_scale: float) -> Result:
    """The run's Result from the master's part and the slave's (or None: a lost peer)."""
    n = master.ticks if slave is None else min(master.ticks, slave.ticks)
    arrays: dict[str, np.ndarray] = {}
    for part in (master, slave):
        if part is None:
            continue
        for name, arr in part.arrays.items():
            if name == "t" and "t" in arrays:
                continue
            arrays[name] = np.asarray(arr)[:n]
    diverged = master.diverged or bool(slave is not None and slave.diverged)
    reasons = [p.diverged_reason for p in (master, slave) if p is not None and p.diverged]
    events = list(master.events)
    if slave is not None:
        events += slave.events
    events.sort(key=lambda e: e["t"])
    interrupted = master.interrupted or bool(slave is not None and slave.interrupted)
    info = {"dt": dt, "T1": T1, "T2": T2, "position_scale": position_scale,
            "force_scale": force_scale, "completion_time": master.completion_time}
    res = Result(scenario=scenario, arrays=arrays,
                 completed=(slave is not None and not (diverged or interrupted)
                            and n >= scenario.scenario.n_ticks),
                 diverged=diverged, diverged_reason="; ".join(reasons), sim_time_s=n * dt,
                 wall_time_s=master.wall_time_s, events=events, info=info,
                 interrupted=interrupted)
    if slave is not None:
        res.events = collect_events(res)  # contact begins/ends from slave.f, as in-process
    return res
