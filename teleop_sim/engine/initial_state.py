"""A start that is already broken: contacts at t = 0 and environments out of reach.

Checked when the world is built (so ``validate`` and ``run`` refuse alike, exit 2), on the
initial state ``q0`` / ``qd0`` after ``mj_forward``:

- **penetration at t = 0**: any slave–environment contact deeper than :data:`START_TOLERANCE`
  (0.1 mm). A wall placed for one arm and used with another can start inside the arm's links;
  the first tick then puts hundreds of N·m on the slave and nothing says why. The message names
  the two geoms and the depth. A case that starts in contact on purpose (a probe resting on a
  surface) says so with ``[slave] start_in_contact = true``; then contacts are allowed but
  still reported if deeper than :data:`MAX_START_PENETRATION` (1 cm: an arm inside an object).
- **environment out of reach**: an object with a surface position (walls, plates, sponges,
  holes) farther from the slave's base than the arm's reach plus the tool's radius — the slave
  can never touch it. The reach of a rotary arm is the largest tip distance over its joint
  space (sampled: q = 0 and 512 seeded random configurations); arms with a slide joint reach
  along it without bound and are not checked.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from teleop_sim.core.environments import registry as env_registry
from teleop_sim.core.errors import ScenarioError

START_TOLERANCE = 1e-4  # m: the hard contacts' resting penetration is µm
MAX_START_PENETRATION = 0.01  # m, with start_in_contact = true
REACH_SAMPLES = 512
REACH_MARGIN = 1.02  # sampled reach underestimates the true one slightly
# kinds without a face the tool touches (held or tied to the tool): read from the registry
NO_SURFACE = tuple(k for k, e in env_registry.kinds().items() if not e.surface)


def start_contacts(world: Any) -> list[tuple[str, str, float]]:
    """(arm geom, environment geom, depth in m) of every penetrating contact at t = 0."""
    m, d = world.model, world.data
    mujoco.mj_forward(m, d)
    out = []
    for i in range(d.ncon):
        c = d.contact[i]
        if c.dist < 0:
            g1, g2 = m.geom(int(c.geom[0])).name, m.geom(int(c.geom[1])).name
            if g1.startswith("env/") and not g2.startswith("env/"):
                g1, g2 = g2, g1
            out.append((g1, g2, float(-c.dist)))
    out.sort(key=lambda x: -x[2])
    return out


def arm_reach(world: Any) -> float | None:
    """Largest distance (m) of the slave tip from its base over the joint space, sampled;
    None when the arm has a slide joint (unbounded along it)."""
    view = world.slave
    if any(jt == int(mujoco.mjtJoint.mjJNT_SLIDE) for jt in view.joint_types):
        return None
    m = world.model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(0)
    best = 0.0
    samples = np.vstack([np.zeros(view.n), rng.uniform(-np.pi, np.pi, (REACH_SAMPLES, view.n))])
    for q in samples:
        d.qpos[view.qpos_slice] = q
        mujoco.mj_kinematics(m, d)
        best = max(best, float(np.linalg.norm(d.site_xpos[view.tip_site] - view.base)))
    return best * REACH_MARGIN


def _tool_radius(world: Any) -> float:
    m = world.model
    body = world.slave.body
    radii = [float(m.geom_rbound[g]) for g in range(m.ngeom) if m.geom_bodyid[g] == body]
    return max(radii, default=0.0)


def check_initial_state(scenario: Any, world: Any) -> None:
    """Raise :class:`ScenarioError` (exit 2) for a start in contact or an unreachable object."""
    file = str(scenario.path or "<scenario>")
    env = scenario.slave.environment
    on_purpose = bool(getattr(scenario.slave, "start_in_contact", False))
    contacts = start_contacts(world)
    limit = MAX_START_PENETRATION if on_purpose else START_TOLERANCE
    deep = [c for c in contacts if c[2] > limit]
    if deep:
        listed = "; ".join(f"{a} is {depth * 1e3:.3g} mm inside {b}" for a, b, depth in deep[:4])
        q0 = list(scenario.slave.q0) if scenario.slave.q0 is not None else "zeros"
        if on_purpose:
            expected = (f"expected at most {MAX_START_PENETRATION * 1e3:g} mm even with "
                        "start_in_contact = true")
        else:
            expected = ("expected a start out of contact: move slave.environment.position "
                        "(its default is made for one arm) or change slave.q0, or set "
                        "[slave] start_in_contact = true if the case starts in contact on purpose")
        raise ScenarioError(f"the slave starts inside the environment at t = 0 (q0 = {q0}): "
                            f"{listed}; {expected}", file=file, key="slave.environment")
    if env is None or getattr(env, "kind", None) in NO_SURFACE or not hasattr(env, "position"):
        return
    reach = arm_reach(world)
    if reach is None:
        return
    pos = np.asarray(env.position, dtype=float)
    dist = float(np.linalg.norm(pos))  # positions are in the slave's base frame
    size = getattr(env, "size", None)
    extent = float(np.linalg.norm(size)) if size is not None else 0.0
    radius = _tool_radius(world)
    if dist - extent > reach + radius:
        raise ScenarioError(
            f"found position = {tuple(float(x) for x in pos)} m, {dist:.4g} m from the slave's "
            f"base; expected an object within the {scenario.slave.arm} arm's reach "
            f"({reach:.3g} m + tool {radius:.3g} m"
            f"{f', object half-size {extent:.3g} m' if extent else ''}): the slave can never "
            "touch it", file=file, key="slave.environment.position")
