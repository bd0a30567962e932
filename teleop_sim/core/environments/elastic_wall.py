"""``kind = "elastic_wall"``: a one-sided elastic wall (Imaida & Senda Sec. 3.2)."""

from __future__ import annotations

from typing import Literal

import mujoco
from pydantic import Field

from teleop_sim.core.environments.base import (
    _D_FRICTION,
    _D_NORMAL,
    _D_POSITION,
    _D_SIZE,
    Vec2,
    Vec3,
    _Compliant,
    _element,
    _place_moving_block,
    _set_box,
    _set_contact,
    compliant_load,
    surface,
)
from teleop_sim.core.environments.registry import register


class ElasticWall(_Compliant):
    """One-sided elastic wall (pushes, never pulls): k, b in N/m, N·s/m; natural position.

    Defaults: Imaida & Senda Sec. 3.2 / Table 4, C_w = 100 N/m, b_w = 0, natural position
    x_s = 0 (here: the face touching linear_1dof's default tool at q = 0 — the 20 mm probe
    sphere (``world.TOOL_RADIUS``) on the tip at x = 0.03 m reaches x = 0.05 m in its base frame).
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


def _build_elastic_wall(child: mujoco.MjSpec, cfg: ElasticWall) -> None:
    k = cfg.kind
    half = _place_moving_block(child, cfg, "elastic_wall", "plate", "slide")
    for name in ("plate_visual", "plate_collision"):
        _set_box(_element(child.geom, name, k), half, (half[0], 0.0, 0.0))
    _set_contact(_element(child.geom, "plate_collision", k), cfg.friction)
    _set_box(
        _element(child.geom, "backstop_visual", k),
        (0.005, cfg.size[0] + 0.01, cfg.size[1] + 0.01),
        (cfg.thickness + cfg.travel + 0.005, 0.0, 0.0),
    )


register(ElasticWall, attach=surface(_build_elastic_wall),
         linear=compliant_load)
