"""The events of a run — one list for metrics.json and the recording's ``/events`` log.

Run events (task phases, divergence, an interrupt) come from the loop; contact begins/ends are
derived from the slave's interaction force after the run (:func:`contact_events`).
:func:`collect_events` merges and sorts them; :class:`~teleop_sim.engine.result.Result` stores its
output, so ``metrics.json``'s ``events`` are exactly the events the recording holds.
"""

from __future__ import annotations

from typing import Any

import numpy as np

CONTACT_MIN_FORCE = 0.01  # N: |slave.f| below this is never a contact (sensor noise ~1e-12 N)
CONTACT_REL_THRESHOLD = 0.02  # contact begins above 2 % of the run's peak |slave.f| ...
CONTACT_HYSTERESIS = 0.5  # ... and ends below half of that threshold ...
CONTACT_RELEASE_S = 0.1  # ... for 0.1 s (chosen: a bouncing hard contact stays one contact)
MAX_CONTACT_EVENTS = 200  # chattering contacts: the series keep everything, the log the first


# ---------------------------------------------------------------------------------------------
# events
def contact_events(t: np.ndarray, f: np.ndarray, *, threshold: float | None = None,
                   release: float = CONTACT_RELEASE_S,
                   max_events: int = MAX_CONTACT_EVENTS) -> list[dict]:
    """Contact begins/ends of the slave tip, from the interaction force ``slave.f`` (N, 2).

    A contact begins at the first tick with |f| > θ and ends at the first later tick from which
    |f| stays below h·θ (h = 0.5) for ``release`` seconds (default 0.1 s), so sensor
    ripple at the threshold and a chattering hard contact give one contact, not hundreds;
    θ = max(0.01 N, 2 % of the run's peak |f|) unless given. Returns event dicts
    {"t", "event", "detail"} like :attr:`Result.events`.
    """
    n = len(t)
    mag = np.linalg.norm(np.nan_to_num(np.asarray(f, dtype=float).reshape(n, -1)), axis=1)
    if n == 0:
        return []
    peak = float(mag.max())
    theta = threshold if threshold is not None else max(CONTACT_MIN_FORCE,
                                                        CONTACT_REL_THRESHOLD * peak)
    low = CONTACT_HYSTERESIS * theta
    above = np.flatnonzero(mag > theta)
    # runs of consecutive ticks below the release level; one lasting `release` s is a release
    below = np.concatenate(([0], (mag < low).astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(below))
    run_start, run_stop = edges[0::2], edges[1::2]
    dt = float(t[1] - t[0]) if n > 1 else 1.0
    need = max(1, round(release / dt))
    ok = (run_stop - run_start) >= need
    releases = run_start[ok]
    events: list[dict] = []
    k = 0
    while len(events) < max_events:
        i = np.searchsorted(above, k)
        if i == len(above):
            break
        start = int(above[i])
        events.append({"t": float(t[start]), "event": "contact begins",
                       "detail": f"|slave.f| = {mag[start]:.3g} N > {theta:.3g} N"})
        j = np.searchsorted(releases, start)
        if j == len(releases):
            break
        end = int(releases[j])
        events.append({"t": float(t[end]), "event": "contact ends",
                       "detail": f"|slave.f| < {low:.3g} N for {release:g} s"})
        k = end
    return events


def collect_events(result: Any) -> list[dict]:
    """Run events + derived contact events + divergence, sorted by time; each with a level.

    Idempotent: a result whose events already hold the contact events (a
    :class:`~teleop_sim.engine.result.Result` stores this list, so metrics.json and the recording
    carry the same events) gets them once.
    """
    events = [dict(e) for e in getattr(result, "events", [])]
    has_contacts = any(str(e.get("event", "")).startswith("contact ") for e in events)
    if "slave.f" in result.arrays and not has_contacts:
        events += contact_events(result.arrays["t"], result.arrays["slave.f"])
    if getattr(result, "diverged", False) and not any(e.get("event") == "diverged"
                                                      for e in events):
        events.append({"t": float(result.sim_time_s), "event": "diverged",
                       "detail": getattr(result, "diverged_reason", "")})
    for e in events:
        e.setdefault("level", "ERROR" if e.get("event") == "diverged" else "INFO")
    events.sort(key=lambda e: float(e["t"]))
    return events


