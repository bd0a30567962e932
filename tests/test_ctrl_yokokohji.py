"""Yokokohji & Yoshikawa (IEEE T-RA 1994) family ``yokokohji``: gains, coupling, Fig. 8, two-port.

Plant of Sec. IV-B / VI-D throughout: m_m = m_s = 6 kg, b_m = b_s = 0.1 N·s/m; object 2
(m_w = 3 kg, b_w = 1 N·s/m, c_w = 50 N/m); operator m_op = 2 kg, b_op = 2 N·s/m, c_op = 10 N/m;
τ_op = 5 − 5 cos 4πt N.

Two kinds of closed loop are used:

- ``same_tick_reference``: the paper's continuous-time assumption ("all the information is
  available and time delay is negligible") — a semi-implicit Euler integration in which, at every
  step, the arm, operator and object equations and the controller law (5)-(6) are solved
  *simultaneously* for (ẍ_m, ẍ_s, f_m, f_s, τ_m, τ_s) (the controller uses the same-step
  accelerations and forces). The law comes from the family's own :class:`GainSet`.
- the runtime (``teleop_sim.engine.system.run``): each side uses its acceleration and force of the
  previous physics step, and the zero-delay channel exchanges both sides' tick-k measurements
  before either computes (same-sample exchange, :mod:`teleop_sim.core.channel.exchange`), as a
  sampled implementation must.
"""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest

from teleop_sim.core.analysis.stability import is_passive
from teleop_sim.core.analysis.yokokohji import intervening_gains
from teleop_sim.core.controllers.base import Layout, SiteContext
from teleop_sim.core.controllers.yokokohji import (
    SIGNALS,
    ArmModel,
    ExperimentScheme,
    ForceReflectingServo,
    ForceReflection,
    GainSet,
    IdealCoupling,
    InterveningImpedance,
    SymmetricPositionServo,
    YokokohjiParams,
    _YokokohjiSide,
    two_port,
)
from teleop_sim.core.errors import TeleopSimError
from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.core.world import SiteBuild, build_world
from teleop_sim.engine.system import run

from .conftest import scenario_dict

PLANT = ArmModel(m_m=6.0, b_m=0.1, m_s=6.0, b_s=0.1)
OPERATOR = (2.0, 2.0, 10.0)  # m_op, b_op, c_op
OBJECTS = {  # Sec. IV-B objects 1-3 (m_w, b_w, c_w) and a free slave
    "object1": (0.5, 0.1, 1.0),
    "object2": (3.0, 1.0, 50.0),
    "object3": (1.0e4, 2.0e4, 4.0e4),
    "free": (0.0, 0.0, 0.0),
}
FIG8 = {  # Fig. 8 caption: (max |τ_m|, max |τ_s|) in N
    "case1": ({"kind": "force_reflecting_servo"}, (18.78, 13.40)),
    "case2": ({"kind": "ideal_coupling", "k1": 8.0, "k2": 70.0}, (13.28, 16.79)),
    "case3": ({"kind": "intervening_impedance", "k1": 8.0, "k2": 70.0, "m_hat": 2.0,
               "b_hat": 1.0, "c_hat": 0.0, "lam": 0.21}, (11.19, 11.00)),
}


def tau_op(t: float) -> float:
    return 5.0 - 5.0 * math.cos(4.0 * math.pi * t)


def same_tick_reference(gains: GainSet, obj: tuple[float, float, float], *, h: float,
                        duration: float) -> dict[str, np.ndarray]:
    """Closed loop with same-step signals (see module docstring); arrays per step."""
    m_m, b_m, m_s, b_s = PLANT.m_m, PLANT.b_m, PLANT.m_s, PLANT.b_s
    m_op, b_op, c_op = OPERATOR
    m_w, b_w, c_w = obj
    zero = gains.torques(0, 0, 0, 0, 0, 0, 0, 0)
    # the law is affine in (ẍ_m, f_m, ẍ_s, f_s): read its coefficients off GainSet.torques
    cols = []
    for i in range(8):
        e = [0.0] * 8
        e[i] = 1.0
        tm, ts = gains.torques(*e)
        cols.append((tm - zero[0], ts - zero[1]))
    cx = np.array(cols).T  # (2, 8) on (x_m, v_m, a_m, f_m, x_s, v_s, a_s, f_s)
    n = round(duration / h)
    out = {k: np.zeros(n) for k in ("xm", "xs", "fm", "fs", "tm", "ts", "am", "as")}
    xm = vm = xs = vs = 0.0
    A = np.zeros((6, 6))
    rhs = np.zeros(6)
    # unknowns u = (a_m, a_s, f_m, f_s, τ_m, τ_s)
    A[0] = [m_m, 0, -1, 0, -1, 0]  # (1): m_m a_m + b_m v_m = τ_m + f_m
    A[1] = [0, m_s, 0, 1, 0, -1]  # (2): m_s a_s + b_s v_s = τ_s − f_s
    A[2] = [m_op, 0, 1, 0, 0, 0]  # (4): τ_op − f_m = m_op a_m + b_op v_m + c_op x_m
    A[3] = [0, m_w, 0, -1, 0, 0]  # (3): f_s = m_w a_s + b_w v_s + c_w x_s
    for r, row in ((4, 0), (5, 1)):  # τ = c·signals, the a/f columns go to the left
        A[r] = [-cx[row, 2], -cx[row, 6], -cx[row, 3], -cx[row, 7], 0, 0]
        A[r, 4 + row] = 1.0
    for k in range(n):
        t = k * h
        rhs[0] = -b_m * vm
        rhs[1] = -b_s * vs
        rhs[2] = tau_op(t) - b_op * vm - c_op * xm
        rhs[3] = -b_w * vs - c_w * xs
        for r, row in ((4, 0), (5, 1)):
            rhs[r] = cx[row, 0] * xm + cx[row, 1] * vm + cx[row, 4] * xs + cx[row, 5] * vs
        am, a_s, fm, fs, tm, ts = np.linalg.solve(A, rhs)
        for key, val in (("xm", xm), ("xs", xs), ("fm", fm), ("fs", fs), ("tm", tm),
                         ("ts", ts), ("am", am), ("as", a_s)):
            out[key][k] = val
        vm += h * am
        xm += h * vm
        vs += h * a_s
        xs += h * vs
    return out


def runtime_scenario(scheme: dict, *, obj: tuple[float, float, float] | None = OBJECTS["object2"],
                     dt: float = 0.001, duration: float = 3.0, mass: float = 6.0,
                     damping: float = 0.1, acceleration: str = "simulator",
                     operator: tuple[float, float, float] = OPERATOR,
                     force: list | None = None, delay: float = 0.0) -> dict:
    data = scenario_dict(
        scenario={"duration": duration, "control_period": dt, "physics_timestep": dt},
        master={"arm": "linear_1dof", "params": {"mass": mass, "damping": damping}},
        slave={"arm": "linear_1dof", "params": {"mass": mass, "damping": damping}},
        operator={"impedance": dict(zip(("mass", "damping", "stiffness"), operator, strict=True)),
                  "force": force if force is not None else
                  [{"kind": "raised_cosine", "amplitude": 5.0, "frequency": 2.0}]},
        channel={"forward": {"kind": "constant", "delay": delay},
                 "backward": {"kind": "constant", "delay": delay}},
    )
    if obj is not None and any(obj):
        data["slave"]["environment"] = {"kind": "grasped_object", "mass": obj[0],
                                        "damping": obj[1], "stiffness": obj[2]}
    data["controller"] = {"kind": "yokokohji", "scheme": scheme,
                          "acceleration": {"kind": acceleration}}
    return data


# ----------------------------------------------------------------------------------------------
# gains


def test_ideal_coupling_gains_are_the_papers_pqrs() -> None:
    """(65)-(66) expanded into (5)-(6) gives Sec. VI-A's P, Q, R, S (exact algebra, 1e-12)."""
    k1, k2, kmf, ksf = 8.0, 70.0, 0.3, 0.7
    g = IdealCoupling(k1=k1, k2=k2, k_mf=kmf, k_sf=ksf).gains(PLANT)
    s = np.array([0.3j, 2.0 + 5.0j, 40.0j])
    got = g.pqrs(s)
    m, b = PLANT.m_m, PLANT.b_m
    want = {
        "P_m": m / 2 * (s - k1 - k2 / s) + b, "Q_m": 0.5 * (kmf - 1),
        "R_m": -m / 2 * (s + k1 + k2 / s), "S_m": 0.5 * (kmf + 1),
        "P_s": m / 2 * (s + k1 + k2 / s), "Q_s": 0.5 * (ksf + 1),
        "R_s": m / 2 * (-s + k1 + k2 / s) - b, "S_s": 0.5 * (ksf - 1),
    }
    for key, val in want.items():
        np.testing.assert_allclose(got[key], val, rtol=1e-12, atol=1e-12, err_msg=key)


def test_experiment_form_equals_section_7c_law() -> None:
    """The κ scheme's gains reproduce Sec. VII-C's τ_m, τ_s for random signals (1e-12)."""
    rng = np.random.default_rng(4)
    kappa, kv, kp, mbar = 0.8, 166.7, 1333.3, 6.04
    g = ExperimentScheme(kappa=kappa, K_v=kv, K_p=kp, M_bar=mbar).gains(PLANT)
    for _ in range(5):
        xm, vm, am, fm, xs, vs, a_s, fs = rng.normal(size=8)
        tm, ts = g.torques(xm, vm, am, fm, xs, vs, a_s, fs)
        ams, fms = (am + a_s) / 2, (fm + fs) / 2
        assert tm == pytest.approx(kappa * mbar * ams + kv * (vs - vm) + kp * (xs - xm) - fms,
                                   abs=1e-12)
        assert ts == pytest.approx(kappa * mbar * ams + kv * (vm - vs) + kp * (xm - xs) + fms,
                                   abs=1e-12)


def test_fig8_case1_supports_grounded_damping() -> None:
    """Sec. IV-B prints only K'_mpm = −50 and K'_sps = 50 (grounded damping). Fig. 8 case 1
    confirms it: same-tick max |τ_m| = 18.6 N (grounded) vs 14.1 N (relative B(ẋ_m − ẋ_s)),
    caption 18.78 N. Tolerance 3 % as in the Fig. 8 tests; relative is off by 25 %."""
    tm = {}
    for damping in ("grounded", "relative"):
        g = ForceReflectingServo(damping=damping).gains(PLANT)
        tm[damping] = np.max(np.abs(same_tick_reference(g, OBJECTS["object2"], h=2e-4,
                                                        duration=1.5)["tm"]))
    assert tm["grounded"] == pytest.approx(18.78, rel=0.03)
    assert tm["relative"] < 0.8 * 18.78


def test_conventional_presets_are_section_4b() -> None:
    """The three presets give the documented laws (exact: integer-valued gains)."""
    xm, vm, am, fm, xs, vs, a_s, fs = 0.1, 0.2, 0.3, 0.4, -0.5, 0.6, -0.7, 0.8
    sps = SymmetricPositionServo().gains(PLANT).torques(xm, vm, am, fm, xs, vs, a_s, fs)
    assert sps == pytest.approx((400 * (xs - xm) - 50 * vm, 400 * (xm - xs) - 50 * vs), abs=1e-12)
    fr = ForceReflection().gains(PLANT).torques(xm, vm, am, fm, xs, vs, a_s, fs)
    assert fr == pytest.approx((-fs, 400 * (xm - xs) - 50 * vs), abs=1e-12)
    frs = ForceReflectingServo().gains(PLANT).torques(xm, vm, am, fm, xs, vs, a_s, fs)
    assert frs == pytest.approx((-fs - 2.5 * (fs - fm), 400 * (xm - xs) - 50 * vs), abs=1e-12)


def test_site_step_applies_the_gain_set() -> None:
    """A site controller's step() computes (5) from its own sensors and the received packet."""
    world = build_world(SiteBuild("linear_1dof", {"mass": 6.0, "damping": 0.1}),
                        SiteBuild("linear_1dof", {"mass": 6.0, "damping": 0.1}),
                        timestep=0.001, hand_mass=2.0)
    m, d = world.model, world.data
    world.master.q[:] = 0.03
    world.master.qd[:] = -0.2
    d.xfrc_applied[world.master.body, 0] = 3.0  # the operator pushes the hand with 3 N
    mujoco.mj_forward(m, d)
    gains = InterveningImpedance().gains(PLANT)
    own, peer = gains.master_coefficients()
    layout = Layout(SIGNALS)
    ctx = SiteContext("master", world.master, 0.001, 10)
    side = _YokokohjiSide(ctx, layout, layout, own=own, peer_gains=peer,
                          lever=1.0, acceleration=YokokohjiParams().acceleration)
    side.reset()
    inbox = np.array([0.01, 0.05, -0.4, 1.5])  # x_s, ẋ_s, ẍ_s, f_s received
    side.step(3, 0.003, inbox)
    f_m = -float(world.master.force_world()[0])
    # (1) with τ = 0 (ctrl not yet applied): f_m = m_m ẍ_m + b_m ẋ_m = 6·(3 + 0.02)/8 − 0.02
    assert f_m == pytest.approx(6.0 * 3.02 / 8.0 - 0.02, rel=1e-9)
    want, _ = gains.torques(0.03, -0.2, float(world.master.qdd[0]), f_m, *inbox)
    assert side.tau[0] == pytest.approx(want, abs=1e-12)
    np.testing.assert_array_equal(side.outbox, [0.03, -0.2, world.master.qdd[0], f_m])


# ----------------------------------------------------------------------------------------------
# ideal coupling and intervening impedance with same-step signals


@pytest.mark.parametrize("obj", sorted(OBJECTS))
def test_ideal_coupling_same_tick_is_exact(obj: str) -> None:
    """(65)-(66) with exact same-step ẍ and f: x_m = x_s and f_m = f_s to 1e-6 for any object.

    In exact arithmetic e = x_m − x_s stays 0 and (59) f_m = f_s holds every step, so what is
    left is round-off of the 6×6 solves (~1e-13); 1e-6 is the issue's claim.
    """
    ref = same_tick_reference(IdealCoupling().gains(PLANT), OBJECTS[obj], h=1e-3, duration=2.0)
    x_peak, f_peak = np.max(np.abs(ref["xm"])), np.max(np.abs(ref["fm"]))
    # the operator really moved the pair (object 3 is nearly rigid: 0.15 mm) and, unless the
    # slave is free, pushed the object with newtons
    assert x_peak > 1e-4 and (obj == "free" or f_peak > 1.0)
    np.testing.assert_allclose(ref["xm"], ref["xs"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(ref["fm"], ref["fs"], rtol=0, atol=1e-6)
    # and relative to the motion it is round-off, not merely small
    assert np.max(np.abs(ref["xm"] - ref["xs"])) <= 1e-9 * x_peak
    assert np.max(np.abs(ref["fm"] - ref["fs"])) <= 1e-9 * max(f_peak, 1.0)


def test_ocr_sign_of_eq_66_breaks_the_coupling() -> None:
    """With (66) read literally ("− k_sf(f_ms − f_s) − f_ms") the coupling fails: the slave's
    force gains flip sign, and e grows to centimetres; with "+" (ours) it is zero."""
    g = IdealCoupling().gains(PLANT)
    literal = GainSet(**{**g.as_dict(), "K_sfm": -g.K_sfm, "K_sfs": -g.K_sfs})
    ref = same_tick_reference(literal, OBJECTS["object2"], h=1e-3, duration=2.0)
    assert np.max(np.abs(ref["xm"] - ref["xs"])) > 1e-3


def test_intervening_impedance_same_tick() -> None:
    """(70)-(71) with λ = 0: x_m = x_s and f_m − f_s = m̂ ẍ + b̂ ẋ + ĉ x (68) to 1e-6 (round-off
    only, as above)."""
    m_hat, b_hat, c_hat = 2.0, 1.0, 5.0
    g = InterveningImpedance(m_hat=m_hat, b_hat=b_hat, c_hat=c_hat, lam=0.0).gains(PLANT)
    h = 1e-3
    ref = same_tick_reference(g, OBJECTS["object2"], h=h, duration=2.0)
    np.testing.assert_allclose(ref["xm"], ref["xs"], rtol=0, atol=1e-6)
    v = np.concatenate([[0.0], np.cumsum(ref["am"][:-1]) * h])  # semi-implicit Euler velocity
    want = m_hat * ref["am"] + b_hat * v + c_hat * ref["xm"]
    np.testing.assert_allclose(ref["fm"] - ref["fs"], want, rtol=0, atol=1e-6)
    assert np.max(np.abs(want)) > 0.5  # the intervening force is not trivially small


@pytest.mark.parametrize("case", sorted(FIG8))
def test_fig8_peak_torques_same_tick(case: str) -> None:
    """Fig. 8 maxima with the paper's assumption of exact same-step signals, h = 0.1 ms.

    Measured: case 1 (18.61, 13.26), case 2 (13.25, 16.68), case 3 (11.28, 10.91) N against the
    caption's (18.78, 13.40), (13.28, 16.79), (11.19, 11.00): within 1.1 %. Tolerance 3 % (the
    issue's); the remaining ~1 % is the paper's own 1 ms sampling, which we do not know in detail.
    """
    scheme, (tm_paper, ts_paper) = FIG8[case]
    params = YokokohjiParams.model_validate({"scheme": scheme})
    ref = same_tick_reference(params.scheme.gains(PLANT), OBJECTS["object2"], h=1e-4,
                              duration=2.5)
    assert np.max(np.abs(ref["tm"])) == pytest.approx(tm_paper, rel=0.03)
    assert np.max(np.abs(ref["ts"])) == pytest.approx(ts_paper, rel=0.03)


# ----------------------------------------------------------------------------------------------
# the runtime


@pytest.mark.parametrize("case", sorted(FIG8))
def test_fig8_peak_torques_runtime(case: str) -> None:
    """Fig. 8 through the simulator (1 ms, simulator accelerations), within 3 % of the caption.

    Measured: case 1 (18.75, 13.35), case 2 (12.94, 16.52), case 3 (11.10, 10.86) N. Case 2's
    max |τ_m| is 2.6 % low: the runtime's signals are one physics step old (own) and two (peer),
    a ~2 ms lag on a torque that swings 160 N/s, i.e. ~0.3 N at the peak (the same-tick
    reference above gives 13.25).
    """
    scheme, (tm_paper, ts_paper) = FIG8[case]
    result = run(scenario_from_dict(runtime_scenario(scheme)))
    assert result.completed
    assert np.max(np.abs(result["master.tau"])) == pytest.approx(tm_paper, rel=0.03)
    assert np.max(np.abs(result["slave.tau"])) == pytest.approx(ts_paper, rel=0.03)


def test_ideal_coupling_runtime_error_is_first_order_in_dt() -> None:
    """In the runtime (previous-step ẍ and f) x_m − x_s and f_m − f_s are O(Δt), not 1e-6.

    Measured at Δt = 1 ms: max|x_m − x_s| = 1.2e-4 m, max|f_m − f_s| = 0.20 N (1.8e-4 m and
    0.27 N with a one-tick exchange); halving Δt halves both (ratios 2.00). The 1e-6 claim
    needs same-step signals (test above); see the report.
    Tolerance on the ratio ±10 %: a first-order error gives 2, a lag-free one would give > 4 or
    a constant error 1.
    """
    errs = []
    for dt in (0.001, 0.0005):
        r = run(scenario_from_dict(runtime_scenario({"kind": "ideal_coupling"}, dt=dt,
                                                    duration=2.0)))
        errs.append((np.max(np.abs(r["master.q"] - r["slave.q"])),
                     np.max(np.abs(r["master.f"][:, 0] - r["slave.f"][:, 0]))))
    assert 1e-5 < errs[0][0] < 1e-3
    assert errs[0][0] / errs[1][0] == pytest.approx(2.0, rel=0.1)
    assert errs[0][1] / errs[1][1] == pytest.approx(2.0, rel=0.1)


@pytest.mark.parametrize("kappa", [0.0, 0.5, 0.8])
def test_kappa_intervening_inertia(kappa: float) -> None:
    """Sec. VII-C: with κ < 1 the operator feels m̂ = 2(1 − κ)M̄ (free slave, so f_s = 0).

    Least-squares fit of f_m on (ẍ_ms, ẋ_ms, x_ms) over 1 s of the raised-cosine push at
    Δt = 0.1 ms. The same-sample exchange leaves the PD on the peer's signals without the
    2 K_v Δt of mass a one-tick exchange added (0.033 kg); measured m̂ = 12.000, 6.003, 2.404 kg
    for κ = 0, 0.5, 0.8 (ideal 12, 6, 2.4; the filter-free κ terms use the previous step's ẍ).
    Tolerance 3 % of the ideal: covers an O(Δt) bias (0.2 % at κ = 0.8 now, 1.7 % with a
    one-tick exchange), and a κ error of 0.05 would be off by 5 % at κ = 0.8.
    """
    mbar = 6.0
    data = runtime_scenario({"kind": "experiment", "kappa": kappa}, obj=None, dt=1e-4,
                            duration=1.0, damping=0.0, mass=mbar)
    r = run(scenario_from_dict(data))
    a = 0.5 * (r["master.qdd"][:, 0] + r["slave.qdd"][:, 0])
    v = 0.5 * (r["master.qd"][:, 0] + r["slave.qd"][:, 0])
    x = 0.5 * (r["master.q"][:, 0] + r["slave.q"][:, 0])
    coef, *_ = np.linalg.lstsq(np.stack([a, v, x], 1), r["master.f"][:, 0], rcond=None)
    assert coef[0] == pytest.approx(2.0 * (1.0 - kappa) * mbar, rel=0.03)


def test_filtered_acceleration_is_a_first_order_low_pass() -> None:
    """The ``filtered`` source: backward difference of ẋ through a matched-pole low-pass.

    Free master under a constant 6 N push with no control gains (general scheme, all zero): the
    true acceleration is constant, 1 m/s², from tick 0, so the backward difference is 0 at tick 0
    and 1 after, and the filter output is 1 − (1 − α)^k exactly (α = 1 − e^{−2π f_c Δt}); 1e-12 is
    round-off.
    """
    data = runtime_scenario({"kind": "general"}, obj=None, duration=0.2, damping=0.0,
                            operator=(0.0, 0.0, 0.0),
                            force=[{"kind": "constant", "value": 6.0}], acceleration="filtered")
    r = run(scenario_from_dict(data))
    np.testing.assert_allclose(r["master.qdd"][:, 0], 1.0, rtol=1e-12)
    alpha = 1.0 - math.exp(-2.0 * math.pi * 19.8 * 0.001)
    k = np.arange(r["t"].size)
    want = np.where(k == 0, 0.0, 1.0 - (1.0 - alpha) ** np.maximum(k, 1))
    np.testing.assert_allclose(r["master.ctrl.xdd"], want, rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------------------------
# the frequency-domain view


def test_two_port_dc_admittance_matches_simulation() -> None:
    """Symmetric position servo, T1 = T2 = 50 ms, free slave, constant 1 N push.

    h11(0) = f_m/ẋ_m = 2(b + B) + K(T1 + T2) = 100.2 + 40 N·s/m (the springs stretch by v·T per
    line at constant velocity): the two-port at ω = 1e-6 rad/s and the simulated steady velocity
    agree to 1e-4 relative (what is left of the slowest transient after 20 s, measured ~1e-6).
    """
    delay = 0.05
    data = runtime_scenario({"kind": "symmetric_position_servo"}, obj=None, duration=20.0,
                            operator=(0.0, 0.0, 0.0), delay=delay,
                            force=[{"kind": "constant", "value": 1.0}])
    r = run(scenario_from_dict(data))
    pair_tp = two_port({"scheme": {"kind": "symmetric_position_servo"}}, PLANT, delay, delay)
    h11 = pair_tp.hybrid(np.array([1e-6]))[0, 0, 0]
    assert h11.real == pytest.approx(2 * (0.1 + 50.0) + 400.0 * 2 * delay, rel=1e-6)
    v_end = float(np.mean(r["master.qd"][-1000:, 0]))
    assert 1.0 / v_end == pytest.approx(h11.real, rel=1e-4)


def test_filtered_two_port_low_passes_only_the_acceleration_terms() -> None:
    """With ``acceleration = filtered`` the two-port's kernel is (14) with every K'' s replaced
    by K'' s ω_c/(s + ω_c), written out here from (12)-(14) for an arbitrary gain set with
    T1 ≠ T2 (1e-12: the same algebra, rounding only)."""
    rng = np.random.default_rng(7)
    gains = GainSet(*rng.normal(size=16))
    g = gains.as_dict()
    fc, T1, T2 = 19.8, 0.03, 0.07
    s = 1j * np.geomspace(0.01, 1e3, 40)
    lt = two_port({"scheme": {"kind": "general", **g}, "acceleration": {"kind": "filtered",
                                                                       "cutoff": fc}},
                  PLANT, T1, T2)
    F = 2 * np.pi * fc / (s + 2 * np.pi * fc)

    def poly(b):
        return g[f"Ka_{b}"] * s * F + g[f"Kv_{b}"] + g[f"K_{b}"] / s

    e1, e2 = np.exp(-s * T1), np.exp(-s * T2)
    zm, zs = PLANT.m_m * s + PLANT.b_m, PLANT.m_s * s + PLANT.b_s
    want = np.zeros((s.size, 2, 4), complex)
    want[:, 0] = np.stack([zm - poly("mpm"), -poly("mps") * e2, -(1 + g["K_mfm"]) + 0 * s,
                           g["K_mfs"] * e2], 1)
    want[:, 1] = np.stack([-poly("spm") * e1, -(zs + poly("sps")), -g["K_sfm"] * e1,
                           1 + g["K_sfs"] + 0 * s], 1)
    np.testing.assert_allclose(lt.kernel_fn(s), want, rtol=1e-12, atol=1e-12)


def test_two_port_of_ideal_coupling_is_identity_chain() -> None:
    """(37): with exact signals the chain matrix of (65)-(66) is the identity (1e-9: round-off of
    the 2×2 solves on s up to 1e3 rad/s)."""
    lt = two_port({"scheme": {"kind": "ideal_coupling"}}, PLANT)
    K = lt.two_port(np.geomspace(0.1, 1e3, 50)).chain()
    np.testing.assert_allclose(K, np.broadcast_to(np.eye(2), K.shape), atol=1e-9)


def test_filtered_accelerations_make_the_kappa_scheme_active() -> None:
    """Why κ = 0.8 was the practical limit: exact accelerations keep the Sec. VII-C scheme
    lossless-passive (σ_max = 1, (73)-(74) with b̂ = ĉ = λ = 0) for every κ; the 19.8 Hz filter
    makes it active (σ_max > 1), the more so the larger κ. Measured σ_max = 1.005, 1.051, 1.211,
    54.7 for κ = 0.5, 0.8, 0.9, 1.0. Tolerance 1e-9 on passivity: round-off of S."""
    w = np.geomspace(0.1, 2000.0, 3000)
    plant = ArmModel(6.04, 0.0, 6.04, 0.0)
    sig = []
    for kappa in (0.5, 0.8, 0.9, 1.0):
        exact = two_port({"scheme": {"kind": "experiment", "kappa": kappa}}, plant)
        assert is_passive(exact.two_port(w), tol=1e-9)[0]
        filt = two_port({"scheme": {"kind": "experiment", "kappa": kappa},
                         "acceleration": {"kind": "filtered"}}, plant)
        passive, smax, _ = is_passive(filt.two_port(w), tol=1e-9)
        assert not passive
        sig.append(smax)
    assert all(a < b for a, b in itertools.pairwise(sig))


def test_pair_two_port_uses_the_runs_plant() -> None:
    """The controller object's two_port() is the plant-parameter two-port of the same gains."""
    from teleop_sim.engine.system import System

    sim = System.build(scenario_from_dict(runtime_scenario({"kind": "ideal_coupling"},
                                                               duration=0.01)))
    pair = sim.controllers
    assert pair.plant == pytest.approx(PLANT)
    assert pair.gains == GainSet(**intervening_gains(m_m=6.0, b_m=0.1, m_s=6.0, b_s=0.1,
                                                     k1=8.0, k2=70.0))
    w = np.array([0.5, 5.0, 50.0])
    np.testing.assert_allclose(pair.two_port().two_port(w).kernel,
                               two_port({"scheme": {"kind": "ideal_coupling"}},
                                        PLANT).two_port(w).kernel, rtol=1e-12)


def test_rejects_a_two_joint_arm() -> None:
    data = runtime_scenario({"kind": "ideal_coupling"}, obj=None, duration=0.01)
    data["master"] = {"arm": "planar_2dof"}
    data["slave"] = {"arm": "planar_2dof"}
    with pytest.raises(TeleopSimError, match="1-DOF scheme"):
        run(scenario_from_dict(data))


def test_rejects_unknown_scheme_key() -> None:
    data = runtime_scenario({"kind": "ideal_coupling", "kappa": 0.5}, duration=0.01)
    with pytest.raises(TeleopSimError, match="kappa"):
        scenario_from_dict(data)


def test_rotary_elbow_with_lever() -> None:
    """Sec. VII's 1-DOF rig: the SCARA's elbow (shoulder locked), x = l2·θ with l2 = 0.3 m.

    The model mass is M̄ = I_elbow / l2² = 6.04 kg (the paper's identified value, 1e-12), and
    every tick's joint torque is l2·τ of (5)-(6) on x = l2 θ, ẋ, ẍ and f = (Jᵀ F)/l2 (1e-12:
    the same arithmetic in another order; forces ~0.5 N).
    """
    lever = 0.3
    data = scenario_dict(scenario={"duration": 0.3})
    data.update(
        master={"arm": "scara", "lock": ["shoulder"]},
        slave={"arm": "scara", "lock": ["shoulder"]},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                  "force": [{"kind": "raised_cosine", "amplitude": 0.5, "frequency": 2.0}]},
        channel={"forward": {"kind": "constant", "delay": 0.0},
                 "backward": {"kind": "constant", "delay": 0.0}},
    )
    data["controller"] = {"kind": "yokokohji", "lever": lever,
                          "scheme": {"kind": "experiment", "kappa": 0.8}}
    from teleop_sim.engine.system import System

    sim = System.build(scenario_from_dict(data))
    assert sim.controllers.plant.m_m == pytest.approx(6.04, rel=1e-12)
    r = sim.run()
    assert r.completed and np.max(np.abs(r["master.q"])) > 1e-3
    g = sim.controllers.gains
    rx = r["master.received.x"][:, 0], r["master.received.xd"][:, 0]
    rxx = r["master.received.xdd"][:, 0], r["master.received.f"][:, 0]
    x, v = lever * r["master.q"][:, 0], lever * r["master.qd"][:, 0]
    a, f = r["master.ctrl.xdd"], r["master.ctrl.f"]
    want = np.array([g.torques(*row)[0] for row in zip(x, v, a, f, rx[0], rx[1], rxx[0], rxx[1],
                                                         strict=True)])
    np.testing.assert_allclose(r["master.tau"][:, 0], lever * want, rtol=0, atol=1e-12)
    # the force used at tick k is the hand force of physics step k − 1 (world frame, the
    # recorded f3 of tick k − 1) mapped through tick k's Jacobian: Jᵀ F / l2 with
    # Jᵀ F = a · ((p_tip − p_elbow) × F) about the elbow's fixed world axis a
    d, elbow = sim.world.data, sim.world.model.joint("master/elbow").id
    axis_z, pivot = float(d.xaxis[elbow][2]), d.xanchor[elbow][:2]
    assert abs(axis_z) == 1.0  # a planar elbow: the z part of the cross product is all of it
    arm = r["master.x"][1:] - pivot
    force = r["master.f3"][:-1]
    torque = axis_z * (arm[:, 0] * force[:, 1] - arm[:, 1] * force[:, 0])
    np.testing.assert_allclose(f[1:], torque / lever, rtol=0, atol=1e-12)
    # and at the same tick it is the recorded joint force (the mapping agrees with the record)
    same = axis_z * ((r["master.x"] - pivot)[:, 0] * r["master.f3"][:, 1]
                     - (r["master.x"] - pivot)[:, 1] * r["master.f3"][:, 0])
    np.testing.assert_allclose(same, r["master.f_joint"][:, 0], rtol=0, atol=1e-12)
