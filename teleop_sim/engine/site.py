"""One site of a scenario, built alone: the world, controller half and inputs of one process.

A split run (``teleop-sim serve`` / ``teleop-sim run --remote``) puts each site in its own
process. :meth:`SiteSystem.build` makes what one process needs:

- **its own site's world**, compiled alone: the master arm with the operator's hand body, or the
  slave arm with its tool and the environment — the same bodies, names (``master/...``,
  ``slave/...``, ``env/...``), record sensors and base position as in the two-site world of
  :func:`teleop_sim.core.world.build_world`, so the record's signals mean the same;
- **its controller half**, built by the family's factory like an in-process pair. The factories
  read both plants when they build (Cho & Park identify each arm, Yokokohji reads both models),
  so the peer's site is compiled too — never stepped, no data of it is used while the run goes —
  and the peer's half is used for one thing: its initial outbox, which the receiver holds until
  the first packet arrives (the theory's x(t) = x(0), t < 0), exactly as in-process;
- the **operator** only at the master; the **environment** and the programmed **external force**
  only at the slave; the divergence bounds of both arms (the state check holds each arm to the
  tighter of the two, as in-process), the contact guard and the initial-state check at the slave.

The links are not built here: the caller gives a :class:`SiteRun` its inbound and outbound
:class:`~teleop_sim.core.channel.Link` (a UDP link, or in tests the scenario's own delay lines
shared
by two site runs stepped in lock-step in one process).

What is refused (a split run cannot reproduce it, :class:`ScenarioError`): a task operator with
``vision = true`` (it would need the slave's pose at the master site).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from teleop_sim.core.arms import ArmInfo, load_arm_spec
from teleop_sim.core.channel.line import build_channel
from teleop_sim.core.channel.schedule import LineSchedule
from teleop_sim.core.controllers.base import (
    ChunkClock,
    SiteController,
)
from teleop_sim.core.errors import ConfigError, ModelError, ScenarioError
from teleop_sim.core.operator import Operator
from teleop_sim.core.scenario import Scenario
from teleop_sim.core.world import (
    SLAVE_OFFSET,
    ArmView,
    SiteBuild,
    _add_hand_or_tool,
    _add_record_sensors,
)
from teleop_sim.engine.divergence import ContactGuard, Limits, resolve_limits
from teleop_sim.engine.initial_state import check_initial_state
from teleop_sim.engine.record import CHUNK_TICKS
from teleop_sim.engine.system import (
    ExternalForce,
    _build_error_key,
    _hand_mass,
    build_external_force,
    build_pair,
)

SIDES = ("master", "slave")


@dataclass
class SiteWorld:
    """One site compiled alone, plus the peer's site (compiled, never stepped).

    ``model`` / ``data`` / ``view`` are this site's; ``master`` and ``slave`` name the two arm
    views (one of them the peer's, in the peer's own model) for code that reads both arms'
    parameters (divergence bounds, controller factories).
    """

    side: str
    model: mujoco.MjModel
    data: mujoco.MjData
    spec: mujoco.MjSpec
    view: ArmView
    info: ArmInfo
    arm_spec: mujoco.MjSpec
    environment: object | None
    peer: ArmView
    peer_info: ArmInfo
    peer_arm_spec: mujoco.MjSpec

    @property
    def master(self) -> ArmView:
        return self.view if self.side == "master" else self.peer

    @property
    def slave(self) -> ArmView:
        return self.view if self.side == "slave" else self.peer

    @property
    def master_info(self) -> ArmInfo:
        return self.info if self.side == "master" else self.peer_info

    @property
    def slave_info(self) -> ArmInfo:
        return self.info if self.side == "slave" else self.peer_info

    def reset(self, build: SiteBuild) -> None:
        """MjData to the initial state of this site (``q0`` / ``qd0``, zeros by default)."""
        mujoco.mj_resetData(self.model, self.data)
        view = self.view
        for arr, values, what in ((view.q, build.q0, "q0"), (view.qd, build.qd0, "qd0")):
            if values is None:
                continue
            if len(values) != view.n:
                raise ModelError(f"{view.prefix}{what}: found {len(values)} values, expected "
                                 f"{view.n} (joints {', '.join(view.info.joints)})")
            arr[:] = values
        if self.environment is not None:
            self.environment.reset(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)


def _compile_site(side: str, build: SiteBuild, *, timestep: float, hand_mass: float,
                  environment: object | None):
    """(model, data, spec, view, info, arm spec, environment runtime) of one site alone.

    The assembly of :func:`teleop_sim.core.world.build_world` restricted to one prefix: the same
    frame position (the slave at ``SLAVE_OFFSET``), hand or tool body, environment and record
    sensors.
    """
    prefix = side + "/"
    spec = mujoco.MjSpec()
    spec.modelname = f"teleop_{side}_site"
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.copy_during_attach = True
    arm_spec, info = load_arm_spec(build.arm, build.params, build.lock, tool=build.tool)
    arm_spec.option.timestep = timestep
    arm_spec.option.integrator = spec.option.integrator
    pos = np.zeros(3) if side == "master" else SLAVE_OFFSET
    frame = spec.worldbody.add_frame(name=prefix + "mount", pos=pos)
    spec.attach(arm_spec, prefix=prefix, frame=frame)
    if side == "master":
        site, sensor, body = _add_hand_or_tool(spec, prefix, "hand", hand_mass,
                                               collision=False, info=info)
    else:
        site, sensor, body = _add_hand_or_tool(spec, prefix, "tool", 0.0, collision=True,
                                               info=info)
        if environment is not None:
            from teleop_sim.core.environments import attach_environment

            mount = spec.worldbody.add_frame(name="env/mount", pos=SLAVE_OFFSET)
            attach_environment(spec, environment, mount=mount, tool_body=body, prefix="env/",
                               arm_spec=arm_spec)
    _add_record_sensors(spec, [site])
    try:
        model = spec.compile()
    except ValueError as exc:  # MuJoCo reports compile errors as ValueError
        raise ModelError(f"the {side} site does not compile: {exc}") from exc
    data = mujoco.MjData(model)
    view = ArmView(model, data, prefix, info, pos, site, sensor, body.name)
    env_runtime = None
    if side == "slave" and environment is not None:
        from teleop_sim.core.environments import build_environment_runtime

        env_runtime = build_environment_runtime(environment, model, prefix="env/",
                                                tool_body_name=body.name)
    return model, data, spec, view, info, arm_spec, env_runtime


def build_site_world(scenario: Scenario, side: str) -> SiteWorld:
    """This side's site world (see :class:`SiteWorld`); ModelError for a bad model."""
    if side not in SIDES:
        raise ValueError(f"side = {side!r}; expected 'master' or 'slave'")
    builds = _builds(scenario)
    file = str(scenario.path or "<scenario>")
    hand = _hand_mass(scenario, file)
    env = scenario.slave.environment
    parts = {}
    for s in SIDES:
        i = SIDES.index(s)
        parts[s] = _compile_site(s, builds[i], timestep=scenario.scenario.physics_timestep,
                                 hand_mass=hand, environment=env)
    own, peer = parts[side], parts["slave" if side == "master" else "master"]
    model, data, spec, view, info, arm_spec, env_runtime = own
    peer_model, peer_data, _, peer_view, peer_info, peer_arm_spec, _ = peer
    peer_build = builds[1 - SIDES.index(side)]
    for arr, values in ((peer_view.q, peer_build.q0), (peer_view.qd, peer_build.qd0)):
        if values is not None and len(values) == peer_view.n:
            arr[:] = values  # its initial state: the peer half's initial outbox reads it
    mujoco.mj_forward(peer_model, peer_data)
    world = SiteWorld(side=side, model=model, data=data, spec=spec, view=view, info=info,
                      arm_spec=arm_spec, environment=env_runtime, peer=peer_view,
                      peer_info=peer_info, peer_arm_spec=peer_arm_spec)
    world.reset(builds[SIDES.index(side)])
    return world


def _builds(scenario: Scenario) -> tuple[SiteBuild, SiteBuild]:
    return (
        SiteBuild(scenario.master.arm, scenario.master.params, scenario.master.lock,
                  scenario.master.q0, scenario.master.qd0),
        SiteBuild(scenario.slave.arm, scenario.slave.params, scenario.slave.lock,
                  scenario.slave.q0, scenario.slave.qd0, scenario.slave.tool),
    )


@dataclass
class SiteSystem:
    """One site of a scenario, built once (see the module doc). Read-only for callers."""

    scenario: Scenario
    side: str
    world: SiteWorld
    controller: SiteController  # this side's half (sensed view wrapped in, if any)
    peer_initial: np.ndarray  # the peer's initial outbox: held until its first packet
    inbound_schedule: LineSchedule  # the emulation of the line this site receives
    site_build: SiteBuild
    dt: float
    n_ticks: int
    substeps: int
    T1: float
    T2: float
    clock: ChunkClock
    limits: Limits
    position_scale: float
    force_scale: float
    operator: Operator | None = None  # master only
    external: ExternalForce | None = None  # slave only
    contact_guard: ContactGuard | None = None  # slave only
    chunk_ticks: int = CHUNK_TICKS

    @property
    def peer_side(self) -> str:
        return "slave" if self.side == "master" else "master"

    @property
    def outbound_width(self) -> int:
        """Floats per packet this site sends."""
        return self.controller.layout.width

    @property
    def inbound_width(self) -> int:
        """Floats per packet this site receives."""
        return int(self.peer_initial.shape[0])

    @classmethod
    def build(cls, scenario: Scenario, side: str, *,
              chunk_ticks: int = CHUNK_TICKS) -> SiteSystem:
        """Build ``side``'s site; user errors → ScenarioError naming the file and key."""
        if chunk_ticks < 16 or chunk_ticks % 16:
            raise ValueError(f"chunk_ticks = {chunk_ticks}; expected a multiple of 16")
        file = str(scenario.path or "<scenario>")
        task = scenario.operator.task
        if task is not None and task.vision:
            raise ScenarioError("found vision = true; a split run cannot give the operator at "
                                "the master site the slave's pose — expected vision = false "
                                "for --remote / serve", file=file, key="operator.task.vision")
        stage = ["slave"]
        try:
            return cls._build(scenario, side, chunk_ticks, stage)
        except (ModelError, ConfigError) as exc:
            raise ScenarioError(str(exc), file=file,
                                key=_build_error_key(scenario, str(exc)) or stage[0]) from None

    @classmethod
    def _build(cls, scenario: Scenario, side: str, chunk_ticks: int,
               stage: list[str]) -> SiteSystem:
        meta = scenario.scenario
        dt = meta.control_period
        world = build_site_world(scenario, side)
        if side == "slave":
            check_initial_state(scenario, world)  # a start already in contact / out of reach
        # the peer's arm is compiled too (never stepped): the families read both arms when they
        # build, and the peer's initial packet is what this site holds until the first arrives
        m_spec = world.arm_spec if side == "master" else world.peer_arm_spec
        s_spec = world.arm_spec if side == "slave" else world.peer_arm_spec
        pair, clock, T1, T2 = build_pair(
            scenario, (world.master, m_spec, world.master_info),
            (world.slave, s_spec, world.slave_info), chunk_ticks, stage)
        own = pair.master if side == "master" else pair.slave
        peer = pair.slave if side == "master" else pair.master
        peer_initial = peer.outbox.copy()
        # the emulation of the line this site receives: the scenario's delay model with packet
        # timing (a network delays each packet), its seed — the in-process line's delays and
        # losses; built here so that a trace shorter than the run is refused now, not mid-run
        stage[0] = "channel"
        channel = build_channel(
            scenario.channel.model_copy(update={"timing": "packet"}), dt=dt,
            n_ticks=meta.n_ticks, forward_width=pair.master.layout.width,
            backward_width=pair.slave.layout.width, forward_initial=pair.master.outbox.copy(),
            backward_initial=pair.slave.outbox.copy(), seed=meta.seed,
            base_dir=scenario.base_dir)
        inbound_schedule = (channel.backward if side == "master" else channel.forward)._schedule
        operator = external = guard = None
        if side == "master":
            stage[0] = "operator"
            dim = world.view.n if scenario.operator.space == "joint" else 2
            operator = Operator(scenario.operator, dim=dim, dt=dt, n_ticks=chunk_ticks,
                                base_dir=scenario.base_dir)
        else:
            stage[0] = "slave.external_force"
            external = build_external_force(scenario, world.view)
        limits = resolve_limits(scenario, world)
        if side == "slave":
            guard = ContactGuard(world, limits)
        return cls(scenario=scenario, side=side, world=world, controller=own,
                   peer_initial=peer_initial, inbound_schedule=inbound_schedule,
                   site_build=_builds(scenario)[SIDES.index(side)],
                   dt=dt, n_ticks=meta.n_ticks, substeps=meta.substeps, T1=T1, T2=T2,
                   clock=clock, limits=limits,
                   position_scale=pair.position_scale, force_scale=pair.force_scale,
                   operator=operator, external=external, contact_guard=guard,
                   chunk_ticks=chunk_ticks)
