"""``kind = "rubber_wall"``: Do & Namerikawa's rubber-covered wall (Sec. 6, Case 2)."""

from __future__ import annotations

from typing import ClassVar, Literal

import mujoco
from pydantic import Field

from teleop_sim.core.environments.base import (
    _D_NORMAL,
    _D_POSITION,
    _D_SIZE,
    Vec2,
    Vec3,
    _element,
    _Layer,
    _place_moving_block,
    _set_box,
    _set_contact,
    compliant_load,
    surface,
)
from teleop_sim.core.environments.registry import register


class RubberWall(_Layer):
    """Hard aluminium wall covered with hard rubber (Do & Namerikawa Sec. 6, Case 2).

    The paper gives the contact point (0.2828, -0.08) m reached from the planar_2dof start pose
    q = (45°, -90°) (tip at (0.2828, 0)) moving in -y, so the face sits at y = -0.08 m facing +y.
    ``position`` is the rubber face; the arm's tip point stops short of it by the radius of the
    tip's collision geom. Stiffness and damping are not given in the paper (chosen, README.md).
    The layer bottoms out on the aluminium after ``travel``.
    """

    kind: Literal["rubber_wall"] = "rubber_wall"
    _material: ClassVar[str] = "rubber"
    position: Vec3 = Field((0.2828, -0.08, 0.0), description=_D_POSITION)
    normal: Vec3 = Field((0.0, 1.0, 0.0), description=_D_NORMAL)
    size: Vec2 = Field((0.1, 0.05), description=_D_SIZE)
    friction: float = Field(1.0, ge=0, description="rubber on the tip, dry [-]")
    stiffness: float = Field(1.0e4, gt=0, description="rubber layer stiffness [N/m]")
    damping: float = Field(10.0, ge=0, description="rubber layer damping [N·s/m]")
    thickness: float = Field(0.005, gt=0, description="rubber layer thickness [m]")
    travel: float = Field(0.004, gt=0, description="compression at which it bottoms out [m]")


def _build_rubber_wall(child: mujoco.MjSpec, cfg: RubberWall) -> None:
    k = cfg.kind
    half = _place_moving_block(child, cfg, "rubber_wall", "rubber", "compression")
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


register(RubberWall, attach=surface(_build_rubber_wall),
         linear=compliant_load)
