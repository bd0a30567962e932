"""The stability verdict of a sweep point: growth of a signal between two windows, plus bounds.

Configured per sweep by a ``[sweep.verdict]`` table in the scenario and/or ``--verdict KEY=VALUE``
on the command line (the command line wins key by key; ``--growth-threshold`` sets
``threshold``)::

    [sweep.verdict]
    signal = "speed"            # "speed" = ‖(q̇_m, q̇_s)‖ (all joints of both arms), or any
                                # recorded signal: "slave.qd", "slave.f", "env.q", "slave.qd[0]"
    early = [8.5, 9.5]          # s: the reference window (default: the second quarter)
    late = [11.0, 12.0]         # s: the test window (default: the last quarter)
    threshold = 1.0             # stable iff G < threshold
    max = { "slave.f" = 1e4 }   # optional bounds: stable also needs max ‖signal‖ < bound

With A(W) = sqrt(mean_{k∈W} ‖x_k‖²) the RMS of the signal's row norm over the ticks of window W
(t_k in [t0, t1)), the growth ratio is G = A(late) / A(early) (0 when both windows are at rest,
∞ when only the early one is). A point is **stable** iff it did not diverge, G < threshold and
every ``max`` bound holds over the whole run; the row's ``verdict_note`` says which condition
decided. Defaults reproduce the fixed verdict of earlier versions bit for bit (quarters of the
run, joint speeds, threshold 1).

Failure modes (why the windows must be chosen for the scenario):

- **excitation inside a window**: a push that lasts into the early window makes A(early) the
  forced response; when the push ends before the late window, a growing mode can still give
  G < 1 ("stable"), and a decaying one G > 1 if the force starts late. Put both windows after the
  last scheduled input (e.g. a release at 8 s of 12 s: ``early = [8.5, 9.5]``,
  ``late = [11, 12]``; the default quarters 3-6 s / 9-12 s misjudge it — tested);
- **a jammed or stuck run**: no motion in either window gives G = 0 ("stable") although forces
  may be huge (a peg wedged at 5 MN): add ``max = { "slave.f" = ... }``;
- **slow growth**: G = e^{σΔ} for a mode growing at σ with window centres Δ apart; σΔ small
  against the ripple of a window (a window shorter than a few periods) is not resolved —
  make the windows several periods long and Δ large;
- **mixed modes**: the signal is a sum of modes; a decaying common mode (e.g. the arms coasting
  after a release) can mask a slowly growing difference mode in ``speed`` — the test window
  must come late enough for the decaying part to have died out;
- **limit cycles**: a sustained oscillation gives G ≈ 1 and lands on either side of
  threshold = 1; use a threshold above 1 to call bounded cycles stable, below 1 to demand decay;
- **windows outside the run**: a window that ends after the duration is refused before the
  sweep starts (exit 2); a point that is shorter (a swept ``scenario.duration``) gets no verdict.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from teleop_sim.core.config import ConfigModel
from teleop_sim.core.errors import ConfigError

SPEED = "speed"
_SIGNAL = re.compile(r"^([A-Za-z_][\w.]*)(?:\[(\d+)\])?$")


class VerdictConfig(ConfigModel):
    """``[sweep.verdict]``: see the module docstring."""

    signal: str = Field(SPEED, description="'speed' (joint speeds of both arms) or a signal name")
    early: tuple[float, float] | None = Field(None, description="reference window [t0, t1), s")
    late: tuple[float, float] | None = Field(None, description="test window [t0, t1), s")
    threshold: float = Field(1.0, gt=0, allow_inf_nan=False, description="stable iff G < this")
    max: dict[str, float] = Field(default_factory=dict,
                                  description="signal -> bound on its max row norm over the run")

    @field_validator("signal")
    @classmethod
    def _signal(cls, value: str) -> str:
        if value != SPEED and not _SIGNAL.match(value):
            raise ValueError(f"signal {value!r}: expected 'speed' or a signal name such as "
                             "'slave.qd' or 'slave.f[1]'")
        return value

    @field_validator("early", "late")
    @classmethod
    def _window(cls, value: tuple[float, float] | None) -> tuple[float, float] | None:
        if value is not None and not (0.0 <= value[0] < value[1] and math.isfinite(value[1])):
            raise ValueError(f"window {list(value)}: expected [t0, t1] with 0 <= t0 < t1 (s)")
        return value

    @field_validator("max")
    @classmethod
    def _bounds(cls, value: dict[str, float]) -> dict[str, float]:
        for sig, bound in value.items():
            if not _SIGNAL.match(sig):
                raise ValueError(f"max: {sig!r} is not a signal name (e.g. 'slave.f')")
            if not (isinstance(bound, (int, float)) and bound > 0):
                raise ValueError(f"max.{sig} = {bound!r}: expected a number > 0")
        return value

    @model_validator(mode="after")
    def _both_or_none(self) -> VerdictConfig:
        if (self.early is None) != (self.late is None):
            raise ValueError("give both windows 'early' and 'late', or neither (the quarters)")
        return self

    def check_duration(self, duration: float) -> None:
        """Refuse windows beyond a run of ``duration`` s (ConfigError naming the window)."""
        for name, w in (("early", self.early), ("late", self.late)):
            if w is not None and w[1] > duration + 1e-9:
                raise ConfigError(f"verdict window {name} = [{w[0]:g}, {w[1]:g}] s ends after "
                                  f"the run's duration {duration:g} s; expected t1 <= {duration:g}")

    def describe(self) -> str:
        """One line: G's definition and the threshold (figure titles, summaries)."""
        sig = "‖(q̇_m, q̇_s)‖" if self.signal == SPEED else f"‖{self.signal}‖"
        if self.early is None or self.late is None:
            win = "last / second quarter"
        else:
            win = (f"{self.late[0]:g}-{self.late[1]:g} s / {self.early[0]:g}-"
                   f"{self.early[1]:g} s")
        text = f"G = RMS {sig} {win}, stable iff G < {self.threshold:g}"
        for s, b in self.max.items():
            text += f" and max ‖{s}‖ < {b:g}"
        return text


class SweepConfig(ConfigModel):
    """``[sweep]``: settings of ``teleop-sim sweep`` that a single run does not use."""

    verdict: VerdictConfig = Field(default_factory=VerdictConfig)


def _signal_rows(result: Any, name: str) -> np.ndarray:
    """(N, k) rows of a named signal (``speed``: both arms' joint speeds)."""
    if name == SPEED:
        return np.hstack([result["master.qd"], result["slave.qd"]])
    m = _SIGNAL.match(name)
    base, index = (m.group(1), m.group(2)) if m else (name, None)
    arrays = result.arrays
    if base not in arrays:
        raise ConfigError(f"verdict signal '{base}' was not recorded; recorded signals include "
                          f"{', '.join(sorted(k for k in arrays if '.ctrl.' not in k)[:12])}")
    a = np.asarray(arrays[base], dtype=float)
    a = a.reshape(len(a), -1)
    if index is not None:
        i = int(index)
        if i >= a.shape[1]:
            raise ConfigError(f"verdict signal '{name}': index {i} out of range; '{base}' has "
                              f"{a.shape[1]} columns")
        a = a[:, i:i + 1]
    return a


def _rms(v: np.ndarray) -> float:
    return math.sqrt(float(np.mean(np.sum(v**2, axis=1))))


def growth(verdict: VerdictConfig, result: Any) -> float:
    """G of the module docstring; ``inf`` if the run diverged; NaN when it cannot be formed
    (fewer than 4 ticks, or a window without ticks)."""
    if result.diverged:
        return math.inf
    v = _signal_rows(result, verdict.signal)
    n = v.shape[0]
    if verdict.early is None or verdict.late is None:
        if n < 4:
            return math.nan
        early, late = _rms(v[n // 4:n // 2]), _rms(v[3 * n // 4:])
    else:
        t = np.asarray(result["t"], dtype=float)
        dt = float(t[1] - t[0]) if n > 1 else 1.0
        cuts = []
        for t0, t1 in (verdict.early, verdict.late):
            i0, i1 = (int(np.searchsorted(t, x - 0.5 * dt)) for x in (t0, t1))
            if i1 <= i0 or t1 > t[-1] + dt * 1.5:  # no ticks, or the run ended before t1
                return math.nan
            cuts.append(v[i0:i1])
        early, late = _rms(cuts[0]), _rms(cuts[1])
    if early == 0.0:
        return 0.0 if late == 0.0 else math.inf
    return late / early


def evaluate(verdict: VerdictConfig, result: Any) -> tuple[bool | None, float, str]:
    """(stable or None for no verdict, G, a note saying what decided)."""
    g = growth(verdict, result)
    if result.diverged:
        return False, g, "diverged"
    if math.isnan(g):
        return None, g, "no verdict: a window holds no ticks of this run"
    for sig, bound in verdict.max.items():
        peak = float(np.max(np.sqrt(np.sum(_signal_rows(result, sig) ** 2, axis=1))))
        if not peak < bound:
            return False, g, f"max ‖{sig}‖ = {peak:.4g} >= {bound:g}"
    stable = g < verdict.threshold
    return stable, g, f"G = {g:.4g} {'<' if stable else '>='} {verdict.threshold:g}"


def _value(text: str) -> Any:
    """A TOML value (as ``--set`` reads it), else the text itself as a string."""
    import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_verdict_items(items: Sequence[str]) -> dict[str, Any]:
    """``--verdict KEY=VALUE`` items as a dict for :func:`make_verdict`.

    Keys: ``signal=NAME``, ``early=T0:T1`` (or a TOML array), ``late=T0:T1``,
    ``threshold=G``, ``max.SIGNAL=BOUND``.
    """
    out: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key, text = key.strip(), text.strip()
        if not sep or not key or not text:
            raise ConfigError(f"--verdict '{item}': expected KEY=VALUE with KEY one of signal, "
                              "early, late, threshold, max.SIGNAL (e.g. early=8.5:9.5)")
        if key in ("early", "late") and ":" in text and not text.startswith("["):
            parts = text.split(":")
            try:
                out[key] = [float(p) for p in parts]
            except ValueError:
                raise ConfigError(f"--verdict '{item}': expected {key}=T0:T1 in seconds, "
                                  "e.g. 8.5:9.5") from None
            if len(parts) != 2:
                raise ConfigError(f"--verdict '{item}': expected two times T0:T1")
        elif key.startswith("max."):
            out.setdefault("max", {})[key[4:]] = _value(text)
        elif key in ("signal", "early", "late", "threshold"):
            out[key] = _value(text)
        else:
            raise ConfigError(f"--verdict '{item}': unknown key '{key}'; expected signal, early, "
                              "late, threshold or max.SIGNAL")
    return out


def make_verdict(base: VerdictConfig | None, changes: Mapping[str, Any] | None = None,
                 threshold: float | None = None) -> VerdictConfig:
    """``base`` (a scenario's ``[sweep.verdict]``) with ``changes`` and ``threshold`` applied."""
    data = (base or VerdictConfig()).model_dump()
    for key, value in (changes or {}).items():
        if key == "max":
            data["max"] = {**data["max"], **value}
        else:
            data[key] = value
    if threshold is not None:
        data["threshold"] = threshold
    try:
        return VerdictConfig.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or "verdict"
        raise ConfigError(f"verdict {where}: {err['msg']} (found {err.get('input')!r})") from None
