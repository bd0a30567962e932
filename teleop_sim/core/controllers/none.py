"""``kind = "none"``: no control — both arms unactuated, nothing meaningful sent.

Useful to check a rig's passive dynamics (the operator pushing the bare master) and as the
reference for 'the controller adds nothing'.
"""

from __future__ import annotations

import numpy as np

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.controllers.base import ControllerPair, Layout, PairContext, SiteController
from teleop_sim.core.controllers.registry import register


class NoneParams(ConfigModel):
    """No parameters."""


class _Idle(SiteController):
    def reset(self) -> None:
        super().reset()
        self.outbox[:] = self.view.q

    def measure(self, k: int, t: float) -> None:
        self.outbox[:] = self.view.q

    def step(self, k: int, t: float, inbox: np.ndarray) -> None:
        self.outbox[:] = self.view.q


@register("none", NoneParams,
          linear_refusal="kind 'none' has no controller: nothing couples master and slave")
def build_none(params: NoneParams, ctx: PairContext) -> ControllerPair:
    """No control: zero torques; each side sends its joint positions (for recording)."""
    lm = Layout([("q", ctx.master.n)])
    ls = Layout([("q", ctx.slave.n)])
    return ControllerPair(_Idle(ctx.master, lm, ls), _Idle(ctx.slave, ls, lm))
