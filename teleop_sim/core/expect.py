"""Scenario assertions: the ``[expect]`` table.

Each key names a quantity, each value a check::

    [expect]
    max_abs_tau_slave = { approx = 13.40, rel = 0.03 }     # a metric, 3 % relative
    diverged = { equals = false }                          # run info: diverged, completed
    "slave.q[0] @ 20.0" = { approx = 0.1, abs = 1e-3 }     # a signal sample at t = 20 s
    "max(slave.f[0]) @ 10:20" = { lt = 5.0 }               # a statistic over a window
    "rms(slave.q) @ 30:" = { between = [0.0, 0.01] }       # open-ended window, row norm
    final_position_error = { lt = 1e-3, known_deviation = "measured 2e-3: ..." }

Quantities: a metric name (:mod:`teleop_sim.engine.metrics`), ``diverged`` / ``completed``, or
``[FUNC(]signal[[i]][)] @ T`` | ``@ T0:T1`` with FUNC one of value, mean, min, max, maxabs, rms,
std, final, ptp (peak to peak). ``signal[i]`` takes column i; without an index a multi-column
signal is reduced to its row norm. A sample ``@ T`` takes the tick nearest to T.

Checks (one or more, all must hold): ``approx`` with ``rel`` and/or ``abs`` (a tolerance is
required: it says how exact the claim is), ``lt``, ``le``, ``gt``, ``ge``, ``between = [lo, hi]``,
``equals`` (exact, for booleans and counts). Optional ``note`` (why), ``known_deviation``
(the claim is evaluated and reported, but a failure does not fail the run: the paper's number
did not come out, and the text says what was measured and why).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from teleop_sim.core.errors import ScenarioError

CHECK_KEYS = {"approx", "rel", "abs", "lt", "le", "gt", "ge", "between", "equals", "note",
              "known_deviation"}
FUNCS = {"value", "mean", "min", "max", "maxabs", "rms", "std", "final", "ptp"}
_QUANTITY = re.compile(
    r"^\s*(?:(?P<func>[a-z]+)\()?\s*(?P<sig>[A-Za-z_][\w.]*)\s*(?:\[(?P<idx>\d+)\])?\s*\)?"
    r"\s*(?:@\s*(?P<t0>[-+0-9.eE]*)\s*(?P<colon>:)?\s*(?P<t1>[-+0-9.eE]*))?\s*$"
)
RUN_INFO = {"diverged", "completed"}


@dataclass(frozen=True)
class Quantity:
    text: str
    func: str | None
    signal: str
    index: int | None
    t0: float | None
    t1: float | None
    window: bool

    @property
    def is_signal(self) -> bool:
        return "." in self.signal or self.func is not None or self.t0 is not None


def parse_quantity(text: str, *, file: str) -> Quantity:
    m = _QUANTITY.match(text)
    if not m:
        raise ScenarioError(
            "expected a metric name or 'FUNC(signal[i]) @ T0:T1' (see README 'Scenario "
            f"assertions'); found {text!r}", file=file, key=f"expect.{text}")
    func = m.group("func")
    if func is not None and func not in FUNCS:
        raise ScenarioError(f"unknown function {func!r}; expected one of {sorted(FUNCS)}",
                            file=file, key=f"expect.{text}")
    try:
        t0 = float(m.group("t0")) if m.group("t0") else None
        t1 = float(m.group("t1")) if m.group("t1") else None
    except ValueError:
        raise ScenarioError(f"times in {text!r} are not numbers", file=file,
                            key=f"expect.{text}") from None
    return Quantity(text, func, m.group("sig"), int(m.group("idx")) if m.group("idx") else None,
                    t0, t1, bool(m.group("colon")))


def parse_expectations(expect: dict[str, Any], *, file: str) -> list[tuple[Quantity, dict]]:
    """Validate the ``[expect]`` table's form (not its truth)."""
    out = []
    for key, check in expect.items():
        q = parse_quantity(key, file=file)
        if not isinstance(check, dict):
            raise ScenarioError(f"found {check!r}; expected a table such as "
                                "{ approx = 1.0, rel = 0.05 } or { lt = 2.0 }",
                                file=file, key=f"expect.{key}")
        unknown = set(check) - CHECK_KEYS
        if unknown:
            raise ScenarioError(f"unknown check(s) {sorted(unknown)}; expected some of "
                                f"{sorted(CHECK_KEYS)}", file=file, key=f"expect.{key}")
        if not set(check) & {"approx", "lt", "le", "gt", "ge", "between", "equals"}:
            raise ScenarioError("no check given; expected approx/lt/le/gt/ge/between/equals",
                                file=file, key=f"expect.{key}")
        if "approx" in check and not ({"rel", "abs"} & set(check)):
            raise ScenarioError("'approx' needs a tolerance 'rel' and/or 'abs'",
                                file=file, key=f"expect.{key}")
        between = check.get("between")
        if between is not None and (not isinstance(between, list) or len(between) != 2):
            raise ScenarioError(f"'between' found {between!r}; expected [low, high]",
                                file=file, key=f"expect.{key}")
        for name in ("approx", "rel", "abs", "lt", "le", "gt", "ge"):
            if name in check and not isinstance(check[name], (int, float)):
                raise ScenarioError(f"'{name}' found {check[name]!r}; expected a number",
                                    file=file, key=f"expect.{key}")
        if between is not None and not all(isinstance(b, (int, float)) for b in between):
            raise ScenarioError(f"'between' found {between!r}; expected two numbers",
                                file=file, key=f"expect.{key}")
        for name in ("approx", "rel", "abs", "lt", "le", "gt", "ge", "equals"):
            values = [check[name]] if name in check else []
            for v in values + (list(between) if name == "approx" and between else []):
                try:
                    float(v) if isinstance(v, (int, float)) else 0.0
                except OverflowError:
                    raise ScenarioError(f"'{name}' found an integer of {len(str(v))} digits; "
                                        "expected a number within float range (|x| < 1.8e308)",
                                        file=file, key=f"expect.{key}") from None
        if "equals" in check and not isinstance(check["equals"], (bool, int, float)):
            raise ScenarioError(f"'equals' found {check['equals']!r}; expected true, false or "
                                "a number", file=file, key=f"expect.{key}")
        for name in ("note", "known_deviation"):
            if name in check and not isinstance(check[name], str):
                raise ScenarioError(f"'{name}' found {check[name]!r}; expected a text",
                                    file=file, key=f"expect.{key}")
        out.append((q, check))
    return out


def quantity_value(q: Quantity, result: Any) -> float:
    """Evaluate a quantity on a result (KeyError text names what is missing)."""
    if not q.is_signal:
        if q.signal in RUN_INFO:
            return float(getattr(result, q.signal))
        if q.signal not in result.metrics:
            raise KeyError(f"no metric '{q.signal}' (metrics: {', '.join(sorted(result.metrics))})")
        return float(result.metrics[q.signal])
    if q.signal not in result.arrays:
        raise KeyError(f"no signal '{q.signal}'")
    x = np.asarray(result.arrays[q.signal], dtype=float)
    t = result.arrays["t"]
    if x.ndim > 1:
        x = x[:, q.index] if q.index is not None else np.sqrt(np.sum(x**2, axis=1))
    elif q.index not in (None, 0):
        raise KeyError(f"signal '{q.signal}' has one column; index {q.index} is out of range")
    if t.size == 0:
        return math.nan
    _check_within_run(q, t)
    if q.window:
        lo = -math.inf if q.t0 is None else q.t0
        hi = math.inf if q.t1 is None else q.t1
        sel = (t >= lo - 1e-12) & (t <= hi + 1e-12)
        x = x[sel]
        if x.size == 0:
            return math.nan
    elif q.t0 is not None:
        x = x[[int(np.argmin(np.abs(t - q.t0)))]]
    func = q.func or ("value" if x.size == 1 else "final")
    return float({
        "value": lambda v: v[0], "final": lambda v: v[-1], "mean": np.mean, "min": np.min,
        "max": np.max, "maxabs": lambda v: np.max(np.abs(v)), "ptp": np.ptp,
        "rms": lambda v: np.sqrt(np.mean(v**2)), "std": np.std,
    }[func](x))


def _check_within_run(q: Quantity, t: np.ndarray) -> None:
    """A sample time or an explicit window end past the recorded run (a shortened, interrupted
    or diverged run) is an error, not the nearest sample or a part of the window. The record's
    rows are the starts of ticks 0 … N−1, so a run of duration D = N·Δt ends one tick after its
    last row: ``@ D`` is the end of the run (its last row), anything later is not recorded."""
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    end = float(t[-1]) + dt
    last = q.t1 if q.window else q.t0
    if last is not None and last > end + 1e-9:
        raise KeyError(f"'{q.text}': t = {last:g} s is past the end of the recorded run "
                       f"(it ends at t = {end:g} s)")


def _check(value: float, check: dict) -> bool:
    ok = True
    if "approx" in check:
        tol = max(check.get("abs", 0.0), check.get("rel", 0.0) * abs(check["approx"]))
        ok &= abs(value - check["approx"]) <= tol
    for name, op in (("lt", float.__lt__), ("le", float.__le__), ("gt", float.__gt__),
                     ("ge", float.__ge__)):
        if name in check:
            ok &= op(float(value), float(check[name]))
    if "between" in check:
        lo, hi = check["between"]
        ok &= lo <= value <= hi
    if "equals" in check:
        ok &= value == float(check["equals"])
    return bool(ok) and not math.isnan(value)


def evaluate_expectations(expect: dict[str, Any], result: Any) -> list[dict]:
    """Evaluate every ``[expect]`` entry on a result: a list of JSON-ready records."""
    out = []
    for q, check in parse_expectations(expect, file=str(result.scenario.path or "<scenario>")):
        record: dict[str, Any] = {"quantity": q.text,
                                  **{k: v for k, v in check.items()
                                     if k not in ("note", "known_deviation")}}
        try:
            value = quantity_value(q, result)
            record["value"] = value if math.isfinite(value) else None
            record["passed"] = _check(value, check)
        except KeyError as exc:
            record["value"] = None
            record["passed"] = False
            record["error"] = str(exc.args[0])
        if "note" in check:
            record["note"] = check["note"]
        if "known_deviation" in check:
            record["known_deviation"] = check["known_deviation"]
        out.append(record)
    return out
