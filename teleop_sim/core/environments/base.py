"""What every environment kind shares: the contact model, the surface schemas, the assembly
helpers and the runtime protocol (see :mod:`teleop_sim.core.environments`).

Conventions
- Positions are in the slave base frame (the ``mount`` frame), metres. Surfaces are given by the
  centre point of the contact face at rest (``position``) and the outward unit normal
  (``normal``, pointing from the object toward the arm; the arm pushes along ``-normal``). In the
  files the face is at the body origin with outward normal ``-x``.
- Known stiffnesses in N/m are never MuJoCo ``solref`` values (those are acceleration-space and
  scale with the effective mass): a compliant object is a light plate on a slide joint whose joint
  ``stiffness``/``damping`` are the object's, behind a stiff contact (solref time constant 2 ms,
  which MuJoCo raises to two timesteps for longer steps). The plate is a numerical device: by
  default the lightest that keeps the contact stiff and the plate's ringing resolved,
  :func:`plate_mass` (10 g, 40 g for the 1e4 N/m rubber at 1 ms).
- Arm-environment contacts are explicit contact pairs (:func:`_add_contact_pairs`) carrying the
  CONTACT_* constants below, including a soft friction reference on an elliptic cone (the
  reason is in the comment at the constants: with MuJoCo's default the friction pushed a sliding
  peg off the wall). The files' collision geoms have contype=0 conaffinity=1 and priority 1
  (so each file collides on its own); in an assembled world their conaffinity is cleared and
  only the pairs collide. Arm geoms have contype=1 conaffinity=0.
- Every element gets ``prefix`` (default ``"env/"``); a site ``<prefix>base`` marks the mount.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, ClassVar, Protocol

import mujoco
import numpy as np
from pydantic import Field, field_validator, model_validator

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.errors import ConfigError, ModelError
from teleop_sim.core.paths import environment_file, models_dir

Vec3 = tuple[float, float, float]
Vec2 = tuple[float, float]

# Hard stops (joint limits of the compliant plates): time constant 2 ms (MuJoCo raises it to two
# timesteps when dt > 1 ms), critical damping, impedance 0.99 rising to 0.999 within 1 mm.
HARD_SOLREF = (0.002, 1.0)
HARD_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)

# Arm-environment contacts (explicit contact pairs, see _add_contact_pairs). Why these values:
# MuJoCo's contact is a convex soft constraint whose friction rows have the reference
# acceleration a_ref = -b_f v_t. While sliding, the cone couples that demand into the normal
# direction: with the normal's own reference (b = 2/(dmax tc) = 1000 1/s at tc = 2 ms) the
# demand μ b |v_t| exceeds the press itself and the peg hops off the wall every few ticks
# (measured on imaida_peg_case2: contact in 5 % of the sliding ticks, one-tick spikes to 50 N,
# 125 N at first contact, on a 3 N press; the pyramidal cone does the same, the elliptic cone
# with the default friction reference too; physics substeps do not help since the coupling is
# a continuous-time effect of the reference, not of the step). Hence:
# - elliptic cone (CONTACT_CONE) with friction reference damping b_f = 5 1/s (direct form of
#   solreffriction: stiffness 0 — friction has no position error — damping 5): the friction
#   still reaches the Coulomb limit μ f_n while sliding at mm/s to dm/s, without the coupling;
# - impedance d = 0.5 within the first 10 um of penetration, rising to 0.99 beyond (solimp
#   0.5 0.99 1e-5): the normal's regularisation (1 - d)/d absorbs what coupling is left at light
#   presses, and heavier presses meet the hard contact (3.4 um under 10 N on the 1 kg rig);
# - impratio 30: friction rows 30x less regularised than the normal, so holding below the
#   Coulomb limit creeps 0.35 mm/s at 55 % of μ f_n on 5 kg (10 mm/s with impratio 1; 100 made
#   sliding chatter again with stiffer friction references). This soft model has no true
#   stiction: it is a regularised Coulomb law with a narrow viscous zone (tests/test_contact.py).
# - the peg's collision geom is a sphere (models/tools/peg_disk.xml): the cylinder-box pair's
#   two alternating rim points made the sliding normal force jump by 8 N per tick even so.
CONTACT_SOLREF = (0.002, 1.0)
CONTACT_SOLIMP = (0.5, 0.99, 1e-5, 0.5, 2.0)
CONTACT_SOLREFFRICTION = (0.0, -5.0)
CONTACT_CONE = mujoco.mjtCone.mjCONE_ELLIPTIC
CONTACT_IMPRATIO = 30.0

# A free plate on an explicit joint spring with semi-implicit Euler is stable for omega*dt < 2;
# 1 keeps a margin (joint damping is integrated implicitly, so it does not tighten this).
MAX_PLATE_OMEGA_DT = 1.0

# The moving plate/block of a compliant object is a numerical device, not part of the object:
# the papers' walls and sponges are a spring-damper with a massless surface. Its mass is felt at
# impact (the probe must accelerate it from rest) and made the plate bounce off the probe
# (measured with the former fixed 0.05 kg, a 1 N push of the 1 kg PD rig onto a 500 N/m,
# 2 N·s/m wall: peak 5.35 N against the spring-damper's 2.62 N, and 2.88 / 3.63 N at 0.5 /
# 0.25 ms). Too light a plate makes the contact soft instead: MuJoCo's contact stiffness is
# an acceleration (solref), so in N/m it is that times the lighter body's mass — below ~10 g
# the 2 ms contact is as soft as the objects (felt stiffness 7-12 % low and contact lost in
# prescribed oscillations at 1-4 g, measured). Default: 10 g, or the lightest plate that rings
# at omega*dt = PLATE_OMEGA_DT at the world's timestep if that is heavier, m = k (dt / 0.5)^2
# (the 1e4 N/m rubber at 1 ms: 40 g).
PLATE_OMEGA_DT = 0.5
MIN_PLATE_MASS = 0.01  # kg


def plate_mass(cfg: _Compliant, dt: float) -> float:
    """Mass of the moving plate/block [kg]: ``cfg.mass`` if set, else max(10 g, k (dt/0.5)²)."""
    if cfg.mass is not None:
        return float(cfg.mass)
    return max(MIN_PLATE_MASS, cfg.stiffness * (dt / PLATE_OMEGA_DT) ** 2)


def _unit(v: Vec3, what: str) -> Vec3:
    n = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    if not n > 1e-9:
        raise ValueError(f"{what} = {v} has zero length; expected a direction vector")
    return (v[0] / n, v[1] / n, v[2] / n)


def quat_minus_x_to(normal: Vec3) -> np.ndarray:
    """Unit quaternion (w, x, y, z) turning the files' outward normal ``-x`` onto ``normal``.

    Shortest-arc rotation; for normals in the xy-plane it is a rotation about z, so the object
    stays upright (an anti-parallel normal, +x, turns by pi about z).
    """
    nx, ny, nz = _unit(normal, "normal")
    c = -nx  # cos of the angle between -x and n
    if c > 1.0 - 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    if c < -1.0 + 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    q = np.array([1.0 + c, 0.0, nz, -ny])  # (1 + cos, (-x) cross n), normalised: half angle
    return q / np.linalg.norm(q)


_D_POSITION = "centre of the contact face at rest, slave base frame [m]"
_D_NORMAL = "outward normal of the face, toward the arm (the arm pushes along -normal) [-]"
_D_SIZE = "half-width and half-height of the face [m]"
_D_FRICTION = "sliding friction coefficient with the arm [-]"


class _Surface(ConfigModel):
    """Placement of a surface object: face centre and outward normal in the slave base frame."""

    position: Vec3 = Field(description=_D_POSITION)
    normal: Vec3 = Field(description=_D_NORMAL)
    size: Vec2 = Field(description=_D_SIZE)
    friction: float = Field(ge=0, description=_D_FRICTION)

    @field_validator("normal")
    @classmethod
    def _normal_nonzero(cls, v: Vec3) -> Vec3:
        return _unit(v, "normal")

    @field_validator("size")
    @classmethod
    def _size_positive(cls, v: Vec2) -> Vec2:
        if min(v) <= 0:
            raise ValueError(f"size = {v}; expected two half-extents > 0 m")
        return v


class _Compliant(_Surface):
    """A surface on a spring-damper: the plate/block moves along -normal when pushed."""

    stiffness: float = Field(gt=0, description="felt stiffness along the normal [N/m]")
    damping: float = Field(ge=0, description="felt damping along the normal [N·s/m]")
    mass: float | None = Field(
        None, gt=0, description="mass of the moving plate/block [kg]; None: "
        "max(10 g, k (dt/0.5)^2) at the world's timestep (environments.plate_mass)")
    thickness: float = Field(gt=0, description="thickness of the moving plate/block [m]")
    travel: float = Field(gt=0, description="displacement at which it hits its hard stop [m]")


class _Layer(_Compliant):
    """A compliant layer or block that compresses into itself (rubber, sponge): its travel to
    the hard stop cannot exceed its thickness."""

    _material: ClassVar[str] = "layer"  # named in the error

    @model_validator(mode="after")
    def _travel_within_thickness(self) -> _Layer:
        if self.travel > self.thickness:
            raise ValueError(
                f"travel = {self.travel} m exceeds thickness = {self.thickness} m; the "
                f"{self._material} cannot compress by more than its thickness"
            )
        return self


def compliant_load(cfg: _Compliant, dt: float) -> tuple[Any, str]:
    """Z_L of a compliant object *in contact*, for ``teleop-sim analyze``: its moving plate
    (:func:`plate_mass` at the world's timestep ``dt`` in s, so the default plate is analysed
    as simulated) plus its spring-damper, m s + b + k/s (kg, N·s/m, N/m)."""
    from teleop_sim.core.analysis.twoport import Impedance

    m = plate_mass(cfg, dt)
    return (Impedance(m, cfg.damping, cfg.stiffness),
            f"{cfg.kind} in contact: plate {m:g} kg + {cfg.damping:g} N·s/m + "
            f"{cfg.stiffness:g} N/m (one-sided in the simulation)")


def list_environments() -> list[str]:
    """Names of the shipped environment files (``models/environments/<name>.xml``)."""
    return sorted(p.stem for p in (models_dir() / "environments").glob("*.xml"))


# --------------------------------------------------------------------------------------------
# Assembly helpers
# --------------------------------------------------------------------------------------------


def _load(kind: str, world: mujoco.MjSpec) -> mujoco.MjSpec:
    path = environment_file(kind)
    if not path.is_file():
        raise ModelError(f"environment file for '{kind}' not found; shipped: {list_environments()}")
    child = mujoco.MjSpec.from_file(str(path))
    # A child's <option> is dropped on attach, with a warning when it differs: match the world.
    child.option.timestep = world.option.timestep
    child.option.integrator = world.option.integrator
    return child


def _element(getter: Callable[[str], Any], name: str, kind: str) -> Any:
    el = getter(name)
    if el is None:
        raise ModelError(f"environment file '{kind}.xml' has no element '{name}'")
    return el


def _set_box(geom: mujoco.MjsGeom, half: Vec3, pos: Vec3) -> None:
    geom.size = [half[0], half[1], half[2]]
    geom.pos = [pos[0], pos[1], pos[2]]


def _box_inertia(mass: float, half: Vec3) -> list[float]:
    """Principal inertia of a solid box of half-extents ``half``: m (b^2 + c^2) / 3 etc."""
    a, b, c = half
    return [mass * (b * b + c * c) / 3, mass * (a * a + c * c) / 3, mass * (a * a + b * b) / 3]


def _set_contact(geom: mujoco.MjsGeom, friction: float) -> None:
    # the geom keeps the values for standalone use of the file; in an assembled world the
    # explicit pairs of _add_contact_pairs carry them (with the friction reference)
    geom.friction = [friction, geom.friction[1], geom.friction[2]]
    geom.solref = list(CONTACT_SOLREF)
    geom.solimp = list(CONTACT_SOLIMP)


def _arm_collision_geoms(tool_body: mujoco.MjsBody) -> list[mujoco.MjsGeom]:
    """Colliding geoms (contype 1) of the arm carrying ``tool_body``: its root subtree."""
    root = tool_body
    while root.parent is not None and root.parent.parent is not None:
        root = root.parent
    return [g for g in root.find_all(mujoco.mjtObj.mjOBJ_GEOM) if g.contype & 1]


def _add_contact_pairs(world: mujoco.MjSpec, env_geoms: list[mujoco.MjsGeom],
                       arm_geoms: list[mujoco.MjsGeom]) -> None:
    """One explicit contact pair per (arm geom, environment geom) with the contact constants.

    Only an explicit pair can carry a friction reference of its own (``solreffriction``), so
    the environment geoms stop colliding by contype/conaffinity (conaffinity 0: no duplicate
    dynamic contacts) and every arm-environment contact is a pair: condim 3 (sliding friction
    in the plane of contact; no torsional or rolling friction), the geom's friction.
    """
    world.option.cone = CONTACT_CONE
    world.option.impratio = CONTACT_IMPRATIO
    for e in env_geoms:
        e.conaffinity = 0
        mu = float(e.friction[0])
        for a in arm_geoms:
            pair = world.add_pair(geomname1=a.name, geomname2=e.name)
            pair.condim = 3
            pair.friction = [mu, mu, float(e.friction[1]), float(e.friction[2]),
                             float(e.friction[2])]
            pair.solref = list(CONTACT_SOLREF)
            pair.solimp = list(CONTACT_SOLIMP)
            pair.solreffriction = list(CONTACT_SOLREFFRICTION)


def _place(root: mujoco.MjsBody, cfg: _Surface) -> None:
    root.pos = list(cfg.position)
    root.quat = quat_minus_x_to(cfg.normal).tolist()


def _check_plate_rate(cfg: _Compliant, dt: float) -> None:
    mass = plate_mass(cfg, dt)
    omega_dt = math.sqrt(cfg.stiffness / mass) * dt
    if omega_dt > MAX_PLATE_OMEGA_DT:
        raise ConfigError(
            f"{cfg.kind}: stiffness {cfg.stiffness} N/m on a {mass} kg plate rings at "
            f"omega*dt = {omega_dt:.3g} with timestep {dt} s; expected <= {MAX_PLATE_OMEGA_DT} "
            f"(raise mass to >= {cfg.stiffness * dt**2 / MAX_PLATE_OMEGA_DT**2:.3g} kg or lower "
            "the timestep)"
        )


def _set_slide(joint: mujoco.MjsJoint, cfg: _Compliant) -> None:
    # MuJoCo 4 joint stiffness/damping are 3-vectors (polynomial coefficients): the linear one
    # is element 0, higher orders stay 0 so the spring is exactly linear.
    joint.stiffness = [cfg.stiffness, 0.0, 0.0]
    joint.damping = [cfg.damping, 0.0, 0.0]
    joint.springref = 0.0
    joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    joint.range = [-cfg.travel, cfg.travel]
    joint.solref_limit = list(HARD_SOLREF)  # the hard stop is as hard as the contact
    joint.solimp_limit = list(HARD_SOLIMP)


def _set_moving_body(body: mujoco.MjsBody, cfg: _Compliant, half: Vec3, dt: float) -> None:
    mass = plate_mass(cfg, dt)
    body.explicitinertial = True
    body.mass = mass
    body.ipos = [half[0], 0.0, 0.0]
    body.inertia = _box_inertia(mass, half)



def _place_moving_block(child: mujoco.MjSpec, cfg: _Compliant, frame: str, body: str,
                        joint: str) -> Vec3:
    """The common part of a compliant object's build: its frame placed at the surface, its
    moving body sized (mass at the world's timestep, :func:`plate_mass`) and its slide given
    the spring-damper and the hard stop. Returns the block's half sizes (m)."""
    k = cfg.kind
    _place(_element(child.body, frame, k), cfg)
    half = (cfg.thickness / 2, cfg.size[0], cfg.size[1])
    _set_moving_body(_element(child.body, body, k), cfg, half, float(child.option.timestep))
    _set_slide(_element(child.joint, joint, k), cfg)
    return half

def surface(build: Callable[[mujoco.MjSpec, Any], None]) -> Callable[..., None]:
    """The ``attach`` of a kind the arm touches (a wall, a plate, a sponge, the peg-in-hole
    wall): ``build(child, cfg)`` sets the file's geometry from the config, then the file is
    attached at the mount and every colliding geom of it gets an explicit contact pair with
    every colliding geom of the slave arm (:func:`_add_contact_pairs`)."""

    def attach(world: mujoco.MjSpec, child: mujoco.MjSpec, cfg: Any, *, mount: mujoco.MjsFrame,
               tool_body: mujoco.MjsBody, prefix: str) -> None:
        build(child, cfg)
        arm_geoms = _arm_collision_geoms(tool_body)
        world.attach(child, prefix=prefix, frame=mount)
        env_geoms = [g for g in world.geoms if g.name.startswith(prefix) and g.conaffinity & 1]
        _add_contact_pairs(world, env_geoms, arm_geoms)

    attach.build = build  # type: ignore[attr-defined]
    return attach


# --------------------------------------------------------------------------------------------
# Runtime (Python-side forces)
# --------------------------------------------------------------------------------------------


class EnvironmentRuntime(Protocol):
    """Python-side part of an environment, called by the loop every control tick."""

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None: ...

    def apply(self, data: mujoco.MjData) -> None:
        """Write Python-side forces into ``data.xfrc_applied`` (before physics; no allocation)."""
        ...
