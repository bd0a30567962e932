"""The loop against an independent reference integrator (runtime issue, 'loop' test).

Imaida & Senda's 1-DOF delayed PD teleoperator (m = 1, b = 0, K = 10, T = 0.05 s; Type A
D1 = 0.5, D2 = 0; Type B D1 = 0.02, D2 = 1; operator 1 N from t = 10 to 20 s) is run through the
MuJoCo rigs and through a plain fixed-step integrator written here with the same discretization:
MuJoCo's semi-implicit Euler (v⁺ = v + h·a, x⁺ = x + h·v⁺), the controller evaluated on the state
at tick k with the peer's sample of tick k − T/h (its initial value before that), and forces held
over the step. Agreement to 1e-9 (absolute, m) proves the loop adds no hidden delay or ordering
error: a one-tick slip changes x by ~v·h ≈ 1e-4 m, five orders of magnitude above the tolerance,
which itself is far above the float rounding (~1e-13) accumulated over 40 000 steps.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.system import run

from .conftest import scenario_dict


def reference(
    K: float,
    D1: float,
    D2: float,
    T: float,
    h: float,
    duration: float,
    m_m: float,
    m_s: float,
    m_w: float,
    c_w: float,
    b_w: float,
    f_start: float,
    f_stop: float,
    f_value: float,
) -> tuple[np.ndarray, np.ndarray]:
    n = round(duration / h)
    d = round(T / h)
    xm = np.zeros(n + 1)
    vm = np.zeros(n + 1)
    xs = np.zeros(n + 1)
    vs = np.zeros(n + 1)
    for k in range(n):
        t = k * h
        j = k - d
        xs_d, vs_d = (xs[j], vs[j]) if j >= 0 else (xs[0], vs[0])
        xm_d, vm_d = (xm[j], vm[j]) if j >= 0 else (xm[0], vm[0])
        tau_m = -K * (xm[k] - xs_d) - D2 * (vm[k] - vs_d) - D1 * vm[k]
        tau_s = K * (xm_d - xs[k]) + D2 * (vm_d - vs[k]) - D1 * vs[k]
        f_op = f_value if f_start <= t < f_stop else 0.0
        am = (tau_m + f_op) / m_m
        a_s = (tau_s - b_w * vs[k] - c_w * xs[k]) / (m_s + m_w)
        vm[k + 1] = vm[k] + h * am
        xm[k + 1] = xm[k] + h * vm[k + 1]
        vs[k + 1] = vs[k] + h * a_s
        xs[k + 1] = xs[k] + h * vs[k + 1]
    return xm[:n], xs[:n]


CASES = {
    "typeA_held_mass": dict(D1=0.5, D2=0.0, m_w=1.0, c_w=0.0),
    "typeB_held_mass": dict(D1=0.02, D2=1.0, m_w=1.0, c_w=0.0),
    "typeA_elastic": dict(D1=0.5, D2=0.0, m_w=1.0, c_w=10.0),
    "typeB_elastic": dict(D1=0.02, D2=1.0, m_w=1.0, c_w=10.0),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_loop_equals_reference_integrator(case: str) -> None:
    c = CASES[case]
    duration = 40.0
    data = scenario_dict(
        scenario={"duration": duration},
        operator={
            "impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
            "force": [{"kind": "step", "value": 1.0, "start": 10.0, "stop": 20.0}],
        },
        slave={
            "environment": {
                "kind": "grasped_object",
                "mass": c["m_w"],
                "damping": 0.0,
                "stiffness": c["c_w"],
            }
        },
        controller={"kind": "pd", "K": 10.0, "D1": c["D1"], "D2": c["D2"]},
    )
    result = run(scenario_from_dict(data))
    xm_ref, xs_ref = reference(
        10.0,
        c["D1"],
        c["D2"],
        0.05,
        0.001,
        duration,
        1.0,
        1.0,
        c["m_w"],
        c["c_w"],
        0.0,
        10.0,
        20.0,
        1.0,
    )
    assert result.completed and not result.diverged
    assert result["master.q"].shape == (40000, 1)
    np.testing.assert_allclose(result["master.q"][:, 0], xm_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result["slave.q"][:, 0], xs_ref, rtol=0, atol=1e-9)
    # the motion is not trivial: the operator moved the pair by centimetres or more
    assert np.max(np.abs(xm_ref)) > 0.05


def test_one_tick_slip_would_be_detected() -> None:
    """The tolerance above is meaningful: a reference with a 51-tick delay differs by >> 1e-9."""
    a = reference(10.0, 0.02, 1.0, 0.050, 0.001, 20.0, 1.0, 1.0, 1.0, 0.0, 0.0, 10.0, 20.0, 1.0)
    b = reference(10.0, 0.02, 1.0, 0.051, 0.001, 20.0, 1.0, 1.0, 1.0, 0.0, 0.0, 10.0, 20.0, 1.0)
    assert np.max(np.abs(a[1] - b[1])) > 1e-6
