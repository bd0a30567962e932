"""``kind = "rigid_plate"``: Yokokohji & Yoshikawa's aluminium plate (Sec. VII, task 2)."""

from __future__ import annotations

from typing import Literal

import mujoco
from pydantic import Field

from teleop_sim.core.environments.base import (
    _D_NORMAL,
    _D_POSITION,
    _D_SIZE,
    Vec2,
    Vec3,
    _element,
    _place,
    _set_box,
    _set_contact,
    _Surface,
    surface,
)
from teleop_sim.core.environments.registry import register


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


register(RigidPlate, attach=surface(_build_rigid_plate),
         linear=lambda c, dt: ("rigid", "rigid plate (Z_L = ∞)"))
