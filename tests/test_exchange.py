"""Same-sample exchange on zero-delay links (:mod:`teleop_sim.core.channel.exchange`).

- A constant 0 s line delivers the sender's tick-k measurements in tick k; any delay > 0 keeps
  the packet semantics (seen ceil(d/Δt) ticks later, at least the next tick).
- Signals computed from the inbox keep one tick: four_channel's plant force is f_ext,k + its
  local terms of tick k + its remote terms of tick k−1.
- Loss on a zero-delay line: the same packets are lost as under the packet semantics, and the
  receiver holds the last one received.

All comparisons of received payloads with recorded states are exact: the packet is a copy of
the same float64 values.
"""

from __future__ import annotations

import numpy as np
import pytest

from teleop_sim.core.channel import ChannelConfig, build_channel
from teleop_sim.core.channel.exchange import SameTickLine, is_zero_delay, with_same_tick_links
from teleop_sim.core.scenario import scenario_from_dict
from teleop_sim.engine.system import run

from .conftest import scenario_dict


def _pd(forward: dict, backward: dict, duration: float = 0.3) -> dict:
    return scenario_dict(
        scenario={"duration": duration},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                  "force": [{"kind": "sine", "amplitude": 1.0, "frequency": 2.0}]},
        channel={"forward": forward, "backward": backward})


def test_zero_delay_link_exchanges_the_same_tick_measurements() -> None:
    r = run(scenario_from_dict(_pd({"kind": "constant", "delay": 0.0},
                                   {"kind": "constant", "delay": 0.0})))
    for rx, tx in (("slave", "master"), ("master", "slave")):
        np.testing.assert_array_equal(r[f"{rx}.received.q"], r[f"{tx}.q"])
        np.testing.assert_array_equal(r[f"{rx}.received.qd"], r[f"{tx}.qd"])
    np.testing.assert_array_equal(r["channel.fwd_age"], 0.0)
    np.testing.assert_array_equal(r["channel.fwd_delay"], 0.0)


@pytest.mark.parametrize("delay", [0.001, 0.0004])
def test_a_delay_above_zero_keeps_the_packet_semantics(delay: float) -> None:
    # 1 ms and 0.4 ms both round up to one tick at Δt = 1 ms; the backward line stays same-sample
    r = run(scenario_from_dict(_pd({"kind": "constant", "delay": delay},
                                   {"kind": "constant", "delay": 0.0})))
    np.testing.assert_array_equal(r["slave.received.q"][1:], r["master.q"][:-1])
    np.testing.assert_array_equal(r["slave.received.q"][0], r["master.q"][0])  # initial = q0
    np.testing.assert_array_equal(r["master.received.q"], r["slave.q"])
    assert np.all(r["channel.fwd_age"][1:] == pytest.approx(0.001))


def test_four_channel_sends_its_remote_terms_one_tick_late() -> None:
    # f_m sent at tick k = f_h,k + (−K x_m,k) + remote_{k−1}, remote = u − local (C_6 = 0;
    # x = q − q0, the default reference): rebuilt from the master's own traces; equal up to
    # the summation order (1e-15 of |f|)
    K = 0.1
    data = scenario_dict(
        scenario={"duration": 0.5},
        master={"arm": "linear_1dof", "params": {"mass": 0.001, "damping": 0.02}, "q0": [0.1]},
        slave={"arm": "linear_1dof", "params": {"mass": 0.001, "damping": 0.02}, "q0": [-0.04]},
        operator={"impedance": {"mass": 0.0, "damping": 0.0, "stiffness": 0.0},
                  "force": [{"kind": "sine", "amplitude": 0.005, "frequency": 0.2}]},
        channel={"forward": {"kind": "constant", "delay": 0.0},
                 "backward": {"kind": "constant", "delay": 0.0}})
    data["controller"] = {"kind": "four_channel", "preset": "gamma-4C", "K": K, "gamma": 1.07}
    r = run(scenario_from_dict(data))
    x = r["master.q"][:, 0] - 0.1
    f_ext = r["master.ctrl.f_ext"]
    u = r["master.ctrl.tau_cmd"]
    local = -K * x
    remote_prev = np.concatenate([[0.0], (u - local)[:-1]])
    sent = r["slave.received.f"][:, 0]
    np.testing.assert_allclose(sent, f_ext + local + remote_prev, rtol=0, atol=1e-15)
    # and not the whole command of the previous tick (the positions would no longer cancel)
    assert np.max(np.abs(sent - (f_ext + np.concatenate([[local[0]], u[:-1]])))) > 1e-6


def test_loss_on_a_zero_delay_line_holds_the_last_packet() -> None:
    cfg = {"kind": "constant", "delay": 0.0, "loss": {"kind": "bernoulli", "p": 0.3}}
    r = run(scenario_from_dict(_pd(cfg, {"kind": "constant", "delay": 0.0})))
    lost = r["channel.fwd_lost"] > 0.5
    assert 0.2 < lost.mean() < 0.4
    rx, q = r["slave.received.q"][:, 0], r["master.q"][:, 0]
    k = np.flatnonzero(~lost)
    np.testing.assert_array_equal(rx[k], q[k])
    held = np.maximum.accumulate(np.where(lost, -1, np.arange(lost.size)))
    have = held >= 0
    np.testing.assert_array_equal(rx[have], q[held[have]])
    np.testing.assert_array_equal(rx[~have], q[0])  # initial payload (q0) until a packet
    # the same packets as the packet-semantics line of the same seed would lose
    channel = build_channel(ChannelConfig.model_validate({"forward": cfg}), dt=0.001,
                            forward_width=2, backward_width=2, forward_initial=np.zeros(2),
                            backward_initial=np.zeros(2), seed=0, base_dir=None)
    line = channel.forward
    packet_lost = []
    for k in range(lost.size):
        line.receive(k)
        line.send(k, np.zeros(2))
        packet_lost.append(line.stats(k)[1])
    np.testing.assert_array_equal(packet_lost, lost)
    line.reset()
    assert isinstance(with_same_tick_links(channel).forward, SameTickLine)


def test_only_a_constant_zero_is_a_same_sample_link() -> None:
    cfg = ChannelConfig.model_validate({
        "forward": {"kind": "constant", "delay": 0.0},
        "backward": {"kind": "jitter", "base": 0.0, "distribution": "uniform", "scale": 0.001}})
    assert is_zero_delay(cfg.forward) and not is_zero_delay(cfg.backward)
