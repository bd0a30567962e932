"""``teleop-sim bench``: the cost of the loop next to the bare MuJoCo floor, in one process.

Absolute times depend on the machine; ratios measured side by side in one process hold on a
noisy one. Every quantity is the best (minimum) of ``repeat`` interleaved repetitions, each on a
freshly built simulation (build time is reported apart, never inside a per-ms figure).

Per case (a shipped scenario, its duration overridden, its ``[expect]`` table dropped):

- floor: MuJoCo alone replaying the run's own recorded actuator forces and hand/tool forces,
  open loop, from the same initial state, in C (``mujoco.rollout``): the physics cost of the
  same motion and contacts with no Python control. (``rest_floor``: ``mj_step`` from a Python
  loop with zero controls, the arm at rest — cheaper than any run with contacts, reported for
  comparison);
- loop: the tick loop alone (``Result.wall_time_s``: the time inside ``Run.advance``, which
  includes cutting each full chunk of the record into named signals);
- run: the whole :meth:`System.run` — loop plus the last chunk, metrics and expectations (what
  a user and a sweep pay per run);
- recording: ``teleop_sim.apps.recording.record_result(result, dir, mode="save")`` after the run;
- arms floor: bare ``mj_step`` of the same two arms (hand and tool welded) without the
  environment, at rest, from Python — no contact, no control: the loop against MuJoCo stepping
  the arms themselves (``ratio_to_arms_floor`` = run / arms floor);
- cli (``pd_2dof_peg``): the whole ``teleop-sim run`` in a subprocess minus ``teleop-sim
  validate`` of the same scenario (start-up), against that run's own loop time.

Figures: µs per simulated ms = wall s · 1e6 / (simulated s · 1e3); real-time factor RTF =
simulated s / wall s of the run; ratio to floor = run µs/ms ÷ floor µs/ms. A case whose scenario
or controller does not exist (yet) is reported ``skipped`` with the reason and picked up as soon
as it exists.

JSON (``teleop-sim bench --json``), one object:

- ``schema``: ``"teleop-sim-bench/1"``; ``quick``: bool; ``repeat``: repetitions (best of);
  ``duration_s``: forced simulated duration or null (each scenario's own, capped at
  :data:`FULL_DURATION_CAP` s); ``versions``: python, numpy, mujoco, pinocchio, teleop_sim;
  ``platform``; ``cpus``.
- ``cases``: {name: case}; a case has ``status`` (``ok`` | ``skipped`` | ``error``), ``reason``
  (why skipped/error, else ""), ``scenario``, ``description``, and when ok: ``samples``
  (measurements the minima are taken over: ``repeat``, times 3 for the delay pair), ``sim_time_s``,
  ``ticks``, ``substeps``, ``diverged``, ``build_s``, ``floor_us_per_ms``,
  ``rest_floor_us_per_ms``, ``loop_us_per_ms``,
  ``run_us_per_ms``, ``rtf``, ``ratio_to_floor`` (run/floor), ``loop_ratio_to_floor``,
  ``recording`` {``status``, ``reason``, ``record_us_per_ms``, ``ratio`` ((run + record)/run)},
  ``arms_floor_us_per_ms``, ``ratio_to_arms_floor``, ``cli`` (null, or {``run_s``,
  ``startup_s``, ``loop_s``, ``ratio`` = (run − start-up)/loop});
  with ``--profile`` also ``profile``: [{``function``, ``calls``, ``own_us_per_tick``,
  ``cum_us_per_tick``}] (cProfile of one run, top 12 by own time).
- ``budgets``: {name: {``description``, ``value``, ``limit``, ``pass`` (bool, null if not
  measurable), ``case``}} for ``pd_2dof_peg_vs_floor`` (≤ 3), ``impedance_2dof_vs_floor``
  (≤ 5), ``delay_10s_vs_1ms`` (ratio of the two runs' ratios to their floors, ≤ 1.10),
  ``recording_overhead`` (worst case, ≤ 1.30), ``cli_run_vs_loop`` (≤ 1.25), ``startup_s``
  (``teleop-sim validate`` of the case's scenario in a fresh process, ≤ 0.6 s: an absolute
  time, so it says as much about the machine as about the code).
- ``all_pass``: every measurable budget passed (null if none was measurable).

Budgets are reported, never asserted: this is a benchmark, not a test.
"""

from __future__ import annotations

import copy
import gc
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from teleop_sim.core.errors import TeleopSimError

SCHEMA = "teleop-sim-bench/1"
FULL_DURATION_CAP = 20.0
"""s: the full benchmark runs each scenario for its own duration, at most this long."""
QUICK_DURATION = 0.5
"""s simulated per run with ``--quick``."""
FULL_REPEAT, QUICK_REPEAT = 5, 5


@dataclass(frozen=True)
class BenchCase:
    """A scenario to time: a shipped name plus fixed overrides."""

    name: str
    scenario: str
    description: str
    overrides: tuple[str, ...] = ()
    record: bool = True
    cli: bool = False
    """Also time the whole ``teleop-sim run`` of this case in a subprocess."""
    samples: int = 1
    """Measurements per repetition: the delay pair is compared at a ~1 % effect, below the
    noise of a shared machine, so its cheap 1-DOF runs are sampled more often."""


def _delay(seconds: float) -> tuple[str, ...]:
    line = f'{{ kind = "constant", delay = {seconds!r} }}'
    return (f"channel.forward={line}", f"channel.backward={line}")


CASES: tuple[BenchCase, ...] = (
    BenchCase("pd_1dof", "imaida_sim_case2",
              "1-DOF Type B PD rig pushing a held mass (Imaida & Senda Table 4 case 2)"),
    BenchCase("pd_2dof_peg", "imaida_peg_case2",
              "2-DOF planar arm, Type B PD, peg-in-hole contact (Imaida & Senda Table 6)",
              cli=True),
    BenchCase("impedance_2dof", "do_namerikawa_free",
              "Do & Namerikawa task-space impedance with Pinocchio terms (free motion)"),
    BenchCase("delay_1ms", "imaida_sim_case2", "pd_1dof with 1 ms delays", _delay(0.001),
              record=False, samples=3),
    BenchCase("delay_10s", "imaida_sim_case2", "pd_1dof with 10 s delays", _delay(10.0),
              record=False, samples=3),
)


@dataclass(frozen=True)
class Budget:
    name: str
    description: str
    limit: float
    case: str | None = None


BUDGETS: tuple[Budget, ...] = (
    Budget("pd_2dof_peg_vs_floor", "2-DOF peg-in-hole PD run within 3x the floor", 3.0,
           "pd_2dof_peg"),
    Budget("impedance_2dof_vs_floor", "Pinocchio impedance run within 5x the floor", 5.0,
           "impedance_2dof"),
    Budget("delay_10s_vs_1ms", "10 s delay costs at most 10% more than 1 ms", 1.10),
    Budget("recording_overhead", "Rerun recording adds at most 30% (worst case)", 1.30),
    Budget("cli_run_vs_loop", "whole `teleop-sim run` minus start-up within 1.25x its loop",
           1.25, "pd_2dof_peg"),
    Budget("startup_s", "start-up (`teleop-sim validate` of the scenario) within 0.6 s", 0.6,
           "pd_2dof_peg"),
)


def _us_per_ms(wall_s: float, sim_s: float) -> float:
    return wall_s * 1e6 / (sim_s * 1e3) if sim_s > 0 else math.nan


def _recorder() -> tuple[Any, str]:
    """(record_result, "") or (None, why it is unavailable)."""
    try:
        from teleop_sim.apps.recording import record_result
    except ImportError as exc:
        return None, f"teleop_sim.apps.recording is not available ({exc})"
    return record_result, ""


def _replay_floor(world: Any, state0: np.ndarray, result: Any, substeps: int) -> float:
    """Wall s of MuJoCo replaying the run's own actuation, open loop, in C (``mujoco.rollout``).

    The at-rest floor (:func:`_floor`) steps an arm that never moves or touches anything; a run
    with contacts (the peg-in-hole) costs MuJoCo more per step than that. Replaying the recorded
    actuator forces and hand/tool forces from the same initial state gives the physics cost of
    the same motion with no Python in the loop — the floor the budgets are meant against. Open
    loop, the replay drifts from the closed-loop run, but it makes the same kind of motion and
    contacts.
    """
    import mujoco
    from mujoco import rollout

    m = world.model
    n = int(result["t"].size)
    ctrl = np.concatenate([result["master.tau"], result["slave.tau"]], axis=1)
    xfrc = np.zeros((n, m.nbody, 6))
    xfrc[:, world.master.body, :3] = result["operator.hand_force"]
    xfrc[:, world.slave.body, :2] = result["slave.external_force"]
    control = np.concatenate([ctrl, xfrc.reshape(n, -1)], axis=1)
    control = np.repeat(control, substeps, axis=0)[None]
    spec = int(mujoco.mjtState.mjSTATE_CTRL) | int(mujoco.mjtState.mjSTATE_XFRC_APPLIED)
    d = mujoco.MjData(m)
    state = np.zeros((1, control.shape[1], mujoco.mj_stateSize(m, int(
        mujoco.mjtState.mjSTATE_FULLPHYSICS))))
    sensordata = np.zeros((1, control.shape[1], m.nsensordata))
    t0 = time.perf_counter()
    rollout.rollout(m, d, state0[None], control, control_spec=spec, state=state,
                    sensordata=sensordata)
    return time.perf_counter() - t0


def _initial_state(world: Any) -> np.ndarray:
    import mujoco

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(world.model, spec))
    mujoco.mj_getState(world.model, world.data, state, spec)
    return state


def _floor(world: Any, n_steps: int) -> float:
    """Wall s of ``n_steps`` bare ``mj_step`` calls on a copy of the world's initial data."""
    import mujoco

    m = world.model
    d = copy.copy(world.data)  # an independent MjData: the simulation's own stays untouched
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(n_steps):
        step(m, d)
    return time.perf_counter() - t0


def _arms_floor(sim: Any, n_steps: int) -> float:
    """Wall s of ``n_steps`` bare ``mj_step`` calls on the same two arms (hand and tool welded)
    without the environment: no contact, no Python control — what the loop costs on top of
    stepping the arms themselves."""
    import mujoco

    from teleop_sim.core.world import build_world

    sc = sim.scenario
    mass = sc.operator.impedance.mass
    world = build_world(*sim.builds, timestep=sc.scenario.physics_timestep,
                        hand_mass=float(mass[0] if isinstance(mass, list) and mass else
                                        (0.0 if isinstance(mass, list) else mass)),
                        environment=None)
    m, d = world.model, mujoco.MjData(world.model)
    mujoco.mj_setState(m, d, _initial_state(world), mujoco.mjtState.mjSTATE_FULLPHYSICS)
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(n_steps):
        step(m, d)
    return time.perf_counter() - t0


def _cli_run(scenario: Any, overrides: Sequence[str]) -> dict[str, float]:
    """Wall s of a whole ``teleop-sim run`` (subprocess), of ``teleop-sim validate`` of the
    same scenario (the start-up: imports, loading, validation), and the run's own loop time
    (``wall_time_s`` of its metrics.json)."""
    import json
    import subprocess

    sets = [a for o in overrides for a in ("--set", o)]
    cmd = [sys.executable, "-m", "teleop_sim.apps.cli"]
    with tempfile.TemporaryDirectory(prefix="teleop-bench-cli-") as tmp:
        t0 = time.perf_counter()
        subprocess.run([*cmd, "validate", scenario, *sets], check=True, capture_output=True)
        startup = time.perf_counter() - t0
        t0 = time.perf_counter()
        subprocess.run([*cmd, "run", scenario, *sets, "--out", tmp, "--quiet", "--rerun", "off"],
                       check=False, capture_output=True)
        whole = time.perf_counter() - t0
        folder = next(Path(tmp).iterdir())
        loop = float(json.loads((folder / "metrics.json").read_text())["wall_time_s"])
    return {"run_s": whole, "startup_s": startup, "loop_s": loop}


@dataclass
class _Prepared:
    """A case whose scenario loaded and built: ready to be timed."""

    case: BenchCase
    scenario: Any
    sim_s: float
    record: Any
    record_reason: str
    best: dict[str, float]
    result: Any = None
    rec_error: str = ""
    error: str = ""
    samples: int = 0  # measurements kept in best (the warm-up is not counted)
    overrides: tuple[str, ...] = ()
    cli: dict[str, float] | None = None  # best ratio's figures of the whole CLI run


def prepare_case(case: BenchCase, duration: float | None) -> _Prepared | dict[str, Any]:
    """Load and build once; a missing scenario/controller gives the ``skipped`` entry."""
    from teleop_sim.core.scenario import load_scenario
    from teleop_sim.engine.system import System

    try:
        base = load_scenario(case.scenario, case.overrides)
        sim_s = (min(base.scenario.duration, FULL_DURATION_CAP) if duration is None
                 else duration)
        overrides = (*case.overrides, f"scenario.duration={sim_s!r}", "expect={}")
        scenario = load_scenario(case.scenario, overrides)
        System.build(scenario)  # fail here (skipped) rather than inside the timing loop
    except TeleopSimError as exc:
        return {**_head(case), "status": "skipped", "reason": str(exc)}
    record, reason = _recorder() if case.record else (None, "not measured for this case")
    best = dict.fromkeys(("build", "floor", "rest_floor", "arms_floor", "loop", "run", "record"),
                         math.inf)
    return _Prepared(case, scenario, sim_s, record, reason, best, overrides=overrides)


def _head(case: BenchCase) -> dict[str, Any]:
    return {"status": "ok", "reason": "", "scenario": case.scenario,
            "description": case.description}


def measure_once(p: _Prepared) -> None:
    """One repetition of one case: build, floor, run, recording; keeps the minima in p.best."""
    from teleop_sim.engine.system import System

    best = p.best
    try:
        gc.collect()
        t0 = time.perf_counter()
        sim = System.build(p.scenario)
        best["build"] = min(best["build"], time.perf_counter() - t0)
        best["rest_floor"] = min(best["rest_floor"],
                                 _floor(sim.world, sim.n_ticks * sim.substeps))
        best["arms_floor"] = min(best["arms_floor"], _arms_floor(sim, sim.n_ticks * sim.substeps))
        state0 = _initial_state(sim.world)
        gc.collect()
        t0 = time.perf_counter()
        result = sim.run()
        best["run"] = min(best["run"], time.perf_counter() - t0)
        best["loop"] = min(best["loop"], result.wall_time_s)
        best["floor"] = min(best["floor"], _replay_floor(sim.world, state0, result,
                                                         sim.substeps))
        p.result = result
        p.samples += 1
        if p.case.cli:
            cli = _cli_run(p.case.scenario, p.overrides)
            ratio = (cli["run_s"] - cli["startup_s"]) / cli["loop_s"]
            if p.cli is None or ratio < p.cli["ratio"]:
                p.cli = {**cli, "ratio": ratio}
    except Exception as exc:  # the bench reports a failing case and goes on with the others
        p.error = f"{type(exc).__name__}: {exc}"
        return
    if p.record is None or p.rec_error:
        return
    with tempfile.TemporaryDirectory(prefix="teleop-bench-") as tmp:
        t0 = time.perf_counter()
        try:
            p.record(result, Path(tmp), mode="save")
        except Exception as exc:  # a broken recorder is reported, not fatal
            p.rec_error = f"{type(exc).__name__}: {exc}"
        best["record"] = min(best["record"], time.perf_counter() - t0)


def summarize_case(p: _Prepared, profile: bool = False) -> dict[str, Any]:
    """The report entry of a measured case (module docstring)."""
    out = _head(p.case)
    if p.error or p.result is None:
        return {**out, "status": "error", "reason": p.error or "not measured"}
    best, result = p.best, p.result
    done_s = result.sim_time_s  # a diverged run stops early: normalise by what was simulated
    floor = _us_per_ms(best["floor"], done_s)  # the replay covers exactly the simulated ticks
    rest_floor = _us_per_ms(best["rest_floor"] * done_s / p.sim_s, done_s)
    arms_floor = _us_per_ms(best["arms_floor"] * done_s / p.sim_s, done_s)
    run = _us_per_ms(best["run"], done_s)
    loop = _us_per_ms(best["loop"], done_s)
    out.update(
        samples=p.samples, sim_time_s=done_s, ticks=int(result["t"].size),
        substeps=p.scenario.scenario.substeps, diverged=bool(result.diverged),
        build_s=best["build"], floor_us_per_ms=floor, rest_floor_us_per_ms=rest_floor,
        loop_us_per_ms=loop, run_us_per_ms=run,
        rtf=done_s / best["run"] if best["run"] > 0 else math.inf,
        ratio_to_floor=run / floor, loop_ratio_to_floor=loop / floor,
        arms_floor_us_per_ms=arms_floor, ratio_to_arms_floor=run / arms_floor,
        cli=p.cli,
    )
    if p.record is None:
        out["recording"] = {"status": "skipped", "reason": p.record_reason,
                            "record_us_per_ms": None, "ratio": None}
    elif p.rec_error:
        out["recording"] = {"status": "error", "reason": p.rec_error, "record_us_per_ms": None,
                            "ratio": None}
    else:
        out["recording"] = {"status": "ok", "reason": "",
                            "record_us_per_ms": _us_per_ms(best["record"], done_s),
                            "ratio": (best["run"] + best["record"]) / best["run"]}
    if profile:
        out["profile"] = profile_case(p.scenario)
    return out


def profile_case(scenario: Any, top: int = 12) -> list[dict[str, Any]]:
    """cProfile of one :meth:`System.run`: the ``top`` functions by own time, µs per tick."""
    import cProfile
    import pstats

    from teleop_sim.engine.system import System

    sim = System.build(scenario)
    prof = cProfile.Profile()
    prof.enable()
    sim.run()
    prof.disable()
    stats = pstats.Stats(prof)
    ticks = max(1, sim.n_ticks)
    rows = []
    for (file, line, func), (_cc, ncalls, tottime, cumtime, _) in stats.stats.items():
        rows.append({"function": f"{Path(file).name}:{line}({func})", "calls": ncalls,
                     "own_us_per_tick": tottime * 1e6 / ticks,
                     "cum_us_per_tick": cumtime * 1e6 / ticks})
    rows.sort(key=lambda r: r["own_us_per_tick"], reverse=True)
    return rows[:top]


def _budgets(cases: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    def ok(name: str) -> dict[str, Any] | None:
        c = cases.get(name)
        return c if c is not None and c["status"] == "ok" else None

    out: dict[str, dict[str, Any]] = {}
    for b in BUDGETS:
        value, case = None, b.case
        if b.name in ("cli_run_vs_loop", "startup_s"):
            c = ok(b.case)
            key = "ratio" if b.name == "cli_run_vs_loop" else "startup_s"
            value = c["cli"][key] if c and c.get("cli") else None
        elif b.case is not None:
            c = ok(b.case)
            value = c["ratio_to_floor"] if c else None
        elif b.name == "delay_10s_vs_1ms":
            short, long = ok("delay_1ms"), ok("delay_10s")
            if short and long:
                # each run against the floor measured beside it: the same physics, so the ratio
                # of ratios is the delay's own cost, free of the machine's speed drifting
                # between the two cases on a shared machine
                value = long["ratio_to_floor"] / short["ratio_to_floor"]
        elif b.name == "recording_overhead":
            ratios = {n: c["recording"]["ratio"] for n, c in cases.items()
                      if c["status"] == "ok" and c["recording"]["status"] == "ok"}
            if ratios:
                case = max(ratios, key=lambda n: ratios[n])
                value = ratios[case]
        out[b.name] = {"description": b.description, "value": value, "limit": b.limit,
                       "pass": None if value is None else bool(value <= b.limit), "case": case}
    return out


def _versions() -> dict[str, str]:
    import mujoco
    import numpy

    from teleop_sim import __version__

    out = {"python": platform.python_version(), "numpy": numpy.__version__,
           "mujoco": mujoco.__version__, "teleop_sim": __version__}
    try:
        import pinocchio

        out["pinocchio"] = pinocchio.__version__
    except ImportError:
        out["pinocchio"] = "not installed"
    return out


def run_bench(*, quick: bool = False, duration: float | None = None, repeat: int | None = None,
              cases: Sequence[str] | None = None, profile: bool = False,
              progress: Any = None) -> dict[str, Any]:
    """Measure the cases (all, or those named) and return the report (module docstring)."""
    from teleop_sim.core.errors import ConfigError

    chosen = list(CASES)
    if cases:
        known = {c.name: c for c in CASES}
        unknown = [n for n in cases if n not in known]
        if unknown:
            raise ConfigError(f"unknown bench case(s) {unknown}; expected some of "
                              f"{', '.join(known)}")
        chosen = [known[n] for n in cases]
    if duration is not None and not (duration > 0 and math.isfinite(duration)):
        raise ConfigError(f"--duration = {duration}; expected a simulated time > 0 (s)")
    reps = repeat if repeat is not None else (QUICK_REPEAT if quick else FULL_REPEAT)
    if reps < 1:
        raise ConfigError(f"--repeat = {reps}; expected an integer >= 1")
    forced = duration if duration is not None else (QUICK_DURATION if quick else None)
    entries: dict[str, _Prepared | dict[str, Any]] = {
        case.name: prepare_case(case, forced) for case in chosen}
    ready = [e for e in entries.values() if isinstance(e, _Prepared)]
    if ready:
        measure_once(ready[0])  # warm-up (first-call costs, caches); its timings are dropped
        ready[0].best = dict.fromkeys(ready[0].best, math.inf)
        ready[0].samples = 0
    # interleaved: repetition r of every case before repetition r + 1 of any, so slow phases
    # of a noisy machine hit all cases alike and the best-of-N minima stay comparable
    for r in range(reps):
        for p in ready:
            if progress is not None:
                progress(f"{p.case.name} ({r + 1}/{reps})")
            for _ in range(p.case.samples):
                if not p.error:
                    measure_once(p)
    results = {name: summarize_case(e, profile) if isinstance(e, _Prepared) else e
               for name, e in entries.items()}
    budgets = _budgets(results)
    measured = [b["pass"] for b in budgets.values() if b["pass"] is not None]
    return {
        "schema": SCHEMA, "quick": quick, "repeat": reps, "duration_s": forced,
        "versions": _versions(), "platform": platform.platform(), "cpus": os.cpu_count(),
        "cases": results, "budgets": budgets,
        "all_pass": all(measured) if measured else None,
    }


def _f(v: float | None, fmt: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, fmt)


def format_report(report: dict[str, Any]) -> str:
    """The human-readable table of a :func:`run_bench` report."""
    v = report["versions"]
    dur = (f"{report['duration_s']:g} s simulated" if report["duration_s"] is not None
           else f"scenario durations (at most {FULL_DURATION_CAP:g} s)")
    lines = [f"teleop-sim bench: {dur}, best of {report['repeat']}; mujoco {v['mujoco']}, "
             f"pinocchio {v['pinocchio']}, python {v['python']}",
             "", f"{'case':16s} {'us/sim-ms':>10s} {'RTF':>8s} {'x floor':>8s} "
                 f"{'loop x floor':>13s} {'floor us/ms':>12s} {'x arms':>7s} {'build s':>8s} "
                 f"{'recording':>10s}"]
    for name, c in report["cases"].items():
        if c["status"] != "ok":
            lines.append(f"{name:16s} {c['status']}: {c['reason']}")
            continue
        r = c["recording"]
        rec = f"{r['ratio']:.2f}x" if r["status"] == "ok" else r["status"]
        note = "  (diverged: shorter run)" if c["diverged"] else ""
        lines.append(f"{name:16s} {_f(c['run_us_per_ms'], '10.1f')} {_f(c['rtf'], '7.1f')}x "
                     f"{_f(c['ratio_to_floor'], '8.2f')} {_f(c['loop_ratio_to_floor'], '13.2f')} "
                     f"{_f(c['floor_us_per_ms'], '12.2f')} {_f(c['ratio_to_arms_floor'], '7.2f')} "
                     f"{_f(c['build_s'], '8.3f')} {rec:>10s}{note}")
        if c.get("cli"):
            cl = c["cli"]
            lines.append(f"{'':16s} teleop-sim run: {cl['run_s']:.2f} s, start-up "
                         f"{cl['startup_s']:.2f} s, loop {cl['loop_s']:.2f} s: "
                         f"(run - start-up) / loop = {cl['ratio']:.2f}")
    skipped_rec = {c["recording"]["reason"] for c in report["cases"].values()
                   if c["status"] == "ok" and c["recording"]["status"] != "ok"
                   and c["recording"]["reason"] != "not measured for this case"}
    for reason in sorted(skipped_rec):
        lines.append(f"recording: {reason}")
    lines += ["", "budgets:"]
    for b in report["budgets"].values():
        tag = "SKIP" if b["pass"] is None else ("PASS" if b["pass"] else "OVER")
        where = f" [{b['case']}]" if b["case"] else ""
        lines.append(f"  {tag:4s}  {b['description']}: {_f(b['value'], '.2f')} "
                     f"(limit {b['limit']:g}){where}")
    for name, c in report["cases"].items():
        if c.get("profile"):
            lines += ["", f"profile {name} (own time, us per tick):"]
            for p in c["profile"]:
                lines.append(f"  {p['own_us_per_tick']:8.2f}  {p['cum_us_per_tick']:8.2f}  "
                             f"{p['calls']:>8d}  {p['function']}")
    return "\n".join(lines)


def progress_to_stderr(name: str) -> None:
    if sys.stderr.isatty():
        print(f"bench: measuring {name} ...", file=sys.stderr, flush=True)
