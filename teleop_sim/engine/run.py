"""The teleoperation loop as a :class:`Run`: one integer clock and a documented step order.

Clock: tick k = 0, 1, 2 ...; t_k = k·Δt with Δt = ``control_period``; each tick runs
``substeps = control_period / physics_timestep`` MuJoCo steps with the controls held (zero-order
hold). Delays in seconds become tick counts once, in the channel.

Step order of tick k (MuJoCo's Euler ``mj_step`` split into ``mj_step1`` / ``mj_step2``):

1. ``mj_step1``: kinematics and velocity-dependent terms of the state (q_k, q̇_k).
2. zero-delay links only (same-sample exchange, :mod:`teleop_sim.core.channel.exchange`): the
   sender's ``measure(k, t)`` writes its tick-k measurements into its outbox and the link sends
   it now.
3. ``forward.receive(k)``, ``backward.receive(k)``: newest packets arrived by t_k (on a
   zero-delay link: the packet of step 2).
4. master controller, then slave controller: each reads its own arm (q_k, q̇_k, tip pose, and the
   interaction force and q̈ of step k−1 — a force sensor reads the last physics step) plus its
   inbox, and writes torques τ_k and its outbox; then the torque limits clip τ_k.
5. delayed links: ``forward.send(k, outbox_m)``, ``backward.send(k, outbox_s)`` (so a delay of
   d > 0 seconds is seen ceil(d/Δt) ticks later, at least the next tick).
6. operator force on the hand (muscle profile/task script − hand damping and stiffness),
   programmed environment force on the tool, Python-side environment forces. With an
   operator source (live mode: a device, :mod:`teleop_sim.apps.live`) the source's force of
   tick k is the muscle force τ_op of tick k (its row of ``operator.muscle``) in place of the
   profiles and task; the hand impedance and the mapping onto the hand are the same.
7. ``mj_step2`` (acceleration, sensors f_k, integration to q_{k+1}); then substeps − 1 more
   ``mj_step``.
8. record tick k into the current chunk: (q_k, q̇_k) as read in 1 and τ_k, q̈_k, f_k, tip pose
   of step 7 (all in ``sensordata``), what each side received in 3 and the links' figures.
   A full chunk is cut into named signals and handed to the sink (:mod:`teleop_sim.engine.record`).
9. divergence check (every 16 ticks, and at :meth:`Run.finish` for the last tick): a
   non-finite state, a joint beyond ``[limits]`` or a MuJoCo instability warning stops the run
   and marks it diverged; the run keeps every tick up to the first offending one. A stop
   request (SIGINT/SIGTERM) ends the run at the same check.

The check runs every 16 ticks rather than every tick because it is not free and a diverging
state stays out of bounds; the first bad tick is then found in the recorded rows. Checking on
the clock (k % 16 == 0), not per call, makes a Run stepped one tick at a time record exactly
what ``system.run()`` records.

How far a Run goes: as far as its caller advances it. ``system.run()`` advances it to the
scenario's duration; a Run advanced past it keeps going (operator profiles, external forces and
the record are made per chunk), ``completed`` meaning "reached the scenario's duration".
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from teleop_sim.core.operator import Perception
from teleop_sim.engine.record import (
    Chunk,
    MemorySink,
    chunk_geometry,
    chunk_signals,
    env_joint_slice,
)
from teleop_sim.engine.result import Result

if TYPE_CHECKING:
    from teleop_sim.core.world import World

System = Any  # a teleop_sim.engine.system.System (which imports this module, not the reverse)

_BAD_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
)


class Run:
    """One run of a :class:`~teleop_sim.engine.system.System`, stepped by its caller.

    ``run.step()`` runs one tick, ``run.advance(n)`` n ticks (fewer if the run diverges),
    ``run.finish()`` returns the :class:`~teleop_sim.engine.result.Result` (not yet evaluated: see
    :func:`teleop_sim.engine.evaluate.evaluate`). ``run.k`` is the next tick to run.
    """

    def __init__(self, system: System, sink=None, stop=None,
                 operator_source: Callable[[int, float], Any] | None = None) -> None:
        self.system = system
        # live mode: source(k, t) gives tick k's muscle force τ_op (operator space, (dim,)),
        # read at step 6 after the state of tick k is known; None: the scenario's operator
        self.operator_source = operator_source
        self.sink = MemorySink() if sink is None else sink
        # a stop request (SIGINT/SIGTERM, :mod:`teleop_sim.engine.interrupt`) ends the run at the
        # next 16-tick check, keeping the ticks done, marked ``interrupted``
        self.stop = stop
        self.interrupted = False
        sc = system.scenario
        world = system.world
        self.k = 0
        self.diverged = False
        self.reason = ""
        self.wall_time_s = 0.0
        self._checked = -1  # last tick whose end state passed the divergence check
        self._finished = False
        self._tail: tuple[int, np.ndarray] | None = None  # last rows of the previous chunk

        # back to the initial state: world, controllers, links, operator
        world.reset(*system.builds)
        pair = system.controllers
        pair.master.reset()
        pair.slave.reset()
        system.forward.reset()
        system.backward.reset()
        self.perception = _perception(system)
        mujoco.mj_forward(world.model, world.data)  # kinematics of the initial state
        system.operator.reset(self.perception.master_x.copy())
        self._push = _hand_force_mapper(system)
        self._static_hand = _hand_forces_are_static(system) and operator_source is None
        m = world.model
        every = max(1, round(1.0 / (sc.output.rerun_geometry_rate * system.dt)))
        self.chunk = Chunk.allocate(m, system.chunk_ticks, system.forward.width,
                                    system.backward.width, every)
        self._env_slice = env_joint_slice(m)
        self._warn_ids = list(_BAD_WARNINGS)
        self._warn0 = int(world.data.warning.number[self._warn_ids].sum())
        self._begin_chunk(0)

    # ------------------------------------------------------------------------------------
    def _begin_chunk(self, k0: int) -> None:
        """Point every per-chunk table at ticks k0 .. k0 + rows − 1."""
        system = self.system
        chunk = self.chunk
        chunk.k0, chunk.filled = k0, 0
        rows = chunk.rows
        system.clock.k0 = k0  # every controller writes tick k's traces at row k - k0
        for ctl in (system.controllers.master, system.controllers.slave):
            for arr in ctl.traces.values():
                arr.fill(0.0)
        op = system.operator
        if k0 > 0:
            op.begin_chunk(k0)
        self._tool, self._tool_joint = system.external.block(k0, rows, system.dt)
        chunk.tool[:] = self._tool
        if self._static_hand:
            # a function of time only: the whole chunk's hand forces at once
            push = self._push
            self._hand_table = np.array([push(op.muscle[i]).copy() for i in range(rows)])
        else:
            self._hand_table = None

    def _flush(self) -> None:
        """Cut the chunk's rows into named signals and hand them to the sink."""
        chunk = self.chunk
        system = self.system
        n = chunk.filled
        if self._hand_table is not None:
            chunk.hand[:n] = self._hand_table[:n]
        if self._tool_joint is not None:
            chunk.tool[:n] = self._tool[:n]
        signals = chunk_signals(chunk, n, world=system.world, dt=system.dt,
                                controllers=system.controllers, operator=system.operator,
                                env_slice=self._env_slice)
        self.sink.append(signals, chunk_geometry(chunk, system.dt))
        self._tail = (chunk.k0 + n - 16, chunk.sensordata[n - 16:n].copy()) if n >= 16 else None

    # ------------------------------------------------------------------------------------
    def step(self) -> bool:
        """Run one tick; False if the run has diverged (then nothing was run)."""
        return self.advance(1) == 1

    def advance(self, n: int) -> int:
        """Run up to ``n`` ticks; returns how many ran (fewer only if the run diverged)."""
        if self._finished:
            raise RuntimeError("this run is finished; start another with system.start()")
        wall0 = time.perf_counter()
        done = 0
        while done < n and not (self.diverged or self.interrupted):
            chunk = self.chunk
            end = min(self.k + (n - done), chunk.k0 + chunk.rows)
            k_start = self.k
            self._ticks(end)
            done += self.k - k_start
            if self.k == chunk.k0 + chunk.rows and not (self.diverged or self.interrupted):
                self._flush()
                self._begin_chunk(self.k)
        self.wall_time_s += time.perf_counter() - wall0
        return done

    def _ticks(self, end: int) -> None:
        """Ticks self.k .. end − 1, all inside the current chunk (see the module's step order)."""
        system = self.system
        sc = system.scenario
        world = system.world
        m, d = world.model, world.data
        mv, sv = world.master, world.slave
        dt = system.dt
        chunk = self.chunk
        k0 = chunk.k0
        fwd, bwd = system.forward, system.backward
        # same-sample links send before the controllers step (teleop_sim.core.channel.exchange)
        fwd_now = getattr(fwd, "same_tick", False)
        bwd_now = getattr(bwd, "same_tick", False)
        master, slave = system.controllers.master, system.controllers.slave
        limits = [(v.ctrl, lim) for v, lim in ((mv, sc.master.torque_limit),
                                               (sv, sc.slave.torque_limit)) if lim is not None]
        op = system.operator
        source = self.operator_source
        perception = self.perception
        joint_space = sc.operator.space == "joint"
        vision = perception.slave_x is not None
        # in task space the felt force is a live view of MjData (LoopPerception.create)
        map_felt_force = perception.needs_force and joint_space
        hand_force = d.xfrc_applied[mv.body, :3]
        tool_force = d.xfrc_applied[sv.body, :3]
        hand_table = self._hand_table
        push = self._push
        tool_table, tool_joint = self._tool, self._tool_joint
        write_tool = system.external.active and tool_joint is None
        env_apply = world.environment.apply if world.environment is not None else None
        extra_steps = range(system.substeps - 1)  # full mj_steps after the tick's mj_step2
        geometry_every = chunk.geometry_every
        rec_sd, rec_qacc, rec_hand = chunk.sensordata, chunk.qacc, chunk.hand
        rec_rx_f, rec_rx_b, rec_stats = chunk.rx_fwd, chunk.rx_bwd, chunk.link_stats
        sensordata, qacc = d.sensordata, d.qacc
        step1, step2, mj_step = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step

        k = self.k
        while k < end:
            t = k * dt
            i = k - k0  # this tick's row in the chunk
            # 1. state of tick k
            step1(m, d)
            # 2. zero-delay links (same-sample exchange, teleop_sim.core.channel.exchange): the
            # sender's tick-k measurements go out before either controller computes
            if fwd_now:
                master.measure(k, t)
                fwd.send(k, master.outbox)
            if bwd_now:
                slave.measure(k, t)
                bwd.send(k, slave.outbox)
            # 3. newest packets arrived by t_k (on a zero-delay link: the packet of step 2)
            rx_f = fwd.receive(k)
            rx_b = bwd.receive(k)
            rec_rx_f[i] = rx_f
            rec_rx_b[i] = rx_b
            # 4. controllers write their torques straight into MjData.ctrl (tau is a view)
            master.step(k, t, rx_b)
            slave.step(k, t, rx_f)
            for ctrl, lim in limits:
                np.clip(ctrl, -lim, lim, out=ctrl)
            # 5. the outboxes leave on the delayed links
            if not fwd_now:
                fwd.send(k, master.outbox)
            if not bwd_now:
                bwd.send(k, slave.outbox)
            rec_stats[i, 0:3] = fwd.stats(k)
            rec_stats[i, 3:6] = bwd.stats(k)
            # 6. operator, programmed and Python-side environment forces
            if hand_table is not None:
                hand_force[:] = hand_table[i]
            else:
                if source is not None:
                    # live mode: the device's force is this tick's muscle force (engine step 6)
                    op.muscle[i] = source(k, t)
                perception.t = t
                if vision:
                    if joint_space:
                        perception.slave_x[:] = sv.q
                    else:
                        perception.update_task(mv, sv)
                if map_felt_force:
                    perception.update_joint_force(mv)
                if joint_space:
                    hand_force[:] = push(op.force(k, perception))
                else:
                    # the planar tip force is the hand body's world force (x, y, 0)
                    fx, fy = op.force_values(k, perception)
                    hand_force[0] = fx
                    hand_force[1] = fy
                rec_hand[i] = hand_force
            if write_tool:
                tool_force[:] = tool_table[i]
            elif tool_joint is not None:
                # joint-space environment torques on a rotary arm: the tip force with JᵀF = τ
                # depends on q, so it is mapped here (and kept for the record)
                tool_table[i] = sv.task_to_body_force(tool_joint[i])
                tool_force[:] = tool_table[i]
            if env_apply is not None:
                env_apply(d)
            # 7. physics
            step2(m, d)
            # 8. record tick k
            rec_sd[i] = sensordata
            rec_qacc[i] = qacc
            if k % geometry_every == 0:
                g = chunk.geometry_row(k)
                chunk.geom_xpos[g] = d.xpos
                chunk.geom_xquat[g] = d.xquat
            for _ in extra_steps:
                mj_step(m, d)
            k += 1
            chunk.filled = i + 1
            # 9. divergence and stop requests, on the clock
            if (k - 1) & 15 == 0 and self._check(k - 1):
                break
        self.k = k

    # ------------------------------------------------------------------------------------
    def _check(self, k: int) -> bool:
        """Divergence check after tick k; on a hit, trims the record and marks the run."""
        d = self.system.world.data
        self._checked = k
        lim = self.system.limits  # resolved per arm (teleop_sim.engine.divergence)
        qpos, qvel = d.qpos, d.qvel
        vv = float(qvel @ qvel)
        qq = float(qpos @ qpos)
        # ‖·‖² is a cheap pre-filter (‖x‖ >= max|x_i|); the exact per-joint test follows
        if (not (math.isfinite(vv) and math.isfinite(qq)) or vv > lim.max_abs_qd ** 2
                or qq > lim.max_abs_q ** 2) and _limit_violation(lim, qpos, qvel) is not None:
            self._diverge(*self._first_bad_tick(k))
            return True
        if int(d.warning.number[self._warn_ids].sum()) != self._warn0:
            self._diverge(k + 1, f"MuJoCo instability warning at t = {k * self.system.dt:.4f} s")
            return True
        # absurd contact force, tool through an object (teleop_sim.engine.divergence): tick k kept
        why = self.system.contact_guard.check(d)
        if why is not None:
            self._diverge(k + 1, f"{why} at t = {k * self.system.dt:.4f} s")
            return True
        if self.stop is not None and self.stop.requested:
            self.interrupted = True  # tick k is recorded and kept
            return True
        return False

    def _diverge(self, n_keep: int, reason: str) -> None:
        """Keep ticks 0 .. n_keep − 1 and mark the run diverged."""
        self.diverged = True
        self.reason = reason
        self._diverged_at = self.k_last_checked = self._checked
        chunk = self.chunk
        if n_keep < chunk.k0:
            self.sink.truncate(n_keep)
            chunk.filled = 0
        else:
            chunk.filled = n_keep - chunk.k0
        self._n_keep = n_keep

    def _recorded_row(self, j: int) -> np.ndarray | None:
        chunk = self.chunk
        if j >= chunk.k0:
            return chunk.sensordata[j - chunk.k0]
        if self._tail is not None and self._tail[0] <= j:
            return self._tail[1][j - self._tail[0]]
        return None

    def _first_bad_tick(self, k: int) -> tuple[int, str]:
        """(ticks to keep, reason) after a divergence detected after tick k.

        The recorded q, q̇ of ticks k−15 .. k are scanned for the first out-of-limits one; if
        all are fine, the bad state is the one after tick k's step.
        """
        world, lim, dt = self.system.world, self.system.limits, self.system.dt
        for j in range(max(0, k - 15), k + 1):
            row = self._recorded_row(j)
            if row is None:
                continue
            for view in (world.master, world.slave):
                why = _limit_violation(lim, row[view.rec_q], row[view.rec_qd])
                if why is not None:
                    return j, f"{why} at t = {j * dt:.4f} s"
        d = world.data
        why = _limit_violation(lim, d.qpos, d.qvel)
        return k + 1, f"{why} after the step at t = {k * dt:.4f} s"

    # ------------------------------------------------------------------------------------
    def finish(self) -> Result:
        """End the run: check the last tick, write the last chunk, return the Result."""
        if self._finished:
            raise RuntimeError("finish() was already called on this run")
        system = self.system
        if not self.diverged and self.k > 0 and self._checked != self.k - 1:
            self._check(self.k - 1)
        self._flush()
        self._finished = True
        n = self.k if not self.diverged else self._n_keep
        dt = system.dt
        events = [{"t": t, "event": "phase", "detail": p} for t, p in system.operator.events]
        if self.diverged:
            events.append({"t": self._diverged_at * dt, "event": "diverged",
                           "detail": self.reason})
        if self.interrupted:
            events.append({"t": (n - 1) * dt, "event": "interrupted",
                           "detail": f"{self.stop.signal_name} after {n} of "
                                     f"{system.n_ticks} ticks"})
        pair = system.controllers
        info = {
            "dt": dt,
            "T1": system.T1,
            "T2": system.T2,
            "position_scale": float(pair.position_scale),  # declared by the family
            "force_scale": float(pair.force_scale),
            "completion_time": float(system.operator.done_time),
        }
        every = self.chunk.geometry_every
        self.sink.close(geometry_rows=(n - 1) // every + 1 if n else 0,
                        attrs={"ticks": n, **info})
        arrays, geometry = self.sink.arrays(), self.sink.geometry()
        res = Result(scenario=system.scenario, arrays=arrays,
                     completed=not (self.diverged or self.interrupted) and n >= system.n_ticks,
                     diverged=self.diverged, diverged_reason=self.reason, sim_time_s=n * dt,
                     wall_time_s=self.wall_time_s, events=events, info=info,
                     geometry=geometry, world=system.world, interrupted=self.interrupted)
        from teleop_sim.engine.events import collect_events

        # one list of events for metrics.json and the recording (contact begins/ends included)
        res.events = collect_events(res)
        return res


# --------------------------------------------------------------------------------------------
def _limit_violation(lim, q: np.ndarray, qd: np.ndarray) -> str | None:
    """Why (q, q̇) is out of ``[limits]`` (non-finite, |q_i| > max_abs_q, |q̇_i| >
    max_abs_qd), or None when it is within them."""
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        return "non-finite state"
    if np.max(np.abs(q), initial=0.0) > lim.max_abs_q:
        return f"|q| exceeded {lim.max_abs_q}"
    if np.max(np.abs(qd), initial=0.0) > lim.max_abs_qd:
        return f"|q̇| exceeded {lim.max_abs_qd}"
    return None


def _perception(system: System) -> LoopPerception:
    sc = system.scenario
    vision = bool(getattr(getattr(sc.operator, "task", None), "vision", False))
    # only a task operator's guards read the felt force; profiles and the passive hand
    # impedance do not, so the per-tick force mapping is skipped for them
    return LoopPerception.create(system.world, sc.operator.space, vision,
                                 needs_force=sc.operator.task is not None)


def _hand_forces_are_static(system: System) -> bool:
    """True when the hand force depends on time only: profile-only operators (no task script,
    no hand damping or stiffness) whose force mapping is constant (task space, or slide
    joints). The run then makes each chunk's hand forces at once."""
    cfg = system.scenario.operator
    imp = cfg.impedance
    passive = any(np.any(np.asarray(v, dtype=float) != 0) for v in (imp.damping, imp.stiffness))
    view = system.world.master
    constant = cfg.space == "task" or all(
        jt == int(mujoco.mjtJoint.mjJNT_SLIDE) for jt in view.joint_types)
    return cfg.task is None and not passive and constant


def _hand_force_mapper(system: System) -> Callable[[np.ndarray], np.ndarray]:
    """Map the operator's force (its space) to the world force on the hand body (3,)."""
    view = system.world.master
    if system.scenario.operator.space == "task":
        buf = np.zeros(3)

        def task(f: np.ndarray) -> np.ndarray:
            buf[0] = f[0]
            buf[1] = f[1]
            return buf

        return task
    slide = all(jt == int(mujoco.mjtJoint.mjJNT_SLIDE) for jt in view.joint_types)
    if slide:
        # a slide arm's tip Jacobian is constant: precompute F = J (JᵀJ)⁻¹ τ once
        jac = view.tip_jacobian().copy()
        mapping = jac @ np.linalg.inv(jac.T @ jac)
        if view.n == 1:
            col = mapping[:, 0].copy()
            return lambda f: col * float(f[0])
        return lambda f: mapping @ f
    return view.task_to_body_force


class LoopPerception(Perception):
    """The run's :class:`~teleop_sim.core.operator.Perception`, filled in place every tick.

    In task space the master's position and velocity are views of ``site_xpos`` and of the
    ``tip_vel`` sensor (the master's base is the world origin, and both are current after
    ``mj_step1``), so they need no per-tick update; the slave (vision) needs its base offset
    subtracted, the felt force a rotation.
    """

    needs_force: bool = True

    @classmethod
    def create(cls, world: World, space: str, vision: bool, needs_force: bool) -> LoopPerception:
        mv, sv = world.master, world.slave
        if space == "joint":
            master_x, master_xd = mv.q, mv.qd
            master_f = np.zeros(mv.n)
        else:
            if np.any(mv.base != 0):
                raise ValueError("the master's base must be the world origin")
            d = world.data
            master_x = d.site_xpos[mv.tip_site, :2]
            master_xd = d.sensordata[mv.vel_adr:mv.vel_adr + 2]
            master_f = mv.force_buffer()[:2]  # a view of MjData: current with no copy
        slave_dim = mv.n if space == "joint" else 2  # the slave seen in the operator's space
        p = cls(t=0.0, master_x=master_x, master_xd=master_xd, master_f=master_f,
                slave_x=np.zeros(slave_dim) if vision else None)
        p.needs_force = needs_force
        p._slave_tip = world.data.site_xpos[sv.tip_site, :2]
        p._slave_base = sv.base[:2].copy()
        if space != "joint":
            p.update_task(mv, sv)
        return p

    def update_task(self, mv, sv) -> None:
        if self.slave_x is not None:
            np.subtract(self._slave_tip, self._slave_base, out=self.slave_x)

    def update_joint_force(self, mv) -> None:
        """Joint-space operator: the felt force mapped to the joints, Jᵀ f (in task space
        ``master_f`` is a view of the world force itself and needs no update)."""
        # what the operator feels: the force the master exerts on the hand (Perception's
        # convention); Imaida's f_m is its negative
        self.master_f[:] = mv.generalized(mv.force_world())
