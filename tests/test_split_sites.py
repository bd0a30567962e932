"""Site-only systems: each site built and stepped alone reproduces the in-process run.

Two :class:`SiteRun` s (the master site and the slave site, each with its own MuJoCo model,
controller half and inputs) are stepped in lock-step in this process over the scenario's own
delay lines: master tick k, then slave tick k. The links' contract holds (receive(k) after the
sender's send(k − 1)), so the packets are those of the in-process run and only the worlds
differ — two models instead of one. That is the reference a split run (two processes, UDP) is
compared against in ``tests/test_split.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import teleop_sim
from teleop_sim.core.channel import build_channel
from teleop_sim.core.errors import ScenarioError
from teleop_sim.engine.evaluate import evaluated
from teleop_sim.engine.site import SiteSystem, build_site_world
from teleop_sim.engine.site_merge import merge_sites
from teleop_sim.engine.site_run import SiteRun
from teleop_sim.engine.system import System


class _LineEnd:
    """One end of the scenario's delay line for lock-step site runs (test harness).

    The simulated line knows a packet's delay and loss when it is sent (its schedule); a
    receiver of a real link learns them on arrival, so the site run asks the receiving end's
    ``packet_log``: here both ends share this object's log.
    """

    def __init__(self, line) -> None:
        self.line = line
        self.log: list[tuple[float, bool]] = []

    def send(self, k, payload):
        self.line.send(k, payload)
        block = self.line._block  # the schedule block holding tick k (loaded by send)
        self.log.append((block.delay[k - block.start], block.lost[k - block.start]))

    def receive(self, k):
        return self.line.receive(k)

    def held_age(self, k):
        j = self.line._current  # send tick of the held packet (-1: the initial one)
        return (k - j) * self.line.dt if j >= 0 else math.nan

    def packet_log(self, n):
        rows = self.log[:n] + [(math.nan, False)] * max(0, n - len(self.log))
        return (np.array([r[0] for r in rows], dtype=float),
                np.array([r[1] for r in rows], dtype=float))


def lockstep(sc):
    ms, ss = SiteSystem.build(sc, "master"), SiteSystem.build(sc, "slave")
    ch = build_channel(sc.channel, dt=ms.dt, forward_width=ms.outbound_width,
                       backward_width=ss.outbound_width, forward_initial=ss.peer_initial,
                       backward_initial=ms.peer_initial, seed=sc.scenario.seed,
                       base_dir=sc.base_dir)
    fwd, bwd = _LineEnd(ch.forward), _LineEnd(ch.backward)
    mr = SiteRun(ms, inbound=bwd, outbound=fwd)
    sr = SiteRun(ss, inbound=fwd, outbound=bwd)
    for _ in range(ms.n_ticks):
        mr.advance(1)
        sr.advance(1)
    mp, sp = mr.finish(), sr.finish()
    return evaluated(merge_sites(sc, mp, sp, dt=ms.dt, T1=ms.T1, T2=ms.T2,
                                 position_scale=ms.position_scale,
                                 force_scale=ms.force_scale))


@pytest.mark.parametrize("name", ["imaida_sim_case2", "do_namerikawa_contact"])
def test_sites_alone_equal_the_two_site_world_bit_for_bit(name):
    """1-DOF PD with a held mass; 2-DOF task-space impedance control (Pinocchio terms,
    theory timing, a rubber wall): every signal and metric identical."""
    sc = teleop_sim.load_scenario(name, overrides=["scenario.duration=1.5"])
    ref = System.build(sc).run()
    res = lockstep(sc)
    assert set(res.arrays) == set(ref.arrays)
    for key in ref.arrays:
        assert np.array_equal(np.asarray(ref.arrays[key]), np.asarray(res.arrays[key]),
                              equal_nan=True), key
    assert res.metrics.keys() == ref.metrics.keys()
    for key, value in ref.metrics.items():
        assert value == res.metrics[key] or (math.isnan(value) and math.isnan(res.metrics[key]))
    assert res.completed and res.passed == ref.passed
    assert [e["event"] for e in res.events] == [e["event"] for e in ref.events]


def test_sites_alone_on_the_omni_agree_to_rounding():
    """``delgado_internet`` (Omni arms, 4C, bounded random delays): the slave's model alone
    sums MuJoCo's terms in another order than the two-arm model, so the signals agree to
    rounding, not bit for bit — 1e-12 of each signal's scale (measured 8e-15 on q̈)."""
    sc = teleop_sim.load_scenario("delgado_internet", overrides=["scenario.duration=1.5"])
    ref = System.build(sc).run()
    res = lockstep(sc)
    assert set(res.arrays) == set(ref.arrays)
    for key in ref.arrays:
        a, b = np.asarray(ref.arrays[key]), np.asarray(res.arrays[key])
        scale = max(1.0, float(np.nanmax(np.abs(a)))) if a.size else 1.0
        assert np.allclose(a, b, rtol=0, atol=1e-12 * scale, equal_nan=True), key


def test_a_site_builds_only_its_inputs():
    sc = teleop_sim.load_scenario("imaida_sim_case2")
    master = SiteSystem.build(sc, "master")
    slave = SiteSystem.build(sc, "slave")
    assert master.operator is not None and master.external is None
    assert slave.operator is None and slave.external is not None
    # the master's world holds no slave body and no environment; the slave's no hand
    names_m = {master.world.model.body(i).name for i in range(master.world.model.nbody)}
    names_s = {slave.world.model.body(i).name for i in range(slave.world.model.nbody)}
    assert any(n.startswith("master/") for n in names_m)
    assert not any(n.startswith(("slave/", "env/")) for n in names_m)
    assert not any(n.startswith("master/") for n in names_s)
    assert any(n.startswith("env/") for n in names_s)
    assert master.inbound_width == slave.outbound_width
    assert build_site_world(sc, "slave").view.n == 1


def test_vision_is_refused_for_a_split_run():
    sc = teleop_sim.load_scenario("imaida_peg_case2")
    with pytest.raises(ScenarioError, match=r"operator\.task\.vision"):
        SiteSystem.build(sc, "master")


def test_a_site_refuses_what_the_in_process_build_refuses(tmp_path):
    """A delay trace shorter than the run, a delay whose packet ring cannot fit: refused when
    each site is built (a server refuses the session), as ``System.build`` refuses them."""
    from teleop_sim.core.paths import scenarios_dir

    shipped = (scenarios_dir() / "imaida_sim_case2.toml").read_text()
    (tmp_path / "short.csv").write_text("0,0.01\n0.5,0.01\n")
    path = tmp_path / "case.toml"
    path.write_text(shipped.replace('forward = { kind = "constant", delay = 0.05 }',
                                    'forward = { kind = "trace", file = "short.csv" }'))
    for overrides in (["scenario.duration=2"],
                      ["channel.forward={ kind = \"constant\", delay = 1e14 }"]):
        sc = teleop_sim.load_scenario(path, overrides)
        with pytest.raises(ScenarioError) as ref:
            System.build(sc)
        for side in ("master", "slave"):
            with pytest.raises(ScenarioError) as got:
                SiteSystem.build(sc, side)
            assert got.value.key == ref.value.key and ref.value.key.startswith("channel")
