"""Claims that compare scenarios: Yokokohji & Yoshikawa (1994) and Do & Namerikawa (2010).

Not collected by itself: ``tests/test_papers.py`` imports these ``test_*`` functions. Every
scenario also asserts its own claims in ``[expect]`` (``tests/test_scenarios.py``); here are the
claims that need two runs (conventional vs proposed, κ = 0 vs κ = 0.8, case 2 vs case 3) or a
quantity the ``[expect]`` form cannot express (a difference of two signals, a least-squares fit,
a windowed error against the delayed peer).

Sections:

- Yokokohji & Yoshikawa, Sec. VI-D, Fig. 8 (``yokokohji_fig8_case1..3``).
- Yokokohji & Yoshikawa, Sec. VII, tasks 1-3 on the SCARA elbow
  (``yokokohji_task1_free_{conventional,kappa0,kappa08}``,
  ``yokokohji_task2_plate_{conventional,kappa08}``,
  ``yokokohji_task3_sponge_{conventional,kappa08}``).
- Do & Namerikawa, Sec. 6, Cases 1-2 (``do_namerikawa_free``, ``do_namerikawa_contact``: 40 s
  and 70 s of Pinocchio-based control, ~2 s wall each, so those tests are marked slow).

Runs are cached per session (:func:`_run`), so a scenario several tests read runs once here.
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

__all__ = [  # what tests/test_papers.py imports
    "test_do_namerikawa_contact_error_larger_than_in_free_motion",
    "test_do_namerikawa_contact_error_smaller_after_leaving",
    "test_do_namerikawa_contact_reflected_force_follows_the_operator",
    "test_do_namerikawa_free_tracking_error_converges",
    "test_yokokohji_fig8_case2_realizes_ideal_response_iii",
    "test_yokokohji_fig8_case3_is_the_intervening_impedance",
    "test_yokokohji_fig8_case3_lowers_the_actuator_inputs",
    "test_yokokohji_fig8_indices_and_passivity",
    "test_yokokohji_task1_conventional_slave_overshoots_the_master",
    "test_yokokohji_task1_kappa0_feels_twice_the_arm_inertia",
    "test_yokokohji_task1_kappa08_lightens_the_master",
    "test_yokokohji_task1_positions_almost_equal_with_the_proposed_scheme",
    "test_yokokohji_task2_position_error_at_contact",
    "test_yokokohji_task3_operator_feels_the_sponge",
    "test_yokokohji_task3_sponge_gives_its_own_stiffness_and_damping",
]

L2 = 0.3  # m, the SCARA's link 2: x = l2·θ, f = f_joint / l2 (Sec. VII-C)
M_BAR = 6.04  # kg, identified equivalent tip mass about the elbow (Sec. VII-C)
K_P, K_V = 1333.3, 166.7  # N/m, N·s/m, Sec. VII-C gains of both schemes


@cache
def _run(name: str) -> Result:
    """Run ``scenarios/<name>.toml`` once per session."""
    result = run(load_scenario(REPO / "scenarios" / f"{name}.toml"))
    assert result.completed and not result.diverged, name
    return result


def _window(result: Result, signal: str, t0: float, t1: float) -> np.ndarray:
    """Rows of ``signal`` with t0 <= t <= t1 (s)."""
    t = result.arrays["t"]
    return result.arrays[signal][(t >= t0 - 1e-9) & (t <= t1 + 1e-9)]


def _smooth_derivatives(x: np.ndarray, dt: float, h: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Central first and second differences of x over ±h ticks (NaN at the ends).

    Used instead of the simulator's per-step q̈, which carries the contact chatter of the sponge's
    light block: with h = 5 at 1.68 ms the stencil spans 17 ms, and the truncation error of a
    0.5 Hz motion is (hΔt·ω)²/12 ≈ 2e-5 relative.
    """
    v = np.full_like(x, np.nan)
    a = np.full_like(x, np.nan)
    v[h:-h] = (x[2 * h:] - x[:-2 * h]) / (2 * h * dt)
    a[h:-h] = (x[2 * h:] - 2 * x[h:-h] + x[:-2 * h]) / (h * dt) ** 2
    return v, a


# =============================================================================================
# Yokokohji & Yoshikawa, Sec. VI-D, Fig. 8: 1-DOF rig m = 6 kg, b = 0.1 N·s/m, object 2,
# operator (2 kg, 2 N·s/m, 10 N/m), τ_op = 5 − 5 cos 4πt, 1 ms. Case 1 force-reflecting servo,
# case 2 ideal coupling (65)-(66), case 3 intervening impedance (70)-(71).
# =============================================================================================


def _fig8(case: int) -> Result:
    return _run(f"yokokohji_fig8_case{case}")


def test_yokokohji_fig8_case2_realizes_ideal_response_iii() -> None:
    # "While case 1 has errors in both position and force responses, case 2 almost realizes ideal
    # response III" (x_m = x_s, f_m = f_s). Bounds: max|x_m − x_s| below the distance travelled in
    # one tick, Δt·max|ẋ_m| (the loop uses accelerations and forces one physics step old: the
    # residual is first order in Δt, tests/test_ctrl_yokokohji.py); max|f_m − f_s| below 5 % of
    # max|f_m|. Measured 1.21e-4 m (bound 3.6e-4 m) and 0.203 N (bound 0.39 N). Case 1 has
    # 0.065 m and 4.40 N: its errors are required to be at least 100× and 10× case 2's (measured
    # 540× and 22×).
    c1, c2 = _fig8(1), _fig8(2)
    dt = float(c2["t"][1] - c2["t"][0])
    ex2 = np.max(np.abs(c2["master.q"] - c2["slave.q"]))
    ef2 = np.max(np.abs(c2["master.f"][:, 0] - c2["slave.f"][:, 0]))
    assert ex2 < dt * np.max(np.abs(c2["master.qd"]))
    assert ef2 < 0.05 * np.max(np.abs(c2["master.f"][:, 0]))
    ex1 = np.max(np.abs(c1["master.q"] - c1["slave.q"]))
    ef1 = np.max(np.abs(c1["master.f"][:, 0] - c1["slave.f"][:, 0]))
    assert ex1 > 100 * ex2
    assert ef1 > 10 * ef2


def test_yokokohji_fig8_indices_and_passivity() -> None:
    # Sec. VI-D, Fig. 7: "Since case 2 realizes the ideal response III, both indices are zero for
    # any Z_L" — J_p, J_f (42)-(43) of the shipped case-2 file (its own gains, plant and operator,
    # ω_max = 100 Hz, 1/T = 50 Hz) for object 2, Z_L = 0 and Z_L = ∞: measured ≤ 1.3e-13 (round-off
    # of exact cancellations); bound 1e-9. Case 1's are not (J_p = 0.22, J_f = 215 measured;
    # required > 0.01 and > 1). Sec. VI-C (73)-(74): the proposed schemes are passive, σ_max(S)
    # ≤ 1 (case 2 lossless, exactly 1); measured 1 + 1.5e-11 and 1 − 3.4e-10; bound 1 + 1e-9.
    keys = ("Jp", "Jf", "Jp_free", "Jf_free", "Jp_rigid", "Jf_rigid")
    out = {c: analyze_scenario(load_scenario(REPO / "scenarios" / f"yokokohji_fig8_case{c}.toml"))
           for c in (1, 2, 3)}
    for key in keys:
        assert abs(out[2][key]) < 1e-9, key
    assert out[1]["Jp"] > 0.01 and out[1]["Jf"] > 1.0
    for c in (2, 3):
        assert out[c]["sigma_max"] <= 1.0 + 1e-9, c


def test_yokokohji_fig8_case3_lowers_the_actuator_inputs() -> None:
    # "The actuator inputs were reduced due to the existence of the intervening impedance": both
    # maxima of case 3 below case 2's (captions: 11.19 < 13.28 N, 11.00 < 16.79 N; measured
    # 11.27 < 13.27 N and 10.97 < 16.81 N).
    c2, c3 = _fig8(2), _fig8(3)
    for key in ("max_abs_tau_master", "max_abs_tau_slave"):
        assert c3.metrics[key] < c2.metrics[key], key


def test_yokokohji_fig8_case3_is_the_intervening_impedance() -> None:
    # Case 3 realizes (68) f_m − f_s = m̂ ẍ_ms + b̂ ẋ_ms + ĉ x_ms with m̂ = 2 kg, b̂ = 1 N·s/m,
    # ĉ = 0, and (69) ë + k1 ė + k2 e = λ f_ms (k1 = 8, k2 = 70, λ = 0.21). Least squares of
    # f_m − f_s on (ẍ_ms, ẋ_ms). At 1 ms: m̂ = 2.005 kg (5 %), while b̂ = 0.758 N·s/m: adding
    # (70) and (71) to the arms' dynamics gives, exactly, f_m − f_s = m̂ ẍ_ms + b̂ ẋ_ms +
    # (2m − m̂)(ẍ_ms − ẍ̃_ms), with ẍ̃ the accelerations the controllers used (the previous
    # physics step's; the step's own depends on the torque being computed) and m = 6 kg: both
    # arms' inertia is cancelled with a one-step-old acceleration. The fit reads that term,
    # ≈ (2m − m̂) Δt x⃛_ms, as damping (for a periodic motion x⃛ projects on ẋ with
    # −‖ẍ‖²/‖ẋ‖²): asserted, the fit equals (m̂, b̂) plus the least squares of that term to
    # 1e-9 (the relation holds to 2e-14 N of a 2.7 N f_m − f_s: nothing else biases the fit).
    # So b̂ converges as Δt → 0 only: the same
    # file at Δt/20 (the convergence tests' reference, 50 µs) gives b̂ = 0.988 (3 %, their
    # tolerance; m̂ 2.000: 1 %), and the bias scales with Δt — (1 − b̂(Δt)) / (1 − b̂(Δt/20))
    # = 20 within 20 % (measured 19.8); an O(1) error or one of another order would miss this.
    # (69) residual: measured 0.004 against max|λ f_ms| = 1.54 N/kg; bound 2 %.
    s = load_scenario(REPO / "scenarios" / "yokokohji_fig8_case3.toml")
    m_hat, b_hat = s.controller["scheme"]["m_hat"], s.controller["scheme"]["b_hat"]
    m = s.master.params["mass"]

    def signals(r: Result) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        a = 0.5 * (r["master.qdd"][:, 0] + r["slave.qdd"][:, 0])
        used = 0.5 * (r["master.ctrl.xdd"] + r["slave.ctrl.xdd"])
        v = 0.5 * (r["master.qd"][:, 0] + r["slave.qd"][:, 0])
        df = r["master.f"][:, 0] - r["slave.f"][:, 0]
        return a, used, v, df

    def fit(r: Result) -> tuple[float, float]:
        a, _, v, df = signals(r)
        (mf, bf), *_ = np.linalg.lstsq(np.stack([a, v], 1), df, rcond=None)
        return float(mf), float(bf)

    r = _fig8(3)
    m_fit, b_fit = fit(r)
    a, used, v, _ = signals(r)
    np.testing.assert_array_equal(used[1:], a[:-1])  # the controllers' ẍ is one step old
    lag = (2.0 * m - m_hat) * (a - used)
    (dm, db), *_ = np.linalg.lstsq(np.stack([a, v], 1), lag, rcond=None)
    assert m_fit == pytest.approx(m_hat + dm, abs=1e-9)
    assert b_fit == pytest.approx(b_hat + db, abs=1e-9)
    meta = s.scenario.model_copy(update={"control_period": 5e-5, "physics_timestep": 5e-5})
    m_fine, b_fine = fit(run(s.model_copy(update={"scenario": meta})))
    assert m_fit == pytest.approx(2.0, rel=0.05)
    assert m_fine == pytest.approx(2.0, rel=0.01)
    assert b_fine == pytest.approx(1.0, rel=0.03)
    assert (1.0 - b_fit) / (1.0 - b_fine) == pytest.approx(20.0, rel=0.2)
    e = r["master.q"][:, 0] - r["slave.q"][:, 0]
    ed = r["master.qd"][:, 0] - r["slave.qd"][:, 0]
    edd = r["master.qdd"][:, 0] - r["slave.qdd"][:, 0]
    lam_fms = 0.21 * 0.5 * (r["master.f"][:, 0] + r["slave.f"][:, 0])
    residual = edd + 8.0 * ed + 70.0 * e - lam_fms
    assert np.max(np.abs(residual)) < 0.02 * np.max(np.abs(lam_fms))
    assert np.max(np.abs(e)) > 1e-2  # λ ≠ 0 really opens a position error (measured 18.8 mm)


# =============================================================================================
# Yokokohji & Yoshikawa, Sec. VII: the SCARA's elbow (shoulder locked), 1.68 ms, conventional
# force-reflecting servo (K_v = 166.7, K_p = 1333.3, K_f = 0.3) vs the proposed scheme with κ.
# =============================================================================================


def _task(task: str, scheme: str) -> Result:
    return _run(f"yokokohji_{task}_{scheme}")


TASK1 = ("conventional", "kappa0", "kappa08")
LED_PHASES = ((0.0, 2.0, +1), (2.0, 4.0, -1), (4.0, 6.0, +1))  # (t0, t1, direction of the move)


def _overshoot_beyond_master(r: Result) -> float:
    """Largest excursion of the slave past the master's own extreme in any LED move (rad)."""
    worst = 0.0
    for t0, t1, sign in LED_PHASES:
        qm = sign * _window(r, "master.q", t0, t1)[:, 0]
        qs = sign * _window(r, "slave.q", t0, t1)[:, 0]
        worst = max(worst, float(qs.max() - qm.max()))
    return worst


def test_yokokohji_task1_conventional_slave_overshoots_the_master() -> None:
    # Sec. VII-D, Fig. 10: "position response of the slave arm has over-shoot with respect to
    # that of the master arm when the conventional force-reflecting servo type is applied"; with
    # the proposed schemes "position responses of the master and slave arms are almost equal".
    # Overshoot = how far the slave's extreme of each LED move passes the master's. Measured:
    # conventional 11.6 mrad (3.5 mm at the tip), κ = 0 and κ = 0.8 below 1e-5 rad. Required:
    # conventional above 3 mrad (1 mm) and at least 10× each proposed run's.
    conv = _overshoot_beyond_master(_task("task1_free", "conventional"))
    assert conv > 3e-3
    for scheme in ("kappa0", "kappa08"):
        assert _overshoot_beyond_master(_task("task1_free", scheme)) < 0.1 * conv, scheme


def test_yokokohji_task1_positions_almost_equal_with_the_proposed_scheme() -> None:
    # "almost equal ... irrespective of the value of κ": max |x_m − x_s| of both proposed runs at
    # most 1/20 of the conventional's (measured 3.4e-5 and 2.8e-5 m vs 4.5e-3 m: 1/130).
    conv = _task("task1_free", "conventional").metrics["max_position_error_task"]
    for scheme in ("kappa0", "kappa08"):
        assert _task("task1_free", scheme).metrics["max_position_error_task"] < conv / 20, scheme


def _felt_inertia(r: Result) -> float:
    """Least-squares m̂ of f_m = m̂ ẍ_ms + b ẋ_ms + c x_ms + f0 (free slave: f_s = 0), kg."""
    a = 0.5 * (r["master.qdd"][:, 0] + r["slave.qdd"][:, 0]) * L2
    v = 0.5 * (r["master.qd"][:, 0] + r["slave.qd"][:, 0]) * L2
    x = 0.5 * (r["master.q"][:, 0] + r["slave.q"][:, 0]) * L2
    f = r["master.f_joint"][:, 0] / L2
    coef, *_ = np.linalg.lstsq(np.stack([a, v, x, np.ones_like(a)], 1), f, rcond=None)
    return float(coef[0])


def test_yokokohji_task1_kappa0_feels_twice_the_arm_inertia() -> None:
    # "When κ = 0.0, the operator feels the intervening inertia which is twice of the original
    # arm inertia": m̂ = 2M̄ = 12.08 kg. The zero delay exchanges x and ẋ same-sample, so the
    # PD on the peer's signals adds no inertia (a one-tick exchange added 2 K_v Δt = 0.560 kg at
    # 1.68 ms); measured 12.080 kg. κ = 0 has no acceleration term, so the 19.8 Hz filter plays no
    # part. Tolerance 2 %: a κ error of 0.02 would move m̂ by 2 %.
    want = 2.0 * M_BAR
    assert _felt_inertia(_task("task1_free", "kappa0")) == pytest.approx(want, rel=0.02)


def test_yokokohji_task1_kappa08_lightens_the_master() -> None:
    # "by canceling the dynamics of the two arms with κ = 0.8, the force at the master side
    # becomes smaller": the RMS operator force of every LED move is smaller than with κ = 0
    # (measured 0.31 / 0.64, 0.51 / 1.15, 0.31 / 0.68 N·m at the elbow), and the felt inertia
    # is far below κ = 0's: ideally 2(1 − κ)M̄ = 2.42 kg vs 12.08 kg; measured 2.63 kg (the
    # filtered acceleration lags; its least-squares mass is not the ideal one) vs 12.08 kg.
    # Required: below a third of κ = 0's.
    k0, k8 = _task("task1_free", "kappa0"), _task("task1_free", "kappa08")
    for t0, t1, _ in LED_PHASES:
        rms0 = np.sqrt(np.mean(_window(k0, "master.f_joint", t0, t1)[:, 0] ** 2))
        rms8 = np.sqrt(np.mean(_window(k8, "master.f_joint", t0, t1)[:, 0] ** 2))
        assert rms8 < rms0, (t0, t1)
    assert _felt_inertia(k8) < _felt_inertia(k0) / 3


def test_yokokohji_task2_position_error_at_contact() -> None:
    # Sec. VII-D, Figs. 12-13: "With the conventional scheme, large position error appears when
    # the slave comes into contact with the object ... In the case of the proposed scheme, the
    # position error between the master and slave arms is almost zero even when the slave arm
    # collides with the object." Steady push (t = 2-3 s, 10 N): mean |θ_m − θ_s| conventional
    # 0.0250 rad (= F/(K_p l2²), the servo's deflection), proposed 7.7e-8 rad; required ratio
    # < 1 %. Whole run, the impact included: maxima 0.0250 vs 0.00183 rad; required < 10 %.
    conv, prop = _task("task2_plate", "conventional"), _task("task2_plate", "kappa08")

    def steady(r: Result) -> float:
        return float(np.mean(np.abs(_window(r, "master.q", 2.0, 3.0)
                                    - _window(r, "slave.q", 2.0, 3.0))))

    assert steady(conv) == pytest.approx(3.0 / (K_P * L2**2), rel=0.01)
    assert steady(prop) < 0.01 * steady(conv)
    assert (prop.metrics["max_position_error"]
            < 0.1 * conv.metrics["max_position_error"])


def _felt_sponge(r: Result, side: str = "master") -> tuple[float, float, float]:
    """(k, m, b) of f = m ÿ + b ẏ + k (y − y_c) + f0 over one side's contact ticks.

    Along the sponge's axis (y in the base frame). ``master``: y the master tip's y, f the y
    component of the force the operator applies to the master (what the operator feels);
    ``slave``: the slave tip and the force it exerts on the sponge (what the sponge gives).
    y_c = 1 mm is where the tip touches the sponge. Contact ticks: the tip more than 1 mm past
    y_c (clear of the touch-down).
    """
    t = r["t"]
    dt = float(t[1] - t[0])
    y = r[f"{side}.x"][:, 1]
    f = r[f"{side}.f"][:, 1]
    v, a = _smooth_derivatives(y, dt)
    y_c = 0.001
    sel = (y - y_c > 0.001) & np.isfinite(a)
    A = np.stack([a, v, y - y_c, np.ones_like(y)], 1)[sel]
    coef, *_ = np.linalg.lstsq(A, f[sel], rcond=None)
    return float(coef[2]), float(coef[0]), float(coef[1])


SPONGE_K, SPONGE_B = 300.0, 5.0  # the sponge defaults (models/environments/README.md)


def test_yokokohji_task3_operator_feels_the_sponge() -> None:
    # Sec. VII-D, Figs. 14-15: "When the proposed scheme is applied, the operator is able to feel
    # a delicate impedance of the sponge." The felt stiffness is the least-squares k of the
    # operator's own force on the hand's own position (:func:`_felt_sponge`). Proposed (κ = 0.8,
    # x_m = x_s): measured 294.1 N/m against the sponge's 300 N/m; tolerance 5 % (the fitted
    # mass, 2.52 kg = m̂ + block + the O(Δt) bias, trades against k by ω² ≈ 10 per kg at 0.5 Hz).
    # Conventional: the servo's 1/K_p lies in series, so at most 1/(1/300 + 1/1333.3) = 245 N/m
    # statically; measured 230.6 N/m. Required: no stiffer than 255 N/m (245 + 4 %) — the
    # operator feels a clearly softer object than the sponge.
    k_prop, m_prop, _ = _felt_sponge(_task("task3_sponge", "kappa08"))
    k_conv, _, _ = _felt_sponge(_task("task3_sponge", "conventional"))
    assert k_prop == pytest.approx(SPONGE_K, rel=0.05)
    assert 0.0 < m_prop < 2.0 * (2.0 * 0.2 * M_BAR)  # a positive intervening mass, below 2 m̂
    series = 1.0 / (1.0 / SPONGE_K + 1.0 / K_P)
    assert k_conv < 1.04 * series


@pytest.mark.parametrize("scheme", ["kappa08", "conventional"])
def test_yokokohji_task3_sponge_gives_its_own_stiffness_and_damping(scheme: str) -> None:
    # Issue 13: "the sponge's felt damping within 20 % of the set value". At the slave (the force
    # the tool exerts on the sponge against the tool's motion) the fit gives the sponge itself:
    # measured k = 300.0, b = 5.00 N·s/m in both runs (before the contact fix the 20 g block
    # chattered on the tool — 3 % of the contact ticks read 0 — and the operator's fit read
    # ~16 N·s/m). The operator of the proposed scheme feels b = 5.97 N·s/m (+19 %, within the
    # 20 % asked: the same-sample exchange of zero-delay links removed the 2 K_p Δt = 4.5 N·s/m of
    # a one-tick transport; the rest is the 19.8 Hz acceleration filter's lag).
    r = _task("task3_sponge", scheme)
    k, _, b = _felt_sponge(r, "slave")
    assert k == pytest.approx(SPONGE_K, rel=0.02)
    assert b == pytest.approx(SPONGE_B, rel=0.20)
    # no zero reading while the sponge's own spring-damper pushes on the tool (> 1 % of its peak;
    # a massless foam surface leaves the tool when k x + b ẋ < 0, and so does the block)
    dt = float(r["t"][1] - r["t"][0])
    x = r["env.q"][:, 0]
    own = SPONGE_K * x + SPONGE_B * np.gradient(x, dt)
    pushing = own > 0.01 * own.max()
    assert np.abs(r["slave.f"][pushing, 1]).min() > 0.0
    if scheme == "kappa08":
        _, _, b_felt = _felt_sponge(r, "master")
        assert b_felt == pytest.approx(SPONGE_B, rel=0.20)


# =============================================================================================
# Do & Namerikawa, Sec. 6: identified planar 2-DOF arms from q = (45°, −90°), T_m = T_s =
# 0.5 sin 0.3t + 0.6 s, H = 2, K_p = 40 / 50, K̄_d = 30 / 35, K_f = 0.03 / 0.5, b̃ ∈ [5, 20],
# z_ymax = 0.07 m. Case 1 free motion (40 s), Case 2 contact with the rubber wall (70 s).
# =============================================================================================


def _slave_error(r: Result) -> np.ndarray:
    """‖e_s(t)‖ = ‖z_s(t) − z_m(t − T_m(t))‖ of eq. (10), with z_m(t − T_m(t)) as received (m)."""
    return np.linalg.norm(r["slave.x"] - r["slave.received.z"], axis=1)


@pytest.mark.slow
def test_do_namerikawa_free_tracking_error_converges() -> None:
    # Case 1: "the free movement of slave robot is achieved accurately the movement of the master
    # robot"; the error e_s of eq. (10) converges once the operator stops (let go at 32 s).
    # Measured max ‖e_s‖ 36.5 mm while the operator moves (0-32 s, dominated by the 0.1-1.1 s
    # delay of z_m), 8.0 mm at most after letting go, 2.4e-6 m at most over the last 2 s and
    # 1.1e-7 m at the end. Required: below 1e-3 of the motion's maximum over the last 2 s, and
    # decreasing (the last 2 s below the 2 s before them).
    r = _run("do_namerikawa_free")
    t = r["t"]
    e = _slave_error(r)
    moving = float(e[t < 32.0].max())
    assert moving > 0.01  # the operator really moved the pair (cm)
    assert float(e[t >= 38.0].max()) < 1e-3 * moving
    assert float(e[t >= 38.0].max()) < float(e[(t >= 36.0) & (t < 38.0)].max())


@pytest.mark.slow
def test_do_namerikawa_contact_reflected_force_follows_the_operator() -> None:
    # Case 2: "the reflecting force appears and increases while the human pushes an increasing
    # force on the master robot ... this contact force is faithfully reflected to the master
    # side." In contact (31-50.9 s: the push rises from 3 to 8 N over 30-45 s, then holds):
    # - F_e follows the operator's force as the slave receives it, F_op(t − T_m(t)): RMS of the
    #   difference 0.016 N; required below 1 % of the 8 N peak;
    # - the operator's force and the force reflected to the master, F_e(t − T_s(t)): RMS 0.28 N
    #   (the 0.33 N/s ramp over two delays, 0.6-1.1 s each); required below 5 % of the peak.
    r = _run("do_namerikawa_contact")
    fe = _window(r, "slave.f", 31.0, 50.9)[:, 1]
    fop_rx = _window(r, "slave.received.F_op", 31.0, 50.9)[:, 1]
    fop = _window(r, "master.f", 31.0, 50.9)[:, 1]
    fe_rx = _window(r, "master.received.F_e", 31.0, 50.9)[:, 1]
    peak = float(np.max(np.abs(fop)))
    assert peak == pytest.approx(8.0, rel=0.01)
    assert np.sqrt(np.mean((fe - fop_rx) ** 2)) < 0.01 * peak
    assert np.sqrt(np.mean((fop - fe_rx) ** 2)) < 0.05 * peak


@pytest.mark.slow
def test_do_namerikawa_contact_error_smaller_after_leaving() -> None:
    # Case 2: "When the slave robot departs from the environment and the human does not exert
    # more force on the master (51-70 sec), the position error becomes smaller." RMS ‖e_s‖ over
    # 56-70 s (after the slave is back at the start) vs in contact (30-50.9 s): measured 0.19 mm
    # vs 0.60 mm.
    r = _run("do_namerikawa_contact")
    t = r["t"]
    e = _slave_error(r)
    contact = np.sqrt(np.mean(e[(t >= 30.0) & (t <= 50.9)] ** 2))
    after = np.sqrt(np.mean(e[t >= 56.0] ** 2))
    assert after < contact


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "known deviation: measured RMS ‖e_s‖ 0.60 mm in contact (30-51 s) vs 17.2 mm in the free "
    "motion before it (0-21 s; Case 1: 17.4 mm over 0-32 s): in steady contact both sides' "
    "target impedances (21)-(23) balance only at z_m = ẑ_s and F_e = F̂_op, so the simulated "
    "error vanishes while pressing, whereas in free motion e_s carries the 0.1-1.1 s delay of a "
    "moving z_m; the paper's larger contact error (unmodelled friction, sensor noise, rubber "
    "impacts of the real rig) does not appear in the ideal model; see "
    "scenarios/README.md"))
def test_do_namerikawa_contact_error_larger_than_in_free_motion() -> None:
    # Case 2: "in this case the position error is larger than the error in free movement case".
    r = _run("do_namerikawa_contact")
    t = r["t"]
    e = _slave_error(r)
    contact = np.sqrt(np.mean(e[(t >= 30.0) & (t <= 50.9)] ** 2))
    free = np.sqrt(np.mean(e[t <= 21.0] ** 2))
    assert contact > free
