"""Zero-delay scenarios converge: each at its own Δt within 3 % of the same scenario at Δt/20.

Every shipped scenario with zero-delay links (both lines a constant 0 s: the same-sample exchange of
:mod:`teleop_sim.core.channel.exchange`), and the same with its environment's mass, damping and
stiffness ×100 where it has such an environment, is run twice: as shipped (control period Δt, its
physics substeps) and with the control period and the physics step both divided by 20 (same
substeps). The two runs are compared in the scenario's own asserted quantities (its ``[expect]``
table), evaluated on both runs by :func:`teleop_sim.core.expect.quantity_value`.

Tolerance, 3 % (the issue's figure), of:

- the Δt/20 value, for a claim that a quantity equals a nonzero number (``approx`` with a
  target ≠ 0) and for the substitute statistics below;
- the full scale of the signal the quantity is measured on (max |signal| over the Δt/20 run;
  for the position-error metrics max ‖x_m‖, for force tracking max ‖f_m‖), for a claim that a
  quantity is zero or small (a zero target, an ``lt`` bound): such a quantity is itself a
  discretisation residual (x_m − x_s of an ideal coupling is 0 in continuous time), so only
  its size against what it is an error of can converge to within 3 %.

Cost (the suite runs on 2 shared cores): a Δt/20 run has 20× the ticks. The Fig. 8 files (3 s,
1-DOF) run whole, in the default selection. The others are marked slow and run a prefix that
holds their dynamics, on the quantities that the prefix contains:

- Yokokohji Sec. VII tasks (6 s at 1.68 ms with 4 physics substeps, scripted operators): task 1
  and task 3 the first 2 s (the first LED move; the first sponge push), task 2 the first 3 s
  (approach, impact on the plate, the steady 10 N push of 2-3 s). A whole-run metric is then
  evaluated over the prefix.
- Delgado Sec. 5 (1-DOF linear loops): the 5 s zero files whole; the 30 s sine files the first
  2.5 s (half a period of the sine force, up to its first crest), the ramp files the first 5 s
  (the rise, and 3 s to settle: γ-4C at its statics, PE drifting). Their asserted steady state
  over 20-30 s and their contact phase (10-18 s) lie outside the prefix; the steady state is
  replaced by the same statistics of the prefix (std of x_m and x_s over 0-2.5 s; the ramp's
  x_m at 5 s and mean ẋ_m over 4.5-5 s: γ-4C's is 0, a residual), and a whole-run metric over
  the prefix is a free-motion tracking residual (compared to full scale). The steady state
  itself is asserted against the continuous-time closed form, the Δt → 0 limit, by the files
  (2 %, 1 % for γ-4C).

Environments scaled ×100: Fig. 8's grasped object (3 kg, 1 N·s/m, 50 N/m → 300, 100, 5000) and
Sec. VII's sponge (block 10 g, 5 N·s/m, 300 N/m). Task 2's rigid plate and the Delgado files
have no mass, damping or stiffness to scale, task 1 no environment.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from teleop_sim.core.environments import plate_mass
from teleop_sim.core.expect import Quantity, parse_expectations, parse_quantity, quantity_value
from teleop_sim.core.scenario import Scenario, load_scenario
from teleop_sim.engine.result import Result
from teleop_sim.engine.system import run

from .conftest import REPO

REL = 0.03  # the 3 %

_SWING = (("std(master.q[0]) @ 0:2.5", True), ("std(slave.q[0]) @ 0:2.5", True))
# (quantity, relative to its value?) standing in for claims outside a Delgado prefix
DELGADO_SUBSTITUTES = {
    "delgado_sine_pe": _SWING, "delgado_sine_3ci": _SWING, "delgado_sine_3cii": _SWING,
    "delgado_sine_g4c": _SWING, "delgado_mismatch_g4c": _SWING,
    "delgado_ramp_pe": (("master.q[0] @ 5.0", True), ("mean(master.qd[0]) @ 4.5:5", True)),
    "delgado_ramp_g4c": (("master.q[0] @ 5.0", True), ("mean(master.qd[0]) @ 4.5:5", False)),
}

# (file, environment scale, prefix duration in s or None for the whole run)
FIG8 = [(f"yokokohji_fig8_case{c}", s, None) for c in (1, 2, 3) for s in (1.0, 100.0)]
TASKS = [
    ("yokokohji_task1_free_conventional", 1.0, 2.0),
    ("yokokohji_task1_free_kappa0", 1.0, 2.0),
    ("yokokohji_task1_free_kappa08", 1.0, 2.0),
    ("yokokohji_task2_plate_conventional", 1.0, 3.0),
    ("yokokohji_task2_plate_kappa08", 1.0, 3.0),
    *[(f"yokokohji_task3_sponge_{k}", s, 2.0) for k in ("conventional", "kappa08")
      for s in (1.0, 100.0)],
]
DELGADO = [
    *[(f"delgado_{n}", 1.0, 2.5) for n in ("sine_pe", "sine_3ci", "sine_3cii", "sine_g4c",
                                           "mismatch_g4c")],
    ("delgado_ramp_pe", 1.0, 5.0), ("delgado_ramp_g4c", 1.0, 5.0),
    ("delgado_zero_pe", 1.0, None), ("delgado_zero_g4c", 1.0, None)]

# The one asserted quantity that does not come within 3 %, checked for what it is instead:
# case 2's x_m − x_s (0 in continuous time) holding the ×100 object (300 kg: the arms move
# 2 mm while the forces are ~100× case 2's) is 2.0e-4 m at 1 ms and 9.9e-6 m at 50 µs, 10 %
# and 0.5 % of the stroke. Its cause, exactly (test_fig8_case2_residual_is_the_force_sample_lag):
# subtracting (66) from (65) with the arms' dynamics leaves ë + k1 ė + k2 e = (2/m)(f_ms − f̃_ms),
# where f̃_ms is the force the controllers used (the sensors' reading, one physics step old: MuJoCo
# computes interaction forces in the acceleration stage of the step they act in) and f_ms the force
# during the step; the accelerations' lag cancels between the two sides. The force during tick k
# depends on the torque computed from the reading, so a sampled controller cannot have it:
# f_ms − f̃_ms = Δt ḟ_ms + O(Δt²), first order, 100× larger with the ×100 object. Asserted: the
# ratio of the two residuals is 20 (±20 %), i.e. the error goes to zero linearly.
FIRST_ORDER_ONLY = {("yokokohji_fig8_case2", 100.0, "max_position_error")}

# Known deviation, not from the exchange (a one-tick zero delay gives the same): task 2 with
# κ = 0.8 holds the rigid plate steadily as shipped (1.68 ms, 4 physics substeps), but at Δt/20
# (84 µs, physics 21 µs) it bounces off the plate: slave force 0 to 4800 N, off the plate in 99 %
# of the ticks over 1.5-3 s. That hold is marginal at any setting
# (test_task2_kappa08_hold_of_the_plate_is_marginal): the scheme feeds κM̄ẍ_ms back through a
# 19.8 Hz filter of the differentiated velocity, which keeps commanding an impact's deceleration
# for ~1/(2π·19.8 Hz) = 8 ms and can throw the arms back off the plate (positive acceleration
# feedback of gain κ); whether it does depends on the impact's details — sampled faster it
# bounces, and at 1.68 ms it bounces with 16 or 40 physics substeps. κ = 0.4 and 0.6 hold
# everywhere tried; the paper found κ = 0.8 "the actual upper bound ... due to the delay of
# acceleration signals".
KNOWN = {("yokokohji_task2_plate_kappa08", 1.0): "κ = 0.8 bounces on the rigid plate at Δt/20"}


def _variant(s: Scenario, div: int, scale: float, duration: float | None, *,
             control: bool = True) -> Scenario:
    """The scenario with its physics step (and, if ``control``, its control period) / div, the
    environment's mass, damping and stiffness × scale, cut to ``duration`` s (None: whole)."""
    meta = s.scenario.model_copy(update={
        "control_period": s.scenario.control_period / (div if control else 1),
        "physics_timestep": s.scenario.physics_timestep / div,
        **({} if duration is None else {"duration": duration})})
    update: dict = {"scenario": meta}
    if scale != 1.0:
        env = s.slave.environment
        scaled = {k: getattr(env, k) * scale for k in ("damping", "stiffness")}
        # a compliant object's plate mass defaults to None (environments.plate_mass): scale the
        # mass it has at the file's own timestep
        mass = env.mass if env.mass is not None else plate_mass(env, s.scenario.physics_timestep)
        scaled["mass"] = mass * scale
        update["slave"] = s.slave.model_copy(update={"environment": env.model_copy(
            update=scaled)})
    return s.model_copy(update=update)


def _full_scale(q: Quantity, r: Result) -> float:
    """max |signal| of what q is measured on (module docstring)."""
    if q.is_signal:
        x = np.asarray(r.arrays[q.signal], dtype=float)
        if x.ndim > 1:
            x = x[:, q.index] if q.index is not None else np.linalg.norm(x, axis=1)
        return float(np.max(np.abs(x)))
    if "position_error" in q.signal:
        sig = "master.x" if q.signal.endswith("_task") else "master.q"
        return float(np.max(np.linalg.norm(r.arrays[sig], axis=1)))
    if "force_tracking" in q.signal:
        return float(np.max(np.linalg.norm(r.arrays["master.f"], axis=1)))
    return abs(float(r.metrics[q.signal]))


def _quantities(s: Scenario, name: str, duration: float | None) -> list[tuple[Quantity, bool]]:
    """(quantity, relative to its value?) of the file's claims that the run contains."""
    out = []
    for q, check in parse_expectations(s.expect, file=name):
        if q.signal in ("diverged", "completed"):
            continue
        if duration is not None and max(t for t in (q.t0, q.t1, 0.0) if t is not None) \
                > duration + 1e-9:
            continue  # outside the prefix (replaced by a substitute below)
        relative = "approx" in check and check["approx"] != 0.0
        if duration is not None and name.startswith("delgado_") and q.t0 is None:
            relative = False  # a whole-run metric over a free-motion prefix: a residual
        out.append((q, relative))
    subs = DELGADO_SUBSTITUTES.get(name, ()) if duration is not None else ()
    out += [(parse_quantity(t, file=name), rel) for t, rel in subs]
    return out


def _params(cases: list[tuple[str, float, float | None]], slow: bool) -> list:
    out = []
    for n, s, d in cases:
        marks = [pytest.mark.slow] if slow else []
        if (n, s) in KNOWN:
            marks.append(pytest.mark.xfail(strict=True, reason=KNOWN[(n, s)]))
        out.append(pytest.param(n, s, d, id=f"{n}{'' if s == 1.0 else f'_x{s:g}'}",
                                marks=marks))
    return out


@pytest.mark.parametrize(("name", "scale", "duration"),
                         _params(FIG8, False) + _params(TASKS, True) + _params(DELGADO, True))
def test_zero_delay_scenario_converges(name: str, scale: float, duration: float | None) -> None:
    s = load_scenario(REPO / "scenarios" / f"{name}.toml")
    assert s.channel.forward.kind == s.channel.backward.kind == "constant"
    assert s.channel.forward.delay == s.channel.backward.delay == 0.0
    coarse = run(_variant(s, 1, scale, duration))
    fine = run(_variant(s, 20, scale, duration))
    problems = _compare(s, name, scale, duration, coarse, fine)
    assert not problems, "\n".join(problems)


def _compare(s: Scenario, name: str, scale: float, duration: float | None, coarse: Result,
             fine: Result) -> list[str]:
    """The asserted quantities (module docstring) that differ by more than 3 %."""
    assert coarse.completed and fine.completed
    quantities = _quantities(s, name, duration)
    assert quantities, "nothing to compare"
    problems = []
    for q, relative in quantities:
        a, b = quantity_value(q, coarse), quantity_value(q, fine)
        assert math.isfinite(a) and math.isfinite(b), q.text
        if (name, scale, q.text) in FIRST_ORDER_ONLY:
            assert a / b == pytest.approx(20.0, rel=0.2), q.text
            continue
        ref = abs(b) if relative else _full_scale(q, fine)
        if abs(a - b) > REL * ref:
            of = "the value" if relative else "full scale"
            problems.append(f"{q.text}: {a:.6g} at Δt, {b:.6g} at Δt/20 "
                            f"({abs(a - b) / ref:.1%} of {of})")
    return problems


def test_every_shipped_zero_delay_scenario_is_covered() -> None:
    shipped = set()
    for path in sorted((REPO / "scenarios").glob("*.toml")):
        s = load_scenario(path)
        lines = (s.channel.forward, s.channel.backward)
        if all(ln.kind == "constant" and ln.delay == 0.0 for ln in lines):
            shipped.add(path.stem)
    covered = {n for n, _, _ in FIG8 + TASKS + DELGADO}
    assert shipped == covered


@pytest.mark.parametrize("scale", [1.0, 100.0])
def test_fig8_case2_residual_is_the_force_sample_lag(scale: float) -> None:
    # FIRST_ORDER_ONLY's cause, as an identity on the 1 ms run: with e = x_m − x_s, (65) − (66)
    # and the arms' dynamics give ë + k1 ė + k2 e = (2/m)(f_ms − f̃_ms), f_ms = (f_m + f_s)/2 the
    # forces during each physics step (recorded master.f, slave.f) and f̃_ms what the controllers
    # used (their traces ctrl.f: the same forces one step earlier). Measured: residual 4e-15
    # against a forcing peak of 1.3e-2 / 2.1e-2 m/s², so nothing else (exchange, accelerations,
    # integration) opens the error; bound 1e-9 of the forcing's peak (round-off). And that
    # forcing is first order: its peak is (2/m) max|Δf| with Δf the tick-to-tick change of f_ms.
    s = load_scenario(REPO / "scenarios" / "yokokohji_fig8_case2.toml")
    scheme = s.controller["scheme"]
    k1, k2, m = scheme["k1"], scheme["k2"], s.master.params["mass"]
    assert s.slave.params["mass"] == m  # (65)-(66) with m_m = m_s
    r = run(_variant(s, 1, scale, None))
    a = r.arrays
    e = a["master.q"][:, 0] - a["slave.q"][:, 0]
    ed = a["master.qd"][:, 0] - a["slave.qd"][:, 0]
    edd = a["master.qdd"][:, 0] - a["slave.qdd"][:, 0]
    f_ms = 0.5 * (a["master.f"][:, 0] + a["slave.f"][:, 0])
    used = 0.5 * (a["master.ctrl.f"] + a["slave.ctrl.f"])
    np.testing.assert_array_equal(used[1:], f_ms[:-1])  # the reading is one step old
    forcing = (2.0 / m) * (f_ms - used)
    residual = edd + k1 * ed + k2 * e - forcing
    assert np.max(np.abs(residual)) <= 1e-9 * np.max(np.abs(forcing))
    assert np.max(np.abs(e)) > 1e-5  # and it is what the claim measures (1.2e-4 / 2.0e-4 m)


@pytest.mark.slow
def test_task2_conventional_converges_in_the_physics_step() -> None:
    # The physics of the rigid-plate task converges: the paper's 1.68 ms sampling kept, the
    # physics step 0.42 ms → 21 µs, the file's asserted quantities over the first 3 s (approach,
    # impact, steady push) within 3 % by the same rules as above (measured: max(slave.q)
    # 0.15008 / 0.15011 rad, f_s 3.0000 / 3.0000 N·m, max error 25.0006 / 25.0006 mrad; the same
    # at every physics step from 1 to 80 substeps). κ = 0.8 is not: see the next test.
    name = "yokokohji_task2_plate_conventional"
    s = load_scenario(REPO / "scenarios" / f"{name}.toml")
    coarse = run(_variant(s, 1, 1.0, 3.0, control=False))
    fine = run(_variant(s, 20, 1.0, 3.0, control=False))
    problems = _compare(s, name, 1.0, 3.0, coarse, fine)
    assert not problems, "\n".join(problems)


def _off_plate(r: Result, t0: float = 1.5, t1: float = 3.0) -> float:
    """Fraction of the ticks in [t0, t1] s of the steady push with no contact force."""
    t = r.arrays["t"]
    w = (t >= t0) & (t <= t1)
    return float(np.mean(np.linalg.norm(r.arrays["slave.f"][w], axis=1) == 0.0))


@pytest.mark.slow
def test_task2_kappa08_hold_of_the_plate_is_marginal() -> None:
    # KNOWN, measured (3 s runs): κ = 0.8 holds the rigid plate or bounces off it depending on
    # the details of the impact. At the paper's 1.68 ms sampling it holds at 1-10 substeps
    # (the file: 4, 0.42 ms), at 20 and at 80, but bounces at 16 (105 µs: off the plate in 83 %
    # of the push's ticks) and 40; sampled at 0.84 ms it bounces (98.6 %), at Δt/20 too (99 %).
    # Contact constants do not cure it (a harder impedance, 4 ms or a damping ratio 2 each
    # bounce at some step), κ = 0.4 and 0.6 hold at every one of these settings: the κM̄ẍ_ms
    # feedback through the 19.8 Hz filter keeps commanding an impact's deceleration for ~8 ms
    # and can throw the arms back off the plate, a bouncing cycle beside the steady hold — the
    # paper's "κ = 0.8 was the actual upper bound ... due to the delay of acceleration signals".
    # Bounds: 0 ticks off for a hold; > 50 % for a bounce (contact lost most of the time).
    s = load_scenario(REPO / "scenarios" / "yokokohji_task2_plate_kappa08.toml")

    def at(period: float, physics: float, kappa: float = 0.8) -> float:
        c = {**s.controller, "scheme": {**s.controller["scheme"], "kappa": kappa}}
        meta = s.scenario.model_copy(update={"control_period": period,
                                             "physics_timestep": physics, "duration": 3.0})
        return _off_plate(run(s.model_copy(update={"scenario": meta, "controller": c})))

    assert at(0.00168, 0.00042) == 0.0  # the file
    assert at(0.00168, 0.000105) > 0.5
    assert at(0.00084, 0.00042) > 0.5
    for kappa in (0.4, 0.6):
        assert at(0.00168, 0.000105, kappa) == 0.0, kappa
        assert at(0.00084, 0.00042, kappa) == 0.0, kappa
