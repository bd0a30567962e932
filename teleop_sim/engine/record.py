"""The run's record: raw per-tick rows in chunks, cut into named signals chunk by chunk.

The engine writes each tick's raw rows (MuJoCo's ``sensordata`` and ``qacc``, the hand force,
what each side received, the channel's per-packet figures) into a :class:`Chunk` of
``rows`` ticks. When the chunk is full (and at the end of the run) :func:`chunk_signals` cuts
it into **named signals** and hands them to a sink (in memory, or an HDF5 file written while
the run goes: :mod:`teleop_sim.engine.store`); then the chunk is reused. Memory does not grow with
the run's length. The same names serve as HDF5 datasets, npz keys, Rerun entity paths and
metric inputs:

==========================  =========  =====================================================
name                        shape      meaning
==========================  =========  =====================================================
``t``                       (N,)       t_k = k·Δt, s
``master.q`` ``slave.q``    (N, n)     joint positions (rad or m) at tick k
``*.qd`` ``*.qdd``          (N, n)     joint velocities; accelerations of step k
``*.tau``                   (N, n)     actuator torques/forces τ_k (N·m or N)
``*.x`` ``*.xd``            (N, 2)     tip position / velocity in the arm's base frame (m, m/s)
``master.f``                (N, 2)     force the operator applies to the master tip (world xy)
``slave.f``                 (N, 2)     force the slave tip exerts on the environment (world xy)
``*.f3``                    (N, 3)     the same with z (3-D arms such as the Omni)
``*.f_joint``               (N, n)     the same mapped to joint space, Jᵀf
``slave.received.<sig>``    (N, ·)     master signal as received by the slave (and vice versa)
``channel.fwd_delay``       (N,)       delay of the packet sent at tick k (s; NaN if lost)
``channel.bwd_delay``       (N,)       same, backward line
``channel.fwd_lost`` ...    (N,)       1.0 where the packet sent at tick k was lost
``channel.fwd_age`` ...     (N,)       age of the packet held by the receiver at tick k, s
``operator.muscle``         (N, dim)   operator muscle force (joint or task space)
``operator.hand_force``     (N, 3)     total force applied to the hand body (world)
``slave.external_force``    (N, 2)     programmed environment force on the tool (world xy)
``<side>.ctrl.<name>``      (N, ·)     controller traces (variable damping, PO energy ...)
``env.q``                   (N, ne)    environment joints (elastic wall, sponge), if any
==========================  =========  =====================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from teleop_sim.core.world import sensor_slice

CHUNK_TICKS = 8192
"""Default rows of a chunk (a multiple of 16, the divergence check's period)."""


@dataclass
class Chunk:
    """Raw rows of ticks ``k0 .. k0 + rows − 1`` (``filled`` of them written so far).

    Geometry (body poses for the 3D scene) is kept every ``geometry_every`` ticks, at ticks
    that are multiples of it.
    """

    rows: int
    sensordata: np.ndarray  # (rows, nsensordata)
    qacc: np.ndarray  # (rows, nv)
    hand: np.ndarray  # (rows, 3) world force on the hand body
    tool: np.ndarray  # (rows, 3) programmed world force on the tool
    rx_fwd: np.ndarray  # (rows, forward width): what the slave held after receive(k)
    rx_bwd: np.ndarray  # (rows, backward width): what the master held
    link_stats: np.ndarray  # (rows, 6): fwd delay, lost, age; bwd delay, lost, age
    geometry_every: int
    geom_xpos: np.ndarray  # (rows // geometry_every + 1, nbody, 3)
    geom_xquat: np.ndarray  # (rows // geometry_every + 1, nbody, 4) wxyz
    k0: int = 0
    filled: int = 0

    @classmethod
    def allocate(cls, model, rows: int, forward_width: int, backward_width: int,
                 geometry_every: int) -> Chunk:
        g = rows // geometry_every + 1
        return cls(rows=rows, sensordata=np.zeros((rows, model.nsensordata)),
                   qacc=np.zeros((rows, model.nv)), hand=np.zeros((rows, 3)),
                   tool=np.zeros((rows, 3)), rx_fwd=np.zeros((rows, forward_width)),
                   rx_bwd=np.zeros((rows, backward_width)), link_stats=np.zeros((rows, 6)),
                   geometry_every=geometry_every, geom_xpos=np.zeros((g, model.nbody, 3)),
                   geom_xquat=np.zeros((g, model.nbody, 4)))

    def geometry_row(self, k: int) -> int:
        """Row of tick k's body poses in ``geom_*`` (k a multiple of ``geometry_every``)."""
        return k // self.geometry_every - (self.k0 + self.geometry_every - 1) // self.geometry_every

    def geometry_ticks(self) -> np.ndarray:
        """Ticks of the geometry rows written so far."""
        g = self.geometry_every
        first = (self.k0 + g - 1) // g * g
        return np.arange(first, self.k0 + self.filled, g)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise a × b of (N, 3) arrays or a (3,) constant, by components."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def _quat_rotate(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v ((N, 3), or one (3,) vector for every row) by unit quaternions (N, 4)
    wxyz: v + w t + u × t with t = 2 u × v (u the vector part)."""
    w = quat[:, :1]
    u = quat[:, 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def _generalized(view, sd: np.ndarray, f_world: np.ndarray) -> np.ndarray:
    """Jᵀ f per tick (N, n) at the tip, from recorded joint frames (vectorized, exact).

    For joint j with world axis a_j and anchor p_j (recorded by the ``rec/jaxis``,
    ``rec/janchor`` sensors of a site on the joint): hinge τ_j = a_j · ((p_tip − p_j) × f),
    slide τ_j = a_j · f — the columns of the tip Jacobian, J_j = a_j × (p_tip − p_j) or a_j.
    """
    tip = sd[:, view.rec_tip]
    out = np.zeros((sd.shape[0], view.n))
    for j, (anchor_sl, axis_sl, hinge) in enumerate(view.rec_joint_frames):
        axis = sd[:, axis_sl]
        if hinge:
            out[:, j] = np.einsum("ni,ni->n", axis, _cross(tip - sd[:, anchor_sl], f_world))
        else:
            out[:, j] = np.einsum("ni,ni->n", axis, f_world)
    return out


def env_joint_slice(model) -> slice | None:
    """``sensordata`` columns of the environment's joints (``env.q``), or None."""
    names = [model.joint(j).name for j in range(model.njnt)
             if model.joint(j).name.startswith("env/")]
    return sensor_slice(model, [f"rec/q/{j}" for j in names]) if names else None


def arm_signals(side: str, view: Any, chunk: Chunk, n: int) -> dict[str, np.ndarray]:
    """One arm's named signals of the chunk's first ``n`` rows (new arrays): ``<side>.q``,
    ``.qd``, ``.qdd``, ``.tau``, ``.x``, ``.xd`` and the interaction force ``.f`` (2,), ``.f3``
    (3,), ``.f_joint`` (n,) in the recorded sign (operator on master, slave on environment).
    Shared by the in-process record and a split run's one-site record."""
    sd = chunk.sensordata[:n]
    a: dict[str, np.ndarray] = {}
    a[f"{side}.q"] = sd[:, view.rec_q].copy()
    a[f"{side}.qd"] = sd[:, view.rec_qd].copy()
    a[f"{side}.qdd"] = chunk.qacc[:n, view.dof_slice].copy()
    a[f"{side}.tau"] = sd[:, view.rec_tau].copy()
    a[f"{side}.x"] = sd[:, view.rec_tip][:, :2] - view.base[:2]
    a[f"{side}.xd"] = sd[:, view.vel_adr:view.vel_adr + 2].copy()
    local = sd[:, view.force_adr:view.force_adr + 3]
    f_world = (-1.0 if side == "master" else 1.0) * _quat_rotate(sd[:, view.rec_quat], local)
    a[f"{side}.f"] = f_world[:, :2].copy()
    a[f"{side}.f3"] = f_world
    a[f"{side}.f_joint"] = _generalized(view, sd, f_world)
    return a


def chunk_signals(chunk: Chunk, n: int, *, world: Any, dt: float, controllers: Any,
                  operator: Any, env_slice: slice | None) -> dict[str, np.ndarray]:
    """The named signals of the first ``n`` rows of ``chunk`` (new arrays; see module doc)."""
    a: dict[str, np.ndarray] = {"t": (np.arange(n) + chunk.k0) * dt}
    sd = chunk.sensordata[:n]
    for side, view in (("master", world.master), ("slave", world.slave)):
        a.update(arm_signals(side, view, chunk, n))
    for line, rx, col, layout, receiver in (
        ("fwd", chunk.rx_fwd, 0, controllers.master.layout, "slave"),
        ("bwd", chunk.rx_bwd, 3, controllers.slave.layout, "master"),
    ):
        for sig in layout.names():
            a[f"{receiver}.received.{sig}"] = rx[:n, layout[sig]].copy()
        a[f"channel.{line}_delay"] = chunk.link_stats[:n, col].copy()
        a[f"channel.{line}_lost"] = chunk.link_stats[:n, col + 1].copy()
        a[f"channel.{line}_age"] = chunk.link_stats[:n, col + 2].copy()
    a["operator.muscle"] = np.asarray(operator.muscle[:n], dtype=float).copy()
    a["operator.hand_force"] = chunk.hand[:n].copy()
    a["slave.external_force"] = chunk.tool[:n, :2].copy()
    if env_slice is not None:
        a["env.q"] = sd[:, env_slice].copy()
    for side, ctl in (("master", controllers.master), ("slave", controllers.slave)):
        for name, arr in ctl.traces.items():
            a[f"{side}.ctrl.{name}"] = np.asarray(arr[:n]).copy()
    return a


def chunk_geometry(chunk: Chunk, dt: float) -> dict[str, np.ndarray]:
    """Body poses of the chunk's geometry ticks: ``t`` (G,), ``xpos`` (G, nbody, 3),
    ``xquat`` (G, nbody, 4)."""
    ticks = chunk.geometry_ticks()
    g = ticks.size
    return {"t": ticks * dt, "xpos": chunk.geom_xpos[:g].copy(),
            "xquat": chunk.geom_xquat[:g].copy()}


class MemorySink:
    """Keeps the chunks' signals in memory; :meth:`arrays` joins them (for API runs)."""

    def __init__(self) -> None:
        self._signals: dict[str, list[np.ndarray]] = {}
        self._geometry: dict[str, list[np.ndarray]] = {}
        self.n = 0

    def append(self, signals: dict[str, np.ndarray], geometry: dict[str, np.ndarray]) -> None:
        for name, arr in signals.items():
            self._signals.setdefault(name, []).append(arr)
        for name, arr in geometry.items():
            self._geometry.setdefault(name, []).append(arr)
        self.n += signals["t"].shape[0]

    def truncate(self, n: int) -> None:
        """Keep ticks 0 .. n − 1 (after a divergence found in an earlier chunk)."""
        for parts in self._signals.values():
            joined = np.concatenate(parts) if len(parts) > 1 else parts[0]
            parts[:] = [joined[:n]]
        self.n = min(self.n, n)

    def arrays(self) -> dict[str, np.ndarray]:
        return {name: (np.concatenate(parts) if len(parts) > 1 else parts[0])
                for name, parts in self._signals.items()}

    def close(self, geometry_rows: int, attrs: dict) -> None:
        """End of the run: keep the first ``geometry_rows`` geometry rows."""
        self._geometry_rows = geometry_rows

    def geometry(self) -> dict[str, np.ndarray]:
        if not self._geometry:
            return {}
        g = self._geometry_rows
        return {name: (np.concatenate(parts) if len(parts) > 1 else parts[0])[:g]
                for name, parts in self._geometry.items()}
