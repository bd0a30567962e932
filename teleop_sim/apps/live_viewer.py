"""The live viewer: MuJoCo's passive viewer on the run's world, synced at display rate.

:class:`LiveViewer` opens ``mujoco.viewer.launch_passive`` on the System's model and data (both
sites: the master with the operator's hand, the slave with its tool and environment). The live
loop (:func:`teleop_sim.apps.live.run_live`) calls :meth:`LiveViewer.sync` at about 60 Hz of
wall time — ``viewer.sync()`` costs milliseconds, far more than a tick — never per tick. Each
sync draws two force arrows in the viewer's user scene (green: the operator's force on the
master's hand, ``operator.hand_force``; red: the slave's force on the environment, the tool's
force sensor) and an overlay (simulation time, both delays, the force felt at the hand,
lateness, paused).

Keys (GLFW codes; MuJoCo's own keys — letters, digits, Tab, F1-F10, Delete, [ ] — keep their
meaning): **Space** pause / resume; **End** reset (the session starts again from the initial
state: what was recorded is dropped); **Page Up / Page Down** forward delay +/− 10 ms;
**Up / Down** backward delay +/− 10 ms. A delay change is applied from the next tick, recorded
as an event and, per packet, in ``channel.fwd_delay`` / ``channel.bwd_delay``.

``--device mouse``: the person grabs the master with MuJoCo's perturbation (double-click a
master link or the hand to select it, then Ctrl + right-drag to pull). ``viewer.sync()`` zeroes
``xfrc_applied``, so the perturbation's force is computed again at every tick
(``mujoco.mjv_applyPerturbForce``, which also scales it with the selected body's mass,
``perturb.localmass``), taken off the selected body, and made the operator's muscle force on the
hand (:meth:`LiveViewer.mouse_source`): it is recorded as ``operator.muscle`` and felt by the
master's force sensor (``master.f``) like any operator force, and replayable like a device's.
"""

from __future__ import annotations

import math
import queue
import threading
from typing import Any

import mujoco
import numpy as np

KEY_SPACE, KEY_END = 32, 269
KEY_PAGE_UP, KEY_PAGE_DOWN, KEY_UP, KEY_DOWN = 266, 267, 265, 264
DELAY_STEP_S = 0.010
ARROW_M_PER_N = 0.02  # arrow length per newton of force (m/N)


class LiveViewer:
    """The passive viewer of a live session (see the module doc)."""

    def __init__(self, system: Any, *, mouse: bool = False) -> None:
        import mujoco.viewer

        self.system = system
        world = system.world
        self.model, self.data = world.model, world.data
        self.keys: queue.SimpleQueue[int] = queue.SimpleQueue()
        before = set(threading.enumerate())
        self.handle = mujoco.viewer.launch_passive(self.model, self.data,
                                                   key_callback=self.keys.put,
                                                   show_left_ui=False, show_right_ui=False)
        # the viewer's render thread: joined at close, or its GL teardown races the
        # interpreter's exit (an X error, a hung or failed exit)
        self._threads = [t for t in threading.enumerate() if t not in before]
        self.mouse = mouse
        mv = world.master
        self._master_bodies = _subtree(self.model, mv.body, world.master.prefix)
        self._hand = mv.body
        self._tool = world.slave.body
        self._tool_force = world.slave.force_buffer()  # world force of the tool (a view)
        self._hand_force = self.data.xfrc_applied[mv.body, :3]
        self._felt = mv.force_buffer()
        self.delays = {"forward": float(system.T1), "backward": float(system.T2)}
        self.syncs = 0
        self.messages: list[str] = []

    # ------------------------------------------------------------------------------------
    def running(self) -> bool:
        return self.handle.is_running()

    def close(self) -> None:
        """Close the window and wait for the render thread to end."""
        self.handle.close()
        for t in self._threads:
            t.join(timeout=10.0)

    def poll(self, controls: Any) -> None:
        """Turn the keys pressed since the last poll into ``controls`` requests."""
        while True:
            try:
                key = self.keys.get_nowait()
            except queue.Empty:
                return
            self.press(key, controls)

    def press(self, key: int, controls: Any) -> None:
        """What one key does (also what a test sends: the same function the viewer calls)."""
        if key == KEY_SPACE:
            controls.paused = not controls.paused
        elif key == KEY_END:
            controls.reset = True
        elif key in (KEY_PAGE_UP, KEY_PAGE_DOWN, KEY_UP, KEY_DOWN):
            line = "forward" if key in (KEY_PAGE_UP, KEY_PAGE_DOWN) else "backward"
            step = DELAY_STEP_S if key in (KEY_PAGE_UP, KEY_UP) else -DELAY_STEP_S
            new = max(0.0, round(self.delays[line] + step, 6))
            self.delays[line] = new
            controls.delay_changes.append((line, new))

    # ------------------------------------------------------------------------------------
    def sync(self, run: Any, pacer: Any) -> None:
        """Draw the arrows and the overlay, then ``viewer.sync()`` (milliseconds: ~60 Hz)."""
        h = self.handle
        d = self.data
        with h.lock():
            scn = h.user_scn
            if scn is not None:
                scn.ngeom = 0
                _arrow(scn, d.xpos[self._hand], self._hand_force, (0.1, 0.8, 0.2, 1.0))
                _arrow(scn, d.xpos[self._tool], -np.asarray(self._tool_force),
                       (0.9, 0.2, 0.1, 1.0))
        t = run.k * self.system.dt
        timing = pacer.timing() if pacer.ticks else {}
        felt = float(np.linalg.norm(self._felt))
        left = "sim time\nforward delay\nbackward delay\nfelt force\nlateness p99\n"
        right = (f"{t:.3f} s\n{self.delays['forward'] * 1e3:.0f} ms\n"
                 f"{self.delays['backward'] * 1e3:.0f} ms\n{felt:.2f} N\n"
                 f"{timing.get('lateness_p99_s', math.nan) * 1e3:.2f} ms\n")
        if self.messages:
            left += "note\n"
            right += self.messages[-1] + "\n"
        h.set_texts((None, mujoco.mjtGridPos.mjGRID_TOPLEFT, left, right))
        h.sync()
        self.syncs += 1

    # ------------------------------------------------------------------------------------
    def mouse_source(self):
        """The operator source of ``--device mouse``: the perturbation's force, at each tick,
        on the master's hand (task space: (F_x, F_y); joint space: Jᵀ F)."""
        m, d = self.model, self.data
        pert = self.handle.perturb
        view = self.system.world.master
        joint = self.system.scenario.operator.space == "joint"
        bodies = self._master_bodies
        f3 = np.zeros(3)
        out = np.zeros(view.n if joint else 2)

        def source(k: int, t: float) -> np.ndarray:
            body = int(pert.select)
            f3[:] = 0.0
            if pert.active and body in bodies:
                saved = d.xfrc_applied[body].copy()
                d.xfrc_applied[body] = 0.0
                mujoco.mjv_applyPerturbForce(m, d, pert)
                f3[:] = d.xfrc_applied[body, :3]
                d.xfrc_applied[body] = saved
            if joint:
                return view.generalized(f3)
            out[0], out[1] = f3[0], f3[1]
            return out

        return source


def _subtree(model: mujoco.MjModel, hand: int, prefix: str) -> set[int]:
    """The master's bodies: its hand and every body named with the master's prefix."""
    names = {hand}
    for b in range(model.nbody):
        if model.body(b).name.startswith(prefix):
            names.add(b)
    return names


def _arrow(scn: mujoco.MjvScene, origin: np.ndarray, force: np.ndarray,
           rgba: tuple[float, float, float, float]) -> None:
    """An arrow from ``origin`` along ``force`` (ARROW_M_PER_N metres per newton)."""
    if scn.ngeom >= scn.maxgeom:
        return
    f = np.asarray(force, dtype=float)
    if not np.all(np.isfinite(f)) or float(np.linalg.norm(f)) < 1e-6:
        return
    g = scn.geoms[scn.ngeom]
    mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_ARROW, np.zeros(3), np.zeros(3), np.zeros(9),
                        np.asarray(rgba, dtype=np.float32))
    a = np.asarray(origin, dtype=float)
    mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_ARROW, 0.006, a, a + ARROW_M_PER_N * f)
    scn.ngeom += 1
