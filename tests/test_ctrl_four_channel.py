"""Delgado et al.'s generic four-channel scheme (``kind = "four_channel"``).

- Table 1: the zero-delay closed-loop poles of every preset, identified from the simulation
  itself (the exact linear map of the sampled loop, fitted to simulated responses) and compared
  with the paper's numbers and with Δ_Λ (eq. 11).
- Fig. 9: with f_h = f_e = 0 and an initial offset, γ-4C drives the whole state to zero while PE
  settles at x_m = x_s ≠ 0.
- Eq. (22): on the Omni's base axis with a dead zone (joint Coulomb friction), the inverse
  dead-zone pre-compensation restores the linear response.
- The two-port (exact delays) against the simulated sinusoidal steady state.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.analysis import delgado_4c, delgado_scheme_gains
from teleop_sim.core.controllers.four_channel import (
    FourChannelParams,
    Plant,
    characteristic_polynomial,
    two_port,
)
from teleop_sim.core.errors import ScenarioError
from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.system import run

from .conftest import scenario_dict

M, B, K = 0.001, 0.02, 0.1  # Delgado Sec. 5: P = 0.001 s² + 0.02 s, C_m = C_s = K = 0.1

# Table 1, as printed (one decimal)
TABLE1 = {
    "PE": [0.0, -20.0, -10 + 10j, -10 - 10j],
    "FP": [-18.7 + 5j, -18.7 - 5j, -1.3 + 5j, -1.3 - 5j],
    "PF": [-18.7 + 5j, -18.7 - 5j, -1.3 + 5j, -1.3 - 5j],
    "3C-i": [0.0, -20.0, -10.0, -10.0],
    "3C-ii": [0.0, -20.0, -10.0, -10.0],
    "gamma-4C": [-10.0, -10.0, -10.0, -10.0],
}
DOUBLE_ROOTS = {"3C-i", "3C-ii", "gamma-4C"}


def _controller(preset: str, **extra) -> dict:
    # Delgado's linear models are in absolute coordinates (Fig. 9 starts from an offset and
    # returns to 0), so these tests measure positions from q = 0, not from the initial pose
    c = {"kind": "four_channel", "preset": preset, "K": K, "reference": "zero", **extra}
    if preset == "gamma-4C" and "gamma" not in c:
        c["gamma"] = 1.07
    return c


def _linear(controller: dict, *, dt: float = 0.001, duration: float = 1.0, q0=(0.0, 0.0),
            qd0=(0.0, 0.0), T=(0.0, 0.0), force=None) -> dict:
    side = {"arm": "linear_1dof", "params": {"mass": M, "damping": B}}
    data = scenario_dict(
        scenario={"duration": duration, "control_period": dt, "physics_timestep": dt},
        master={**side, "q0": [q0[0]], "qd0": [qd0[0]]},
        slave={**side, "q0": [q0[1]], "qd0": [qd0[1]]},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                  "force": force or []},
        channel={"forward": {"kind": "constant", "delay": T[0]},
                 "backward": {"kind": "constant", "delay": T[1]}},
    )
    data["controller"] = controller
    return data


def _sampled_loop_map(controller: dict, dt: float) -> tuple[np.ndarray, float]:
    """A with z_{k+1} = A z_k for the sampled closed loop, fitted to simulated responses.

    z_k = (x_m, ẋ_m, x_s, ẋ_s, packets received at k): with f_h = f_e = 0 and the channel's one
    tick of transport this is the complete state, so the map is exact (linear, no inputs) and a
    least-squares fit over four runs (one per initial state direction) recovers it; the fit
    residual (returned) is at rounding level when that is so.
    """
    z0, z1 = [], []
    for ic in 0.1 * np.eye(4):
        r = run(scenario_from_dict(_linear(controller, dt=dt, duration=200 * dt,
                                           q0=(ic[0], ic[2]), qd0=(ic[1], ic[3]))))
        z = np.hstack([r[k] for k in ("master.q", "master.qd", "slave.q", "slave.qd",
                                      "slave.received.x", "slave.received.xd",
                                      "slave.received.f", "master.received.x",
                                      "master.received.xd", "master.received.f")])
        z0.append(z[:-1])
        z1.append(z[1:])
    Z0, Z1 = np.vstack(z0), np.vstack(z1)
    A = np.linalg.lstsq(Z0, Z1, rcond=None)[0].T
    return A, float(np.max(np.abs(Z1 - Z0 @ A.T)))


@pytest.mark.parametrize("preset", sorted(TABLE1))
def test_zero_delay_poles_match_table1(preset: str) -> None:
    """Identified continuous poles λ = ln(z)/Δt of the sampled loop at Δt = 0.1 ms.

    Only four eigenvalues are slow (|λ| < 200 /s); the others are the one-tick transport
    (z ≈ 0). Tolerances: the semi-implicit Euler step with one tick of transport perturbs Δ_Λ by
    O(λΔt) relative, which moves a simple root by ~λ²Δt (0.04 at λ = 20: measured ≤ 0.015)
    and splits a double root by ~λ^1.5 Δt^0.5 (0.32 at λ = 10: measured 0.316; it falls as
    √Δt, 0.1 at Δt = 0.01 ms). The paper prints one decimal (±0.05). So: simple roots within
    0.05 + 0.05, each double-root pair's mean within 0.05 + 0.05 and its split below 0.4; the
    fitted monic polynomial matches Δ_Λ/(M²(1 + C2 C3)), coefficients c_i scaled by
    10^(4-i) (the loop's ~10 /s), to 0.01 absolute.
    """
    dt = 1e-4
    A, residual = _sampled_loop_map(_controller(preset), dt)
    assert residual < 1e-12
    z = np.linalg.eigvals(A)
    lam = np.log(z[np.abs(z) > 1e-6].astype(complex)) / dt
    slow = lam[np.abs(lam) < 200.0]
    assert slow.size == 4, f"expected 4 slow poles, found {np.round(lam, 2)}"
    paper = np.array(TABLE1[preset], dtype=complex)
    slow = slow[np.lexsort((slow.imag, slow.real))]
    paper = paper[np.lexsort((paper.imag, paper.real))]
    if preset in DOUBLE_ROOTS:
        # pair the identified poles with the repeated paper root(s) by nearest real part
        for root in np.unique(paper):
            mult = int(np.sum(paper == root))
            near = slow[np.argsort(np.abs(slow - root))[:mult]]
            assert abs(near.mean() - root) < 0.1
            if mult > 1:
                assert np.max(np.abs(near - root)) < 0.4
    else:
        np.testing.assert_allclose(slow, paper, atol=0.1)
    params = FourChannelParams(**{k: v for k, v in _controller(preset).items() if k != "kind"})
    delta = characteristic_polynomial(params, Plant(M, B))
    monic = np.real(np.poly(slow))[::-1]  # ascending powers
    ref = delta / delta[4]
    # c_i ~ ω^(4-i) with ω ~ 10 /s: compare dimensionless coefficients to 0.01
    scale = 10.0 ** (4 - np.arange(5))
    np.testing.assert_allclose(monic / scale, ref / scale, rtol=0, atol=0.01)


def test_fig9_gamma4c_goes_to_zero_pe_to_a_common_offset() -> None:
    """f_h = f_e = 0, x_m(0) = 0.1, x_s(0) = −0.04 (zero delay), 4 s.

    γ-4C: poles at −10 (×4) decay e^{-40} ≈ 4e-18 in 4 s, times the t³ of the Jordan blocks:
    |x| < 1e-9 is a loose bound. PE: the force pair K(x_s − x_m), K(x_m − x_s) cancels, so with
    zero initial velocities the sum x_m + x_s is conserved exactly (its dynamics are
    homogeneous in ẋ_m + ẋ_s = 0) and both end at the mean 0.03; the remaining modes decay
    like e^{-10 t}, so 1e-9 at 4 s.
    """
    x0 = (0.1, -0.04)
    g4 = run(scenario_from_dict(_linear(_controller("gamma-4C"), duration=4.0, q0=x0)))
    pe = run(scenario_from_dict(_linear(_controller("PE"), duration=4.0, q0=x0)))
    for r in (g4, pe):
        assert r.completed
    end = lambda r: np.array([r[k][-1, 0] for k in ("master.q", "slave.q", "master.qd",  # noqa: E731
                                                     "slave.qd")])
    np.testing.assert_allclose(end(g4), 0.0, atol=1e-9)
    np.testing.assert_allclose(end(pe), [0.03, 0.03, 0.0, 0.0], atol=1e-9)
    # PE really moved both arms (the slave from −0.04 to +0.03)
    assert pe["slave.q"][-1, 0] - pe["slave.q"][0, 0] > 0.069


def _omni(q0: float, deadzone: float) -> dict:
    return {"arm": "omni", "lock": ["shoulder", "elbow"], "params": {"base_deadzone": deadzone},
            "q0": [q0]}


def test_deadzone_precompensation_restores_the_linear_response() -> None:
    """γ-4C (γ = 1.07, K = 0.1) on two Omni base axes from x_m = 0.5, x_s = −0.3 rad, 3 s.

    Linear reference: no friction. With a dead zone D = 0.01 N·m (frictionloss) the arms stick
    as soon as |K x| drops to about D, i.e. near |x| = D/K = 0.1 rad (measured 0.0996/0.0998).
    With eq. (22) compensation the trajectories follow the linear ones: measured RMS deviation
    9.3e-5 rad against 0.095 rad uncompensated (0.1%); the bar is 1% and 2e-4 rad.
    """
    D = 0.01

    def sim(dz: float, comp: bool):
        ctrl = _controller("gamma-4C")
        if comp:
            ctrl["deadzone"] = {"pos": dz}
        data = scenario_dict(
            scenario={"duration": 3.0},
            master=_omni(0.5, dz), slave=_omni(-0.3, dz),
            operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                      "force": []},
            channel={"forward": {"kind": "constant", "delay": 0.0},
                     "backward": {"kind": "constant", "delay": 0.0}},
        )
        data["controller"] = ctrl
        r = run(scenario_from_dict(data))
        assert r.completed
        return np.hstack([r["master.q"], r["slave.q"]])

    lin, raw, comp = sim(0.0, False), sim(D, False), sim(D, True)
    np.testing.assert_allclose(lin[-1], 0.0, atol=1e-6)
    assert np.all(np.abs(raw[-1]) > 0.5 * D / K) and np.all(np.abs(raw[-1]) <= 1.01 * D / K)
    dev_raw = np.sqrt(np.mean((raw - lin) ** 2))
    dev_comp = np.sqrt(np.mean((comp - lin) ** 2))
    assert dev_raw > 0.05
    assert dev_comp < 0.01 * dev_raw
    assert dev_comp < 2e-4


CASES = {
    "gamma-4C_T50ms": (_controller("gamma-4C", gamma=12.0), (0.05, 0.05)),
    "PE_T50ms": (_controller("PE"), (0.05, 0.05)),
    "custom_PD_external_asym": (
        {"kind": "four_channel", "preset": "custom", "K": K, "exchange": "external",
         "C1": {"kp": 0.1, "kv": 0.01}, "C4": {"kp": -0.1, "kv": -0.01}, "C2": -0.5,
         "C3": 0.5}, (0.03, 0.08)),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_sinusoidal_steady_state_matches_the_two_port(case: str) -> None:
    """f_h = 0.01 sin(3t) on the free pair; the last three periods of a 10 s run are fitted.

    The two-port gives X_m/F_h and X_s/F_h with F_e = 0 (free slave). A zero delay runs as one
    tick, so the model takes max(T, Δt). Tolerance 1.5% of |X/F|: the sampled loop (one-tick
    force sensor, zero-order hold) differs from the continuous model by O(λΔt) with loop
    bandwidths λ ~ 10 /s, measured 0.1-0.4% at Δt = 1 ms and five times less at 0.2 ms; a wrong
    sign, delay or channel gain changes the response by tens of percent.
    """
    ctrl, T = CASES[case]
    w, amp, dur = 3.0, 0.01, 10.0
    r = run(scenario_from_dict(_linear(ctrl, duration=dur, T=T, force=[
        {"kind": "sine", "amplitude": amp, "angular_frequency": w}])))
    assert r.completed
    t = r["t"]
    sel = t > dur - 3 * 2 * np.pi / w
    X = np.column_stack([np.sin(w * t[sel]), np.cos(w * t[sel]), np.ones(sel.sum())])
    sim = []
    for key in ("master.q", "slave.q"):
        c = np.linalg.lstsq(X, r[key][sel, 0], rcond=None)[0]
        sim.append((c[0] + 1j * c[1]) / amp)  # response Im(G e^{jωt}) to sin ωt
    params = FourChannelParams(**{k: v for k, v in ctrl.items() if k != "kind"})
    dt = 0.001
    model = two_port(params, Plant(M, B), T1=max(T[0], dt), T2=max(T[1], dt))
    ker = model.two_port(np.array([w])).kernel[0]
    i1, i2 = np.linalg.solve(ker[:, :2], -ker[:, 2])  # V1 = F_h = 1, V2 = 0
    ref = np.array([i1 / (1j * w), -i2 / (1j * w)])
    assert np.all(np.abs(np.array(sim) - ref) < 0.015 * np.abs(ref))


def _reference_kernel(params: FourChannelParams, T1: float, T2: float):
    """An independent writing of eqs (5)-(6) (plant forces) and of Appendix B (external forces)
    with C(s) = kp + kv s, variables [I1, I2, V1, V2] = [s x_m, −s x_s, f_h, −f_e]."""
    g = params.gains

    def c(name, s):
        kp, kv = g[name]
        return kp + kv * s

    def kernel(s):
        pm = ps = M * s**2 + B * s
        e1, e2 = np.exp(-s * T1), np.exp(-s * T2)
        c2, c3, c5, c6 = (g[n][0] for n in ("C2", "C3", "C5", "C6"))
        ker = np.zeros((s.size, 2, 4), dtype=complex)
        ker[:, 0, 0] = (pm + c("C_m", s)) / s
        ker[:, 1, 1] = -(ps + c("C_s", s)) / s
        ker[:, 0, 2] = -(1.0 + c6)
        ker[:, 1, 3] = 1.0 + c5
        if params.exchange == "plant":
            ker[:, 0, 1] = -(c("C4", s) + c2 * ps) * e2 / s
            ker[:, 1, 0] = -(c("C1", s) + c3 * pm) * e1 / s
        else:
            ker[:, 0, 1] = -c("C4", s) * e2 / s
            ker[:, 0, 3] = -c2 * e2
            ker[:, 1, 0] = -c("C1", s) * e1 / s
            ker[:, 1, 2] = -c3 * e1
        return ker

    return kernel


@pytest.mark.parametrize("exchange", ["plant", "external"])
@pytest.mark.parametrize("preset", ["PE", "3C-ii", "gamma-4C", "custom-pd"])
def test_two_port_equals_an_independent_kernel(preset: str, exchange: str) -> None:
    """The family's two-port (analysis.delgado_4c with its constants, PD velocity parts and
    exchange) against eqs (5)-(6) / Appendix B written out again here: equal to 1e-12 (the same
    algebra, in another order; the comparison is of the kernels, before any 2×2 solve)."""
    w = np.geomspace(0.1, 1e3, 40)
    if preset == "custom-pd":
        table = {"preset": "custom", "C_m": {"kp": 3.0, "kv": 0.4}, "C_s": {"kp": 2.0, "kv": 0.5},
                 "C1": {"kp": 2.0, "kv": 0.5}, "C4": {"kp": -3.0, "kv": -0.4}, "C2": 0.8,
                 "C3": 1.0, "C5": -0.2, "C6": 0.1}
    else:
        table = {k: v for k, v in _controller(preset).items() if k != "kind"}
    params = FourChannelParams(**table, exchange=exchange)
    model = two_port(params, Plant(M, B), T1=0.02, T2=0.05)
    s = 1j * w
    np.testing.assert_allclose(model.kernel_fn(s), _reference_kernel(params, 0.02, 0.05)(s),
                               rtol=1e-12, atol=1e-12)
    if preset != "custom-pd" and exchange == "plant":  # the analysis' own scheme builder
        ref = delgado_4c(**delgado_scheme_gains(preset, K=K, gamma=params.gamma),
                         M_m=M, B_m=B, T1=0.02, T2=0.05)
        np.testing.assert_allclose(model.hybrid(w), ref.hybrid(w), rtol=1e-9)


def test_multi_joint_laws_on_recorded_signals() -> None:
    """planar_2dof on both sides (joint space, γ-4C with K' = 0.3 and a dead zone): every tick's
    torques and sent forces equal eqs (5)-(6) and (22) evaluated on the recorded signals.
    Exact up to rounding (1e-12): the same operations on the same floats, only reordered."""
    ctrl = _controller("gamma-4C", gamma=2.0, K=5.0, K_prime=0.3,
                       deadzone={"pos": 0.01, "neg": 0.02})
    data = scenario_dict(
        scenario={"duration": 1.0},
        master={"arm": "planar_2dof", "params": {}, "q0": [0.3, 0.5]},
        slave={"arm": "planar_2dof", "params": {}, "q0": [0.0, 0.5]},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                  "force": [{"kind": "step", "value": 0.2, "start": 0.2, "stop": 0.6}]},
        channel={"forward": {"kind": "constant", "delay": 0.02},
                 "backward": {"kind": "constant", "delay": 0.03}},
    )
    data["controller"] = ctrl
    r = run(scenario_from_dict(data))
    assert r.completed
    g = FourChannelParams(**{k: v for k, v in ctrl.items() if k != "kind"}).gains
    c = {n: kp for n, (kp, _) in g.items()}
    f_h, f_e = r["master.ctrl.f_ext"], r["slave.ctrl.f_ext"]
    u_m = -(c["C_m"] * r["master.q"] + c["C2"] * r["master.received.f"]
            + c["C4"] * r["master.received.x"] - c["C6"] * f_h)
    u_s = (-c["C_s"] * r["slave.q"] + c["C3"] * r["slave.received.f"]
           + c["C1"] * r["slave.received.x"] + c["C5"] * f_e)
    np.testing.assert_allclose(r["master.ctrl.tau_cmd"], u_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["slave.ctrl.tau_cmd"], u_s, rtol=0, atol=1e-12)
    dz = lambda u: np.where(u > 0, u + 0.01, np.where(u < 0, u - 0.02, 0.0))  # noqa: E731
    np.testing.assert_allclose(r["master.tau"], dz(u_m), rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["slave.tau"], dz(u_s), rtol=0, atol=1e-12)
    # the plant forces sent (f_m = f_h − f_mc, f_s = f_e + f_sc) arrive T later
    np.testing.assert_allclose(r["slave.received.f"][20:], (f_h + u_m)[:-20], rtol=0,
                               atol=1e-12)
    np.testing.assert_allclose(r["master.received.f"][30:], (f_e + u_s)[:-30], rtol=0,
                               atol=1e-12)
    # the operator's force is seen by the master (joint torques from a tip force)
    assert np.max(np.abs(f_h)) > 0.01


def test_user_errors() -> None:
    with pytest.raises(ScenarioError, match="gamma"):
        scenario_from_dict(_linear({"kind": "four_channel", "preset": "gamma-4C"}))
    with pytest.raises(ScenarioError, match="gamma"):
        scenario_from_dict(_linear({"kind": "four_channel", "preset": "gamma-4C",
                                    "gamma": 1.0}))
    with pytest.raises(ScenarioError, match="preset"):
        scenario_from_dict(_linear({"kind": "four_channel", "preset": "4C"}))
    data = _linear(_controller("PE"))
    data["master"] = {"arm": "planar_2dof"}
    with pytest.raises(ScenarioError, match="equal joint counts"):
        run(scenario_from_dict(data))


# ------------------------------------------------------------------------------------------
# multi-joint arms: the reference pose

Q0_2DOF = [np.pi / 4, -np.pi / 2]  # rad: (45°, −90°), tip (0.2828, 0) m


def _planar(preset: str, reference: str = "initial", duration: float = 3.0) -> dict:
    """Both arms planar_2dof from (45°, −90°), a rubber wall under the slave's tip (placed at
    y = −0.03 m; the tool meets it at y ≈ −0.01 m), the hand (0.5 kg, 5 N·s/m) pushing 3 N down
    from 0.2 s, zero delay, K = 10 N·m/rad (−K q0 = (−7.85, 15.71) N·m: the issue's case)."""
    side = {"arm": "planar_2dof", "q0": Q0_2DOF,
            # Delgado's plant is P = M s² + B s: the presets have no damping of their own, and
            # the shipped arm has none (B = 0 leaves PE and γ-4C marginal, Δ_Λ with P = M s²),
            # so both arms get B = 2 N·m·s/rad per joint
            "params": {"shoulder.damping": 2.0, "elbow.damping": 2.0}}
    data = scenario_dict(
        scenario={"duration": duration},
        master=side,
        slave={**side, "environment": {"kind": "rubber_wall", "position": [0.2828, -0.03, 0.0],
                                       "normal": [0.0, 1.0, 0.0]}},
        operator={"space": "task", "impedance": {"mass": 0.5, "damping": 5.0, "stiffness": 0.0},
                  "force": [{"kind": "table", "axis": 1,
                             "points": [[0.0, 0.0], [0.2, 0.0], [0.5, -3.0], [10.0, -3.0]]}]},
        channel={"forward": {"kind": "constant", "delay": 0.0},
                 "backward": {"kind": "constant", "delay": 0.0}})
    data["controller"] = {"kind": "four_channel", "preset": preset, "K": 10.0,
                          "reference": reference}
    if preset == "gamma-4C":
        data["controller"]["gamma"] = 12.0  # Delgado's experiments; 1.07 rings on this rig
    return data


@pytest.mark.parametrize("preset", sorted(TABLE1))
def test_presets_behave_on_planar_2dof_arms(preset: str) -> None:
    """Every preset on the 2-DOF arms from (45°, −90°), pushing onto a wall.

    With positions measured from the initial pose (the default) the run starts at rest in the
    scheme's equilibrium: zero torques at t = 0 and no motion before the push (exact: a planar
    arm has no gravity). Then: no drift towards the stretched, singular elbow q2 = 0 (|q2|
    stays above 1.4 rad, i.e. within 0.17 rad of −90°; measured ≥ 1.568) and bounded motion
    (|q − q0| < 0.2 rad; measured ≤ 0.12). Schemes that transmit the slave's position to the
    slave side statically (PE, PF, 3C-i, 3C-ii, γ-4C) keep the slave on the wall over the last
    second, pressing between 1.5 and 3.3 N (the 3 N push shared by each scheme's statics;
    measured 2.1-3.0 N) with no tick below 1 N (no bouncing). FP sends the master's plant force
    only, P_m x_m = 0 at rest, so its slave returns to its reference pose and leaves the wall:
    asserted as its statics (no force over the last 0.5 s).
    """
    r = run(scenario_from_dict(_planar(preset)))
    assert r.completed and not r.diverged
    for side in ("master", "slave"):
        assert np.all(r[f"{side}.tau"][0] == 0.0)
        q = r[f"{side}.q"]
        assert np.max(np.abs(q[:200] - Q0_2DOF)) < 1e-12
        assert np.min(np.abs(q[:, 1])) > 1.4
        assert np.max(np.abs(q - Q0_2DOF)) < 0.2
    fy = r["slave.f"][:, 1]
    if preset == "FP":
        assert np.max(np.abs(r["slave.f"][2500:])) < 1e-9
    else:
        assert 1.5 < -np.mean(fy[2000:]) < 3.3
        assert np.max(fy[2000:]) < -1.0


def test_absolute_angles_pull_a_2dof_arm_off_its_start() -> None:
    # the failure the reference pose removes: with reference = "zero" the local terms act on
    # absolute joint angles, and γ-4C puts −K q0 = (−7.85, 15.71) N·m on the master at t = 0
    r = run(scenario_from_dict(_planar("gamma-4C", reference="zero", duration=0.01)))
    np.testing.assert_allclose(r["master.tau"][0], [-10.0 * np.pi / 4, 10.0 * np.pi / 2],
                               rtol=1e-12)
