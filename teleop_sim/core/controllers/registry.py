"""Controller registry: ``[controller] kind = "..."`` resolves here.

A family registers a parameter schema (a :class:`~teleop_sim.core.config.ConfigModel`), a factory
``factory(params, ctx: PairContext) -> ControllerPair`` and, beside them, its linear 1-DOF
model for ``teleop-sim analyze`` — ``linear(params, plant, T1, T2) -> LinearTeleoperator``
with ``plant`` = (m_m, b_m, m_s, b_s) of the two 1-DOF arms (kg or kg·m², N·s/m or N·m·s/rad)
and the constant delays T1, T2 (s) — or the reason it has none (``linear_refusal``)::

    @register("pd", PDParams, linear=linear_pd)
    def build_pd(params: PDParams, ctx: PairContext) -> ControllerPair: ...

A family's two-port reads the same gain function as its controllers, so the analysis and the
simulation describe one controller.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError

from teleop_sim.core.controllers import families
from teleop_sim.core.controllers.base import ControllerPair, PairContext
from teleop_sim.core.errors import ScenarioError
from teleop_sim.core.validation_errors import format_validation_error

Plant = tuple[float, float, float, float]
"""(m_m, b_m, m_s, b_s) of two 1-DOF arms: what a family's linear model is built on."""


@dataclass(frozen=True)
class Family:
    """A registered controller family: ``kind``, its parameter schema, its factory, a summary
    line (the factory's docstring), and its linear model (or why it has none)."""

    kind: str
    params: type[BaseModel]
    factory: Callable[[Any, PairContext], ControllerPair]
    summary: str
    linear: Callable[[Any, Plant, float, float], Any] | None = None
    linear_refusal: str | None = None


_FAMILIES: dict[str, Family] = {}


def register(kind: str, params: type[BaseModel], *,
             linear: Callable[[Any, Plant, float, float], Any] | None = None,
             linear_refusal: str | None = None) -> Callable[[Callable], Callable]:
    """Register a controller family under ``kind`` with its parameter schema and, optionally,
    its linear model ``linear(params, plant, T1, T2)`` or the reason it has none."""

    def deco(factory: Callable) -> Callable:
        doc = (factory.__doc__ or "").strip().splitlines()
        _FAMILIES[kind] = Family(kind, params, factory, doc[0] if doc else "", linear,
                                 linear_refusal)
        return factory

    return deco


def family(kind: str) -> Family:
    """The family registered as ``kind`` (its module imported on first use); ValueError listing
    the known kinds otherwise."""
    if isinstance(kind, str) and kind not in _FAMILIES:
        families.load(kind)
    if not isinstance(kind, str) or kind not in _FAMILIES:
        known = sorted(set(_FAMILIES) | set(families.BUILTIN))
        close = difflib.get_close_matches(str(kind), known, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ValueError(
            f"unknown controller kind {kind!r}{hint}; expected one of {', '.join(known)}"
        )
    return _FAMILIES[kind]


def list_controllers() -> list[Family]:
    families.load_all()
    return [_FAMILIES[k] for k in sorted(_FAMILIES)]


def validate(controller: dict[str, Any], *, file: str) -> BaseModel:
    """Validate the ``[controller]`` table against its family's schema."""
    kind = controller.get("kind")
    try:
        fam = family(kind)
    except ValueError as exc:
        raise ScenarioError(str(exc), file=file, key="controller.kind") from None
    params = {k: v for k, v in controller.items() if k != "kind"}
    try:
        return fam.params.model_validate(params)
    except ValidationError as exc:
        text = format_validation_error(exc, params, file, model=fam.params)
        text = (text.replace(f"{file}: key '", f"{file}: key 'controller.")
                .replace(f"{file}: unknown key '", f"{file}: unknown key 'controller.")
                .replace("'controller.<table>'", "'controller'"))
        raise ScenarioError(text) from None


def build(params: BaseModel, kind: str, ctx: PairContext) -> ControllerPair:
    """The pair of family ``kind`` from its already validated ``params``
    (:meth:`teleop_sim.core.scenario.Scenario.controller_params`: validated once, at loading)."""
    return family(kind).factory(params, ctx)
