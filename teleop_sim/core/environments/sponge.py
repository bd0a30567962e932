"""``kind = "sponge"``: Yokokohji & Yoshikawa's sponge, a compliant block (Sec. VII, task 3)."""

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


class Sponge(_Layer):
    """Dishwashing sponge: compliant block, visibly pushed back (Yokokohji Sec. VII, task 3).

    The paper gives no values (chosen, README.md). The block bottoms out at ``travel``.
    """

    kind: Literal["sponge"] = "sponge"
    _material: ClassVar[str] = "sponge"
    position: Vec3 = Field((0.08, 0.0, 0.0), description=_D_POSITION)
    normal: Vec3 = Field((-1.0, 0.0, 0.0), description=_D_NORMAL)
    size: Vec2 = Field((0.045, 0.035), description=_D_SIZE)
    friction: float = Field(0.8, ge=0, description="foam on the tip [-]")
    stiffness: float = Field(300.0, gt=0, description="sponge stiffness [N/m]")
    damping: float = Field(5.0, ge=0, description="sponge damping [N·s/m]")
    thickness: float = Field(0.03, ge=0.005, description="block thickness [m]")
    travel: float = Field(0.024, gt=0, description="compression at which it bottoms out [m]")


_SCOUR = 0.003  # thickness of the sponge's green scouring layer (visual only) [m]


def _build_sponge(child: mujoco.MjSpec, cfg: Sponge) -> None:
    k = cfg.kind
    half = _place_moving_block(child, cfg, "sponge", "block", "compression")
    sy, sz = cfg.size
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


register(Sponge, attach=surface(_build_sponge),
         linear=compliant_load)
