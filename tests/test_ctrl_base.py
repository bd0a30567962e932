"""The controller base: one force sign convention, declared scales, the cheap Jᵀf reader."""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.controllers.base import ControllerPair
from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.system import System, run

from .conftest import scenario_dict


def _scaled_pd(n: float, k: float):
    # Imaida App. A on the 1-DOF rig: the slave holds a 100 N/m spring, the operator pushes the
    # master with 1 N from 0.1 s on (T = 0.05 s each way); Type B gains damp it within ~10 s.
    return scenario_dict(
        scenario={"duration": 15.0},
        slave={"environment": {"kind": "grasped_object", "mass": 0.0, "damping": 0.0,
                               "stiffness": 100.0}},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                  "force": [{"kind": "step", "value": 1.0, "start": 0.1}]},
        controller={"kind": "pd", "K": 10.0, "D1": 2.0, "D2": 2.0, "n": n, "k": k})


def test_scaled_pd_declares_its_scales_and_force_tracking_uses_them() -> None:
    """pd declares position_scale = 1/n and force_scale = k (eq. 38: ideally x_s = x_m/n,
    f_m = k f_s). With n = 2, k = 3: at rest f_m = 1 N and f_s = 1/3 N, so the error metric
    against κ_f = k vanishes, where κ_f = 1 (the old undeclared default) reads 2/3 N."""
    n, k = 2.0, 3.0
    r = run(scenario_from_dict(_scaled_pd(n, k)))
    assert r.completed and not r.diverged
    assert r.info["position_scale"] == 1.0 / n and r.info["force_scale"] == k
    fm, fs = r["master.f"], r["slave.f"]
    # statics (the last second): f_m = 1 N (operator), f_s = f_m / k, and the PD's static
    # position error x_m/n − x_s = f_s / K_s (eq. 20 at rest), which the error metrics measure
    # with the declared position scale s = 1/n
    tail = slice(-1000, None)
    np.testing.assert_allclose(fm[tail, 0], 1.0, atol=1e-3)  # 1e-3 N: residual ring at 15 s
    np.testing.assert_allclose(fs[tail, 0], 1.0 / k, atol=1e-3)
    e_static = (1.0 / k) / 10.0
    np.testing.assert_allclose(r["master.q"][tail, 0] / n - r["slave.q"][tail, 0], e_static,
                               rtol=1e-2)  # 1 %: the same residual ring
    assert r.metrics["final_position_error"] == pytest.approx(e_static, rel=1e-2)
    # force_tracking_rms = sqrt(mean |f_m(t) − κ_f f_s(t − T2)|²), written out here (with
    # f_s(0) before t = T2, as the metric's doc says), equals the evaluated metric (1e-12:
    # block sums vs one numpy sum)
    lag = round(0.05 / 0.001)
    fs_d = np.concatenate([np.repeat(fs[:1], lag, axis=0), fs[:-lag]])
    want = np.sqrt(np.mean(np.sum((fm - k * fs_d) ** 2, axis=1)))
    assert r.metrics["force_tracking_rms"] == pytest.approx(want, rel=1e-12)
    # and it is the right reference: the settled part tracks with κ_f = k, not with 1
    settled = np.abs(fm[tail, 0] - k * fs_d[tail, 0])
    assert settled.max() < 3e-3 and np.abs(fm[tail, 0] - fs_d[tail, 0]).min() > 0.6


def test_pairs_declare_their_scales() -> None:
    """Every pair is a ControllerPair with the two declared scales (1 unless the family scales),
    also when a wrapper (task space, TDPA) or the sensor models wrap the sides."""
    for ctrl, scales in (
        ({"kind": "pd", "K": 10.0, "n": 4.0, "k": 0.5}, (0.25, 0.5)),
        ({"kind": "tdpa", "inner": {"kind": "pd", "K": 10.0, "n": 4.0, "k": 0.5}}, (0.25, 0.5)),
        ({"kind": "wave_variables", "b": 10.0, "K_s": 10.0, "B_s": 10.0}, (1.0, 1.0)),
    ):
        data = scenario_dict()
        data["controller"] = ctrl  # the whole table (scenario_dict merges tables)
        pair = System.build(scenario_from_dict(data)).controllers
        assert isinstance(pair, ControllerPair)
        assert (pair.position_scale, pair.force_scale) == scales, ctrl["kind"]


def test_force_sign_convention_master_operator_slave_environment() -> None:
    """The base's tip_force() is the record's convention: the operator's push on the master and
    the slave's push on the environment are both +x when the operator pushes +x into a spring
    (statics of the PD rig above, n = k = 1: both 1 N)."""
    system = System.build(scenario_from_dict(_scaled_pd(1.0, 1.0)))
    run_ = system.start()
    run_.advance(15000)
    pair = system.controllers
    fm = pair.master.tip_force()[0]
    fs = pair.slave.tip_force()[0]
    assert pair.master.force_sign == -1.0 and pair.slave.force_sign == 1.0
    assert fm == pytest.approx(1.0, abs=1e-3) and fs == pytest.approx(1.0, abs=1e-3)
    # the one-float reader agrees with the vector form (1e-12 N: a precomputed rotation)
    from teleop_sim.core.controllers.base import JointForce

    for side in (pair.master, pair.slave):
        jf = JointForce(side.view, side.force_sign)
        assert jf() == pytest.approx(float(side.view.generalized(side.tip_force())[0]),
                                     abs=1e-12)
