"""Paper claims that compare scenarios: Cho & Park (2004) and Delgado et al. (2016).

Imported by ``tests/test_papers.py`` (this module is not collected on its own). Every scenario
file asserts its own claims in ``[expect]`` (``tests/test_scenarios.py``); what compares two runs
(one Table 2 set against the other, PE against γ-4C, matched against mismatched plants), needs a
whole trajectory, a variant of a shipped file (``--set``-style overrides) or the frequency-domain
analysis lives here. Each test names the sentence, table or figure it checks; measured values
and the known deviations are collected in ``scenarios/README.md``.

Scenario files: ``cho_park_unstable``, ``cho_park_stable`` (Table 2, Figs 5-6);
``delgado_sine_pe/3ci/3cii/g4c`` (Figs 5-8), ``delgado_zero_pe/g4c`` (Fig. 9),
``delgado_ramp_pe/g4c`` (Figs 10-11), ``delgado_mismatch_g4c`` (Fig. 12),
``delgado_local_delay`` (Fig. 15), ``delgado_internet`` (Figs 18-19).
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import numpy as np
import pytest

from teleop_sim.core.scenario import Scenario, load_scenario
from teleop_sim.engine.linear_model import analyze_scenario
from teleop_sim.engine.result import Result
from teleop_sim.engine.system import run

from .conftest import REPO

SCENARIOS = REPO / "scenarios"

# `from .paper_claims_cho_delgado import *` in test_papers.py takes the tests and the cached
# runners only (no helper or constant names leak into that module).
__all__ = [
    "cd_analysis",
    "cd_run",
    "test_cho_park_delay_separates_the_sets_for_a_light_grip",
    "test_cho_park_fstar_flags_the_first_set",
    "test_cho_park_heavy_slave_chatters_through_the_sampled_force_loop",
    "test_cho_park_no_operator_in_the_bounded_range_destabilizes_the_contact",
    "test_cho_park_stable_set_satisfies_eq12_at_rtt_1_5",
    "test_cho_park_stable_set_tracks_worse_with_its_reduced_stiffness",
    "test_delgado_internet_deadzone_compensation_removes_the_offset",
    "test_delgado_mismatched_slave_tracks_with_different_forces",
    "test_delgado_mu_test_passes_for_gamma_12",
    "test_delgado_only_g4c_is_internally_stable",
    "test_delgado_ramp_pe_grows_while_g4c_stays_bounded",
    "test_delgado_sine_error_follows_eq11",
    "test_delgado_transparent_schemes_track_best_in_free_motion",
]



def _load(name: str, overrides: tuple[str, ...] = ()) -> Scenario:
    return load_scenario(SCENARIOS / f"{name}.toml", overrides=list(overrides))


@cache
def cd_run(name: str, overrides: tuple[str, ...] = ()) -> Result:
    """Run ``scenarios/<name>.toml`` (with ``--set``-style overrides) once per session."""
    return run(_load(name, overrides))


@cache
def cd_analysis(name: str) -> dict[str, Any]:
    """``teleop-sim analyze`` of a shipped file, with its ``[analysis]`` table."""
    sc = _load(name)
    return analyze_scenario(sc, **sc.analysis.kwargs())


def _window(result: Result, signal: str, t0: float, t1: float, column: int = 0) -> np.ndarray:
    t = result.arrays["t"]
    return result.arrays[signal][(t >= t0 - 1e-9) & (t <= t1 + 1e-9), column]


# =============================================================================================
# H. C. Cho, J. H. Park, "Design and Stability Analysis of Impedance Controller for Bilateral
# Teleoperation under a Time Delay" (KSME Int. J. 2004). Scenarios: cho_park_unstable,
# cho_park_stable — Table 2's two slave impedances, RTT 1.5 s (750-sample FIFO buffers each
# way), the operator at the paper's Z_h,min, an alternating target angle ±0.3 rad that pushes
# the slave into a 3·10^4 N/m wall 10 mm away (hold windows 1.95-10.6 s and 14.6-20 s).
# =============================================================================================

CHO_SETS = ("cho_park_unstable", "cho_park_stable")
CHO_KBAR = {"cho_park_unstable": 80.0, "cho_park_stable": 45.0}  # k̄_s, N/m (Table 2)


def _cho_free_motion_J(result: Result, settle: float = 0.5) -> float:
    """J = std(x_s − k_p x_m^d) over the free-motion samples (m).

    Free: no wall contact now and none during the last ``settle`` s — the slave impedance's
    return from the wall decays as e^{-9.7 t} (stable set, slowest pole) or e^{-21 t}
    (unstable set), below 1 % after 0.5 s. x_m^d is what the slave received.
    """
    a, t = result.arrays, result.arrays["t"]
    k_p = result.scenario.controller["k_p"]
    e = a["slave.q"][:, 0] - k_p * a["slave.received.x"][:, 0]
    contact = a["slave.f"][:, 0] > 0.0
    last_contact = np.maximum.accumulate(np.where(contact, t, -np.inf))
    free = ~contact & (t - last_contact >= settle) & (t >= settle)
    assert free.sum() > 3000, "expected seconds of free motion"
    return float(np.std(e[free]))


def test_cho_park_stable_set_tracks_worse_with_its_reduced_stiffness() -> None:
    # Sec. 5 / Table 2: "though the reduced stiffness degrades the tracking performance of the
    # slave, the slave can keep the stable contacts"; J_unstable = 0.9344 < J_stable = 10.0632.
    # In free motion eq. (6) makes e = x_s − k_p x_m^d obey m̄ ë + b̄ ė + k̄ e = disturbance, so
    # with a perfect model J → 0 (measured 4.9 and 5.9 µm without the slide's friction) and
    # with the unmodelled 0.1 N Coulomb friction J ≈ f_c/k̄_s: the ratio is about
    # k̄_unstable/k̄_stable = 80/45 = 1.78 (measured J = 1.10 and 1.89 mm, ratio 1.71; 10 %:
    # the impedances' different transient responses to each friction reversal). The paper's
    # ratio 10.8 (its J windows include contact and its own disturbances) is not reproduced.
    J = {name: _cho_free_motion_J(cd_run(name)) for name in CHO_SETS}
    assert J["cho_park_stable"] > J["cho_park_unstable"]
    ratio = J["cho_park_stable"] / J["cho_park_unstable"]
    assert ratio == pytest.approx(CHO_KBAR["cho_park_unstable"] / CHO_KBAR["cho_park_stable"],
                                  rel=0.10)
    # The metric over the whole run (contacts included, like the paper's windows) keeps the
    # order: measured 7.89 mm (unstable) and 8.42 mm (stable).
    m = {name: cd_run(name).metrics["std_tracking_error"] for name in CHO_SETS}
    assert m["cho_park_stable"] > m["cho_park_unstable"]


def test_cho_park_fstar_flags_the_first_set() -> None:
    # Fig. 5: "the condition of Eq. (12) is not satisfied with the designed parameters at low
    # frequencies"; with k̄_s reduced to 45 and b̄_s raised to 5.5 it "is satisfied for all the
    # frequencies". The analysis of the same files (Z_h,min/max, Z_e,max of Sec. 5 by default):
    # the first set violates (12) by max f* = 5.31e-3 at 1.87 rad/s; the second comes 40× closer
    # (1.34e-4 at 0.72 rad/s) but still violates it at RTT = 1.5 s (satisfied up to 1.406 s,
    # README "Analysis") — that part is the xfail below.
    un, st = cd_analysis("cho_park_unstable"), cd_analysis("cho_park_stable")
    assert not un["fstar_satisfied"]
    assert un["fstar_max"] == pytest.approx(5.31e-3, rel=0.01)  # README's value, 3 digits
    assert un["fstar_max"] > 10.0 * st["fstar_max"]


@pytest.mark.xfail(strict=True, reason=(
    "known deviation (analysis): Cho & Park's stable set violates eq. (12) at RTT = 1.5 s by "
    "max f* = 1.34e-4 at 0.72 rad/s; it satisfies it up to RTT = 1.406 s (README 'Analysis')"))
def test_cho_park_stable_set_satisfies_eq12_at_rtt_1_5() -> None:
    assert cd_analysis("cho_park_stable")["fstar_satisfied"]


def _contact_loop_gain(name: str, b_h: float, k_h: float, w: np.ndarray) -> np.ndarray:
    """|L(jω)| of the rigid-contact loop master → slave → wall → master (no delay factor).

    With the slave resting on a rigid wall (x_s = x_w), eq. (6) gives the contact force
    f_e = k_p (m̄_s s² + b̄_s s + k̄_s) x_m^d − k̄_s x_w, and eq. (4) with the hand
    f_h = τ − (b_h s + k_h) x_m closes the loop through −k_f f_e^d:
        L(s) = k_f k_p (m̄_s s² + b̄_s s + k̄_s) e^{−s(T1+T2)} / (m̄_m s² + (b̄_m + b_h) s + k̄_m + k_h).
    |e^{−sT}| = 1, so max_ω |L| < 1 makes the loop stable for every delay (small gain).
    """
    c = _load(name).controller
    mi, si = c["master_impedance"], c["slave_impedance"]
    s = 1j * w
    num = c["k_f"] * c["k_p"] * (si["mass"] * s**2 + si["damping"] * s + si["stiffness"])
    den = mi["mass"] * s**2 + (mi["damping"] + b_h) * s + mi["stiffness"] + k_h
    return np.abs(num / den)


def test_cho_park_no_operator_in_the_bounded_range_destabilizes_the_contact() -> None:
    # Issue 13 item 5: is there an operator inside the paper's bounded-impedance range under which
    # the first set chatters on the wall? The range (Sec. 4, eq. 11): |Z_h,min(jω)| ≤ |Z_h(jω)| ≤
    # |Z_h,max(jω)| at every ω with Z_h,max = 6.75 + 22.5/s, Z_h,min = 0.1 Z_h,max. A passive hand
    # Z_h = m_h s + b_h + k_h/s meets the upper bound as ω → ∞ only with m_h = 0, and then
    # |Z_h|² = b_h² + k_h²/ω² lies between the bounds at every ω exactly when b_h ∈ [0.675, 6.75]
    # and k_h ∈ [2.25, 22.5]: the range is that rectangle. Over it (25 × 25 grid, ω from 1e-3 to
    # 1e4 rad/s) max |L| is the static gain at Z_h,min: 0.175 for the first set, 0.098 for the
    # second — below 1, so no operator in the range makes the rigid contact unstable, for any
    # delay. `analyze` (test_cho_park_fstar_flags_the_first_set) says only that the first set
    # fails the *sufficient* test (12); the sweep in scenarios/README.md (both sets, 3 × 3
    # points of the rectangle at 5 kHz control, the 750-sample buffers as 3750 samples) finds
    # contact kept in every hold. The paper's chatter needs k_h in (0.185, 0.36) N·m/rad, below
    # the range (test_cho_park_delay_separates_the_sets_for_a_light_grip).
    w = np.logspace(-3, 4, 4001)
    worst = {}
    for name in CHO_SETS:
        worst[name] = max(
            float(_contact_loop_gain(name, b_h, k_h, w).max())
            for b_h in np.linspace(0.675, 6.75, 25) for k_h in np.linspace(2.25, 22.5, 25))
        at_min = float(_contact_loop_gain(name, 0.675, 2.25, w).max())
        assert worst[name] == pytest.approx(at_min, rel=1e-9)  # the worst operator is Z_h,min
    assert worst["cho_park_unstable"] == pytest.approx(0.4 / 2.29, rel=1e-3)
    assert worst["cho_park_stable"] == pytest.approx(0.225 / 2.29, rel=1e-3)
    assert max(worst.values()) < 1.0


def _soft_hand(name: str, k_h: float) -> tuple[str, ...]:
    """Overrides: hand stiffness k_h (N·m/rad), damping 0.3 s·k_h (Z_h,max's ratio 6.75/22.5),
    muscle torque rescaled so that the target angle stays the file's ±0.3 rad."""
    raw = _load(name).raw["operator"]
    k0 = raw["impedance"]["stiffness"]
    points = [[t, v * k_h / k0] for t, v in raw["force"][0]["points"]]
    return (f"operator.impedance.stiffness={k_h}", f"operator.impedance.damping={0.3 * k_h}",
            f"operator.force.0.points={points}")


NO_DELAY = ("channel.forward.size=1", "channel.backward.size=1")  # one tick + 1 ms each way


def _contact_onsets(result: Result, t0: float, t1: float) -> int:
    f = _window(result, "slave.f", t0, t1)
    return int(np.sum((f[1:] > 0.0) & (f[:-1] <= 0.0)))


def test_cho_park_delay_separates_the_sets_for_a_light_grip() -> None:
    # Known deviation of cho_park_unstable.toml, and where the paper's claim does come out.
    # In rigid contact the loop master → slave → wall → master has the static gain
    # L = k_p k_f k̄_s / (k̄_m + k_h): 0.4/(0.04 + k_h) for the first set, 0.225/(0.04 + k_h) for
    # the second. At the paper's Z_h,min (k_h = 2.25) both are < 1 and stable for any delay
    # (the files). For k_h in (0.185, 0.36) N·m/rad L > 1 for the first set only; k_h = 0.3
    # (1.3 % of Z_h,max, below the paper's assumed 10 %) is in the middle of that band. Then,
    # with RTT = 1.5 s, the first set bounces off the wall again and again during the holds
    # (measured: contact lost in both holds, 12 new contact onsets over 4-20 s counting the
    # short bounces of each re-impact) while the second keeps contact (measured min 0.35 N,
    # no new contact over 4-10 s). Without the delay (one tick) both settle at
    # the statics of (4), (6) — so the delay is what separates them. Statics with k_h = 0.3:
    # f_e = k̄_s (k_p M/(k̄_m + k_h) − x_w)/(1 + k̄_s/k_w + k̄_s k_p k_f/(k̄_m + k_h)) =
    # 0.6047 N (first set), 0.4456 N (second), M = 0.09 N·m; measured 0.6047, 0.4456. The
    # slide's friction band is ±f_c/(…) = ±0.05 N; 1 % is used because it is not engaged at
    # rest here (measured to 1e-4).
    statics = {"cho_park_unstable": 0.6047, "cho_park_stable": 0.4456}
    for name in CHO_SETS:
        delayed = cd_run(name, _soft_hand(name, 0.3))
        undelayed = cd_run(name, _soft_hand(name, 0.3) + NO_DELAY)
        for r in (delayed, undelayed):
            assert not r.diverged
        # without delay: stable contact at the statics, in both holds
        for t0, t1 in ((4.0, 9.0), (16.0, 20.0)):
            f = _window(undelayed, "slave.f", t0, t1)
            assert f.min() > 0.0
            assert np.ptp(_window(undelayed, "slave.f", t1 - 2.0, t1)) < 0.01
            assert f[-1] == pytest.approx(statics[name], rel=0.01)
    first = cd_run("cho_park_unstable", _soft_hand("cho_park_unstable", 0.3))
    second = cd_run("cho_park_stable", _soft_hand("cho_park_stable", 0.3))
    for t0, t1 in ((4.0, 9.0), (16.0, 20.0)):
        assert _window(first, "slave.f", t0, t1).min() == 0.0  # leaves the wall
        assert _window(second, "slave.f", t0, t1).min() > 0.2  # keeps contact
    assert _contact_onsets(first, 4.0, 20.0) >= 3
    assert _contact_onsets(second, 4.0, 10.0) == 0


@pytest.mark.slow
def test_cho_park_heavy_slave_chatters_through_the_sampled_force_loop() -> None:
    # Why the files use m_s = m̄_s, and what the controller tests saw ("against a 3e4 N/m wall the
    # unstable set diverges even with zero delay"). With r_s = m_s/m̄_s > 1, eq. (7) shapes the
    # slave's inertia with (1 − r_s) f_e from a force sensor one sample old; against the wall
    # spring k_w that acts like a negative damping ≈ (r_s − 1) k_w Δt_eff next to the controlled
    # r_s b̄_s, so the contact chatters (leaves and hits the wall) when b̄_s < (1 − 1/r_s) k_w
    # Δt_eff — with no delay at all. With m_s = 0.17 kg (r_s = 1.89) at 1 kHz this holds for the
    # first set (b̄_s = 3.73) and not the second (5.5): the paper's picture, by a mechanism the
    # paper does not discuss. At 5 kHz control both keep contact. Measured over 4-9 s: 1 kHz
    # min f_e 0 (first set, peak-to-peak 11.8 N) and 0.78 N (second); 5 kHz 1.31 and 0.78 N.
    # (The thresholds moved with the contact model of issue 13: the first set held at 0.15 kg and
    # chatters from 0.17 kg; the second chatters at 0.18 and 0.2 kg but holds at 0.19 kg, so the
    # band where only the first one chatters is narrow; at 5 kHz the first set chatters at 0.5 kg.
    # Before, with the fully hard contact, the thresholds were 0.12 and 0.15 kg.)
    heavy = ("slave.params.mass=0.17", "scenario.duration=9.0", *NO_DELAY,
             "channel.forward.latency=0.0", "channel.backward.latency=0.0")
    fast = ("scenario.control_period=0.0002",)
    min_f = {(name, rate): _window(cd_run(name, heavy + extra), "slave.f", 4.0, 9.0).min()
             for name in CHO_SETS for rate, extra in (("1kHz", ()), ("5kHz", fast))}
    assert min_f[("cho_park_unstable", "1kHz")] == 0.0
    assert min_f[("cho_park_stable", "1kHz")] > 0.5
    assert min_f[("cho_park_unstable", "5kHz")] > 0.5
    assert min_f[("cho_park_stable", "5kHz")] > 0.5


# =============================================================================================
# E. Delgado, A. Barreiro, P. Falcón, M. Díaz-Cacho, "Robust Stability of Scaled-Four-Channel
# Teleoperation with Internet Time-Varying Delays" (Sensors 2016). Scenarios: delgado_sine_pe,
# _3ci, _3cii, _g4c (Figs 5-8), delgado_zero_pe/_g4c (Fig. 9), delgado_ramp_pe/_g4c
# (Figs 10-11), delgado_mismatch_g4c (Fig. 12), delgado_local_delay (Fig. 15),
# delgado_internet (Figs 18-19). Sec. 5 rig: P = 0.001 s² + 0.02 s, K = 0.1, zero delay (one
# tick), f_h = 0.005 sin(2π·0.2 t), f_e = −0.005 from 10 s to 18 s.
# =============================================================================================

DG_M, DG_B, DG_K = 0.001, 0.02, 0.1
DG_SINE = ("delgado_sine_pe", "delgado_sine_3ci", "delgado_sine_3cii", "delgado_sine_g4c")


def _error_ode(t: np.ndarray, u: np.ndarray, stiffness: float) -> np.ndarray:
    """e(t) of M ë + B ė + stiffness·e = u(t), e(0) = ė(0) = 0, u held over each tick.

    Exact discretisation of the second-order system with a zero-order-hold input: the
    exponential of the augmented matrix [[A, b], [0, 0]]·Δt (‖·‖ ≈ 0.2, so 30 Taylor terms are
    exact to rounding; A has a double eigenvalue for stiffness = K, which rules out an
    eigen-decomposition). An independent reference: no MuJoCo, no controller.
    """
    dt = float(t[1] - t[0])
    aug = np.zeros((3, 3))
    aug[:2, :2] = [[0.0, 1.0], [-stiffness / DG_M, -DG_B / DG_M]]
    aug[1, 2] = 1.0 / DG_M
    aug *= dt
    expm, term = np.eye(3), np.eye(3)
    for n in range(1, 30):
        term = term @ aug / n
        expm = expm + term
    Ad, Bd = expm[:2, :2], expm[:2, 2]
    out = np.empty_like(t)
    x = np.zeros(2)
    for i, ui in enumerate(u):
        out[i] = x[0]
        x = Ad @ x + Bd * ui
    return out


# Eqs (10)-(11) with Table 1: e = x_m − x_s = N(s)/(M s² + B s + c) with
#   PE: N = f_h − f_e, c = 2K   3C-i: N = f_h, c = K   3C-ii, γ-4C: N = −f_e, c = K
DG_ERROR_DYNAMICS = {
    "delgado_sine_pe": (2 * DG_K, lambda fh, fe: fh - fe),
    "delgado_sine_3ci": (DG_K, lambda fh, fe: fh),
    "delgado_sine_3cii": (DG_K, lambda fh, fe: -fe),
    "delgado_sine_g4c": (DG_K, lambda fh, fe: -fe),
}


def _dg_inputs(result: Result) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t, f_h, f_e of the Sec. 5 runs, from the scenario's own profiles (not from sensors)."""
    t = result.arrays["t"]
    sc = result.scenario
    f_h = np.zeros_like(t)
    for prof in sc.operator.force:
        f_h += prof.amplitude * np.sin(2.0 * math.pi * prof.frequency * t)
    f_e = np.zeros_like(t)
    for prof in sc.slave.external_force:
        f_e += np.where((t >= prof.start - 1e-12) & (t < prof.stop - 1e-12), prof.value, 0.0)
    return t, f_h, f_e


@pytest.mark.parametrize("name", DG_SINE)
def test_delgado_sine_error_follows_eq11(name: str) -> None:
    # Figs 5-8, eqs (10)-(11): the whole trajectory of e = x_m − x_s against the closed-form
    # error dynamics of each scheme (exactly discretised, no controller involved). This is what
    # separates the schemes: PE's error follows f_h − f_e, 3C-i's f_h only, 3C-ii's and γ-4C's
    # −f_e only (free-motion tracking is exact). Tolerance: the zero delay exchanges positions
    # same-sample but the remote part of the sent plant forces crosses in one tick, a lag of at
    # most one tick of motion (|ẋ_m|·Δt, up to 0.95e-3 for γ-4C), plus 2 % of max|e| for the
    # O(λΔt) ≈ 1 % perturbation of the sampled loop. Measured max deviations: 5.8e-5 (PE),
    # 4.9e-4 (3C-i), 5.0e-4 (3C-ii), 1.6e-3 (γ-4C) against bounds of 1.3e-3, 1.5e-3, 1.5e-3
    # and 2.7e-3; another scheme's dynamics misses by 0.049-0.050.
    r = cd_run(name)
    t, f_h, f_e = _dg_inputs(r)
    stiffness, rhs = DG_ERROR_DYNAMICS[name]
    ref = _error_ode(t, rhs(f_h, f_e), stiffness)
    e = r.arrays["master.q"][:, 0] - r.arrays["slave.q"][:, 0]
    lag = np.max(np.abs(r.arrays["master.qd"][:, 0])) * float(t[1] - t[0])
    assert np.max(np.abs(e - ref)) < lag + 0.02 * np.max(np.abs(ref))
    # the reference discriminates: the PE law on a 4C/3C run, or the 4C law on PE, is far off
    other = "delgado_sine_g4c" if name == "delgado_sine_pe" else "delgado_sine_pe"
    k_o, rhs_o = DG_ERROR_DYNAMICS[other]
    assert np.max(np.abs(e - _error_ode(t, rhs_o(f_h, f_e), k_o))) > 0.01


def test_delgado_transparent_schemes_track_best_in_free_motion() -> None:
    # Sec. 5: "The best results for tracking properties were obtained for the schemes which
    # approximated the ideal transparency conditions (γ-4C) or, at least, the schemes (PE, 3Ci,
    # 3Cii) in which conditions were achieved in the steady state". Free motion after the
    # contact (20-30 s): max |x_m − x_s| measured 0.94e-3 (γ-4C: the one-tick force transport
    # under its fast motion), 0.25e-3 (3C-ii), 0.0250 (PE) and 0.0490 (3C-i): the transparent
    # schemes are at least 10× better. (PE and 3C-i reach x_s = x_m only as s → 0: at 0.2 Hz
    # their slave lags by |P/(P + K)| = 25 % of the swing.)
    err = {n: np.max(np.abs(_window(cd_run(n), "master.q", 20, 30)
                            - _window(cd_run(n), "slave.q", 20, 30))) for n in DG_SINE}
    for good in ("delgado_sine_g4c", "delgado_sine_3cii"):
        for poor in ("delgado_sine_pe", "delgado_sine_3ci"):
            assert err[good] < 0.1 * err[poor], (good, poor, err)


def test_delgado_only_g4c_is_internally_stable() -> None:
    # Sec. 5 / Fig. 9: "Only the γ-4C scheme provided internal stability to the system. Because
    # the other schemes have a closed-loop pole at the origin, without external forces, some
    # states of the system tended to the same value (in this case x_m = x_s) but not to zero".
    # Poles of Δ_Λ (eq. 11) from `teleop-sim analyze` of the two files (Table 1: PE 0, −20,
    # −10 ± 10i; γ-4C −10 four times), and the runs' end states (from x_m = 0.1, x_s = −0.04):
    # PE at the conserved mean 0.03, γ-4C at zero (1e-9: see the files).
    pe = np.array(cd_analysis("delgado_zero_pe")["poles"])
    g4 = np.array(cd_analysis("delgado_zero_g4c")["poles"])
    assert np.min(np.abs(pe[:, 0])) < 1e-9  # a pole at the origin
    assert np.all(g4[:, 0] < -9.9)  # −10 (×4); the analysis' root finder splits it by < 1e-3
    end = {n: (cd_run(n).arrays["master.q"][-1, 0], cd_run(n).arrays["slave.q"][-1, 0])
           for n in ("delgado_zero_pe", "delgado_zero_g4c")}
    assert end["delgado_zero_pe"][0] == pytest.approx(end["delgado_zero_pe"][1], abs=1e-9)
    assert abs(end["delgado_zero_pe"][0]) > 0.029
    assert max(abs(x) for x in end["delgado_zero_g4c"]) < 1e-9


def test_delgado_ramp_pe_grows_while_g4c_stays_bounded() -> None:
    # Figs 10-11: "the master and slave positions are not bounded for systems without internal
    # stability, although position tracking is accomplished". Over the last 5 s (7 s after the
    # environment force ends: transients below 1e-27) PE gains 5 × 0.125 = 0.625 (its drift
    # f_h/(2B), exact with the same-sample exchange, see the file; measured 0.62488 over the
    # 4.999 s window; 1e-3) while γ-4C stays at its static 0.7643 (1e-9);
    # both track (|x_m − x_s| at the end: PE's constant f_h/(2K) = 0.025, γ-4C's 0).
    pe, g4 = cd_run("delgado_ramp_pe"), cd_run("delgado_ramp_g4c")
    gain_pe = _window(pe, "slave.q", 29.999, 30)[-1] - _window(pe, "slave.q", 25, 25)[0]
    gain_g4 = _window(g4, "slave.q", 29.999, 30)[-1] - _window(g4, "slave.q", 25, 25)[0]
    assert gain_pe == pytest.approx(5.0 * 0.125, rel=1e-3)
    assert abs(gain_g4) < 1e-9
    for r in (pe, g4):
        assert abs(r.arrays["master.q"][-1, 0] - r.arrays["slave.q"][-1, 0]) <= 0.025 + 1e-9


def test_delgado_mismatched_slave_tracks_with_different_forces() -> None:
    # Fig. 12 / Remark 6: with P_s = (M/3) s² + 2B s "the master and slave forces — obtained
    # from the external forces and local proportional controllers — were also different in
    # order to accomplish position tracking". The plant forces the sides exchange (f_m as the
    # slave receives it, f_s as the master receives it), steady sine over 20-30 s:
    # matched (delgado_sine_g4c): equal, max |f_m − f_s| measured 2.4e-5 against an amplitude
    # of 0.019 (one tick apart: 1 % bound); mismatched: std ratio f_s/f_m =
    # |P_s (P_m + K)|/|P_m (P_s + K)| = 1.819 (measured 1.826; 1 %, the files' tolerance) while
    # the slave keeps 91.1 % of the master's swing (|P_m + K|/|P_s + K|; measured 91.15 %).
    s = 1j * 0.4 * math.pi
    pm, ps = DG_M * s**2 + DG_B * s, DG_M / 3 * s**2 + 2 * DG_B * s
    matched, mism = cd_run("delgado_sine_g4c"), cd_run("delgado_mismatch_g4c")
    fm = _window(matched, "slave.received.f", 20, 30)
    fs = _window(matched, "master.received.f", 20, 30)
    assert np.max(np.abs(fm - fs)) < 0.01 * np.max(np.abs(fm))
    ratio_f = (_window(mism, "master.received.f", 20, 30).std()
               / _window(mism, "slave.received.f", 20, 30).std())
    assert ratio_f == pytest.approx(abs(ps * (pm + DG_K)) / abs(pm * (ps + DG_K)), rel=0.01)
    ratio_x = _window(mism, "slave.q", 20, 30).std() / _window(mism, "master.q", 20, 30).std()
    assert ratio_x == pytest.approx(abs(pm + DG_K) / abs(ps + DG_K), rel=0.01)


def _gamma_min_closed_form(d: float) -> float:
    # identical plants: ρ((I + G)⁻¹G) = 1/(√γ − 1) at every ω, Γ = k/(√γ − 1),
    # k = 1 + 1/√(1 − d): γ_min = (1 + k)² (README "Analysis")
    return (2.0 + 1.0 / math.sqrt(1.0 - d)) ** 2


@pytest.mark.parametrize(("name", "h_max"), [("delgado_local_delay", 0.5),
                                             ("delgado_internet", 0.028)])
def test_delgado_mu_test_passes_for_gamma_12(name: str, h_max: float) -> None:
    # Sec. 5-6, Theorem 1 (eqs 19-21): with h_max and d = 0.45 the μ-test holds for γ = 12, so
    # the delayed system is stable (the file asserts that the run stays stable and returns to
    # zero). `teleop-sim analyze` of the same file: Γ = k/(√12 − 1) = 0.9530 < 1 (analysis grid
    # and multiplier optimisation: 0.5 %), γ_min = (1 + k)² = 11.21 < 12 (bisection to 1e-3
    # relative: 0.2 %), the same for both h_max.
    out = cd_analysis(name)
    assert out["h_max"] == h_max and out["d"] == 0.45
    assert out["mu_bound"] < 1.0 and out["mu_passes"]
    k = 1.0 + 1.0 / math.sqrt(1.0 - 0.45)
    assert out["mu_bound"] == pytest.approx(k / (math.sqrt(12.0) - 1.0), rel=5e-3)
    assert out["gamma_min"] == pytest.approx(_gamma_min_closed_form(0.45), rel=2e-3)
    assert out["gamma_min"] < 12.0
    # the delays the run used obey the bounds, rate included (|τ_{k+1} − τ_k| ≤ d·Δt)
    r = cd_run(name)
    for line in ("channel.fwd_delay", "channel.bwd_delay"):
        tau = r.arrays[line]
        assert 0.0 <= tau.min() and tau.max() <= h_max
        assert np.max(np.abs(np.diff(tau))) <= 0.45 * 0.001 * (1 + 1e-9)


def test_delgado_internet_deadzone_compensation_removes_the_offset() -> None:
    # Sec. 4: the Omni's static friction "slightly damaged linearity, producing small
    # steady-state errors, ... easily mitigated by pre-compensation at input by an inverse
    # function" (eq. 22). Without the compensation (widths set to 0) both arms stop where
    # |K x| falls below the dead zone D = 0.01 N·m, at |x| = D/K = 0.1 (measured 0.0996 and
    # 0.0996, within 1 %); with it they return to within 1e-7 (measured 7e-9).
    comp = cd_run("delgado_internet")
    raw = cd_run("delgado_internet", ("controller.deadzone.pos=0.0",
                                      "controller.deadzone.neg=0.0"))
    for side in ("master.q", "slave.q"):
        assert np.max(np.abs(_window(comp, side, 38, 40))) < 1e-7
        assert abs(raw.arrays[side][-1, 0]) == pytest.approx(0.01 / DG_K, rel=0.01)
