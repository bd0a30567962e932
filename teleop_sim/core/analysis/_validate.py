"""Input checks shared by the analysis modules.

Every function here raises :class:`teleop_sim.core.errors.ConfigError` with a message naming the
parameter, the value found and what was expected, so that a wrong scenario key or a wrong call
from a notebook fails with one readable line instead of a NaN somewhere downstream.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable

import numpy as np

from teleop_sim.core.errors import ConfigError


def real(name: str, value: object, unit: str = "") -> float:
    """``value`` as a finite Python float (bools rejected: ``True`` is no gain)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(f"{name} = {value!r}; expected a finite real number{_u(unit)}")
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(f"{name} = {value!r}; expected a finite real number{_u(unit)}")
    return out


def positive(name: str, value: object, unit: str = "") -> float:
    """Finite float > 0 (masses, bandwidths)."""
    out = real(name, value, unit)
    if out <= 0.0:
        raise ConfigError(f"{name} = {out:g}{_u(unit)}; expected a value > 0")
    return out


def nonneg(name: str, value: object, unit: str = "") -> float:
    """Finite float >= 0 (delays, viscous coefficients, stiffnesses of passive objects)."""
    out = real(name, value, unit)
    if out < 0.0:
        raise ConfigError(f"{name} = {out:g}{_u(unit)}; expected a value >= 0")
    return out


def in_range(name: str, value: object, lo: float, hi: float, unit: str = "") -> float:
    """Finite float in the half-open interval [lo, hi)."""
    out = real(name, value, unit)
    if not lo <= out < hi:
        raise ConfigError(f"{name} = {out:g}{_u(unit)}; expected {lo:g} <= {name} < {hi:g}")
    return out


def grid(w: object, name: str = "w") -> np.ndarray:
    """A frequency grid: 1-D, non-empty, finite, every entry > 0 rad/s; returned as float64.

    ω = 0 is excluded on purpose: every model here has integrators (K/s terms), so the DC
    value is a limit, computed by the dedicated ``*_dc`` functions, never a sample.
    """
    try:
        arr = np.asarray(w, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{name}: expected a 1-D array of frequencies in rad/s ({exc})") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise ConfigError(f"{name}: got an array of shape {arr.shape}; expected a 1-D grid")
    if arr.size == 0:
        raise ConfigError(f"{name}: the frequency grid is empty; expected at least one value")
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name}: the frequency grid holds NaN or inf; expected finite rad/s")
    if np.any(arr <= 0.0):
        raise ConfigError(
            f"{name}: smallest frequency is {arr.min():g} rad/s; expected every ω > 0 "
            "(DC values are limits: use the *_dc functions)"
        )
    return arr


def one_of(name: str, value: object, choices: Iterable[str]) -> str:
    """``value`` if it is one of ``choices`` (strings), else a ConfigError listing them."""
    options = tuple(choices)
    if not isinstance(value, str) or value not in options:
        raise ConfigError(f"{name} = {value!r}; expected one of {', '.join(options)}")
    return value


def _u(unit: str) -> str:
    return f" {unit}" if unit else ""
