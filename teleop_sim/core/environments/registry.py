"""Environment registry: ``[slave] environment = { kind = "..." }`` resolves here.

A kind is one module of :mod:`teleop_sim.core.environments` that registers its config schema (a
frozen :class:`~teleop_sim.core.config.ConfigModel` with ``kind: Literal["..."]``) and how it is
built and run::

    register(ElasticWall, attach=surface(_build_elastic_wall), linear=...)

- ``attach(world, child, cfg, *, mount, tool_body, prefix)`` puts the kind's file ``child``
  (``models/environments/<kind>.xml``, loaded for it) into the assembled world spec;
  :func:`~teleop_sim.core.environments.base.surface` makes it for a kind the arm touches;
- ``runtime(cfg, model, *, prefix, tool_body_name)`` (optional) returns the kind's Python-side
  part, called by the loop every tick (:class:`~teleop_sim.core.environments.base.
  EnvironmentRuntime`);
- ``surface``: whether the kind has a face the tool can touch (the initial-state check measures
  the distance to it);
- ``linear(cfg, dt) -> (Z_L, description)`` (optional; dt the physics timestep, s): the load
  ``teleop-sim analyze`` puts on the slave port (an
  :class:`~teleop_sim.core.analysis.twoport.Impedance`, ``"rigid"`` or ``"free"``); without it
  the analysis gives J_p, J_f for the free and rigid limits only.

The scenario's config union (``EnvironmentConfig``), the build dispatch and the tests' list of
kinds are all read from here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel


@dataclass(frozen=True)
class EnvironmentKind:
    """A registered environment kind (see the module docstring)."""

    kind: str
    config: type[BaseModel]
    attach: Callable[..., None]
    runtime: Callable[..., Any] | None = None
    surface: bool = True
    linear: Callable[[Any, float], tuple[Any, str]] | None = None


_KINDS: dict[str, EnvironmentKind] = {}


def register(config: type[BaseModel], *, attach: Callable[..., None],
             runtime: Callable[..., Any] | None = None, surface: bool = True,
             linear: Callable[[Any, float], tuple[Any, str]] | None = None) -> EnvironmentKind:
    """Register the kind of ``config`` (its ``kind`` field's default) with its build and run."""
    kind = config.model_fields["kind"].default
    if not isinstance(kind, str):  # pragma: no cover - a programming error in a new kind
        raise TypeError(f"{config.__name__} needs a field kind: Literal['...'] = '...'")
    entry = EnvironmentKind(kind, config, attach, runtime, surface, linear)
    _KINDS[kind] = entry
    return entry


def kinds() -> dict[str, EnvironmentKind]:
    """Every registered kind by name, in registration order."""
    return dict(_KINDS)


def get(kind: str) -> EnvironmentKind:
    """The registered kind ``kind`` (KeyError naming the known kinds otherwise)."""
    try:
        return _KINDS[kind]
    except KeyError:
        raise KeyError(f"unknown environment kind {kind!r}; expected one of "
                       f"{', '.join(sorted(_KINDS))}") from None
