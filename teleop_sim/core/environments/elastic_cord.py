"""``kind = "elastic_cord"``: Imaida & Senda's one-sided elastic cord (Sec. 4.1)."""

from __future__ import annotations

from typing import Literal

import mujoco
from pydantic import Field

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.environments.base import Vec3, _element
from teleop_sim.core.environments.registry import register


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


def _attach_cord(
    world: mujoco.MjSpec,
    child: mujoco.MjSpec,
    cfg: ElasticCord,
    *,
    mount: mujoco.MjsFrame,
    tool_body: mujoco.MjsBody,
    prefix: str,
) -> None:
    """Anchor the cord at the mount and end it on a site of the tool body."""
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


register(ElasticCord, attach=_attach_cord, surface=False)
