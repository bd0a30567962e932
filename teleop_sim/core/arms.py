"""Arm library: load an arm's MJCF as an ``MjSpec`` with joint locking and parameter overrides.

Both MuJoCo (site assembly, :mod:`teleop_sim.core.world`) and Pinocchio
(:mod:`teleop_sim.core.dynamics`)
are built from the spec this module returns, so a locked or overridden arm is identical in both.

Conventions every arm file ``models/arms/<name>/<name>.xml`` follows:

- one root body ``base`` with identity pose and no joint (the frame of the arm's dynamics);
- every joint named; one ``motor`` actuator per joint named ``<joint>_motor`` with gear 1;
- a site named ``tip`` at the end effector, its frame aligned with the last link;
- default classes ``visual`` (no collision) and ``collision``; arm collision geoms collide only
  with environment geoms (contype=1, conaffinity=0 on the arm; the environment has the reverse);
- planar arms rotate about +z, so gravity (-z) does no work on them.

``params`` keys are ``<body>.mass``, ``<joint>.<attr>`` (attr: damping, frictionloss, armature,
stiffness, springref) or an alias from the arm's ``params.toml`` (e.g. ``mass`` for
``linear_1dof``). An alias names one target or a list of targets that all get the value (e.g.
``friction`` for every joint of ``planar_kyoto``). Locking deletes the joint (and its actuator),
freezing it at its reference angle 0.

A ``tool`` (``models/tools/<tool>.xml``, one root body) is welded to the ``tip`` site with its
names prefixed ``tool/`` (e.g. the peg of Imaida & Senda's slave: body ``tool/peg_disk``, site
``tool/mount`` at the tip). The tool is part of the arm spec, so its inertia is in both the
MuJoCo and the Pinocchio model; ``<body>.mass`` overrides can address ``tool/<body>``.
"""

from __future__ import annotations

import math
import numbers
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco

from teleop_sim.core.errors import ModelError
from teleop_sim.core.paths import arm_file, models_dir

JOINT_ATTRIBUTES = ("damping", "frictionloss", "armature", "stiffness", "springref")
TOOL_PREFIX = "tool/"


@dataclass(frozen=True)
class ArmInfo:
    """What a loaded arm is: its name, file, the joints left after locking, and its tip site."""

    name: str
    path: Path
    joints: tuple[str, ...]
    locked: tuple[str, ...]
    tip_site: str = "tip"
    tool: str | None = None
    tool_body: str | None = None

    @property
    def ndof(self) -> int:
        return len(self.joints)


def list_arms() -> list[str]:
    """Names of the shipped arms (folders of ``models/arms`` holding ``<name>.xml``)."""
    root = models_dir() / "arms"
    return sorted(p.name for p in root.iterdir() if (p / f"{p.name}.xml").is_file())


def list_tools() -> list[str]:
    """Names of the shipped tools (``models/tools/<name>.xml``)."""
    root = models_dir() / "tools"
    if not root.is_dir():
        return []
    return sorted(p.stem for p in root.glob("*.xml"))


def arm_aliases(name: str) -> dict[str, tuple[str, ...]]:
    """Parameter aliases of arm ``name`` from its ``params.toml``: alias -> target keys."""
    path = models_dir() / "arms" / name / "params.toml"
    if not path.is_file():
        return {}
    with path.open("rb") as fh:
        raw = tomllib.load(fh).get("aliases", {})
    aliases: dict[str, tuple[str, ...]] = {}
    for alias, target in raw.items():
        targets = (target,) if isinstance(target, str) else tuple(target)
        if not targets or not all(isinstance(t, str) for t in targets):
            raise ModelError(
                f"{path.name} of arm '{name}': alias '{alias}' = {target!r}; expected a string "
                "'<element>.<attr>' or a non-empty list of them"
            )
        aliases[alias] = targets
    return aliases


def _apply_param(
    spec: mujoco.MjSpec, arm: str, key: str, value: float, locked: Sequence[str] = ()
) -> None:
    aliases = arm_aliases(arm)
    if not isinstance(value, numbers.Real) or isinstance(value, bool) or not math.isfinite(value):
        raise ModelError(f"arm '{arm}': parameter '{key}' = {value!r}; expected a finite number")
    # an alias over several joints (e.g. 'friction') skips the joints that were locked away
    targets = [t for t in aliases.get(key, (key,)) if t.rpartition(".")[0] not in locked]
    if not targets:
        raise ModelError(
            f"arm '{arm}': parameter '{key}' only targets locked joints {list(locked)}"
        )
    for target in targets:
        _apply_target(spec, arm, key, target, float(value), aliases)


def _apply_target(
    spec: mujoco.MjSpec,
    arm: str,
    key: str,
    target: str,
    value: float,
    aliases: Mapping[str, tuple[str, ...]],
) -> None:
    element, _, attr = target.rpartition(".")
    if not element:
        known = [*sorted(aliases), "<body>.mass", "<joint>.<attr>"]
        raise ModelError(
            f"arm '{arm}': unknown parameter '{key}'; expected one of {', '.join(known)}"
        )
    if value < 0 and attr != "springref":
        raise ModelError(f"arm '{arm}': parameter '{key}' = {value}; expected a value >= 0")
    if attr == "mass":
        body = spec.body(element)
        if body is None:
            raise ModelError(f"arm '{arm}': parameter '{key}' names no body '{element}'")
        if value <= 0:
            raise ModelError(f"arm '{arm}': parameter '{key}' = {value}; expected a mass > 0")
        body.mass = float(value)
        return
    joint = spec.joint(element)
    if joint is None or attr not in JOINT_ATTRIBUTES:
        raise ModelError(
            f"arm '{arm}': parameter '{key}' is not '<body>.mass' or '<joint>.<attr>' with attr "
            f"in {JOINT_ATTRIBUTES} (joints: {[j.name for j in spec.joints]})"
        )
    current = getattr(joint, attr)
    if hasattr(current, "__len__"):
        # MuJoCo 4 stores joint damping and stiffness as 3-vectors (polynomial coefficients);
        # the papers' viscous/spring coefficient is the linear one, element 0.
        updated = current.copy()
        updated[0] = float(value)
        setattr(joint, attr, updated)
    else:
        setattr(joint, attr, float(value))


def _attach_tool(spec: mujoco.MjSpec, arm: str, tool: str, tip_site: str) -> str:
    """Weld tool ``tool`` to the arm's tip site; return the tool's (prefixed) root body name."""
    path = models_dir() / "tools" / f"{tool}.xml"
    if not path.is_file():
        raise ModelError(f"unknown tool '{tool}'; expected one of {', '.join(list_tools())}")
    tool_spec = mujoco.MjSpec.from_file(str(path))
    roots = list(tool_spec.worldbody.bodies)
    if len(roots) != 1:
        raise ModelError(f"tool '{tool}' has {len(roots)} root bodies; expected exactly one")
    root_name = TOOL_PREFIX + roots[0].name  # attach renames the child's elements in place
    site = spec.site(tip_site)
    if site is None:
        raise ModelError(f"arm '{arm}' has no site '{tip_site}' to carry tool '{tool}'")
    spec.attach(tool_spec, site=site, prefix=TOOL_PREFIX)
    return root_name


def load_arm_spec(
    name: str,
    params: Mapping[str, float] | None = None,
    lock: Sequence[str] = (),
    tool: str | None = None,
) -> tuple[mujoco.MjSpec, ArmInfo]:
    """Load arm ``name`` as an ``MjSpec``, lock joints, attach a tool and apply overrides.

    Order: lock, then tool, then ``params`` (so overrides may address the tool's bodies).
    Returns the spec (uncompiled, ready to attach, or for
    :class:`teleop_sim.core.dynamics.ArmDynamics`)
    and its :class:`ArmInfo`. Raises :class:`ModelError` for unknown arms, joints, tools or
    parameters.
    """
    path = arm_file(name)
    if not path.is_file():
        raise ModelError(f"unknown arm '{name}'; expected one of {', '.join(list_arms())}")
    if isinstance(lock, str):
        raise ModelError(f"arm '{name}': lock = {lock!r}; expected a list of joint names")
    spec = mujoco.MjSpec.from_file(str(path))
    all_joints = [j.name for j in spec.joints]
    for joint_name in lock:
        joint = spec.joint(joint_name)
        if joint is None:
            raise ModelError(
                f"arm '{name}': cannot lock '{joint_name}'; joints are {', '.join(all_joints)}"
            )
        for act in list(spec.actuators):
            if act.target == joint_name:
                spec.delete(act)
        spec.delete(joint)
    joints = tuple(j.name for j in spec.joints)
    if not joints:
        raise ModelError(f"arm '{name}': locking {list(lock)} leaves no joint")
    tool_body = _attach_tool(spec, name, tool, "tip") if tool is not None else None
    for key, value in (params or {}).items():
        _apply_param(spec, name, key, value, locked=tuple(lock))
    return spec, ArmInfo(
        name=name,
        path=path,
        joints=joints,
        locked=tuple(lock),
        tool=tool,
        tool_body=tool_body,
    )
