"""Delay profiles of one channel line: the pydantic schemas of ``[channel] forward/backward``.

Each time-based profile is evaluated by a stream of :mod:`teleop_sim.core.channel.delays` at the
send times (``timing = "packet"``) or the receive times (``timing = "theory"``) of the ticks, a
block at a time. ``buffered`` is the exception: its delay is a property of the sender's buffer, not
of time (:func:`teleop_sim.core.channel.schedule.buffered_block`, packet timing only).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, model_validator

from teleop_sim.core.channel.loss import LossConfig
from teleop_sim.core.config import ConfigModel

# Tick conversions accept a delay that lands within 1e-9 ticks of a tick boundary as on it, so
# 0.05 s / 0.001 s (= 50.000000000000007 in floating point) is exactly 50 ticks.
TICK_TOL = 1e-9


class _Line(ConfigModel):
    loss: LossConfig | None = Field(
        default=None, description="packet-loss model of this line; none by default"
    )


class ConstantDelay(_Line):
    """τ = delay."""

    kind: Literal["constant"] = "constant"
    delay: float = Field(ge=0.0, allow_inf_nan=False, description="one-way delay (s)")


class FunctionDelay(_Line):
    """τ(t) = offset + amplitude·sin(ω t + phase) (Do & Namerikawa 2010, Sec. 6)."""

    kind: Literal["function"] = "function"
    offset: float = Field(ge=0.0, allow_inf_nan=False, description="mean delay (s)")
    amplitude: float = Field(allow_inf_nan=False, description="sinusoid amplitude (s)")
    angular_frequency: float | None = Field(
        default=None, ge=0.0, allow_inf_nan=False, description="ω (rad/s)"
    )
    frequency: float | None = Field(
        default=None, ge=0.0, allow_inf_nan=False, description="ω/2π (Hz), instead of ω"
    )
    phase: float = Field(default=0.0, allow_inf_nan=False, description="phase at t = 0 (rad)")

    @model_validator(mode="after")
    def _check(self) -> FunctionDelay:
        if (self.angular_frequency is None) == (self.frequency is None):
            raise ValueError(
                "give exactly one of angular_frequency (rad/s) and frequency (Hz); found "
                f"angular_frequency={self.angular_frequency}, frequency={self.frequency}"
            )
        if self.offset - abs(self.amplitude) < 0.0:
            raise ValueError(
                f"delay would go negative: offset - |amplitude| = {self.offset} - "
                f"{abs(self.amplitude)} < 0; expected offset >= |amplitude|"
            )
        return self

    @property
    def omega(self) -> float:
        """Angular frequency ω (rad/s)."""
        if self.angular_frequency is not None:
            return self.angular_frequency
        return 2.0 * math.pi * float(self.frequency)  # type: ignore[arg-type]

    @property
    def max_rate(self) -> float:
        """max |τ̇| = |amplitude|·ω (-); < 1 keeps packets in order (Do & Namerikawa Ass. 5)."""
        return abs(self.amplitude) * self.omega


class BoundedRandomDelay(_Line):
    """Delgado et al. 2016 eqs (2)-(3): τ(t) = h + η(t), |η| ≤ κ ≤ h, |τ̇| ≤ d < 1.

    Generator (our choice; the paper only bounds the delay): η is piecewise linear between
    random waypoints drawn uniformly in [-κ, κ], starting at a uniform η(0); each segment is
    traversed at a slope drawn uniformly in [d/2, d]. Both bounds therefore hold exactly, also
    between ticks, and the sampled delays obey |τ_{k+1} - τ_k| ≤ d·dt. κ = 0 or d = 0 gives the
    constant delay h.
    """

    kind: Literal["bounded_random"] = "bounded_random"
    h: float = Field(ge=0.0, allow_inf_nan=False, description="nominal delay h (s)")
    kappa: float = Field(ge=0.0, allow_inf_nan=False, description="bound κ on |η(t)| (s)")
    d: float = Field(ge=0.0, lt=1.0, allow_inf_nan=False, description="bound d on |τ̇| (-)")
    h_max: float | None = Field(
        default=None, ge=0.0, allow_inf_nan=False, description="bound h_max on τ (s); optional"
    )

    @model_validator(mode="after")
    def _check(self) -> BoundedRandomDelay:
        if self.kappa > self.h:
            raise ValueError(
                f"kappa = {self.kappa} > h = {self.h}; Delgado eq. (2) needs |η| ≤ κ ≤ h so "
                "that the delay stays >= 0"
            )
        if self.h_max is not None and self.h + self.kappa > self.h_max:
            raise ValueError(
                f"h + kappa = {self.h + self.kappa} exceeds h_max = {self.h_max} (eq. (2))"
            )
        return self


class JitterDelay(_Line):
    """τ = clip(base + J, 0, max_delay), J i.i.d. per packet.

    ``uniform``: J ~ U[0, scale]; ``exponential``: J ~ Exp(mean = scale); ``normal``:
    J ~ N(0, scale²), with the total clipped at 0 (so the mean is slightly above ``base`` when
    ``scale`` is comparable to ``base``).
    """

    kind: Literal["jitter"] = "jitter"
    base: float = Field(ge=0.0, allow_inf_nan=False, description="base delay (s)")
    distribution: Literal["uniform", "exponential", "normal"] = Field(
        description="distribution of the jitter J"
    )
    scale: float = Field(
        ge=0.0, allow_inf_nan=False, description="width / mean / std of J (s), see class doc"
    )
    max_delay: float | None = Field(
        default=None, ge=0.0, allow_inf_nan=False, description="cap on τ (s); optional"
    )

    @model_validator(mode="after")
    def _check(self) -> JitterDelay:
        if self.max_delay is not None and self.max_delay < self.base:
            raise ValueError(f"max_delay = {self.max_delay} < base = {self.base}")
        return self


class TraceDelay(_Line):
    """Replay a measured trace: CSV rows ``send_time, delay`` (s), header optional.

    The trace is replayed from its first row at t = 0 (its times are shifted by the first
    ``send_time``); delay = scale·trace + offset. Between rows: ``linear`` interpolation or
    ``previous`` (hold the last row). Before the first row the first value holds. Past the last
    row: ``error`` (the run must fit in the trace), ``hold`` the last value, or ``repeat`` the
    trace with period ``t_last - t_first + (t_last - t_prev)`` (the last row lasts one step,
    linear interpolation wraps back to the first value).
    """

    kind: Literal["trace"] = "trace"
    file: str = Field(description="CSV file, relative to the scenario file's folder")
    interpolation: Literal["linear", "previous"] = Field(
        default="linear", description="how delays between rows are read"
    )
    beyond: Literal["error", "hold", "repeat"] = Field(
        default="error", description="what happens after the trace's last row"
    )
    scale: float = Field(
        default=1.0, gt=0.0, allow_inf_nan=False, description="factor on the trace (-)"
    )
    offset: float = Field(default=0.0, ge=0.0, allow_inf_nan=False, description="added delay (s)")


class BufferedDelay(_Line):
    """Cho & Park 2004 Sec. 5: data are sent only when an N-sample buffer is full.

    ``block``: samples j = bN .. bN+N-1 are all released at tick r = bN+N-1 (the send of the
    sample that fills the buffer), so sample bN+i waits (N-1-i) ticks: the delay is a sawtooth.
    ``fifo``: the buffer is a queue of N; the sample that makes it full pushes out the oldest,
    so every sample waits N-1 ticks. Either way the released packets then travel ``latency``.
    Release happens in the send step of tick r, after that tick's receive, so packets are seen
    at tick r + max(1, ceil(latency/dt)). With N = 1 both are a plain ``latency`` delay.
    Packet timing only.

    ``block`` is the literal reading of the paper ("sent to their intended destination only when
    the buffer is full"); ``fifo`` is the reading that yields the constant delay T1, T2 their
    analysis assumes. The paper does not say which its software did.
    """

    kind: Literal["buffered"] = "buffered"
    size: int = Field(ge=1, description="buffer size N (samples of the control tick)")
    release: Literal["block", "fifo"] = Field(
        default="block", description="flush the whole full buffer, or push out the oldest"
    )
    latency: float = Field(
        default=0.0, ge=0.0, allow_inf_nan=False, description="transport delay after release (s)"
    )


LineConfig = Annotated[
    ConstantDelay | FunctionDelay | BoundedRandomDelay | JitterDelay | TraceDelay | BufferedDelay,
    Field(discriminator="kind"),
]
