"""Cho & Park's impedance controllers with force loop-back (``kind = "impedance_loopback"``).

- The loop-back: the slave's f_e^dd is f_e(t − T1 − T2) *exactly* (same float), for symmetric
  and asymmetric constant delays, although no part of the controller knows the delays.
- Eqs (5), (7) realise the desired impedances (4), (6): evaluated on the recorded states and
  accelerations, the residuals vanish to rounding except at the ticks where the operator force
  jumps (the force sensor is one physics step old there).
- A rotary master (the Omni's base axis, k_p in m/rad, k_f in m; Table 2) with a linear slave
  holding a spring settles where the two-port (eq. 9, :func:`two_port`) says it must.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.analysis import TABLE2_COMMON, TABLE2_STABLE, TABLE2_UNSTABLE, cho_park_hybrid
from teleop_sim.core.controllers.cho_park import TABLE2, ChoParkParams, Plant1DOF, two_port
from teleop_sim.core.errors import ScenarioError
from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.system import run

from .conftest import scenario_dict

DT = 0.001


def _scenario(controller: dict, **changes) -> dict:
    data = scenario_dict(**changes)
    data["controller"] = controller
    return data


LINEAR = {
    "kind": "impedance_loopback", "k_p": 1.0, "k_f": 1.0,
    "master_impedance": {"mass": 2.0, "damping": 8.0, "stiffness": 10.0},
    "slave_impedance": {"mass": 0.5, "damping": 20.0, "stiffness": 100.0},
}


@pytest.mark.parametrize("T1, T2", [(0.05, 0.05), (0.02, 0.13)])
def test_loopback_is_f_e_delayed_by_the_round_trip_exactly(T1: float, T2: float) -> None:
    data = _scenario(
        LINEAR,
        scenario={"duration": 3.0},
        slave={"environment": {"kind": "grasped_object", "mass": 0.2, "damping": 1.0,
                               "stiffness": 200.0}},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                  "force": [{"kind": "step", "value": 2.0, "start": 0.1, "stop": 1.5}]},
        channel={"forward": {"kind": "constant", "delay": T1},
                 "backward": {"kind": "constant", "delay": T2}},
    )
    r = run(scenario_from_dict(data))
    assert r.completed
    f_e = r["slave.ctrl.f_e"]
    f_dd = r["slave.ctrl.f_e_dd"]
    d = round(T1 / DT) + round(T2 / DT)
    # the slave's f_e is its tool sensor: the force of the previous physics step
    np.testing.assert_allclose(f_e[1:], r["slave.f_joint"][:-1, 0], rtol=0, atol=1e-12)
    # exact: the packet carries the very float the slave measured d ticks earlier
    np.testing.assert_array_equal(f_dd[d:], f_e[:-d])
    # before the first echo returns the slave holds the initial values (zero force at rest)
    np.testing.assert_array_equal(f_dd[:d], 0.0)
    # one tick more or less would be visibly different: the force really varies
    assert np.max(np.abs(f_e)) > 0.5
    assert np.max(np.abs(f_dd[d:] - f_e[1:-d + 1])) > 1e-3
    # the master also shows the operator the delayed force (its echo = what it received)
    np.testing.assert_array_equal(r["slave.received.f_e_echo"][round(T1 / DT):, 0],
                                  r["master.received.f_e"][:-round(T1 / DT), 0])


def test_control_laws_realise_the_desired_impedances() -> None:
    """Residuals of eqs (4) and (6) on the recorded run (linear rigs with plant damping).

    ``*.qdd`` is MuJoCo's forward-dynamics acceleration of step k, so m ẍ + b ẋ = u + f holds
    for it exactly. The controllers use the operator force of step k − 1 (sensor), so the
    residual is (1 − m̄/m)(f(k−1) − f(k)) at the two ticks where the step force switches and
    their echoes T1 later at the slave, and rounding (< 1e-12 N) elsewhere.
    """
    mm, ms = 1.5, 0.8
    data = _scenario(
        LINEAR,
        scenario={"duration": 2.0},
        master={"arm": "linear_1dof", "params": {"mass": mm, "damping": 0.5}},
        slave={"arm": "linear_1dof", "params": {"mass": ms, "damping": 0.3}},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                  "force": [{"kind": "step", "value": 1.0, "start": 0.2, "stop": 1.2}]},
        channel={"forward": {"kind": "constant", "delay": 0.03},
                 "backward": {"kind": "constant", "delay": 0.04}},
    )
    r = run(scenario_from_dict(data))
    mi, si = LINEAR["master_impedance"], LINEAR["slave_impedance"]
    x, v, a = (r[f"master.{s}"][:, 0] for s in ("q", "qd", "qdd"))
    f_h = r["master.f_joint"][:, 0]  # operator force on the master during step k
    f_ed = r["master.received.f_e"][:, 0]
    res_m = mi["mass"] * a + mi["damping"] * v + mi["stiffness"] * x - (f_h - f_ed)
    jumps = np.flatnonzero(np.abs(np.diff(f_h)) > 0.5) + 1
    assert jumps.tolist() == [200, 1200]
    quiet = np.ones(x.size, bool)
    quiet[jumps] = False
    assert np.max(np.abs(res_m[quiet])) < 1e-9
    assert np.max(np.abs(res_m[~quiet])) > 0.1  # the one-step-old sensor is visible
    d1 = 30
    xs, vs, a_s = (r[f"slave.{s}"][:, 0] for s in ("q", "qd", "qdd"))
    xm_d, vm_d = r["slave.received.x"][:, 0], r["slave.received.xd"][:, 0]
    am_d = np.concatenate([np.zeros(d1), a[:-d1]])
    f_e = r["slave.f_joint"][:, 0]  # free slave: zero
    res_s = (si["mass"] * (a_s - am_d) + si["damping"] * (vs - vm_d)
             + si["stiffness"] * (xs - xm_d) + f_e)
    quiet_s = np.ones(x.size, bool)
    quiet_s[jumps + d1] = False
    quiet_s[:d1 + 1] = False
    assert np.max(np.abs(res_s[quiet_s])) < 1e-9
    assert np.max(np.abs(xs)) > 0.02  # the slave did follow the master


def test_rotary_master_linear_slave_settles_at_the_two_port_static_solution() -> None:
    """Table 2 (stable set) on the Omni base axis driving a linear slave that holds a spring.

    Statics of (4), (6) with f_e = c x_s: k̄_m x_m = F − k_f c x_s and
    k̄_s (x_s − k_p x_m) = −c x_s. The same numbers come out of the two-port terminated by the
    environment Z_e = c/s, evaluated at ω = 1e-7 rad/s (the DC limit; the s-terms are 1e-7 of
    the k/s terms there). The run settles like e^{-0.8 t}: after 20 s it is within 1e-6 of the
    end state, so 1e-5 relative is far above the residual transient and far below any error
    in the statics (a wrong k_p, k_f or sign changes them by O(1)).
    """
    F, c = 0.05, 200.0
    ctrl = dict(TABLE2["stable"])
    data = _scenario(
        ctrl,
        scenario={"duration": 20.0},
        master={"arm": "omni", "lock": ["shoulder", "elbow"], "params": {"base_deadzone": 0.0}},
        slave={"arm": "linear_1dof", "params": {"mass": 0.5, "damping": 1.0},
               "environment": {"kind": "grasped_object", "mass": 0.0, "damping": 0.0,
                               "stiffness": c}},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                  "force": [{"kind": "step", "value": F, "start": 0.1}]},
        channel={"forward": {"kind": "constant", "delay": 0.1},
                 "backward": {"kind": "constant", "delay": 0.1}},
    )
    r = run(scenario_from_dict(data))
    assert r.completed
    params = ChoParkParams(**{k: v for k, v in ctrl.items() if k != "kind"})
    # the plant the controller identified: Omni base M = 0.00118 kg·m², B = 0.0199 (Delgado 23)
    m_m, b_m = 0.00118, 0.0199
    model = two_port(params, Plant1DOF(m_m, b_m, 0.5, 1.0), T1=0.1, T2=0.1)
    w = np.array([1e-7])
    s = 1j * w[0]
    ker = model.two_port(w).kernel[0]
    # unknowns I1 = s x_m, I2 = −s x_s, V2 = f_e; V1 = F; termination V2 = (c/s)(−I2)
    A = np.array([[ker[0, 0], ker[0, 1], ker[0, 3]],
                  [ker[1, 0], ker[1, 1], ker[1, 3]],
                  [0.0, c / s, 1.0]])
    i1, i2, v2 = np.linalg.solve(A, -F * np.array([ker[0, 2], ker[1, 2], 0.0]))
    xm_tp, xs_tp, fe_tp = (i1 / s).real, (-i2 / s).real, v2.real
    kbm, kbs = params.master_impedance.stiffness, params.slave_impedance.stiffness
    xm_an = F / (kbm + params.k_f * c * kbs * params.k_p / (kbs + c))
    np.testing.assert_allclose([xm_tp, xs_tp, fe_tp],
                               [xm_an, kbs * params.k_p * xm_an / (kbs + c),
                                c * kbs * params.k_p * xm_an / (kbs + c)], rtol=1e-6)
    np.testing.assert_allclose(r["master.q"][-1, 0], xm_tp, rtol=1e-5)
    np.testing.assert_allclose(r["slave.q"][-1, 0], xs_tp, rtol=1e-5)
    np.testing.assert_allclose(r["slave.f"][-1, 0], fe_tp, rtol=1e-5)
    # the master is a rotary joint: 0.22 rad, the slave 4 mm (k_p = 0.1 m/rad in between)
    assert 0.2 < r["master.q"][-1, 0] < 0.25 and 0.003 < r["slave.q"][-1, 0] < 0.005
    assert r.metrics["std_tracking_error"] > 0  # J uses pair.position_scale = k_p


def test_table2_matches_the_analysis_constants() -> None:
    for name, slave in (("stable", TABLE2_STABLE), ("unstable", TABLE2_UNSTABLE)):
        c = TABLE2[name]
        assert (c["k_p"], c["k_f"]) == (TABLE2_COMMON["k_p"], TABLE2_COMMON["k_f"])
        for side, imp, src in (("m", c["master_impedance"], TABLE2_COMMON),
                               ("s", c["slave_impedance"], slave)):
            assert (imp["mass"], imp["damping"], imp["stiffness"]) == (
                src[f"mbar_{side}"], src[f"bbar_{side}"], src[f"kbar_{side}"])


def test_two_port_is_eq9_with_exact_plant_model() -> None:
    """With the controller's model equal to the plant, the kernel's H is eq. (9) to rounding."""
    ctrl = TABLE2["unstable"]
    params = ChoParkParams(**{k: v for k, v in ctrl.items() if k != "kind"})
    w = np.geomspace(0.01, 1e3, 50)
    h = two_port(params, Plant1DOF(0.00118, 0.0199, 0.5, 1.0), T1=0.3, T2=0.45).hybrid(w)
    ref = cho_park_hybrid(w, mbar_m=0.02, bbar_m=0.05, kbar_m=0.04, mbar_s=0.09, bbar_s=3.73,
                          kbar_s=80.0, k_p=0.1, k_f=0.05, T1=0.3, T2=0.45)
    np.testing.assert_allclose(h, ref, rtol=1e-9, atol=1e-12)


def test_own_kernel_agrees_with_the_analysis_builder_under_model_error() -> None:
    """two_port delegates to analysis.cho_park; an independent derivation of (1)+(5), (2)+(7)
    (tests/test_analysis_report.py) must give the same two-port, also when the controller's
    plant model is wrong (then the plant terms do not cancel and H is not eq. 9)."""
    from .test_analysis_report import _cho_park_reference

    ctrl = dict(TABLE2["stable"], plant_master={"mass": 0.8, "damping": 0.1},
                plant_slave={"mass": 1.3, "damping": 0.2})
    params = ChoParkParams(**{k: v for k, v in ctrl.items() if k != "kind"})
    plant = Plant1DOF(1.0, 0.05, 1.0, 0.3)
    w = np.geomspace(1e-2, 1e3, 80)
    ours = _cho_park_reference(params, (1.0, 0.05, 1.0, 0.3), T1=0.3, T2=0.5).hybrid(w)
    theirs = two_port(params, plant, T1=0.3, T2=0.5).hybrid(w)
    np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-14)
    assert np.max(np.abs(ours[:, 0, 0] - cho_park_hybrid(
        w, mbar_m=0.02, bbar_m=0.05, kbar_m=0.04, mbar_s=0.09, bbar_s=5.5, kbar_s=45.0,
        k_p=0.1, k_f=0.05, T1=0.3, T2=0.5)[:, 0, 0])) > 0.1  # the model error is visible


def test_user_errors_are_scenario_errors() -> None:
    two_dof = _scenario(LINEAR, master={"arm": "planar_2dof", "params": {}})
    with pytest.raises(ScenarioError, match="1-DOF"):
        run(scenario_from_dict(two_dof))
    bad = dict(LINEAR, slave_impedance={"mass": 0.0, "damping": 1.0, "stiffness": 1.0})
    with pytest.raises(ScenarioError, match=r"slave_impedance\.mass"):
        scenario_from_dict(_scenario(bad))
    with pytest.raises(ScenarioError, match="k_f"):
        scenario_from_dict(_scenario(dict(LINEAR, k_f=-1.0)))
