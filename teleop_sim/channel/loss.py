"""Packet-loss models of a delay line (seeded, drawn for all packets at reset).

``bernoulli``
    Each packet is lost independently with probability ``p``. Loss rate ``p``.
``gilbert_elliott``
    Two-state Markov chain per packet, Good ↔ Bad (Gilbert 1960, Elliott 1963). Before each
    packet the chain moves Good → Bad with probability ``p`` and Bad → Good with probability
    ``r``; a packet is lost with probability ``loss_good`` in Good (default 0) and ``loss_bad``
    in Bad (default 1). Stationary P(Bad) = p / (p + r); with the defaults the loss rate is
    p / (p + r) and a loss burst (a run of Bad packets) is geometric with mean 1 / r packets.
    The chain starts in its stationary distribution.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from ..config import ConfigModel


class BernoulliLoss(ConfigModel):
    """Independent losses."""

    kind: Literal["bernoulli"] = "bernoulli"
    p: float = Field(ge=0.0, le=1.0, description="probability that a packet is lost (-)")


class GilbertElliottLoss(ConfigModel):
    """Bursty losses from a Good/Bad Markov chain."""

    kind: Literal["gilbert_elliott"] = "gilbert_elliott"
    p: float = Field(ge=0.0, le=1.0, description="P(Good → Bad) before each packet (-)")
    r: float = Field(
        gt=0.0, le=1.0, description="P(Bad → Good) before each packet (-); mean Bad run 1/r"
    )
    loss_good: float = Field(default=0.0, ge=0.0, le=1.0, description="P(lost | Good) (-)")
    loss_bad: float = Field(default=1.0, ge=0.0, le=1.0, description="P(lost | Bad) (-)")

    @model_validator(mode="after")
    def _bad_is_worse(self) -> GilbertElliottLoss:
        if self.loss_bad < self.loss_good:
            raise ValueError(
                f"loss_bad = {self.loss_bad} < loss_good = {self.loss_good}; the Bad state "
                "must lose at least as often as the Good state"
            )
        return self

    @property
    def loss_rate(self) -> float:
        """Stationary loss probability (-)."""
        pi_bad = self.p / (self.p + self.r)
        return (1.0 - pi_bad) * self.loss_good + pi_bad * self.loss_bad


LossConfig = Annotated[BernoulliLoss | GilbertElliottLoss, Field(discriminator="kind")]


def _gilbert_elliott_states(n: int, p: float, r: float, rng: np.random.Generator) -> np.ndarray:
    """Bad-state flags (shape (n,), bool) of the chain for n packets.

    Vectorized by sojourns: a run of Good packets is Geometric(p) long and a run of Bad packets
    Geometric(r) (support 1, 2, ...), alternating; n runs of each always cover n packets.
    """
    start_bad = bool(rng.random() < p / (p + r))
    good = rng.geometric(p, size=n) if p > 0.0 else np.full(n, n, dtype=np.int64)
    bad = rng.geometric(r, size=n)
    runs = np.empty(2 * n, dtype=np.int64)
    first, second = (bad, good) if start_bad else (good, bad)
    runs[0::2] = first
    runs[1::2] = second
    ends = np.cumsum(runs)
    run_index = np.searchsorted(ends, np.arange(n), side="right")
    in_first = run_index % 2 == 0
    return in_first if start_bad else ~in_first


def draw_losses(config: LossConfig | None, n: int, rng: np.random.Generator) -> np.ndarray:
    """Lost flags (shape (n,), bool) of packets 0..n-1; all False without a loss model."""
    if config is None or n == 0:
        return np.zeros(n, dtype=bool)
    if isinstance(config, BernoulliLoss):
        return rng.random(n) < config.p
    bad_state = _gilbert_elliott_states(n, config.p, config.r, rng)
    u = rng.random(n)
    threshold = np.where(bad_state, config.loss_bad, config.loss_good)
    return u < threshold
