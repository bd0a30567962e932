"""The tick loop of one site (:class:`SiteRun`): the step order of :mod:`teleop_sim.engine.run`,
restricted to the arm, controller half and inputs this process has.

Tick k of side S (t = k·Δt), with ``inbound`` the link from the peer, ``outbound`` to it:

0. with a pacer: wait for the tick's wall-clock deadline (``pacer.wait(k)``, absolute
   deadlines, :mod:`teleop_sim.engine.pacing`);
1. ``mj_step1`` (state q_k, q̇_k of this site);
2. ``inbound.receive(k)``: the newest packet arrived by tick k (its initial outbox before any);
3. this side's controller: ``step(k, t, inbox)`` writes τ_k; the torque limit clips it;
4. ``outbound.send(k, outbox)``;
5. master: the operator's force on the hand; slave: the programmed force on the tool and the
   Python-side environment forces;
6. ``mj_step2`` (+ substeps − 1 ``mj_step``); 7. record tick k;
8. every 16 ticks (on the clock, as in-process): divergence (this site's state against the
   bounds of both arms, MuJoCo warnings, the slave's contact guard), a stop request, and
   ``poll()`` — the session's watchdog and the peer's messages: a non-empty answer ends the run
   at that tick (``stopped_by_peer``, the reason kept).

A zero-delay line is an ordinary one-tick line here: across processes nothing can be exchanged
within a tick (the links of a split run never claim ``same_tick``).

What the site records (its own signals, named as in :mod:`teleop_sim.engine.record`): ``<side>.q`` …
``<side>.f_joint``, ``<side>.received.<sig>``, ``<side>.ctrl.<name>``; the master adds
``operator.muscle`` and ``operator.hand_force``, the slave ``slave.external_force`` and
``env.q``; the receiving end of each line adds ``channel.<line>_age`` (per tick) and, at
:meth:`SiteRun.finish`, ``channel.<line>_delay`` / ``_lost`` of the packets sent at ticks
0 … N−1, from the link's ``packet_log`` (a receiver knows a packet's delay only when it
arrives). :func:`teleop_sim.engine.site_merge.merge_sites` joins the two sites' parts into one
:class:`~teleop_sim.engine.result.Result`. The site record is kept in memory (a split run is paced
to
the wall clock: an hour is 3.6·10⁶ ticks, a few hundred MB for a 2-DOF pair).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import mujoco
import numpy as np

from teleop_sim.engine.record import Chunk, MemorySink, arm_signals, env_joint_slice
from teleop_sim.engine.run import (
    _BAD_WARNINGS,
    LoopPerception,
    _hand_force_mapper,
    _hand_forces_are_static,
    _limit_violation,
)
from teleop_sim.engine.site import SiteSystem

LINE_IN = {"master": "bwd", "slave": "fwd"}  # the line a side receives on


class SiteLink(Protocol):
    """What a site run needs of its links (the ends in :mod:`teleop_sim.core.channel.udp_link`:
    a sender, a receiver)."""

    def receive(self, k: int) -> np.ndarray: ...

    def send(self, k: int, payload: np.ndarray) -> None: ...

    def held_age(self, k: int) -> float: ...

    def packet_log(self, n: int) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass
class SitePart:
    """What one site ran: its signals (arrays of N rows), how it ended, its events."""

    side: str
    arrays: dict[str, np.ndarray]
    ticks: int
    diverged: bool = False
    diverged_reason: str = ""
    interrupted: bool = False
    stopped_by_peer: str = ""
    wall_time_s: float = 0.0
    events: list[dict] = field(default_factory=list)
    completion_time: float = float("nan")


class _OwnWorld:
    """The two-arm shape :class:`LoopPerception` reads, with this site's arm on both sides
    (vision is refused in split runs, so the slave entry is never read)."""

    def __init__(self, world) -> None:
        self.model, self.data = world.model, world.data
        self.master = self.slave = world.view


class SiteRun:
    """One run of a :class:`~teleop_sim.engine.site.SiteSystem`, stepped by its caller (see the
    module doc). ``run.k`` is the next tick."""

    def __init__(self, system: SiteSystem, inbound: SiteLink, outbound: SiteLink, *,
                 pacer: Any = None, stop: Any = None,
                 poll: Callable[[int], str | None] | None = None) -> None:
        self.system = system
        self.inbound, self.outbound = inbound, outbound
        self.pacer, self.stop, self.poll = pacer, stop, poll
        self.sink = MemorySink()
        self.k = 0
        self.diverged = self.interrupted = False
        self.reason = ""
        self.stopped_by_peer = ""
        self.wall_time_s = 0.0
        self._checked = -1
        self._n_keep: int | None = None
        self._finished = False
        world = system.world
        world.reset(system.site_build)
        system.controller.reset()
        m = world.model
        self._master = system.side == "master"
        if self._master:
            sc = system.scenario
            self.perception = LoopPerception.create(_OwnWorld(world), sc.operator.space, False,
                                                    needs_force=sc.operator.task is not None)
            mujoco.mj_forward(m, world.data)
            system.operator.reset(self.perception.master_x.copy())
            self._push = _hand_force_mapper(system)
            self._static_hand = _hand_forces_are_static(system)
        every = max(1, round(1.0 / (system.scenario.output.rerun_geometry_rate * system.dt)))
        w_in = system.inbound_width
        w_out = system.outbound_width
        fw, bw = (w_out, w_in) if self._master else (w_in, w_out)
        self.chunk = Chunk.allocate(m, system.chunk_ticks, fw, bw, every)
        self._env_slice = env_joint_slice(m) if not self._master else None
        self._warn_ids = list(_BAD_WARNINGS)
        self._warn0 = int(world.data.warning.number[self._warn_ids].sum())
        self._begin_chunk(0)

    # ------------------------------------------------------------------------------------
    def _begin_chunk(self, k0: int) -> None:
        system, chunk = self.system, self.chunk
        chunk.k0, chunk.filled = k0, 0
        rows = chunk.rows
        system.clock.k0 = k0
        for arr in system.controller.traces.values():
            arr.fill(0.0)
        self._hand_table = None
        self._tool = self._tool_joint = None
        if self._master:
            op = system.operator
            if k0 > 0:
                op.begin_chunk(k0)
            if self._static_hand:
                push = self._push
                self._hand_table = np.array([push(op.muscle[i]).copy() for i in range(rows)])
        else:
            self._tool, self._tool_joint = system.external.block(k0, rows, system.dt)
            chunk.tool[:] = self._tool

    def _flush(self) -> None:
        chunk, n = self.chunk, self.chunk.filled
        if self._hand_table is not None:
            chunk.hand[:n] = self._hand_table[:n]
        if self._tool_joint is not None:
            chunk.tool[:n] = self._tool[:n]
        self.sink.append(self._signals(n), {})

    def _signals(self, n: int) -> dict[str, np.ndarray]:
        """The site's named signals of the chunk's first n rows (see the module doc)."""
        system, chunk = self.system, self.chunk
        side, view = system.side, system.world.view
        sd = chunk.sensordata[:n]
        a: dict[str, np.ndarray] = {"t": (np.arange(n) + chunk.k0) * system.dt}
        a.update(arm_signals(side, view, chunk, n))
        rx = chunk.rx_bwd if self._master else chunk.rx_fwd
        layout = system.controller.peer
        for sig in layout.names():
            a[f"{side}.received.{sig}"] = rx[:n, layout[sig]].copy()
        a[f"channel.{LINE_IN[side]}_age"] = chunk.link_stats[:n, 2].copy()
        if self._master:
            a["operator.muscle"] = np.asarray(system.operator.muscle[:n], dtype=float).copy()
            a["operator.hand_force"] = chunk.hand[:n].copy()
        else:
            a["slave.external_force"] = chunk.tool[:n, :2].copy()
            if self._env_slice is not None:
                a["env.q"] = sd[:, self._env_slice].copy()
        for name, arr in system.controller.traces.items():
            a[f"{side}.ctrl.{name}"] = np.asarray(arr[:n]).copy()
        return a

    # ------------------------------------------------------------------------------------
    @property
    def ended(self) -> bool:
        return self.diverged or self.interrupted or bool(self.stopped_by_peer)

    def advance(self, n: int) -> int:
        """Run up to ``n`` ticks; returns how many ran (fewer if the run ended)."""
        if self._finished:
            raise RuntimeError("this site run is finished")
        wall0 = time.perf_counter()
        done = 0
        while done < n and not self.ended:
            chunk = self.chunk
            end = min(self.k + (n - done), chunk.k0 + chunk.rows)
            k_start = self.k
            self._ticks(end)
            done += self.k - k_start
            if self.k == chunk.k0 + chunk.rows and not self.ended:
                self._flush()
                self._begin_chunk(self.k)
        self.wall_time_s += time.perf_counter() - wall0
        return done

    def _ticks(self, end: int) -> None:
        """Ticks self.k .. end − 1, inside the current chunk (the module doc's order)."""
        system = self.system
        sc = system.scenario
        world = system.world
        m, d = world.model, world.data
        view = world.view
        dt = system.dt
        chunk = self.chunk
        k0 = chunk.k0
        inbound, outbound = self.inbound, self.outbound
        ctl = system.controller
        side_cfg = sc.master if self._master else sc.slave
        lim = side_cfg.torque_limit
        pacer = self.pacer
        rec_rx = chunk.rx_bwd if self._master else chunk.rx_fwd
        rec_stats, rec_sd, rec_qacc = chunk.link_stats, chunk.sensordata, chunk.qacc
        geometry_every = chunk.geometry_every
        sensordata, qacc = d.sensordata, d.qacc
        step1, step2, mj_step = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step
        extra_steps = range(system.substeps - 1)
        master = self._master
        if master:
            op = system.operator
            perception = self.perception
            joint_space = sc.operator.space == "joint"
            map_felt_force = perception.needs_force and joint_space
            hand_force = d.xfrc_applied[view.body, :3]
            hand_table, push, rec_hand = self._hand_table, self._push, chunk.hand
        else:
            tool_force = d.xfrc_applied[view.body, :3]
            tool_table, tool_joint = self._tool, self._tool_joint
            write_tool = system.external.active and tool_joint is None
            env_apply = world.environment.apply if world.environment is not None else None

        k = self.k
        while k < end:
            t = k * dt
            i = k - k0
            if pacer is not None:
                pacer.wait(k)  # 0. the tick's wall-clock deadline
            step1(m, d)  # 1.
            rx = inbound.receive(k)  # 2.
            rec_rx[i] = rx
            ctl.step(k, t, rx)  # 3.
            if lim is not None:
                np.clip(view.ctrl, -lim, lim, out=view.ctrl)
            outbound.send(k, ctl.outbox)  # 4.
            rec_stats[i, 2] = inbound.held_age(k)
            if master:  # 5. the operator's force on the hand
                if hand_table is not None:
                    hand_force[:] = hand_table[i]
                else:
                    perception.t = t
                    if map_felt_force:
                        perception.update_joint_force(view)
                    if joint_space:
                        hand_force[:] = push(op.force(k, perception))
                    else:
                        fx, fy = op.force_values(k, perception)
                        hand_force[0] = fx
                        hand_force[1] = fy
                    rec_hand[i] = hand_force
            else:  # 5. programmed and Python-side environment forces
                if write_tool:
                    tool_force[:] = tool_table[i]
                elif tool_joint is not None:
                    tool_table[i] = view.task_to_body_force(tool_joint[i])
                    tool_force[:] = tool_table[i]
                if env_apply is not None:
                    env_apply(d)
            step2(m, d)  # 6.
            rec_sd[i] = sensordata  # 7.
            rec_qacc[i] = qacc
            if k % geometry_every == 0:
                g = chunk.geometry_row(k)
                chunk.geom_xpos[g] = d.xpos
                chunk.geom_xquat[g] = d.xquat
            for _ in extra_steps:
                mj_step(m, d)
            k += 1
            chunk.filled = i + 1
            if (k - 1) & 15 == 0 and self._check(k - 1):  # 8.
                break
        self.k = k

    def _check(self, k: int) -> bool:
        """The 16-tick check after tick k (divergence, stop request, the session's poll)."""
        system = self.system
        d = system.world.data
        self._checked = k
        why = _limit_violation(system.limits, d.qpos, d.qvel)
        if why is None and int(d.warning.number[self._warn_ids].sum()) != self._warn0:
            why = "MuJoCo instability warning"
        if why is None and system.contact_guard is not None:
            why = system.contact_guard.check(d)
        if why is not None:
            # this site's first bad tick is not searched as in-process: the state after tick
            # k is out, tick k is kept (at most 15 ticks more than the in-process run keeps)
            self.diverged = True
            self.reason = f"{system.side}: {why} at t = {k * system.dt:.4f} s"
            self._n_keep = k + 1
            return True
        if self.stop is not None and self.stop.requested:
            self.interrupted = True
            return True
        if self.poll is not None:
            msg = self.poll(k)
            if msg:
                self.stopped_by_peer = msg
                return True
        return False

    # ------------------------------------------------------------------------------------
    def halt(self) -> None:
        """Stop safely: zero this arm's motor commands (a run that ended early)."""
        self.system.world.view.ctrl[:] = 0.0

    def finish(self) -> SitePart:
        """End the run: flush the record, add the inbound line's packet log, return it."""
        if self._finished:
            raise RuntimeError("finish() was already called on this site run")
        if not self.ended and self.k > 0 and self._checked != self.k - 1:
            self._check(self.k - 1)
        if self.chunk.filled:
            self._flush()
        self._finished = True
        arrays = self.sink.arrays()
        n = int(arrays["t"].shape[0]) if arrays else 0
        if self._n_keep is not None and self._n_keep < n:
            arrays = {name: arr[:self._n_keep] for name, arr in arrays.items()}
            n = self._n_keep
        line = LINE_IN[self.system.side]
        delay, lost = self.inbound.packet_log(n)
        arrays[f"channel.{line}_delay"] = np.asarray(delay, dtype=float)[:n]
        arrays[f"channel.{line}_lost"] = np.asarray(lost, dtype=float)[:n]
        system = self.system
        events = []
        op = system.operator
        if op is not None:
            events = [{"t": t, "event": "phase", "detail": p} for t, p in op.events]
        if self.diverged:
            events.append({"t": (n - 1) * system.dt, "event": "diverged",
                           "detail": self.reason})
        return SitePart(side=system.side, arrays=arrays, ticks=n, diverged=self.diverged,
                        diverged_reason=self.reason, interrupted=self.interrupted,
                        stopped_by_peer=self.stopped_by_peer, wall_time_s=self.wall_time_s,
                        events=events,
                        completion_time=float(op.done_time) if op is not None else float("nan"))
