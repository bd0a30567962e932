"""Packet-loss models of a delay line (seeded), drawn a block of packets at a time.

``bernoulli``
    Each packet is lost independently with probability ``p``. Loss rate ``p``.
``gilbert_elliott``
    Two-state Markov chain per packet, Good ↔ Bad (Gilbert 1960, Elliott 1963). Before each
    packet the chain moves Good → Bad with probability ``p`` and Bad → Good with probability
    ``r``; a packet is lost with probability ``loss_good`` in Good (default 0) and ``loss_bad``
    in Bad (default 1). Stationary P(Bad) = p / (p + r); with the defaults the loss rate is
    p / (p + r) and a loss burst (a run of Bad packets) is geometric with mean 1 / r packets.
    The chain starts in its stationary distribution.

A :class:`LossStream` gives the lost flags of consecutive blocks of packets; blocks of any sizes
concatenate to the flags of one block of the summed size (every draw is a block of one numpy
``Generator`` method per generator, which fills arrays element by element from its bit stream),
so a line needs no knowledge of the run's length.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from teleop_sim.core.config import ConfigModel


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


class LossStream:
    """Lost flags of consecutive packets; the base class loses nothing."""

    def reset(self, rng: np.random.Generator) -> None:
        """Start again at packet 0, drawing from ``rng``."""
        del rng

    def block(self, n: int) -> np.ndarray:
        """Lost flags (shape (n,), bool) of the next n packets."""
        return np.zeros(n, dtype=bool)


class BernoulliStream(LossStream):
    """Packet j is lost when u_j < p, u_j the j-th ``random()`` of the generator."""

    def __init__(self, config: BernoulliLoss) -> None:
        self.p = config.p
        self._rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator) -> None:
        self._rng = rng

    def block(self, n: int) -> np.ndarray:
        assert self._rng is not None, "reset() first"
        return self._rng.random(n) < self.p


class GilbertElliottStream(LossStream):
    """The Good/Bad chain by sojourns: alternating Geometric(p) Good and Geometric(r) Bad runs.

    Three generators, so that each draws one method in blocks: ``rng`` itself gives the start
    state (one ``random()``: Bad with the stationary probability p / (p + r)) and then one
    ``random()`` per packet for its loss; two generators spawned from it give the lengths of the
    Good runs and of the Bad runs, 256 at a time. The state of packet j is read off the runs,
    packet by packet within a block (O(1) per packet, a few integer operations).
    """

    _RUNS = 256

    def __init__(self, config: GilbertElliottLoss) -> None:
        self.config = config
        self._rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator) -> None:
        cfg = self.config
        self._rng = rng
        self._good_rng, self._bad_rng = rng.spawn(2)
        self._runs: dict[bool, list[int]] = {False: [], True: []}
        self._bad = bool(rng.random() < cfg.p / (cfg.p + cfg.r))
        self._left = self._next_run(self._bad)  # packets left in the current run

    def _next_run(self, bad: bool) -> int:
        runs = self._runs[bad]
        if not runs:
            if bad:
                runs.extend(self._bad_rng.geometric(self.config.r, size=self._RUNS).tolist())
            elif self.config.p > 0.0:
                runs.extend(self._good_rng.geometric(self.config.p, size=self._RUNS).tolist())
            else:
                runs.append(2**62)  # p = 0: the chain never leaves Good
            runs.reverse()  # pop() from the end takes them in draw order
        return runs.pop()

    def block(self, n: int) -> np.ndarray:
        assert self._rng is not None, "reset() first"
        bad_state = np.empty(n, dtype=bool)
        i = 0
        while i < n:
            take = min(self._left, n - i)
            bad_state[i:i + take] = self._bad
            i += take
            self._left -= take
            if self._left == 0:
                self._bad = not self._bad
                self._left = self._next_run(self._bad)
        u = self._rng.random(n)
        cfg = self.config
        return u < np.where(bad_state, cfg.loss_bad, cfg.loss_good)


def make_loss_stream(config: LossConfig | None) -> LossStream:
    """The loss stream of a line's ``loss`` table (None: no loss)."""
    if config is None:
        return LossStream()
    if isinstance(config, BernoulliLoss):
        return BernoulliStream(config)
    return GilbertElliottStream(config)


def draw_losses(config: LossConfig | None, n: int, rng: np.random.Generator) -> np.ndarray:
    """Lost flags (shape (n,), bool) of packets 0..n-1 drawn from ``rng``; a single block."""
    stream = make_loss_stream(config)
    stream.reset(rng)
    return stream.block(n)
