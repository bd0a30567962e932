"""``kind = "peg_in_hole"``: Imaida & Senda's wall with a hole (Sec. 5)."""

from __future__ import annotations

from typing import Literal

import mujoco
from pydantic import Field, model_validator

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.environments.base import Vec3, _element, _set_box, _set_contact, surface
from teleop_sim.core.environments.registry import register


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


register(PegInHole, attach=surface(_build_peg_in_hole))
