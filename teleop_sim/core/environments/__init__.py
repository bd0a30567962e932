"""Environment library: the objects the slave touches, holds or is tied to.

Each kind is one module of this package (config, build and runtime together) that registers
itself (:mod:`.registry`); its MJCF file ``models/environments/<kind>.xml`` loads on its own and
its config's defaults are the papers' numbers (``models/environments/README.md`` says where each
comes from). :func:`attach_environment` loads the file, applies the config and attaches it to
the assembled world spec at the slave's base frame; :func:`build_environment_runtime` returns
the Python-side part (only the grasped object has one). Free space is no environment. What the
kinds share — the contact model, the surface schemas, the assembly helpers and their
conventions — is :mod:`.base`.

``EnvironmentConfig`` (the scenario's ``[slave] environment`` table) is the discriminated union
of the registered configs: adding a kind is adding its module (the modules of this package are
all imported here, sorted by name), nothing else.
"""

from __future__ import annotations

import importlib
import pkgutil
from typing import Annotated, Union

import mujoco
from pydantic import Field

from teleop_sim.core.environments import registry
from teleop_sim.core.environments.base import (
    CONTACT_CONE,
    CONTACT_IMPRATIO,
    CONTACT_SOLIMP,
    CONTACT_SOLREF,
    CONTACT_SOLREFFRICTION,
    HARD_SOLIMP,
    HARD_SOLREF,
    MAX_PLATE_OMEGA_DT,
    MIN_PLATE_MASS,
    PLATE_OMEGA_DT,
    EnvironmentRuntime,
    _check_plate_rate,
    _Compliant,
    _load,
    _Surface,
    list_environments,
    plate_mass,
    quat_minus_x_to,
)
from teleop_sim.core.errors import ConfigError

_INFRASTRUCTURE = {"base", "registry"}
for _info in sorted(pkgutil.iter_modules(__path__), key=lambda i: i.name):
    if _info.name not in _INFRASTRUCTURE and not _info.name.startswith("_"):
        importlib.import_module(f"{__name__}.{_info.name}")

from teleop_sim.core.environments.elastic_cord import ElasticCord  # noqa: E402
from teleop_sim.core.environments.elastic_wall import ElasticWall  # noqa: E402
from teleop_sim.core.environments.grasped_object import (  # noqa: E402
    PAPER_OBJECTS,
    GraspedObject,
    GraspedObjectRuntime,
)
from teleop_sim.core.environments.peg_in_hole import PegInHole, peg_in_hole_boxes  # noqa: E402
from teleop_sim.core.environments.rigid_plate import RigidPlate  # noqa: E402
from teleop_sim.core.environments.rubber_wall import RubberWall  # noqa: E402
from teleop_sim.core.environments.sponge import Sponge  # noqa: E402

EnvironmentConfig = Annotated[
    Union[tuple(k.config for k in registry.kinds().values())],  # noqa: UP007 - built at runtime
    Field(discriminator="kind"),
]
"""The ``[slave] environment`` table: one of the registered kinds' configs, by ``kind``."""

#: kind -> its surface builder ``build(child, cfg)`` (the kinds the arm touches)
_SURFACE_BUILDERS = {k: e.attach.build for k, e in registry.kinds().items()
                     if hasattr(e.attach, "build")}


def attach_environment(
    world: mujoco.MjSpec,
    config: EnvironmentConfig,
    *,
    mount: mujoco.MjsFrame,
    tool_body: mujoco.MjsBody,
    prefix: str = "env/",
    arm_spec: mujoco.MjSpec | None = None,
) -> None:
    """Add the environment ``config`` to ``world`` (the assembled spec, before compile).

    ``mount`` is a frame at the slave arm's base pose (config positions are in that frame);
    ``tool_body`` is the body at the slave's tip carrying its force sensor: the grasped object is
    welded to it as a child body, the elastic cord's end is a site on it. All names get
    ``prefix``; a site ``<prefix>base`` marks the mount (the runtime reads the base frame from
    it). ``arm_spec`` is accepted for the site assembly's convenience and not needed by any
    current kind. Raises :class:`ConfigError` when a compliant plate would ring unstably at the
    world's timestep and :class:`ModelError` when a shipped file lacks an expected element.
    """
    del arm_spec  # reserved: no current kind needs the arm's own spec
    kind = config.kind
    if kind not in registry.kinds():  # pragma: no cover - the union is closed
        raise ConfigError(f"unknown environment kind '{kind}'; expected {list_environments()}")
    entry = registry.get(kind)
    child = _load(kind, world)
    mount.add_site(name=f"{prefix}base", size=[0.004, 0.004, 0.004], group=4)
    if isinstance(config, _Compliant):
        _check_plate_rate(config, float(world.option.timestep))
    entry.attach(world, child, config, mount=mount, tool_body=tool_body, prefix=prefix)


def build_environment_runtime(
    config: EnvironmentConfig | None,
    model: mujoco.MjModel,
    *,
    prefix: str = "env/",
    tool_body_name: str,
) -> EnvironmentRuntime | None:
    """The Python-side part of ``config`` in the compiled ``model``, or None if it has none
    (only the grasped object has one). Raises :class:`ModelError` when the model was not built
    by :func:`attach_environment` with the same prefix and tool body."""
    if config is None:
        return None
    entry = registry.get(config.kind)
    if entry.runtime is None:
        return None
    return entry.runtime(config, model, prefix=prefix, tool_body_name=tool_body_name)


__all__ = [
    "CONTACT_CONE", "CONTACT_IMPRATIO", "CONTACT_SOLIMP", "CONTACT_SOLREF",
    "CONTACT_SOLREFFRICTION", "HARD_SOLIMP", "HARD_SOLREF", "MAX_PLATE_OMEGA_DT",
    "MIN_PLATE_MASS", "PAPER_OBJECTS", "PLATE_OMEGA_DT", "ElasticCord", "ElasticWall",
    "EnvironmentConfig", "EnvironmentRuntime", "GraspedObject", "GraspedObjectRuntime",
    "PegInHole", "RigidPlate", "RubberWall", "Sponge", "_Surface", "attach_environment",
    "build_environment_runtime", "list_environments", "peg_in_hole_boxes", "plate_mass",
    "quat_minus_x_to", "registry",
]
