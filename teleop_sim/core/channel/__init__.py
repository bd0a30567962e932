"""Communication channel: a forward (master → slave) and a backward (slave → master) link.

Each line carries one flat float vector per control tick (the sender's outbox: named signals
packed by the loop) as a *packet* ``(send time, arrival time, payload)``. The receiver holds the
newest packet **by send time** that has arrived, and drops older packets that arrive late
(out-of-order arrivals under jitter). A lost packet never arrives, so the receiver keeps holding
the last one. Before anything has arrived the receiver holds ``initial`` — the delay-differential
theory's convention ``x(t) = x(0)`` for ``t < 0``.

Timing semantics (``[channel] timing``)
---------------------------------------
``"packet"`` (default)
    The packet sent at ``t_j = j·dt`` is assigned the delay ``τ(t_j)`` (delay as a function of
    **send** time) and arrives at ``t_j + τ(t_j)``. The loop reads, then sends, in each tick, so a
    packet is visible at tick ``j + max(1, ceil(τ/dt))``: 0.05 s at dt = 1 ms is seen 50 ticks
    later, a zero delay at the next tick. This is what a network does, and it is the only
    semantics under which ``buffered`` delays and packet reordering exist.
``"theory"``
    The receiver at ``t_k = k·dt`` reads ``x(t_k − τ(t_k))`` (delay as a function of **receive**
    time), as in Delgado et al. eq. (4) and Do & Namerikawa eq. (25): the sample with
    ``j = floor(k − τ(t_k)/dt)``, at most ``k − 1``. It is read literally, so it can step back
    in send time if ``τ`` grows faster than time (``τ̇ > 1``, which those papers exclude).
    Loss still removes samples (the reader keeps the last sample it could read).
For a constant delay both give the same samples.

Delay profiles (``kind``; every line may add ``loss = {...}``)
--------------------------------------------------------------
``constant``        ``delay`` (s). T1 ≠ T2 is just two lines with different delays.
``function``        ``τ(t) = offset + amplitude·sin(ω t + phase)`` (Do & Namerikawa Sec. 6:
                    offset 0.6, amplitude 0.5, ω = 0.3 rad/s). ``frequency`` (Hz) may replace
                    ``angular_frequency``.
``bounded_random``  Delgado et al. eqs (2)-(3): ``τ = h + η(t)``, ``|η| ≤ κ ≤ h``,
                    ``|τ̇| ≤ d < 1``, optional ``h_max ≥ h + κ``. Seeded (see
                    :mod:`teleop_sim.core.channel.profiles` for the generator).
``jitter``          ``base + J`` with ``J`` i.i.d. per packet (uniform, exponential or normal),
                    seeded; reorders packets when the jitter exceeds one tick. Optional
                    ``max_delay`` caps τ; exponential or normal jitter needs it under theory
                    timing (the reader's history must be bounded).
``trace``           replay a CSV ``send_time, delay`` (a measured network trace), file relative
                    to the scenario's folder.
``buffered``        Cho & Park Sec. 5: samples are released only when an N-sample buffer is full
                    (``release = "block"``: the whole buffer is flushed; ``"fifo"``: the oldest
                    sample leaves), plus an optional transport ``latency``.

Loss (``loss = { kind = ... }``): ``bernoulli`` (i.i.d. with probability ``p``) or
``gilbert_elliott`` (two-state Markov chain, bursty). Seeded.

Example (TOML 1.0 inline tables must fit on one line; use a sub-table for long ones)::

    [channel]
    timing = "packet"
    forward = { kind = "constant", delay = 0.05 }
    # forward = { kind = "bounded_random", h = 0.25, kappa = 0.2, d = 0.45 }
    # forward = { kind = "jitter", base = 0.02, distribution = "exponential", scale = 0.005 }
    # forward = { kind = "trace", file = "traces/udp.csv", beyond = "repeat" }
    # forward = { kind = "buffered", size = 100, release = "block", latency = 0.001 }

    [channel.backward]
    kind = "function"
    offset = 0.6
    amplitude = 0.5
    angular_frequency = 0.3
    loss = { kind = "bernoulli", p = 0.1 }
    # loss = { kind = "gilbert_elliott", p = 0.01, r = 0.25 }   # mean burst 1/r = 4 packets

Links (:mod:`teleop_sim.core.channel.link`)
--------------------------------------
Each line is a :class:`Link`: ``reset()``, ``send(k, payload)``, ``receive(k) -> payload``,
``stats(k) -> (delay, lost, age)``, called tick by tick for as long as the caller wants. Every
model above is a :class:`DelayLine`, which computes its schedule incrementally
(:mod:`.schedule`: blocks of 1024 ticks from delay streams :mod:`.delays` and loss streams
:mod:`.loss`, bit-identical to a schedule of the whole run) and keeps the packets in flight in a
ring sized by the delay's bound (:mod:`.line` says what bounds it for each model): O(1) work per
tick and storage independent of the run's length. A real transport implements the same
protocol. The links keep no history; :class:`ChannelLog` records a run of known length.
"""

from __future__ import annotations

from teleop_sim.core.channel.line import (
    Channel,
    ChannelConfig,
    DelayLine,
    build_channel,
    nominal_delay,
)
from teleop_sim.core.channel.link import Link
from teleop_sim.core.channel.log import ChannelLog, LinkLog
from teleop_sim.core.channel.loss import BernoulliLoss, GilbertElliottLoss, LossConfig, draw_losses
from teleop_sim.core.channel.profiles import (
    BoundedRandomDelay,
    BufferedDelay,
    ConstantDelay,
    FunctionDelay,
    JitterDelay,
    LineConfig,
    TraceDelay,
)
from teleop_sim.core.channel.tables import read_numeric_csv, resolve_data_file

__all__ = [
    "BernoulliLoss",
    "BoundedRandomDelay",
    "BufferedDelay",
    "Channel",
    "ChannelConfig",
    "ChannelLog",
    "ConstantDelay",
    "DelayLine",
    "FunctionDelay",
    "GilbertElliottLoss",
    "JitterDelay",
    "LineConfig",
    "Link",
    "LinkLog",
    "LossConfig",
    "TraceDelay",
    "build_channel",
    "draw_losses",
    "nominal_delay",
    "read_numeric_csv",
    "resolve_data_file",
]
