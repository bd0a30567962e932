"""Time-domain passivity approach (``kind = "tdpa"``) around other families.

An unstable-by-design scheme: Imaida's Type A PD with K = 10 and no damping (D1 = D2 = 0) on
two free 1 kg masses, 0.2 s each way. An operator pulse (1 N for 0.5 s) starts a delayed-spring
oscillation that grows without bound; wrapped in TDPA the same scheme stays bounded and the
observers' energies stay >= 0 — checked from the recorded torques and velocities, not only
from the controller's own trace.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.errors import ScenarioError
from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.system import System, run

from .conftest import scenario_dict

DT = 0.001
PD = {"kind": "pd", "K": 10.0, "D1": 0.0, "D2": 0.0}


def _scenario(controller: dict, duration: float = 10.0, T: float = 0.2) -> dict:
    data = scenario_dict(
        scenario={"duration": duration},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                  "force": [{"kind": "step", "value": 1.0, "start": 0.1, "stop": 0.6}]},
        channel={"forward": {"kind": "constant", "delay": T},
                 "backward": {"kind": "constant", "delay": T}},
        limits={"max_abs_q": 10.0},
    )
    data["controller"] = controller
    return data


def _observed(tau: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(E_in, E_out) of one port from recorded signals: P = −τ·q̇ into the network."""
    p = -np.sum(tau * qd, axis=1)
    return np.cumsum(np.maximum(p, 0.0)) * DT, np.cumsum(np.maximum(-p, 0.0)) * DT


def test_tdpa_stabilizes_a_pd_that_diverges_without_it() -> None:
    raw = run(scenario_from_dict(_scenario(PD)))
    assert raw.diverged and "|q|" in raw.diverged_reason  # |q| > 10 m, at ~7.5 s
    r = run(scenario_from_dict(_scenario({"kind": "tdpa", "inner": PD})))
    assert r.completed and not r.diverged
    d = round(0.2 / DT)
    ein_m, eout_m = _observed(r["master.tau"], r["master.qd"])
    ein_s, eout_s = _observed(r["slave.tau"], r["slave.qd"])
    # the observers, recomputed from what was applied: W = E_in(other, T earlier) − E_out.
    # ε = 1e-12 J: the PC makes W exactly zero when it acts, up to float rounding.
    delayed = lambda e: np.concatenate([np.zeros(d), e[:-d]])  # noqa: E731
    w_s = delayed(ein_m) - eout_s
    w_m = delayed(ein_s) - eout_m
    assert w_s.min() >= -1e-12 and w_m.min() >= -1e-12
    np.testing.assert_allclose(r["slave.ctrl.tdpa_W"], w_s, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["master.ctrl.tdpa_W"], w_m, rtol=0, atol=1e-12)
    # the PC acted on both sides (the test exercises it)
    assert r["master.ctrl.tdpa_beta"].max() > 0 and r["slave.ctrl.tdpa_beta"].max() > 0
    # bounded: the arms' kinetic energy stays at the scale of what the operator put in
    # (0.10 J), not the 1e3 J of the raw run. The bound is 1.2x: the sampled observer (τ_k q̇_k)
    # and symplectic Euler's kinetic energy differ by Σ F² Δt²/(2m), measured 0.0096 J here.
    ekin = 0.5 * r["master.qd"][:, 0] ** 2 + 0.5 * r["slave.qd"][:, 0] ** 2
    e_op = np.cumsum(r["master.f_joint"][:, 0] * r["master.qd"][:, 0]) * DT
    assert ekin.max() <= 1.2 * e_op.max()
    ekin_raw = 0.5 * raw["master.qd"][:, 0] ** 2 + 0.5 * raw["slave.qd"][:, 0] ** 2
    assert ekin_raw.max() > 1e3 * ekin.max()


def test_energy_packets_and_inner_traces_pass_through() -> None:
    """The wrapper sends the inner scheme's signals plus E_in; the peer receives E_in exactly
    T later. Inner traces (here Cho & Park's loop-back force) keep their names."""
    inner = {"kind": "impedance_loopback", "k_p": 0.5, "k_f": 2.0,
             "master_impedance": {"mass": 1.0, "damping": 5.0, "stiffness": 10.0},
             "slave_impedance": {"mass": 1.0, "damping": 20.0, "stiffness": 100.0}}
    data = _scenario({"kind": "tdpa", "inner": inner}, duration=2.0, T=0.05)
    data["slave"]["environment"] = {"kind": "grasped_object", "mass": 0.0, "damping": 0.0,
                                    "stiffness": 100.0}
    sim = System.build(scenario_from_dict(data))
    # scale factors of the inner pair reach the metrics (x_s vs k_p x_m, f_m vs k_f f_s)
    assert sim.controllers.position_scale == 0.5 and sim.controllers.force_scale == 2.0
    r = sim.run()
    assert r.completed
    d = round(0.05 / DT)
    np.testing.assert_array_equal(r["slave.received.tdpa_E_in"][d:, 0],
                                  r["master.ctrl.tdpa_E_in"][:-d])
    assert "slave.ctrl.f_e_dd" in r.arrays and "slave.received.f_e_echo" in r.arrays
    assert r["master.ctrl.tdpa_E_in"][-1] > 0.01


def test_inner_table_is_validated_by_the_inner_schema() -> None:
    with pytest.raises(ScenarioError, match=r"controller\.inner.*pd: K must be >= 0"):
        scenario_from_dict(_scenario({"kind": "tdpa", "inner": {"kind": "pd", "K": -1.0}}))
    with pytest.raises(ScenarioError, match=r"inner\.k_f.*greater than 0"):
        scenario_from_dict(_scenario({"kind": "tdpa", "inner": {
            "kind": "impedance_loopback", "k_f": 0.0,
            "master_impedance": {"mass": 1.0, "damping": 1.0, "stiffness": 1.0},
            "slave_impedance": {"mass": 1.0, "damping": 1.0, "stiffness": 1.0}}}))
    with pytest.raises(ScenarioError, match=r"inner\.Kp"):
        scenario_from_dict(_scenario({"kind": "tdpa", "inner": {"kind": "pd", "K": 1.0,
                                                                 "Kp": 2.0}}))
    with pytest.raises(ScenarioError, match="unknown controller kind"):
        scenario_from_dict(_scenario({"kind": "tdpa", "inner": {"kind": "pdd"}}))
    with pytest.raises(ScenarioError, match="cannot wrap itself"):
        scenario_from_dict(_scenario({"kind": "tdpa", "inner": {"kind": "tdpa",
                                                                 "inner": PD}}))
    with pytest.raises(ScenarioError, match="kind"):
        scenario_from_dict(_scenario({"kind": "tdpa", "inner": {"K": 1.0}}))
