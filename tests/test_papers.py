"""The papers' claims that compare scenarios, and their analytic numbers, one section per paper.

Every scenario file asserts its own claims in ``[expect]`` (``tests/test_scenarios.py``); what
compares two runs (Type A vs Type B, with vs without vision, rigid vs elastic wall) or needs a
quantity the ``[expect]`` form cannot express (a frequency, a first-passage time, a difference of
two signals) lives here. Each section names its paper, the scenario files it reads and, per test,
the sentence, table or figure it checks. Runs are cached per test session (:func:`shipped`):
a scenario used by several tests runs once.

Sections: Imaida & Senda. (Other papers append their own sections below, in the same form.)
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from teleop_sim.core.scenario import load_scenario
from teleop_sim.engine.linear_model import analyze_scenario
from teleop_sim.engine.result import Result
from teleop_sim.engine.system import run

from .conftest import REPO


@cache
def shipped(name: str) -> Result:
    """Run ``scenarios/<name>.toml`` once per session."""
    return run(load_scenario(REPO / "scenarios" / f"{name}.toml"))


def window(result: Result, signal: str, column: int, t0: float, t1: float) -> np.ndarray:
    """Samples of ``signal[:, column]`` with t0 <= t <= t1 (s)."""
    t = result.arrays["t"]
    return result.arrays[signal][(t >= t0 - 1e-9) & (t <= t1 + 1e-9), column]


def dominant_frequency(x: np.ndarray, dt: float) -> float:
    """Frequency (Hz) of the largest peak of |FFT(x − mean x)|, zero-padded to 2^18 samples
    (bin 0.004 Hz at 1 kHz, far finer than the ±20 % "around 0.5 Hz" tested below)."""
    spectrum = np.abs(np.fft.rfft(x - x.mean(), n=1 << 18))
    freqs = np.fft.rfftfreq(1 << 18, dt)
    return float(freqs[1 + np.argmax(spectrum[1:])])


# =============================================================================================
# Imaida & Senda, "Performance improvement of the PD-based bilateral teleoperators with time
# delay by introducing relative D-control". Scenarios: imaida_sim_case1..4 (Table 4, Figs 7-8),
# imaida_appb_rigid_wall_a/b (Fig. 22), imaida_appb_damped_a/b (Fig. 23), imaida_exp1dof_case1..4
# (Table 5, Figs 10-12), imaida_peg_case1..4 (Table 6, Figs 15-20). Type A = grounded damping
# only (D2 = 0), Type B = grounded + relative damping.
# =============================================================================================

# The 1-DOF cases: Type A (D2 = 0) and Type B share K = 10 and T = 0.05 s in Secs. 3, 4 and
# App. B (linear units on the linear rig, rotary on the planar arm's shoulder), so |h11(0)| is
# 2.0 and 1.04 in all of them.
IMAIDA_1DOF = [
    *(f"imaida_sim_case{i}" for i in range(1, 5)),
    "imaida_appb_rigid_wall_a", "imaida_appb_rigid_wall_b",
    "imaida_appb_damped_a", "imaida_appb_damped_b",
    *(f"imaida_exp1dof_case{i}" for i in range(1, 5)),
]


@pytest.mark.parametrize("name", IMAIDA_1DOF)
def test_imaida_analysis_of_the_1dof_cases(name: str) -> None:
    # Sec. 3.1: "The magnitude of h11 at ω → 0 is 2.0 with a type A controller, while it is 1.04
    # with a type B controller." Closed form (Table 2) D1m + D1s + K (T1 + T2): exact in floats
    # up to rounding (1e-12); the sampled |h11(j·1e-4)| differs from it by O(ω²) ~ 1e-8.
    # Sec. 3.1 designs both to be stable: Type A meets (18) with equality, Type B meets (24)
    # (D1 = 0.02 >= D1_min = 0.0141), and Llewellyn's criteria hold on the analysis grid.
    from teleop_sim.engine.linear_model import model_from_scenario

    scenario = load_scenario(REPO / "scenarios" / f"{name}.toml")
    expected = 1.04 if scenario.controller["D2"] > 0 else 2.0
    report = analyze_scenario(scenario)
    assert report["h11_dc"] == pytest.approx(expected, rel=1e-12)
    assert report["imaida_24_satisfied"] and report["llewellyn_stable"]
    model, _ = model_from_scenario(scenario)
    assert abs(model.hybrid(np.array([1e-4]))[0, 0, 0]) == pytest.approx(expected, rel=1e-6)


def test_imaida_sim_type_b_moves_the_held_mass_faster() -> None:
    # Sec. 3.3: "the mass moves more quickly with the type B controller than the type A. This
    # result agrees with the low-frequency h11 value". At the end of the push (20 s) B is ahead;
    # at rest the displacements are impulse / |h11(0)|, so their ratio is 2.0 / 1.04 = 1.923.
    # Measured 9.6122 / 4.9997 = 1.9226 (B still creeps 3 mm); 1 % tolerance.
    a, b = shipped("imaida_sim_case1"), shipped("imaida_sim_case2")
    assert window(b, "slave.q", 0, 20, 20)[0] > window(a, "slave.q", 0, 20, 20)[0]
    ratio = window(b, "slave.q", 0, 39.9, 40).mean() / window(a, "slave.q", 0, 30, 40).mean()
    assert ratio == pytest.approx(2.0 / 1.04, rel=0.01)


def test_imaida_sim_slave_force_fluctuates_less_with_type_b() -> None:
    # Sec. 3.3: "The fluctuation of force at the slave arm is less with a type B controller, see
    # Fig. 7(b)." Peak-to-peak of f_s during the push after its first 2 s (the onset transient);
    # measured 0.63 N (A) and 0.22 N (B).
    fa = np.ptp(window(shipped("imaida_sim_case1"), "slave.f", 0, 12, 20))
    fb = np.ptp(window(shipped("imaida_sim_case2"), "slave.f", 0, 12, 20))
    assert fb < fa


def test_imaida_sim_wall_fluctuation_is_near_half_a_hertz_and_smaller_with_type_b() -> None:
    # Sec. 3.3: "Fluctuation of arm positions occurs around the frequency of 0.5 Hz and is
    # smaller with a type B controller." The master rings on the coupling spring: sqrt(K/M)/2π
    # = 0.503 Hz; "around" is taken as ±20 %. Measured 0.48 Hz for both; peak-to-peak of x_m
    # over 12-20 s 0.101 m (A) and 0.067 m (B).
    a, b = shipped("imaida_sim_case3"), shipped("imaida_sim_case4")
    for result in (a, b):
        f = dominant_frequency(window(result, "master.q", 0, 10, 20), 0.001)
        assert 0.4 < f < 0.6, (result.name, f)
    assert np.ptp(window(b, "master.q", 0, 12, 20)) < np.ptp(window(a, "master.q", 0, 12, 20))


def _wall_fluctuation(result: Result, static: float) -> dict[str, float]:
    """Overshoot of x_m above its static value, peak-to-peak over 12-20 s, ring frequency."""
    xm = window(result, "master.q", 0, 10, 20)
    return {
        "overshoot": float(xm.max() - static),
        "ptp": float(np.ptp(window(result, "master.q", 0, 12, 20))),
        "frequency": dominant_frequency(xm, 0.001),
    }


@pytest.mark.parametrize(("rigid", "elastic"), [("imaida_appb_rigid_wall_a", "imaida_sim_case3"),
                                                ("imaida_appb_rigid_wall_b", "imaida_sim_case4")])
def test_imaida_appb_rigid_wall_shows_no_significant_difference(rigid: str, elastic: str) -> None:
    # App. B: "Fig. 22 [C_w = 10000 N/m] is similar to Fig. 8 [C_w = 100 N/m]. No significant
    # difference can be seen." The static master position differs by F/C_w = 0.01 m by
    # construction (0.1001 vs 0.11 m), so the fluctuation is compared about each static value.
    # "Not significant" = within a factor 4/3 (the operator and wall damping of Fig. 23 change
    # it by a factor 3-4, next test), the ring frequency within 10 %. Measured ratios rigid /
    # elastic: overshoot 0.97 (A), 0.89 (B); peak-to-peak 1.07, 0.85; frequency 1.05, 1.05.
    r = _wall_fluctuation(shipped(rigid), 1.0 * (1 / 10000 + 1 / 10))
    e = _wall_fluctuation(shipped(elastic), 1.0 * (1 / 100 + 1 / 10))
    for key in ("overshoot", "ptp"):
        assert 0.75 < r[key] / e[key] < 4 / 3, (key, r[key], e[key])
    assert r["frequency"] == pytest.approx(e["frequency"], rel=0.10)


@pytest.mark.parametrize(("damped", "undamped"), [("imaida_appb_damped_a", "imaida_sim_case3"),
                                                  ("imaida_appb_damped_b", "imaida_sim_case4")])
def test_imaida_appb_damping_removes_the_oscillation(damped: str, undamped: str) -> None:
    # App. B: with b_op = b_w = 1 N·s/m "the oscillation is significantly less than Fig. 8".
    # "Significantly" = at least halved, during the push (12-20 s, after the first overshoot)
    # and after the release (22-30 s). Measured ratios: 0.27 (A), 0.27 (B) during the push.
    for t0, t1 in ((12, 20), (22, 30)):
        d = np.ptp(window(shipped(damped), "master.q", 0, t0, t1))
        u = np.ptp(window(shipped(undamped), "master.q", 0, t0, t1))
        assert d < 0.5 * u, (t0, t1, d, u)


def test_imaida_exp_type_b_moves_faster_in_free_motion() -> None:
    # Sec. 4.2 / Fig. 10(a): "the arm moves more quickly with a type B controller than a type A
    # when the same force is applied". The mean speed over the whole motion (1-16 s) is higher,
    # and the terminal speeds are (τ_op − 2 f_c) / |h11(0)|, so their ratio is |h11| A / B =
    # 2.0 / 1.04 = 1.92; measured 0.5538 / 0.2908 = 1.904 (B settles to within 1 % by 12-16 s),
    # 3 % tolerance.
    a, b = shipped("imaida_exp1dof_case1"), shipped("imaida_exp1dof_case2")
    assert window(b, "slave.qd", 0, 1, 16).mean() > window(a, "slave.qd", 0, 1, 16).mean()
    ratio = window(b, "slave.qd", 0, 12, 16).mean() / window(a, "slave.qd", 0, 10, 16).mean()
    assert ratio == pytest.approx(2.0 / 1.04, rel=0.03)


def test_imaida_exp_motor_command_fluctuates_less_with_type_b() -> None:
    # Sec. 4.2 / Fig. 12: "the motor command fluctuation in free motion is less with a type B
    # controller". Standard deviation of the master motor torque once moving (5-16 s):
    # measured 0.228 N·m (A, it rings on the edge of (18)) and 0.016 N·m (B).
    sa = window(shipped("imaida_exp1dof_case1"), "master.tau", 0, 5, 16).std()
    sb = window(shipped("imaida_exp1dof_case2"), "master.tau", 0, 5, 16).std()
    assert sb < sa


@pytest.mark.parametrize("reading", ["slave.q", "master.q", "contact_overshoot"])
def test_imaida_exp_overshoot_at_the_cord_is_smaller_with_type_b(reading: str) -> None:
    # Sec. 4.2 / Fig. 10(b): "overshoot of the arm position at the moment of wall contact is
    # observed. The overshoot is smaller with controller type B than type A." Position overshoot
    # = peak minus the position the arm comes to rest at (10-12 s); the metric
    # contact_overshoot is the same on the cord force, relative to its final value. Measured,
    # slave: 20.3 mrad (A), 18.9 mrad (B); master: 108.8, 103.6 mrad; cord force: 0.744, 0.683.
    # The margin is small (5-8 %), and with a slack gap before the cord tightens (not in the
    # paper) it is not robust: 0.05 rad of slack gives 38.8 (A) vs 39.2 (B) mrad.
    def overshoot(name: str) -> float:
        result = shipped(name)
        if reading == "contact_overshoot":
            return result.metrics["contact_overshoot"]
        return float(window(result, reading, 0, 1, 12).max()
                     - window(result, reading, 0, 10, 12).mean())

    assert overshoot("imaida_exp1dof_case4") < overshoot("imaida_exp1dof_case3")


# --- 2-DOF peg-in-hole (Sec. 5) ---------------------------------------------------------------

PEG_RADIUS = 0.037  # m, the 74 mm disk (Sec. 5.1)
PEG_CASES = {1: ("A", True), 2: ("B", True), 3: ("A", False), 4: ("B", False)}


@cache
def peg(case: int) -> dict[str, float]:
    """What Fig. 15 and Fig. 20 report for one run, measured on the slave side.

    - ``t_done``: "When the peg insertion on the slave side reaches the bottom of the hole, we
      consider the task completed": first t with the peg's centre within 0.5 mm of
      bottom_y − radius (s).
    - ``deviation``: mean ‖x_m(t) − x_s(t)‖ of the tips over the operation [0, t_done] (m).
    - ``deviation_x_insertion``: mean |x_m − x_s| along x while the peg goes in: from the first
      t with the peg 2 mm into the hole to t_done (m).
    - ``motor_command_deviation``: mean ‖τ_m + τ_s‖ over the operation (N·m); Fig. 20's "motor
      command average deviation between master and slave" (τ_m = −τ_s for a static coupling).
    """
    result = shipped(f"imaida_peg_case{case}")
    a, t = result.arrays, result.arrays["t"]
    env = result.scenario.slave.environment
    y_done = env.bottom_y - PEG_RADIUS - 0.0005
    y_in = env.surface_y - PEG_RADIUS + 0.002
    ys = a["slave.x"][:, 1]
    reached = np.flatnonzero(ys >= y_done)
    t_done = float(t[reached[0]]) if reached.size else float("nan")
    operation = t <= t_done
    insertion = operation & (t >= t[np.flatnonzero(ys > y_in)[0]])
    dx = a["master.x"] - a["slave.x"]
    return {
        "t_done": t_done,
        "operator_done": result.metrics["completion_time"],
        "duration": result.scenario.scenario.duration,
        "deviation": float(np.linalg.norm(dx[operation], axis=1).mean()),
        "deviation_x_insertion": float(np.abs(dx[insertion, 0]).mean()),
        "motor_command_deviation": float(
            np.linalg.norm((a["master.tau"] + a["slave.tau"])[operation], axis=1).mean()),
    }


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(PEG_CASES))
def test_imaida_peg_every_case_completes(case: int) -> None:
    # Sec. 5.2: "tasks can be completed even without transmitting visual information". The
    # operator's own "done" (completion_time, what it perceives) comes at or after the slave's
    # truth: the recorded tip pose leads the operator's perception by one tick (1 ms), and
    # without vision the operator needs its 0.2 s dwell plus the delays (measured 0.44 s).
    p = peg(case)
    assert p["t_done"] < p["duration"]
    assert -0.0015 <= p["operator_done"] - p["t_done"] <= 1.0


@pytest.mark.slow
@pytest.mark.parametrize(("a", "b"), [(1, 2), (3, 4)], ids=["vision", "no_vision"])
def test_imaida_peg_type_b_completes_sooner(a: int, b: int) -> None:
    # Fig. 15: "a type B controller completes the task more quickly than a type A". Measured
    # 14.92 / 9.70 s with vision, 19.19 / 11.57 s without.
    assert peg(b)["t_done"] < peg(a)["t_done"]


@pytest.mark.slow
@pytest.mark.parametrize(("with_vision", "without"), [(1, 3), (2, 4)], ids=["A", "B"])
def test_imaida_peg_vision_completes_sooner(with_vision: int, without: int) -> None:
    # Sec. 5.2: "In cases with visual information, the task completion times are shorter than
    # in cases without visual information."
    assert peg(with_vision)["t_done"] < peg(without)["t_done"]


@pytest.mark.slow
@pytest.mark.parametrize(("a", "b"), [(1, 2), (3, 4)], ids=["vision", "no_vision"])
def test_imaida_peg_type_b_tracks_position_better(a: int, b: int) -> None:
    # Fig. 15: "The position tracking performance is better with a type B controller than a
    # type A." Measured 4.15 mm (A) vs 3.83 mm (B) with vision, 4.96 vs 4.35 mm without (a
    # known deviation, 4.99 vs 5.01 mm, while the peg chattered along the wall: see
    # scenarios/README.md).
    assert peg(b)["deviation"] < peg(a)["deviation"]


@pytest.mark.slow
@pytest.mark.parametrize(("a", "b"), [(1, 2), (3, 4)], ids=["vision", "no_vision"])
def test_imaida_peg_type_b_x_deviation_during_insertion_is_smaller(a: int, b: int) -> None:
    # Sec. 5.2: "The position difference in x direction during the peg insertion is smaller
    # with a type B controller." Measured 3.87 mm (A) vs 3.08 mm (B) with vision, 5.17 vs
    # 4.74 mm without (a known deviation, 5.88 vs 6.00 mm, before the contact fix).
    assert peg(b)["deviation_x_insertion"] < peg(a)["deviation_x_insertion"]


@pytest.mark.slow
@pytest.mark.parametrize(("a", "b"), [(1, 2), (3, 4)], ids=["vision", "no_vision"])
def test_imaida_peg_type_b_motor_command_deviation_is_smaller(a: int, b: int) -> None:
    # Fig. 20: "The error during the task is smaller with a type B controller than a type A
    # controller." Measured 0.54 / 0.44 N·m with vision, 0.45 / 0.39 N·m without.
    assert peg(b)["motor_command_deviation"] < peg(a)["motor_command_deviation"]


# ---------------------------------------------------------------------------------------------
# Yokokohji & Yoshikawa, Do & Namerikawa, Cho & Park, Delgado et al.: one module per pair of
# papers (written alongside their scenario files), collected here so that every comparison
# claim lives in test_papers.
from .paper_claims_cho_delgado import *  # noqa: E402, F403
from .paper_claims_yokokohji_do import *  # noqa: E402, F403
