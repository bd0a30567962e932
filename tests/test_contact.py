"""Contact without simulator artefacts (issue 13 items 1-2): forces that are the objects' own.

- Peg-in-hole (Imaida & Senda Sec. 5, ``imaida_peg_case2``/``_case4``): over the contact ticks
  the sensed force stays near the operator's press — p99 of |slave.f| within 2x the median, no
  sustained tick-to-tick jumps above 1 N — and the first-contact peak is the approach momentum
  stopped by the 2 ms contact.
- The contact model itself (``environments.CONTACT_*``), on a standalone probe: sliding friction
  at the Coulomb limit with a constant normal force (no hopping), creep below it.
- A compliant wall (1-DOF PD, 1 N push onto a 500 N/m, 2 N·s/m ``elastic_wall``): the sensed
  peak is the wall's own spring-damper force, the same at every physics step, and the sensor
  never reads zero while the wall's spring-damper pushes.
- Default placements: ``elastic_wall`` touches linear_1dof's default tool at q = 0.
- A rigid impact (Yokokohji task 2's plate) stops the tool inelastically at any physics step.

Contact ticks are found geometrically (the tool within 0.2 mm of an environment surface, from
the recorded positions and the environment's own geometry), not from the force, so a force that
drops to zero while the surfaces touch counts against the model.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from teleop_sim.core import environments as env
from teleop_sim.core.scenario import load_scenario, scenario_from_dict
from teleop_sim.core.world import TOOL_RADIUS, SiteBuild, build_world
from teleop_sim.engine.result import Result
from teleop_sim.engine.system import run

from .conftest import REPO
from .test_papers import PEG_RADIUS, shipped

NEAR = 2e-4  # m: a tick is a contact tick when the tool is within 0.2 mm of a surface
TOUCH = 1e-5  # m: touching (the contacts penetrate micrometres); impacts are its onsets


def peg_gaps(result: Result) -> np.ndarray:
    """(N, 3) distances (m) from the peg's circle (centre slave.x, radius 37 mm) to each wall box
    (left wall, right wall, hole bottom: :func:`teleop_sim.core.environments.peg_in_hole_boxes`)."""
    x = result.arrays["slave.x"][:, :2]
    gaps = []
    for half, centre in env.peg_in_hole_boxes(result.scenario.slave.environment).values():
        d = np.maximum(np.abs(x - np.asarray(centre[:2])) - np.asarray(half[:2]), 0.0)
        gaps.append(np.hypot(d[:, 0], d[:, 1]) - PEG_RADIUS)
    return np.stack(gaps, axis=1)


def impacts(touch: np.ndarray, free_ticks: int = 5) -> np.ndarray:
    """Ticks where a contact with one surface (a column of ``touch``) begins after at least
    ``free_ticks`` ticks without one, over all surfaces."""
    out = []
    for col in np.atleast_2d(touch.T):
        idx = np.flatnonzero(col)
        out.append(idx[np.diff(idx, prepend=-free_ticks - 1) > free_ticks])
    return np.unique(np.concatenate(out))


@pytest.mark.slow
@pytest.mark.parametrize("case", [2, 4])
def test_peg_contact_force_is_the_press_not_the_solver(case: int) -> None:
    result = shipped(f"imaida_peg_case{case}")
    t = result.arrays["t"]
    f = np.linalg.norm(result.arrays["slave.f"], axis=1)
    gaps = peg_gaps(result)  # per surface
    contact = (gaps < NEAR).any(axis=1)
    fc = f[contact]
    median, p99 = np.median(fc), np.percentile(fc, 99)
    # Issue 13: over the contact ticks, p99 within 2x the median press. Measured (case 2 / 4):
    # median 3.05 / 3.04 N, p99 4.01 / 5.15 N; before the fix the median was 0.13 N (the peg
    # touched the wall in 5 % of the sliding ticks, hopping off it) and p99 47.8 / 40 N.
    assert p99 <= 2.0 * median
    assert median > 2.0  # the operator's 3 N press reaches the wall (not a hovering peg)
    # The same along the wall alone, where the chatter was (from 50 ms after the first touch to
    # the hole's edge): measured median 2.65 / 2.69 N, p99 5.05 / 4.46 N (1.90x / 1.66x).
    cfg = result.scenario.slave.environment
    x = result.arrays["slave.x"]
    first = np.flatnonzero(contact)[0]
    along = (contact & (np.arange(t.size) > first + 50)
             & (x[:, 0] > cfg.hole_x + cfg.opening / 2 + PEG_RADIUS)
             & (np.abs(x[:, 1] - (cfg.surface_y - PEG_RADIUS)) < NEAR))
    fa = f[along]
    print(f"case {case}: all {median:.3f} / {p99:.3f}; along {np.median(fa):.3f} / "
          f"{np.percentile(fa, 99):.3f} N over {along.sum()} ticks; max {fc.max():.1f}")
    assert along.sum() > 2000  # seconds of sliding
    assert np.percentile(fa, 99) <= 2.0 * np.median(fa)
    # No sustained jumps: every tick-to-tick change above 1 N lies within 30 ms of an impact
    # (the first touch, the drop into the hole, the bottom). Before: 580 jumps > 1 N along the
    # wall, at 4-6 tick intervals.
    both = contact[1:] & contact[:-1]
    jumps = np.flatnonzero(both & (np.abs(np.diff(f)) > 1.0)) + 1
    hits = impacts(gaps < TOUCH)
    since = jumps[:, None] - hits[None, :]
    near_hit = np.any((since >= 0) & (since <= 30), axis=1)
    print(f"  {jumps.size} jumps > 1 N, at {t[jumps[~near_hit]]} s away from impacts")
    assert near_hit.all()
    assert jumps.size <= 10 * hits.size  # a few ticks per impact


def _commanded_force(result: Result, ticks: np.ndarray) -> np.ndarray:
    """|J⁻ᵀ τ_s| (N) at the given ticks: the tip force the slave's motor torques command, the
    contact force of a static arm without joint friction."""
    sc = result.scenario
    s = sc.slave
    world = build_world(
        SiteBuild(sc.master.arm, sc.master.params, sc.master.lock, sc.master.q0),
        SiteBuild(s.arm, s.params, s.lock, s.q0, None, s.tool),
        timestep=sc.scenario.physics_timestep)
    m, d, slave = world.model, world.data, world.slave
    out = np.zeros(ticks.size)
    for i, k in enumerate(ticks):
        d.qpos[slave.qpos_slice] = result.arrays["slave.q"][k]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jac = slave.tip_jacobian()[:2]
        out[i] = np.linalg.norm(np.linalg.solve(jac.T, result.arrays["slave.tau"][k]))
    return out


def _operation(result: Result) -> tuple[np.ndarray, np.ndarray]:
    """(‖slave.f‖ per tick, the contact ticks from the first touch to completion: the peg's
    centre within 0.5 mm of the hole's bottom)."""
    cfg = result.scenario.slave.environment
    f = np.linalg.norm(result.arrays["slave.f"], axis=1)
    contact = (peg_gaps(result) < NEAR).any(axis=1)
    done = int(np.flatnonzero(result.arrays["slave.x"][:, 1] >= cfg.bottom_y - PEG_RADIUS
                              - 5e-4)[0])
    return f, np.flatnonzero(contact & (np.arange(f.size) <= done))


@pytest.mark.slow
@pytest.mark.parametrize("case", [2, 4])
def test_peg_operation_tail_is_the_commanded_press(case: int) -> None:
    # Known deviation (issue 13), asserted as measured: from the first touch to completion (the
    # slave at the bottom) p99 of |slave.f| is 2.08× (case 2) / 2.12× (case 4) the median, not
    # ≤ 2×. The tail is not the contact: its ticks (> 2× median: 86 / 304) are the PD coupling's
    # own load — case 2 right after the first touch (2.67-3.2 s: the master travels on for the
    # 100 ms round trip and stretches the coupling, 5.2 N on the 3 N press), case 4 the peg held
    # at the hole's far edge while the no-vision operator's 5 cm/s servo pushes on in −x until
    # its stop cue (8.1-9.1 s, to 6.2 N). Shown three ways: the tail's ticks are static (≥ 95 %
    # below 2 mm/s; the rest are the impact's first ticks) and sensed within 10 % of the force
    # the motors command, |J⁻ᵀ τ_s| (measured ≤ 2 % / ≤ 8 %: the arm's 0.05 N·m joint friction);
    # the command itself spans ~2× over the window (1.95× / 1.90×, bound > 1.8×), so a contact
    # that transmitted it exactly would sit on the 2× line; and the ratio does not depend on
    # the physics step (2.08 / 2.09 / 2.10 at 1 / 0.25 / 0.1 ms for case 2; asserted at
    # 0.25 ms). The median is low because the window holds light brushes of the hole's sides
    # (0.85 N).
    result = shipped(f"imaida_peg_case{case}")
    f, operation = _operation(result)
    median = np.median(f[operation])
    ratio = np.percentile(f[operation], 99) / median
    finer = _operation(run(load_scenario(REPO / "scenarios" / f"imaida_peg_case{case}.toml",
                                         overrides=["scenario.physics_timestep=0.00025"])))
    ratio_finer = np.percentile(finer[0][finer[1]], 99) / np.median(finer[0][finer[1]])
    print(f"case {case}: p99 / median over the operation {ratio:.3f}, {ratio_finer:.3f} at 0.25 ms")
    assert 2.0 < ratio < 2.25  # the measured deviation (2.08 / 2.12)
    # not the solver's: a 4× finer physics step gives it within 2 % (measured 2.09 / 2.11)
    assert ratio_finer == pytest.approx(ratio, rel=0.02)
    tail = operation[f[operation] > 2.0 * median]
    static = np.linalg.norm(result.arrays["slave.xd"][tail], axis=1) < 2e-3
    assert static.mean() >= 0.95
    commanded = _commanded_force(result, tail[static])
    assert np.all(np.abs(f[tail[static]] - commanded) <= 0.10 * f[tail[static]])
    command = _commanded_force(result, operation)
    assert np.percentile(command, 99) / np.median(command) > 1.8


def _coulomb_impact(w: np.ndarray, v: np.ndarray, mu: float) -> float:
    """Normal impulse (N·s) that stops the normal (+y) velocity of a tip with operational-space
    mobility ``w`` = J M⁻¹ Jᵀ (2x2, 1/kg) and velocity ``v`` (m/s) at a wall facing −y, perfectly
    inelastic, with Coulomb friction μ: sticking if the sticking impulse is inside the cone,
    else sliding with the friction opposing the tangential velocity after the impact."""
    stick = -np.linalg.solve(w, v)
    if abs(stick[0]) <= mu * abs(stick[1]):
        return float(-stick[1])
    for sign in (1.0, -1.0):
        p_n = v[1] / (w[1, 1] - sign * mu * w[1, 0])  # v_y + (w P)_y = 0 with P = (s μ Pn, −Pn)
        v_after = v + w @ np.array([sign * mu * p_n, -p_n])
        if p_n > 0 and sign * v_after[0] <= 0:  # friction opposes the sliding that remains
            return float(p_n)
    raise AssertionError("no consistent Coulomb impact")


@pytest.mark.slow
def test_peg_first_contact_peak_is_the_approach_momentum() -> None:
    # Issue 13: "impact peaks at first contact explained by the approach momentum". The peg hits
    # the wall at 24 mm/s; the arm's operational-space inertia at that pose (3.2 kg along y with
    # x free, 5.2 kg with x held) and the wall's Coulomb friction μ = 0.3 give the inelastic
    # normal impulse P_n = 0.103 N·s (the peg slides on at 9 mm/s). The sensed impulse of the
    # impact (its ticks above 1 N) is P_n (1 + e) with a restitution e: measured 0.130 N·s over
    # two ticks (53 and 77 N), e = 0.26, then the peg is back on the wall within 5 ms. Before the
    # contact fix: 125 N. Bounds: e in [0, 0.5] (an aluminium peg on a wall, 0.3-0.7 in
    # practice); the peak is the impulse delivered within ~2 ticks, at most the impulse / Δt.
    r = shipped("imaida_peg_case2")
    sc = r.scenario
    dt = sc.scenario.control_period
    k0 = int(np.flatnonzero((peg_gaps(r) < TOUCH).any(axis=1))[0])
    fy = r.arrays["slave.f"][:, 1]
    k1 = k0 + int(np.argmax(fy[k0:] < 1.0))  # the impact ends when the force drops below 1 N
    impulse = float(fy[k0:k1].sum() * dt)
    s = sc.slave
    world = build_world(
        SiteBuild(sc.master.arm, sc.master.params, sc.master.lock, sc.master.q0),
        SiteBuild(s.arm, s.params, s.lock, list(r.arrays["slave.q"][k0 - 1]), None, s.tool),
        timestep=sc.scenario.physics_timestep)
    m, d = world.model, world.data
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    sl = world.slave.dof_slice
    jac = world.slave.tip_jacobian()[:2]
    mobility = jac @ np.linalg.solve(full[sl, sl], jac.T)
    p_n = _coulomb_impact(mobility, r.arrays["slave.xd"][k0 - 1], s.environment.friction)
    print(f"impact at {k0 * dt:.3f} s: {impulse:.4f} N·s over {k1 - k0} ticks, P_n = {p_n:.4f}")
    assert p_n <= impulse <= 1.5 * p_n
    assert k1 - k0 <= 3
    assert fy[k0:k1].max() <= impulse / dt


# ------------------------------------------------------------------------------------------
# The contact model on a standalone probe
# ------------------------------------------------------------------------------------------


def _sliding_probe(mass: float) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """A probe sphere (r = 37 mm, the peg's) on x/y slides, its front at a rigid_plate facing
    −y at y = 0.037 m (friction 0.3, the peg wall's); motors on both slides."""
    world = mujoco.MjSpec()
    world.option.timestep = 0.001
    world.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    mount = world.worldbody.add_frame(name="mount")
    body = world.worldbody.add_body(name="probe")
    for name, axis in (("x", [1.0, 0.0, 0.0]), ("y", [0.0, 1.0, 0.0])):
        body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=axis)
        world.add_actuator(name=f"{name}_motor", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    body.mass, body.inertia, body.explicitinertial = mass, [1e-3] * 3, True
    body.add_geom(name="probe_collision", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                  size=[PEG_RADIUS, 0, 0], contype=1, conaffinity=0, density=0)
    tool = body.add_body(name="tool")
    plate = env.RigidPlate(position=(0.0, PEG_RADIUS, 0.0), normal=(0.0, -1.0, 0.0),
                           size=(0.5, 0.05), friction=0.3)
    env.attach_environment(world, plate, mount=mount, tool_body=tool)
    model = world.compile()
    return model, mujoco.MjData(model)


def _push(model: mujoco.MjModel, data: mujoco.MjData, tangential: float, normal: float,
          seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Step with constant motor forces; return per-step normal contact force and x (N, m)."""
    n = round(seconds / model.opt.timestep)
    fn, x = np.zeros(n), np.zeros(n)
    wrench = np.zeros(6)
    for k in range(n):
        data.ctrl[:] = (tangential, normal)
        mujoco.mj_step(model, data)
        for i in range(data.ncon):
            mujoco.mj_contactForce(model, data, i, wrench)
            fn[k] += wrench[0]
        x[k] = data.qpos[0]
    return fn, x


@pytest.mark.parametrize("mass", [0.5, 5.0])
def test_sliding_friction_is_coulomb_and_the_normal_force_is_steady(mass: float) -> None:
    # Pressed with 3 N and pushed along the wall with 1.5 N > μ·3 = 0.9 N, the probe accelerates
    # under 1.5 − 0.9 N and the normal force stays 3 N while it slides (to 0.6 m/s on 0.5 kg).
    # Before the fix (pyramidal cone, friction reference = the contact's 2 ms): the normal force
    # jumped between 0 and 105 N (the probe hopped); the elliptic cone with the same reference
    # pushed it off the wall by μ b |v_t| (normal force 2-8 N). Tolerances: 1e-6 N on the normal
    # force (measured 5e-8 N of jitter), 1 % on the acceleration.
    model, data = _sliding_probe(mass)
    _push(model, data, 0.0, 3.0, 0.2)  # settle on the wall
    fn, x = _push(model, data, 1.5, 3.0, 0.5)
    assert np.ptp(fn[50:]) < 1e-6
    assert fn[-1] == pytest.approx(3.0, rel=1e-6)
    dt = model.opt.timestep
    accel = np.diff(x[50:], 2) / dt**2
    assert np.mean(accel) == pytest.approx((1.5 - 0.3 * 3.0) / mass, rel=0.01)


def test_holding_below_the_friction_limit_creeps_slowly() -> None:
    # MuJoCo's friction is a soft constraint: below the Coulomb limit it creeps (a regularised
    # Coulomb law). With the contact constants (b_f = 5 1/s, impratio 30) a 5 kg probe held at
    # 0.5 N < μ·3 N = 0.9 N creeps at 0.33 mm/s (measured; 10 mm/s with impratio 1, 0.1 mm/s
    # with impratio 100, where sliding starts to chatter again). Bound: 1 mm/s — far below the
    # peg's 1.5-5 cm/s tracing speeds, so it acts as static friction there.
    model, data = _sliding_probe(5.0)
    _push(model, data, 0.0, 3.0, 0.2)
    _, x = _push(model, data, 0.5, 3.0, 1.0)
    speed = (x[-1] - x[500]) / (0.5 - model.opt.timestep)
    assert 0.0 < speed < 1e-3


Q0_2DOF = [0.7853981633974483, -1.5707963267948966]  # planar_2dof at (45°, −90°): tip (0.2828, 0)


@pytest.mark.parametrize("wall", [{"kind": "rubber_wall"},
                                  {"kind": "elastic_wall", "stiffness": 500.0, "damping": 2.0}])
def test_frictionless_sliding_along_a_compliant_wall_keeps_contact(wall: dict) -> None:
    # Issue 13 residue: "sliding along a frictionless wall loses contact one tick every ~28
    # ticks" (seen while the task-space tests were written, with the contact of issue 13). Not
    # reproduced with the contact constants: task-space PD (K = 300 N/m, zero delay) on the
    # planar_2dof arms, the operator pressing 3 N onto the wall below the tip and pushing 2 N
    # along it from 1 s; the tool slides 12 cm at up to 8 cm/s (the press varies 1.0-3.7 N as
    # the arm's pose changes). Measured: no zero reading and no tick-to-tick change above 0.5 N
    # from 50 ms after the touch on (also with a 1000 N/m undamped wall, and with friction 0.5;
    # the 10 g plate on 500 N/m rings with 2π√(m/k) = 28 ms, the reported interval, yet keeps
    # contact). Bounds: exactly those.
    d = {"scenario": {"name": "slide", "duration": 3.0, "control_period": 0.001,
                      "physics_timestep": 0.001, "seed": 0},
         "master": {"arm": "planar_2dof", "q0": Q0_2DOF},
         "slave": {"arm": "planar_2dof", "q0": Q0_2DOF, "environment": {
             **wall, "position": [0.2828, -0.0201, 0.0], "normal": [0.0, 1.0, 0.0],
             "size": [0.2, 0.05], "friction": 0.0}},
         "operator": {"space": "task", "impedance": {"mass": 0.5, "damping": 5.0,
                                                     "stiffness": 0.0},
                      "force": [{"kind": "step", "value": -3.0, "start": 0.1, "axis": 1},
                                {"kind": "step", "value": 2.0, "start": 1.0, "axis": 0}]},
         "channel": {"forward": {"kind": "constant", "delay": 0.0},
                     "backward": {"kind": "constant", "delay": 0.0}},
         "controller": {"kind": "pd", "space": "task", "K": 300.0, "D1": 5.0, "D2": 5.0}}
    r = run(scenario_from_dict(d))
    f = np.linalg.norm(r.arrays["slave.f"], axis=1)
    touch = int(np.flatnonzero(f > 0.5)[0])
    after = f[touch + 50:]
    assert r.arrays["slave.x"][-1, 0] - r.arrays["slave.x"][touch, 0] > 0.05  # it slides
    assert after.min() > 0.0
    assert np.max(np.abs(np.diff(after))) < 0.5


# ------------------------------------------------------------------------------------------
# A compliant wall feels like its spring-damper
# ------------------------------------------------------------------------------------------

WALL_K, WALL_B = 500.0, 2.0  # N/m, N·s/m


def _wall_push(physics_timestep: float) -> Result:
    """Imaida's 1-DOF Type B PD rig (1 kg arms, K = 10, 50 ms each way), a 1 N push from 0.5 s
    onto an elastic wall 10 mm in front of the default probe; 4 s."""
    overrides = [
        "scenario.duration=4.0", f"scenario.physics_timestep={physics_timestep}",
        "operator.force.0.start=0.5", "operator.force.0.stop=4.0",
        f'slave.environment={{ kind = "elastic_wall", stiffness = {WALL_K}, damping = {WALL_B}, '
        "position = [0.06, 0.0, 0.0] }",
    ]
    return run(load_scenario(REPO / "scenarios" / "imaida_sim_case2.toml", overrides=overrides))


def test_elastic_wall_push_peaks_at_its_own_spring_damper_force_at_any_step() -> None:
    # Issue 13: a new user's 1 N push onto a 500 N/m, 2 N·s/m wall read max_contact_force
    # 8.08 N while the wall's spring and damper never exceeded 3.08 N, 8.08 / 4.18 / 4.59 N at
    # 1 / 0.5 / 0.25 ms, with zero readings in contact (the 50 g plate bounced off the probe).
    # Now: the sensed peak within 10 % of the wall's own k x + b ẋ (measured 0.5 %: the 10 g
    # plate's inertia), the same at the three steps within 2 % (measured 0.1 %), and no zero
    # reading while the wall's spring-damper pushes on the probe (> 1 % of its peak).
    peaks = []
    for step in (0.001, 0.0005, 0.00025):
        r = _wall_push(step)
        assert not r.diverged
        dt = r.scenario.scenario.control_period
        x = r.arrays["env.q"][:, 0]  # plate displacement into the wall (m)
        own = WALL_K * x + WALL_B * np.gradient(x, dt)
        sensed = np.abs(r.arrays["slave.f"][:, 0])
        assert sensed.max() == pytest.approx(own.max(), rel=0.10)
        pushing = own > 0.01 * own.max()
        assert pushing.sum() > 1000
        assert sensed[pushing].min() > 0.0
        peaks.append(r.metrics["max_contact_force"])
    assert max(peaks) == pytest.approx(min(peaks), rel=0.02)


def test_elastic_wall_default_face_touches_the_default_probe() -> None:
    # models/environments/README.md: the default face is where linear_1dof's default tool (the
    # 20 mm probe sphere on the tip at x = 0.03 m) is at q = 0 — in contact with no force (the
    # former default x = 0.03 m started 20 mm inside the probe: 238 N at t = 0, slave kicked back
    # to −0.067 m with no operator force). Tolerance: the probe rests within 1 µm of the face.
    assert env.ElasticWall().position[0] == pytest.approx(0.03 + TOOL_RADIUS)
    world = build_world(SiteBuild("linear_1dof"), SiteBuild("linear_1dof"), timestep=0.001,
                        environment=env.ElasticWall())
    m, d = world.model, world.data
    for _ in range(200):
        mujoco.mj_step(m, d)
    assert abs(world.slave.q[0]) < 1e-6
    assert np.linalg.norm(world.slave.force_world()) < 1e-6
    dist = [d.contact[i].dist for i in range(d.ncon)]
    assert dist and min(dist) == pytest.approx(0.0, abs=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("scheme", ["conventional", "kappa08"])
def test_rigid_plate_impact_is_inelastic_at_any_physics_step(scheme: str) -> None:
    # Yokokohji task 2: the slave reaches the rigid plate at 47 mm/s. Its sensed impact peak is
    # one 1.68 ms sample of a ~2 ms contact pulse (350 N conventional, 496 N κ = 0.8 at the
    # file's 0.42 ms physics; 132 / 521 N at 21 µs: where the sample falls), not a converging
    # quantity; the momentum exchange is. Measured speed when the force drops below 1 N again:
    # 3.6 / 5.6 mm/s (conventional, 0.42 ms / 21 µs) and 4.0 / 5.3 mm/s (κ = 0.8): the plate
    # stops the tip. Bound: below 20 % of the approach speed (an elastic bounce would give 100 %),
    # and the approach speed itself the script's 5 cm/s within 10 %.
    for step in (0.00042, 0.000021):
        r = run(load_scenario(REPO / "scenarios" / f"yokokohji_task2_plate_{scheme}.toml",
                              overrides=["scenario.duration=1.5",
                                         f"scenario.physics_timestep={step}"]))
        f = np.linalg.norm(r.arrays["slave.f"], axis=1)
        k0 = int(np.flatnonzero(f > 1.0)[0])
        k1 = k0 + int(np.argmax(f[k0:] < 1.0))
        v = np.linalg.norm(r.arrays["slave.xd"], axis=1)
        assert v[k0 - 1] == pytest.approx(0.05, rel=0.1)
        assert v[k1] < 0.2 * v[k0 - 1], step
