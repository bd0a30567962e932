"""Environment library: the objects the slave touches, holds or is tied to.

Each kind has an MJCF file ``models/environments/<kind>.xml`` (loadable on its own) and a frozen
config here whose defaults are the papers' numbers (``models/environments/README.md`` says where
each comes from). :func:`attach_environment` loads the file, applies the config and attaches it
to the assembled world spec at the slave's base frame; :func:`build_environment_runtime` returns
the Python-side part (only the grasped object has one). Free space is no environment.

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
from typing import Annotated, Any, Literal, Protocol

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


# --------------------------------------------------------------------------------------------
# Config schemas
# --------------------------------------------------------------------------------------------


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


class ElasticWall(_Compliant):
    """One-sided elastic wall (pushes, never pulls): k, b in N/m, N·s/m; natural position.

    Defaults: Imaida & Senda Sec. 3.2 / Table 4, C_w = 100 N/m, b_w = 0, natural position
    x_s = 0 (here: the face touching linear_1dof's default tool at q = 0 — the 20 mm probe
    sphere (``sites.TOOL_RADIUS``) on the tip at x = 0.03 m reaches x = 0.05 m in its base frame).
    For the paper's "constrained by elastic wall" cases, where the slave stays attached, use
    :class:`GraspedObject` with mass 0 (it pulls back too).
    """

    kind: Literal["elastic_wall"] = "elastic_wall"
    position: Vec3 = Field((0.05, 0.0, 0.0), description=_D_POSITION)
    normal: Vec3 = Field((-1.0, 0.0, 0.0), description=_D_NORMAL)
    size: Vec2 = Field((0.05, 0.05), description=_D_SIZE)
    friction: float = Field(0.5, ge=0, description=_D_FRICTION)
    stiffness: float = Field(100.0, gt=0, description="wall stiffness C_w [N/m]")
    damping: float = Field(0.0, ge=0, description="wall damping b_w [N·s/m]")
    thickness: float = Field(0.01, gt=0, description="plate thickness [m]")
    travel: float = Field(0.1, gt=0, description="plate displacement at its hard stop [m]")


class RigidPlate(_Surface):
    """Aluminium plate clamped to the table, hard contact (Yokokohji & Yoshikawa Sec. VII, task 2).

    Fixed body with the hard contact described in the module docstring: the penetration under a
    10 N push is below 1 um for a 1 kg probe (tested).
    """

    kind: Literal["rigid_plate"] = "rigid_plate"
    position: Vec3 = Field((0.08, 0.0, 0.0), description=_D_POSITION)
    normal: Vec3 = Field((-1.0, 0.0, 0.0), description=_D_NORMAL)
    size: Vec2 = Field((0.05, 0.05), description=_D_SIZE)
    friction: float = Field(1.0, ge=0, description="aluminium on aluminium, dry [-]")
    thickness: float = Field(0.01, gt=0, description="plate thickness [m]")


class RubberWall(_Compliant):
    """Hard aluminium wall covered with hard rubber (Do & Namerikawa Sec. 6, Case 2).

    The paper gives the contact point (0.2828, -0.08) m reached from the planar_2dof start pose
    q = (45°, -90°) (tip at (0.2828, 0)) moving in -y, so the face sits at y = -0.08 m facing +y.
    ``position`` is the rubber face; the arm's tip point stops short of it by the radius of the
    tip's collision geom. Stiffness and damping are not given in the paper (chosen, README.md).
    The layer bottoms out on the aluminium after ``travel``.
    """

    kind: Literal["rubber_wall"] = "rubber_wall"
    position: Vec3 = Field((0.2828, -0.08, 0.0), description=_D_POSITION)
    normal: Vec3 = Field((0.0, 1.0, 0.0), description=_D_NORMAL)
    size: Vec2 = Field((0.1, 0.05), description=_D_SIZE)
    friction: float = Field(1.0, ge=0, description="rubber on the tip, dry [-]")
    stiffness: float = Field(1.0e4, gt=0, description="rubber layer stiffness [N/m]")
    damping: float = Field(10.0, ge=0, description="rubber layer damping [N·s/m]")
    thickness: float = Field(0.005, gt=0, description="rubber layer thickness [m]")
    travel: float = Field(0.004, gt=0, description="compression at which it bottoms out [m]")

    @model_validator(mode="after")
    def _travel_within_layer(self) -> RubberWall:
        if self.travel > self.thickness:
            raise ValueError(
                f"travel = {self.travel} m exceeds thickness = {self.thickness} m; the rubber "
                "cannot compress by more than its thickness"
            )
        return self


class Sponge(_Compliant):
    """Dishwashing sponge: compliant block, visibly pushed back (Yokokohji Sec. VII, task 3).

    The paper gives no values (chosen, README.md). The block bottoms out at ``travel``.
    """

    kind: Literal["sponge"] = "sponge"
    position: Vec3 = Field((0.08, 0.0, 0.0), description=_D_POSITION)
    normal: Vec3 = Field((-1.0, 0.0, 0.0), description=_D_NORMAL)
    size: Vec2 = Field((0.045, 0.035), description=_D_SIZE)
    friction: float = Field(0.8, ge=0, description="foam on the tip [-]")
    stiffness: float = Field(300.0, gt=0, description="sponge stiffness [N/m]")
    damping: float = Field(5.0, ge=0, description="sponge damping [N·s/m]")
    thickness: float = Field(0.03, ge=0.005, description="block thickness [m]")
    travel: float = Field(0.024, gt=0, description="compression at which it bottoms out [m]")

    @model_validator(mode="after")
    def _travel_within_block(self) -> Sponge:
        if self.travel > self.thickness:
            raise ValueError(
                f"travel = {self.travel} m exceeds thickness = {self.thickness} m; the sponge "
                "cannot compress by more than its thickness"
            )
        return self


class ElasticCord(ConfigModel):
    """One-sided elastic cord from a ground anchor to the slave's tool body.

    Force k (L - rest_length) along the cord when L > rest_length, zero when slack (spatial
    tendon with springlength = (0, rest_length)). No damping: a tendon damper would act while
    slack too. Defaults (Imaida & Senda Sec. 4.1, Table 5): the planar_kyoto tip is at
    (0.7, 0, 0) at q = 0; the anchor 0.5 m below it keeps the cord perpendicular to the arm, so the
    equivalent shoulder stiffness is k r^2 = (48 / 0.7^2) 0.7^2 = 48 N·m/rad; the cord is just taut
    at q = 0 (the natural position x_s = 0 of Sec. 3.2) and resists q > 0 (tip moving +y).
    """

    kind: Literal["elastic_cord"] = "elastic_cord"
    stiffness: float = Field(48.0 / 0.7**2, gt=0, description="cord stiffness when taut [N/m]")
    rest_length: float = Field(0.5, gt=0, description="length below which the cord is slack [m]")
    anchor: Vec3 = Field((0.7, -0.5, 0.0), description="ground anchor, slave base frame [m]")
    tool_offset: Vec3 = Field(
        (0.0, 0.0, 0.0), description="cord end on the tool body, in the tool body frame [m]"
    )


class GraspedObject(ConfigModel):
    """Mass-damper-spring rigidly held by the slave: f_s = m_w ẍ + b_w ẋ + c_w (x - x0).

    Yokokohji & Yoshikawa eq. (3) (objects 1-3, Sec. IV), Imaida & Senda eq. (4) (Table 4: "mass
    hold" m_w = 1, "elastic wall" c_w = 100 with m_w = 0). Held both ways: it pulls back too.
    The mass is a point mass welded to the tool body at the tool point; the spring-damper is
    computed in Python each tick from the tool point's position and velocity and applied through
    ``data.xfrc_applied``. It acts in the slave base frame's xy-plane (for the linear_1dof rig
    that is along x; for rotary arms on the tip point in the plane), never along z.
    Defaults: Yokokohji object 2, the object of their Sec. VI-D simulation.
    """

    kind: Literal["grasped_object"] = "grasped_object"
    mass: float = Field(3.0, ge=0, description="object mass m_w [kg]")
    damping: float = Field(1.0, ge=0, description="object viscous coefficient b_w [N·s/m]")
    stiffness: float = Field(50.0, ge=0, description="object stiffness c_w [N/m]")
    natural_position: Vec3 | None = Field(
        None,
        description="spring rest point x0 in the slave base frame [m]; None: the tool point at "
        "reset (the papers' x_s = 0 at the start); only its x and y are used",
    )


class PegInHole(ConfigModel):
    """Wall with a hole for Imaida & Senda's 2-DOF peg-in-hole task (Sec. 5, Figs 13-19).

    The wall's surface lies at y = ``surface_y`` facing -y (the operator pushes the peg against it
    in +y), and an opening of width ``gap + clearance`` centred at x = ``hole_x`` runs ``depth``
    into it, closed by a bottom. The peg is the arm's tool (``peg_disk``). Rigid, hard contact.
    """

    kind: Literal["peg_in_hole"] = "peg_in_hole"
    hole_x: float = Field(-0.3, description="x of the hole's centre line, slave base frame [m]")
    gap: float = Field(0.074, gt=0, description="nominal width of the hole (the paper's) [m]")
    clearance: float = Field(
        0.0005,
        ge=0,
        description="added to gap: the opening is gap + clearance [m]. The paper's 74 mm disk in "
        "a 74 mm gap is an interference fit for a rigid-body simulator: with zero clearance the "
        "collision tolerance (~0.2 um overlap) squeezes the disk with ~250 N and it jams",
    )
    depth: float = Field(0.05, gt=0, description="depth of the hole, surface to bottom [m]")
    surface_y: float = Field(0.45, description="y of the wall surface, slave base frame [m]")
    x_min: float = Field(-0.65, description="left end of the wall [m]")
    x_max: float = Field(0.35, description="right end of the wall [m]")
    back_thickness: float = Field(0.02, gt=0, description="wall thickness behind the bottom [m]")
    height: float = Field(0.06, gt=0, description="wall height along z, centred on z = 0 [m]")
    friction: float = Field(0.3, ge=0, description="sliding friction with the peg [-]")

    @model_validator(mode="after")
    def _hole_inside_wall(self) -> PegInHole:
        left, right = self.hole_x - self.opening / 2, self.hole_x + self.opening / 2
        if not self.x_min < left < right < self.x_max:
            raise ValueError(
                f"hole [{left}, {right}] m is not inside the wall [{self.x_min}, {self.x_max}] m"
            )
        return self

    @property
    def opening(self) -> float:
        """Width of the hole as built, gap + clearance [m]."""
        return self.gap + self.clearance

    @property
    def bottom_y(self) -> float:
        """y of the hole's bottom face [m]."""
        return self.surface_y + self.depth


EnvironmentConfig = Annotated[
    ElasticWall | RigidPlate | RubberWall | Sponge | ElasticCord | GraspedObject | PegInHole,
    Field(discriminator="kind"),
]

# Paper presets of the grasped object (name -> parameters), for scenarios and tests.
PAPER_OBJECTS: dict[str, GraspedObject] = {
    "yokokohji_object1": GraspedObject(mass=0.5, damping=0.1, stiffness=1.0),
    "yokokohji_object2": GraspedObject(mass=3.0, damping=1.0, stiffness=50.0),
    "yokokohji_object3": GraspedObject(mass=1.0e4, damping=2.0e4, stiffness=4.0e4),
    "imaida_mass_hold": GraspedObject(mass=1.0, damping=0.0, stiffness=0.0),
    "imaida_elastic_wall": GraspedObject(mass=0.0, damping=0.0, stiffness=100.0),
    "imaida_rigid_wall": GraspedObject(mass=0.0, damping=0.0, stiffness=1.0e4),
}


def list_environments() -> list[str]:
    """Names of the shipped environment files (``models/environments/<name>.xml``)."""
    return sorted(p.stem for p in (models_dir() / "environments").glob("*.xml"))


# --------------------------------------------------------------------------------------------
# Assembly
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


def _build_elastic_wall(child: mujoco.MjSpec, cfg: ElasticWall) -> None:
    k = cfg.kind
    _place(_element(child.body, "elastic_wall", k), cfg)
    half = (cfg.thickness / 2, cfg.size[0], cfg.size[1])
    _set_moving_body(_element(child.body, "plate", k), cfg, half, float(child.option.timestep))
    _set_slide(_element(child.joint, "slide", k), cfg)
    for name in ("plate_visual", "plate_collision"):
        _set_box(_element(child.geom, name, k), half, (half[0], 0.0, 0.0))
    _set_contact(_element(child.geom, "plate_collision", k), cfg.friction)
    _set_box(
        _element(child.geom, "backstop_visual", k),
        (0.005, cfg.size[0] + 0.01, cfg.size[1] + 0.01),
        (cfg.thickness + cfg.travel + 0.005, 0.0, 0.0),
    )


def _build_rubber_wall(child: mujoco.MjSpec, cfg: RubberWall) -> None:
    k = cfg.kind
    _place(_element(child.body, "rubber_wall", k), cfg)
    half = (cfg.thickness / 2, cfg.size[0], cfg.size[1])
    _set_moving_body(_element(child.body, "rubber", k), cfg, half, float(child.option.timestep))
    _set_slide(_element(child.joint, "compression", k), cfg)
    for name in ("rubber_visual", "rubber_collision"):
        _set_box(_element(child.geom, name, k), half, (half[0], 0.0, 0.0))
    for name in ("backing_visual", "backing_collision"):
        _set_box(
            _element(child.geom, name, k),
            (0.01, cfg.size[0], cfg.size[1]),
            (cfg.thickness + 0.01, 0.0, 0.0),
        )
    for name in ("rubber_collision", "backing_collision"):
        _set_contact(_element(child.geom, name, k), cfg.friction)


_SCOUR = 0.003  # thickness of the sponge's green scouring layer (visual only) [m]


def _build_sponge(child: mujoco.MjSpec, cfg: Sponge) -> None:
    k = cfg.kind
    _place(_element(child.body, "sponge", k), cfg)
    sy, sz = cfg.size
    half = (cfg.thickness / 2, sy, sz)
    _set_moving_body(_element(child.body, "block", k), cfg, half, float(child.option.timestep))
    _set_slide(_element(child.joint, "compression", k), cfg)
    foam = (cfg.thickness - _SCOUR) / 2
    _set_box(_element(child.geom, "foam_visual", k), (foam, sy, sz), (foam, 0.0, 0.0))
    _set_box(
        _element(child.geom, "scour_visual", k),
        (_SCOUR / 2, sy, sz),
        (cfg.thickness - _SCOUR / 2, 0.0, 0.0),
    )
    collision = _element(child.geom, "block_collision", k)
    _set_box(collision, half, (half[0], 0.0, 0.0))
    _set_contact(collision, cfg.friction)
    _set_box(
        _element(child.geom, "holder_visual", k),
        (0.005, sy + 0.01, sz + 0.01),
        (cfg.thickness + cfg.travel + 0.005, 0.0, 0.0),
    )


def _build_rigid_plate(child: mujoco.MjSpec, cfg: RigidPlate) -> None:
    k = cfg.kind
    _place(_element(child.body, "rigid_plate", k), cfg)
    half = (cfg.thickness / 2, cfg.size[0], cfg.size[1])
    for name in ("plate_visual", "plate_collision"):
        _set_box(_element(child.geom, name, k), half, (half[0], 0.0, 0.0))
    _set_contact(_element(child.geom, "plate_collision", k), cfg.friction)
    _set_box(
        _element(child.geom, "clamp_visual", k),
        (0.015, cfg.size[0] + 0.01, 0.01),
        (0.015, 0.0, -cfg.size[1] - 0.01),
    )


def peg_in_hole_boxes(cfg: PegInHole) -> dict[str, tuple[Vec3, Vec3]]:
    """Box geoms of the peg-in-hole wall: name -> (half-extents, centre), slave base frame [m].

    Wall segments span y in [surface_y, surface_y + depth + back_thickness] left and right of the
    opening [hole_x - w/2, hole_x + w/2], w = gap + clearance; the bottom closes it at
    y = surface_y + depth.
    """
    left, right = cfg.hole_x - cfg.opening / 2, cfg.hole_x + cfg.opening / 2
    y0, y1 = cfg.surface_y, cfg.surface_y + cfg.depth + cfg.back_thickness
    hz = cfg.height / 2

    def box(xa: float, xb: float, ya: float, yb: float) -> tuple[Vec3, Vec3]:
        return ((xb - xa) / 2, (yb - ya) / 2, hz), ((xa + xb) / 2, (ya + yb) / 2, 0.0)

    return {
        "wall_left": box(cfg.x_min, left, y0, y1),
        "wall_right": box(right, cfg.x_max, y0, y1),
        "hole_bottom": box(left, right, cfg.bottom_y, y1),
    }


def _build_peg_in_hole(child: mujoco.MjSpec, cfg: PegInHole) -> None:
    k = cfg.kind
    for name, (half, pos) in peg_in_hole_boxes(cfg).items():
        _set_box(_element(child.geom, f"{name}_visual", k), half, pos)
        collision = _element(child.geom, f"{name}_collision", k)
        _set_box(collision, half, pos)
        _set_contact(collision, cfg.friction)
    _element(child.site, "hole_entry", k).pos = [cfg.hole_x, cfg.surface_y, 0.0]
    _element(child.site, "hole_bottom", k).pos = [cfg.hole_x, cfg.bottom_y, 0.0]


def _attach_cord(
    world: mujoco.MjSpec,
    child: mujoco.MjSpec,
    cfg: ElasticCord,
    mount: mujoco.MjsFrame,
    tool_body: mujoco.MjsBody,
    prefix: str,
) -> None:
    k = cfg.kind
    _element(child.body, "elastic_cord", k).pos = list(cfg.anchor)
    src = _element(child.tendon, "cord", k)
    width, rgba = float(src.width), list(src.rgba)
    end = _element(child.site, "tool_end", k)
    end_size, end_rgba, end_group = list(end.size), list(end.rgba), int(end.group)
    # Deleting the stand-in tool also deletes the tendon that references it; the cord is rebuilt
    # in the world between the attached anchor and a site on the real tool body.
    child.delete(_element(child.body, "tool_stub", k))
    world.attach(child, prefix=prefix, frame=mount)
    tool_body.add_site(
        name=f"{prefix}tool_end",
        pos=list(cfg.tool_offset),
        size=end_size,
        rgba=end_rgba,
        group=end_group,
    )
    cord = world.add_tendon(name=f"{prefix}cord")
    cord.stiffness = [cfg.stiffness, 0.0, 0.0]
    cord.damping = [0.0, 0.0, 0.0]
    cord.springlength = [0.0, cfg.rest_length]  # dead band [0, L]: slack below L
    cord.width = width
    cord.rgba = rgba
    cord.wrap_site(f"{prefix}anchor")
    cord.wrap_site(f"{prefix}tool_end")


def _attach_grasped(
    world: mujoco.MjSpec,
    child: mujoco.MjSpec,
    cfg: GraspedObject,
    tool_body: mujoco.MjsBody,
    prefix: str,
) -> None:
    body = _element(child.body, "grasped_object", cfg.kind)
    body.explicitinertial = True
    body.mass = cfg.mass
    body.ipos = [0.0, 0.0, 0.0]  # xfrc_applied acts at the COM: keep it on the tool point
    body.inertia = [0.0, 0.0, 0.0]  # point mass, as in the papers' 1-DOF object model
    world.attach(child, prefix=prefix, frame=tool_body.add_frame())


_SURFACE_BUILDERS = {
    "elastic_wall": _build_elastic_wall,
    "rubber_wall": _build_rubber_wall,
    "sponge": _build_sponge,
    "rigid_plate": _build_rigid_plate,
    "peg_in_hole": _build_peg_in_hole,
}


def attach_environment(
    world: mujoco.MjSpec,
    config: EnvironmentConfig,
    *,
    mount: mujoco.MjsFrame,
    tool_body: mujoco.MjsBody,
    prefix: str = "env/",
    arm_spec: mujoco.MjSpec | None = None,
) -> None:
    """Add the environment ``config`` to ``world`` (the assembled spec, before compile).

    ``mount`` is a frame at the slave arm's base pose (config positions are in that frame);
    ``tool_body`` is the body at the slave's tip carrying its force sensor: the grasped object is
    welded to it as a child body, the elastic cord's end is a site on it. All names get
    ``prefix``; a site ``<prefix>base`` marks the mount (the runtime reads the base frame from
    it). ``arm_spec`` is accepted for the site assembly's convenience and not needed by any
    current kind. Raises :class:`ConfigError` when a compliant plate would ring unstably at the
    world's timestep and :class:`ModelError` when a shipped file lacks an expected element.
    """
    del arm_spec  # reserved: no current kind needs the arm's own spec
    kind = config.kind
    child = _load(kind, world)
    mount.add_site(name=f"{prefix}base", size=[0.004, 0.004, 0.004], group=4)
    if isinstance(config, _Compliant):
        _check_plate_rate(config, float(world.option.timestep))
    if kind in _SURFACE_BUILDERS:
        _SURFACE_BUILDERS[kind](child, config)
        arm_geoms = _arm_collision_geoms(tool_body)
        world.attach(child, prefix=prefix, frame=mount)
        env_geoms = [g for g in world.geoms if g.name.startswith(prefix) and g.conaffinity & 1]
        _add_contact_pairs(world, env_geoms, arm_geoms)
    elif isinstance(config, ElasticCord):
        _attach_cord(world, child, config, mount, tool_body, prefix)
    elif isinstance(config, GraspedObject):
        _attach_grasped(world, child, config, tool_body, prefix)
    else:  # pragma: no cover - the union is closed
        raise ConfigError(f"unknown environment kind '{kind}'; expected {list_environments()}")


# --------------------------------------------------------------------------------------------
# Runtime (Python-side forces)
# --------------------------------------------------------------------------------------------


class EnvironmentRuntime(Protocol):
    """Python-side part of an environment, called by the loop every control tick."""

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None: ...

    def apply(self, data: mujoco.MjData) -> None:
        """Write Python-side forces into ``data.xfrc_applied`` (before physics; no allocation)."""
        ...


class GraspedObjectRuntime:
    """Spring-damper of a grasped object: F = -b_w v - c_w (p - x0) on the tool point.

    Yokokohji & Yoshikawa eq. (3) / Imaida & Senda eq. (4) without the m_w ẍ term (that is the
    welded mass, integrated by MuJoCo). p, v are the tool point's position and velocity in the
    slave base frame's xy-plane; F is written, rotated to the world frame, into
    ``data.xfrc_applied`` of the object body (applied at its COM = the tool point; no torque).

    :meth:`apply` reads ``data.xipos`` and ``data.cvel`` (via ``mj_objectVelocity``), so the
    kinematics must be those of the current state: call it after ``mj_step1`` (then
    ``mj_step2``) or after ``mj_forward``. With ``mj_step1 -> apply -> mj_step2`` a 1-DOF rig is
    exactly the semi-implicit Euler discretisation of (m_s + m_w) ẍ = τ - b_w ẋ - c_w (x - x0).
    """

    def __init__(self, config: GraspedObject, body_id: int, base_site_id: int) -> None:
        self.config = config
        self.body_id = body_id
        self.base_site_id = base_site_id
        self._b = float(config.damping)
        self._c = float(config.stiffness)
        self._vel = np.zeros(6)
        self._objvel = mujoco.mj_objectVelocity
        self._objtype = int(mujoco.mjtObj.mjOBJ_BODY)
        self._model: mujoco.MjModel | None = None
        self._xipos: np.ndarray | None = None
        self._xfrc: np.ndarray | None = None
        # base x and y axes in world coordinates (columns 0, 1 of the base's rotation matrix)
        self._ex = (1.0, 0.0, 0.0)
        self._ey = (0.0, 1.0, 0.0)
        # (base x, y of the tool point) - x0 = ex . p + cx, ey . p + cy
        self._cx = 0.0
        self._cy = 0.0
        self.x0 = (0.0, 0.0)
        self.force_local = [0.0, 0.0]  # last applied force in the base xy-plane [N]

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Bind to ``data``, read the base frame and the rest point (from the current qpos)."""
        mujoco.mj_kinematics(model, data)
        self._model = model
        self._xipos = data.xipos[self.body_id]
        self._xfrc = data.xfrc_applied[self.body_id]
        self._xfrc[:] = 0.0
        o = data.site_xpos[self.base_site_id].tolist()
        r = data.site_xmat[self.base_site_id].tolist()  # row-major world-from-base
        self._ex, self._ey = (r[0], r[3], r[6]), (r[1], r[4], r[7])
        ox = -(r[0] * o[0] + r[3] * o[1] + r[6] * o[2])
        oy = -(r[1] * o[0] + r[4] * o[1] + r[7] * o[2])
        if self.config.natural_position is None:
            p = self._xipos.tolist()
            ex, ey = self._ex, self._ey
            self.x0 = (
                ex[0] * p[0] + ex[1] * p[1] + ex[2] * p[2] + ox,
                ey[0] * p[0] + ey[1] * p[1] + ey[2] * p[2] + oy,
            )
        else:
            self.x0 = (self.config.natural_position[0], self.config.natural_position[1])
        self._cx, self._cy = ox - self.x0[0], oy - self.x0[1]
        self.force_local[0] = 0.0
        self.force_local[1] = 0.0

    def apply(self, data: mujoco.MjData) -> None:
        """Write F = -b_w v - c_w (p - x0) (base xy-plane, rotated to world) into xfrc_applied.

        Python floats only (numpy scalar arithmetic is slower); ~1.5 us a call.
        """
        f = self._xfrc
        if f is None:
            raise ModelError("GraspedObjectRuntime.apply() called before reset()")
        self._objvel(self._model, data, self._objtype, self.body_id, self._vel, 0)
        px, py, pz = self._xipos.tolist()
        _, _, _, vx, vy, vz = self._vel.tolist()  # world-oriented linear velocity at the COM
        ax, ay, az = self._ex
        bx, by, bz = self._ey
        b, c = self._b, self._c
        fx = -b * (ax * vx + ay * vy + az * vz) - c * (ax * px + ay * py + az * pz + self._cx)
        fy = -b * (bx * vx + by * vy + bz * vz) - c * (bx * px + by * py + bz * pz + self._cy)
        self.force_local[0] = fx
        self.force_local[1] = fy
        f[0] = ax * fx + bx * fy
        f[1] = ay * fx + by * fy
        f[2] = az * fx + bz * fy


def build_environment_runtime(
    config: EnvironmentConfig | None,
    model: mujoco.MjModel,
    *,
    prefix: str = "env/",
    tool_body_name: str,
) -> EnvironmentRuntime | None:
    """The Python-side part of ``config`` in the compiled ``model``, or None if it has none.

    Only :class:`GraspedObject` has one. Raises :class:`ModelError` when the model was not built
    by :func:`attach_environment` with the same prefix and tool body.
    """
    if not isinstance(config, GraspedObject):
        return None
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{prefix}grasped_object")
    base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{prefix}base")
    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tool_body_name)
    if body < 0 or base < 0:
        raise ModelError(
            f"model has no body '{prefix}grasped_object' or site '{prefix}base'; expected an "
            f"environment attached with prefix '{prefix}'"
        )
    if tool < 0 or model.body_parentid[body] != tool:
        raise ModelError(f"'{prefix}grasped_object' is not welded to tool body '{tool_body_name}'")
    return GraspedObjectRuntime(config, body, base)
