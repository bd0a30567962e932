"""A :class:`System`: everything a run needs, built once from a validated scenario.

``System.build(scenario)`` assembles the MuJoCo world of both sites, the controller pair (with
its typed parameters, validated once when the scenario was loaded), the operator, the channel's
two links and the programmed forces, and computes the channel's nominal delays once. Nothing in
it depends on how long a run will be: tables that depend on time (operator profiles, external
forces, controller traces, the record) are made per chunk of ticks by the run.

``system.run()`` runs the scenario's duration and returns an evaluated
:class:`~teleop_sim.engine.result.Result`; it may be called any number of times (each call starts
from
the initial state with the same seeds: bit-identical results). ``system.start()`` gives a
:class:`~teleop_sim.engine.run.Run` to step by hand; ``system.run()`` is that same Run advanced to
the end.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from teleop_sim.core.channel import Link, build_channel
from teleop_sim.core.channel.exchange import with_same_tick_links
from teleop_sim.core.channel.line import nominal_delay
from teleop_sim.core.controllers import registry
from teleop_sim.core.controllers.base import (
    ChunkClock,
    ControllerPair,
    PairContext,
    ParamError,
    SiteContext,
)
from teleop_sim.core.errors import ConfigError, ModelError, ScenarioError, TeleopSimError
from teleop_sim.core.operator import Operator, profile_values
from teleop_sim.core.scenario import Scenario
from teleop_sim.core.sensors import sensed_views, wrap_pair
from teleop_sim.core.world import ArmView, SiteBuild, World, build_world
from teleop_sim.engine.divergence import ContactGuard, Limits, resolve_limits
from teleop_sim.engine.initial_state import check_initial_state
from teleop_sim.engine.record import CHUNK_TICKS
from teleop_sim.engine.resources import check_channel_memory
from teleop_sim.engine.run import Run

if TYPE_CHECKING:
    from teleop_sim.engine.result import Result

ProgressCallback = Callable[[int, int], None]


def _build_error_key(scenario: Scenario, message: str) -> str | None:
    """The scenario key a build error is about, when its message says (environment errors
    start with the kind and name the parameter), else None."""
    import re

    env = scenario.slave.environment
    if env is not None and message.startswith(str(env.kind)):
        for word in re.findall(r"[A-Za-z_]+", message):
            if word != "kind" and word in type(env).model_fields:
                return f"slave.environment.{word}"
        return "slave.environment"
    return None


def _hand_mass(scenario: Scenario, file: str) -> float:
    """The hand is one rigid body: its mass must be one number (kg)."""
    mass = scenario.operator.impedance.mass
    if isinstance(mass, list):
        if len(set(mass)) > 1:
            raise ScenarioError(f"found {mass}; expected one mass for the hand body (kg) — "
                                "per-axis damping and stiffness are fine, per-axis mass is not",
                                file=file, key="operator.impedance.mass")
        mass = mass[0] if mass else 0.0
    return float(mass)


def _all_slide(view) -> bool:
    return all(jt == int(mujoco.mjtJoint.mjJNT_SLIDE) for jt in view.joint_types)


@dataclass
class ExternalForce:
    """The programmed environment force on the slave's tool, per chunk of ticks.

    A list of profiles (or ``space = "task"``) is a tip force in the slave base frame's xy
    plane. ``space = "joint"`` gives joint torques τ_e; on slide arms JᵀF = τ_e has a constant
    solution F = J (JᵀJ)⁻¹ τ_e; on rotary arms the run maps them at each tick's q.
    """

    profiles: list
    space: str  # "task" or "joint"
    n: int  # slave joints
    base_dir: object
    mapping: np.ndarray | None = None  # (3, n) slide-arm map, J (JᵀJ)⁻¹

    @property
    def active(self) -> bool:
        return bool(self.profiles)

    @property
    def per_tick(self) -> bool:
        """Joint torques on a rotary arm: mapped to a tip force at each tick's q."""
        return self.active and self.space == "joint" and self.mapping is None

    def block(self, k0: int, rows: int, dt: float) -> tuple[np.ndarray, np.ndarray | None]:
        """(world forces (rows, 3), joint torques (rows, n) to map per tick, or None)."""
        ext = np.zeros((rows, 3))
        if not self.profiles:
            return ext, None
        t = (np.arange(rows) + k0) * dt
        if self.space == "task":
            ext[:, :2] = profile_values(self.profiles, t, 2, self.base_dir)
            return ext, None
        tau = profile_values(self.profiles, t, self.n, self.base_dir)
        if self.mapping is not None:
            ext[:] = tau @ self.mapping.T
            return ext, None
        return ext, tau


def _dynamics_factory(spec: mujoco.MjSpec, info) -> Callable[[], object]:
    """The arm's Pinocchio model, built on first use (``SiteContext.dynamics``)."""

    def factory():
        from teleop_sim.core.dynamics import ArmDynamics

        return ArmDynamics.from_spec(spec, info)

    return factory


def build_pair(scenario: Scenario, master: tuple, slave: tuple, rows: int,
               stage: list[str]) -> tuple[ControllerPair, ChunkClock, float, float]:
    """The scenario's controller pair on two arms, ready for tick 0, with its trace clock and
    the nominal delays T1, T2 (s, computed once here).

    ``master`` / ``slave`` are (ArmView, arm MjSpec, ArmInfo) of each side; ``rows`` the trace
    rows per chunk; ``stage[0]`` is set to the scenario table being built (the key a build error
    names). Used by the in-process :class:`System` and by a split run's one-site build
    (:mod:`teleop_sim.engine.site`), so both build the same pair: the delay ring's memory
    checked, the sensor models' views, the typed parameters validated at loading (not
    re-validated), the pair wrapped in the sensor models and reset.
    """
    dt = scenario.scenario.control_period
    file = str(scenario.path or "<scenario>")
    stage[0] = "channel"
    T1 = nominal_delay(scenario.channel.forward, dt, scenario.base_dir)
    T2 = nominal_delay(scenario.channel.backward, dt, scenario.base_dir)
    check_channel_memory(scenario, (T1, T2))  # a ring of the packets in flight
    stage[0] = "sensors"
    # the views the controllers read: the arms themselves unless [sensors] gives a side a model
    m_view, s_view = sensed_views(scenario.sensors, master[0], slave[0], dt,
                                  scenario.scenario.seed)
    clock = ChunkClock()  # the trace rows' tick offset, moved by the run per chunk
    ctx = PairContext(
        master=SiteContext("master", m_view, dt, rows, _dynamics_factory(*master[1:]),
                           clock=clock),
        slave=SiteContext("slave", s_view, dt, rows, _dynamics_factory(*slave[1:]),
                          clock=clock),
        T1=T1, T2=T2,
    )
    stage[0] = "controller"
    try:
        pair = registry.build(scenario.controller_params(), scenario.controller["kind"], ctx)
    except (ValueError, TypeError) as exc:
        if isinstance(exc, TeleopSimError):
            raise
        # a per-joint entry or a gain that does not fit the arm names its own key
        key = "controller" + (f".{exc.key}" if isinstance(exc, ParamError) else "")
        raise ScenarioError(str(exc), file=file, key=key) from None
    pair = wrap_pair(pair, m_view, s_view)  # refreshes the sensed views before each step
    pair.master.reset()
    pair.slave.reset()
    return pair, clock, T1, T2


def build_external_force(scenario: Scenario, slave: ArmView) -> ExternalForce:
    """The programmed force on the slave's tool (``[slave] external_force``), checked now: a
    bad profile fails at build, not mid-run."""
    cfg = scenario.slave.external_force
    profiles = cfg if isinstance(cfg, list) else cfg.force
    space = "task" if isinstance(cfg, list) else cfg.space
    mapping = None
    if profiles and space == "joint" and _all_slide(slave):
        # a slide arm's tip Jacobian is constant: F = J (JᵀJ)⁻¹ τ once
        jac = slave.tip_jacobian().copy()
        mapping = jac @ np.linalg.inv(jac.T @ jac)
    external = ExternalForce(list(profiles), space, slave.n, scenario.base_dir, mapping)
    external.block(0, 1, scenario.scenario.control_period)
    return external


@dataclass
class System:
    """A scenario built once (see the module doc). Fields are read-only for callers."""

    scenario: Scenario
    world: World
    controllers: ControllerPair
    operator: Operator
    forward: Link
    backward: Link
    external: ExternalForce
    builds: tuple[SiteBuild, SiteBuild]
    dt: float
    n_ticks: int  # the scenario's duration in ticks (a Run may go on past it)
    substeps: int
    T1: float  # nominal forward delay (s), computed once
    T2: float  # nominal backward delay (s)
    clock: ChunkClock
    chunk_ticks: int = CHUNK_TICKS
    limits: Limits | None = None  # divergence bounds, resolved per arm (engine.divergence)
    contact_guard: ContactGuard | None = None

    @classmethod
    def build(cls, scenario: Scenario, *, chunk_ticks: int = CHUNK_TICKS) -> System:
        """Assemble world, controllers, links and operator; user errors → ScenarioError."""
        if chunk_ticks < 16 or chunk_ticks % 16:
            raise ValueError(f"chunk_ticks = {chunk_ticks}; expected a multiple of 16")
        stage = ["slave"]  # the scenario table being built: the key a build error names
        try:
            return cls._build(scenario, chunk_ticks, stage)
        except (ModelError, ConfigError) as exc:
            raise ScenarioError(str(exc), file=str(scenario.path or "<scenario>"),
                                key=_build_error_key(scenario, str(exc)) or stage[0]) from None

    @classmethod
    def _build(cls, scenario: Scenario, chunk_ticks: int, stage: list[str]) -> System:
        meta = scenario.scenario
        dt = meta.control_period
        n_ticks = meta.n_ticks
        rows = chunk_ticks
        file = str(scenario.path or "<scenario>")
        builds = (
            SiteBuild(scenario.master.arm, scenario.master.params, scenario.master.lock,
                      scenario.master.q0, scenario.master.qd0),
            SiteBuild(scenario.slave.arm, scenario.slave.params, scenario.slave.lock,
                      scenario.slave.q0, scenario.slave.qd0, scenario.slave.tool),
        )
        world = build_world(*builds, timestep=meta.physics_timestep,
                            hand_mass=_hand_mass(scenario, file),
                            environment=scenario.slave.environment)
        check_initial_state(scenario, world)  # a start already in contact / out of reach
        pair, clock, T1, T2 = build_pair(
            scenario, (world.master, world.master_spec, world.master_info),
            (world.slave, world.slave_spec, world.slave_info), rows, stage)
        dim = world.master.n if scenario.operator.space == "joint" else 2
        # nothing built here grows with the duration (the record streams in chunks, the links
        # compute their schedules as they go); only the delay ring grows with the delay bound,
        # checked in build_pair. n_ticks only checks that a trace covers the scenario's duration
        stage[0] = "channel"
        channel = build_channel(
            scenario.channel, dt=dt, n_ticks=n_ticks,
            forward_width=pair.master.layout.width, backward_width=pair.slave.layout.width,
            forward_initial=pair.master.outbox.copy(), backward_initial=pair.slave.outbox.copy(),
            seed=meta.seed, base_dir=scenario.base_dir,
        )
        # zero-delay lines exchange the same sample (core/channel/exchange.py): measure, send,
        # then receive within the tick
        channel = with_same_tick_links(channel)
        forward, backward = channel.forward, channel.backward
        stage[0] = "operator"
        operator = Operator(scenario.operator, dim=dim, dt=dt, n_ticks=rows,
                            base_dir=scenario.base_dir)
        stage[0] = "slave.external_force"
        external = build_external_force(scenario, world.slave)
        limits = resolve_limits(scenario, world)
        return cls(scenario=scenario, world=world, controllers=pair, operator=operator,
                   forward=forward, backward=backward, external=external, builds=builds,
                   dt=dt, n_ticks=n_ticks, substeps=meta.substeps, T1=T1, T2=T2,
                   clock=clock, chunk_ticks=chunk_ticks, limits=limits,
                   contact_guard=ContactGuard(world, limits))

    # ----------------------------------------------------------------------------------------
    def start(self, sink=None, stop=None, operator_source=None) -> Run:
        """A :class:`~teleop_sim.engine.run.Run` at tick 0 (the initial state, fresh seeds).

        ``sink`` receives the record chunk by chunk (default: kept in memory; an
        :class:`~teleop_sim.engine.store.H5Sink` writes it to a file while the run goes). Only one
        Run of a System is live at a time: starting another resets the shared world.
        ``stop`` (a :class:`~teleop_sim.engine.interrupt.StopFlag`) ends the run at the next 16-tick
        check once ``stop.requested``. ``operator_source(k, t)`` (live mode) gives tick k's
        muscle force in place of the scenario's profiles and task (engine step 6).
        """
        return Run(self, sink, stop, operator_source)

    def run(self, progress: ProgressCallback | None = None, stop=None, sink=None) -> Result:
        """Run the scenario's duration (or until divergence or ``stop.requested``) and return
        the evaluated :class:`~teleop_sim.engine.result.Result`. ``progress(k, n)`` is called ~100
        times."""
        from teleop_sim.engine.evaluate import evaluated

        run = self.start(sink, stop)
        n = self.n_ticks
        piece = max(16, n // 100)
        while run.k < n and not (run.diverged or run.interrupted):
            run.advance(min(piece, n - run.k))
            if progress is not None:
                progress(run.k, n)
        return evaluated(run.finish())


def run(scenario: Scenario, progress: ProgressCallback | None = None, stop=None) -> Result:
    """Build and run a scenario once, evaluated: ``teleop_sim.run(load_scenario(path))``."""
    return System.build(scenario).run(progress=progress, stop=stop)
