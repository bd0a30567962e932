"""Scenario files: TOML schema, loading, ``--set`` overrides and clear error messages.

A scenario is a TOML file (stdlib ``tomllib``) validated with pydantic v2 into a frozen
:class:`Scenario`. Every error names the file, the dotted key, what was found and what was
expected; unknown keys are rejected with a did-you-mean. Units are SI throughout (s, m, kg, N,
rad, N·m); rotary joints take N·m/rad and N·m·s/rad where a linear rig takes N/m and N·s/m.

Tables (see README "Scenario format" for every key):

- ``[scenario]`` name, description, source, duration (s), control_period (s),
  physics_timestep (s; control_period must be an integer multiple), seed.
- ``[master]``, ``[slave]`` arm, params, lock, q0, qd0; the slave also environment and
  external_force (programmed force profiles on the slave's tool, N).
- ``[operator]`` see :mod:`teleop_sim.core.operator`.
- ``[channel]`` see :mod:`teleop_sim.core.channel`.
- ``[controller]`` ``kind`` plus the family's parameters (:mod:`teleop_sim.core.controllers`).
- ``[limits]`` divergence bounds; ``[expect]`` claims (:mod:`teleop_sim.core.expect`); ``[output]``.
"""

from __future__ import annotations

import copy
import datetime
import difflib
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    BaseModel,
    Field,
    PrivateAttr,
    ValidationError,
    field_validator,
    model_validator,
)

from teleop_sim.core.channel import ChannelConfig
from teleop_sim.core.config import ConfigModel
from teleop_sim.core.devices.coupling import DeviceConfig
from teleop_sim.core.environments import EnvironmentConfig
from teleop_sim.core.errors import ScenarioError, TeleopSimError
from teleop_sim.core.operator import ExternalForceConfig, ForceProfileConfig, OperatorConfig
from teleop_sim.core.sensors import SensorsConfig
from teleop_sim.core.sweep_verdict import SweepConfig
from teleop_sim.core.validation_errors import format_validation_error

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
MAX_SCENARIO_BYTES = 10_000_000  # a scenario is a page of TOML; anything this big is not one
MAX_SUBSTEPS = 1_000_000  # physics steps per control tick
MAX_TICKS = 1e15  # control ticks of a run (the disk check refuses far fewer)


class ScenarioMeta(ConfigModel):
    """``[scenario]``: identity and clock."""

    name: str = Field(pattern=NAME_PATTERN, description="run name; output folder OUT/<name>/")
    description: str = ""
    source: str = Field("", description="paper, section, table or figure this case comes from")
    duration: float = Field(gt=0, allow_inf_nan=False, description="simulated time, s")
    control_period: float = Field(0.001, gt=0, allow_inf_nan=False,
                                  description="controller and channel period, s")
    physics_timestep: float = Field(0.001, gt=0, allow_inf_nan=False,
                                    description="MuJoCo timestep, s")
    seed: int = Field(0, ge=0, description="seed of every random element (delays, loss)")

    @model_validator(mode="after")
    def _periods(self) -> ScenarioMeta:
        ratio = self.control_period / self.physics_timestep
        if not ratio <= MAX_SUBSTEPS:
            raise ValueError(
                f"control_period = {self.control_period} s is {ratio:.3g} physics steps of "
                f"{self.physics_timestep} s; expected at most {MAX_SUBSTEPS} per control tick")
        if self.duration / self.control_period > MAX_TICKS:
            raise ValueError(
                f"duration = {self.duration} s is {self.duration / self.control_period:.3g} "
                f"control ticks of {self.control_period} s; expected at most {MAX_TICKS:.0e}")
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ValueError(
                f"control_period = {self.control_period} s is not an integer multiple of "
                f"physics_timestep = {self.physics_timestep} s"
            )
        return self

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return round(self.control_period / self.physics_timestep)

    @property
    def n_ticks(self) -> int:
        """Number of control ticks: t_k = k * control_period, k = 0 .. n_ticks - 1."""
        return max(1, math.ceil(self.duration / self.control_period - 1e-9))


class SideConfig(ConfigModel):
    """``[master]`` / ``[slave]``: the arm of one site."""

    arm: str = Field(description="arm name (teleop-sim list)")
    params: dict[str, float] = Field(default_factory=dict,
                                     description="arm parameter overrides, e.g. mass (kg)")
    lock: list[str] = Field(default_factory=list, description="joints frozen at angle 0")
    q0: list[float] | None = Field(None, description="initial joint positions (rad or m)")
    qd0: list[float] | None = Field(None, description="initial joint velocities")
    torque_limit: float | None = Field(None, gt=0, description="actuator saturation, N or N·m")


class SlaveConfig(SideConfig):
    """``[slave]``: the slave arm plus its tool and environment."""

    tool: str | None = Field(None, description="tool welded at the tip (models/tools), e.g. "
                             "peg_disk; default: a probe sphere of radius 20 mm")
    environment: EnvironmentConfig | None = None
    start_in_contact: bool = Field(False, description="the case starts in contact with the "
                                   "environment on purpose (else a contact at t = 0 is an "
                                   "error: teleop_sim.engine.initial_state)")
    external_force: list[ForceProfileConfig] | ExternalForceConfig = Field(
        default_factory=list,
        description="programmed force the environment applies to the slave, e.g. Delgado's "
        "f_e step: a list of profiles is a tip force (x, y; N); a table "
        "{ space = 'joint' | 'task', force = [...] } may give joint torques (N·m or N) instead",
    )


class LimitsConfig(ConfigModel):
    """``[limits]``: when a run counts as diverged (it then stops, results are kept).

    A key left out comes from each arm's model (:mod:`teleop_sim.engine.divergence`).
    """

    max_abs_q: float | None = Field(None, gt=0, allow_inf_nan=False,
                                    description="|q| bound, m or rad (default: per arm)")
    max_abs_qd: float | None = Field(None, gt=0, allow_inf_nan=False,
                                     description="|q'| bound, m/s or rad/s (default: per arm)")
    max_contact_force: float | None = Field(None, gt=0, allow_inf_nan=False,
                                            description="|f_s| bound, N (default: per arm)")
    max_penetration: float | None = Field(None, gt=0, allow_inf_nan=False,
                                          description="deepest contact / environment joint "
                                          "beyond its range, m (default 0.005)")


class OutputConfig(ConfigModel):
    """``[output]``: what a run writes besides metrics.json and record.h5."""

    rerun_geometry_rate: float = Field(60.0, gt=0, description="3D scene log rate, Hz")


class ImpedanceSpec(ConfigModel):
    """Z(s) = m s + b + k/s (N·s/m; rotary ports kg·m², N·m·s/rad, N·m/rad)."""

    m: float = Field(0.0, ge=0, description="mass, kg")
    b: float = Field(0.0, ge=0, description="damping, N·s/m")
    k: float = Field(0.0, ge=0, description="stiffness, N/m")


class AnalysisConfig(ConfigModel):
    """``[analysis]``: inputs of ``teleop-sim analyze`` that the simulation does not need.

    Defaults are each family's paper values (Cho & Park's Z_h bounds, Yokokohji's ω_max, T).
    """

    Zh_min: ImpedanceSpec | None = Field(None, description="Cho & Park Z_h,min")
    Zh_max: ImpedanceSpec | None = Field(None, description="Cho & Park Z_h,max")
    Ze_max: ImpedanceSpec | Literal["rigid"] | None = Field(None, description="Z_e,max")
    h_max: float | None = Field(None, gt=0, description="Delgado μ-test delay bound, s")
    d: float | None = Field(None, ge=0, lt=1, description="Delgado μ-test delay-rate bound")
    w_max_J: float | None = Field(None, gt=0, description="Yokokohji J_p/J_f ω_max, rad/s")
    T_J: float | None = Field(None, gt=0, description="Yokokohji J_p/J_f lag T, s")

    def kwargs(self) -> dict[str, Any]:
        """Keyword arguments for :func:`teleop_sim.engine.linear_model.analyze_scenario`."""
        from teleop_sim.core.analysis import Impedance

        out: dict[str, Any] = {}
        for key, value in self.model_dump(exclude_none=True).items():
            out[key] = Impedance(**value) if isinstance(value, dict) else value
        return out


class _Memo:
    """A cache that takes no part in a Scenario's equality (two equal scenarios stay equal
    whether or not one has validated its controller table yet)."""

    def __init__(self) -> None:
        self.source: object = None
        self.params: Any = None

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Memo)

    __hash__ = None  # type: ignore[assignment]


class Scenario(ConfigModel):
    """A whole validated scenario. ``path`` is the file it came from (None if built in code)."""

    scenario: ScenarioMeta
    master: SideConfig
    slave: SlaveConfig
    operator: OperatorConfig = Field(default_factory=lambda: OperatorConfig())
    channel: ChannelConfig
    controller: dict[str, Any]
    limits: LimitsConfig = Field(default_factory=LimitsConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)
    analysis: AnalysisConfig = Field(default_factory=AnalysisConfig)
    sensors: SensorsConfig = Field(default_factory=SensorsConfig)
    device: DeviceConfig = Field(default_factory=DeviceConfig)  # live mode (core.devices)
    sweep: SweepConfig = Field(default_factory=SweepConfig)  # teleop_sim.core.sweep_verdict
    expect: dict[str, Any] = Field(default_factory=dict)

    path: Path | None = Field(None, exclude=True)
    raw: dict[str, Any] = Field(default_factory=dict, exclude=True, repr=False)
    # the [controller] table validated by its family's schema, once (controller_params)
    _controller_memo: _Memo = PrivateAttr(default_factory=lambda: _Memo())

    @field_validator("controller")
    @classmethod
    def _controller_kind(cls, value: dict[str, Any]) -> dict[str, Any]:
        from teleop_sim.core.controllers import registry

        kind = value.get("kind")
        if kind is None:
            raise ValueError("missing 'kind'")
        registry.family(kind)  # raises with the list of known kinds
        return value

    @property
    def name(self) -> str:
        return self.scenario.name

    @property
    def base_dir(self) -> Path:
        """Folder that relative file paths in the scenario are resolved against."""
        return self.path.parent if self.path is not None else Path.cwd()

    def controller_params(self) -> BaseModel:
        """The controller's validated parameter model (family schema), validated once: loading
        validates it (:func:`scenario_from_dict`) and every later caller (the System, the
        analysis) gets that same typed object."""
        memo = self._controller_memo
        if memo.source is not self.controller:
            from teleop_sim.core.controllers import registry

            memo.params = registry.validate(self.controller, file=str(self.path or "<scenario>"))
            memo.source = self.controller
        return memo.params


# --------------------------------------------------------------------------------------------
# --set overrides


def parse_override(text: str) -> tuple[list[str], Any]:
    """Split ``dotted.key=value``; the value is parsed as a TOML value, else taken as a string."""
    if "=" not in text:
        raise ScenarioError(f"override '{text}': expected KEY=VALUE, e.g. controller.K=10")
    key, _, value_text = text.partition("=")
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ScenarioError(f"override '{text}': the key '{key}' is not a dotted key")
    try:
        value = tomllib.loads(f"v = {value_text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = value_text.strip()
    return key.split("."), value


def apply_overrides(raw: dict[str, Any], overrides: Sequence[str], *, file: str) -> dict[str, Any]:
    """Return a copy of the raw TOML dict with each ``dotted.key=value`` applied.

    Integer path parts index lists (``operator.force.0.value``). Missing intermediate tables are
    created (validation then rejects keys that do not exist in the schema).
    """
    data = copy.deepcopy(raw)
    for text in overrides:
        parts, value = parse_override(text)
        node: Any = data
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            dotted = ".".join(parts[: i + 1])
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ScenarioError(
                        f"override '{text}': found index '{part}', expected an index below "
                        f"{len(node)}", file=file, key=dotted)
                idx = int(part)
                if last:
                    node[idx] = value
                else:
                    node = node[idx]
            elif isinstance(node, dict):
                if last:
                    node[part] = value
                else:
                    node = node.setdefault(part, {})
            else:
                raise ScenarioError(
                    f"override '{text}': '{'.'.join(parts[:i])}' is a value, not a table",
                    file=file, key=dotted)
    return data


# --------------------------------------------------------------------------------------------
# loading


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file, turning syntax errors into :class:`ScenarioError`."""
    try:
        size = path.stat().st_size
        if size > MAX_SCENARIO_BYTES and path.is_file():
            raise ScenarioError(f"the file is {size / 1e6:.1f} MB; expected a TOML scenario of "
                                f"at most {MAX_SCENARIO_BYTES / 1e6:g} MB", file=str(path))
        data = path.read_bytes()
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ScenarioError(f"not valid TOML: line {line}, column {col} (byte {exc.start}) is "
                            "not valid UTF-8; expected UTF-8 text", file=str(path)) from None
    except PermissionError:
        raise ScenarioError(f"cannot read {path}: permission denied") from None
    except FileNotFoundError:
        raise ScenarioError(f"file not found: {path}") from None
    except IsADirectoryError:
        raise ScenarioError(f"{path} is a folder, expected a .toml scenario file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"not valid TOML: {exc}", file=str(path)) from None


def scenario_from_dict(data: dict[str, Any], *, file: str = "<scenario>",
                       path: Path | None = None) -> Scenario:
    """Validate a raw dict (as parsed from TOML) into a :class:`Scenario`."""
    try:
        scenario = Scenario.model_validate({**data, "path": path, "raw": data})
    except ValidationError as exc:
        raise ScenarioError(format_validation_error(exc, data, file, Scenario)) from None
    except TeleopSimError:
        raise
    # controller params are validated by the family's own schema
    scenario.controller_params()
    for side in ("master", "slave"):
        check_side(getattr(scenario, side), side, file)
    from teleop_sim.core.expect import parse_expectations

    parse_expectations(scenario.expect, file=file)
    return scenario


def check_side(side: SideConfig, name: str, file: str) -> None:
    """Check arm, lock, params and initial-state lengths against the arm's model file."""
    from teleop_sim.core.arms import list_arms, load_arm_spec
    from teleop_sim.core.errors import ModelError

    arms = list_arms()
    if side.arm not in arms:
        close = difflib.get_close_matches(side.arm, arms, n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ScenarioError(f"found unknown arm {side.arm!r}{hint}; expected one of "
                            f"{', '.join(arms)}", file=file, key=f"{name}.arm")
    try:
        _, info = load_arm_spec(side.arm, {}, side.lock, tool=getattr(side, "tool", None))
    except ModelError as exc:
        raise ScenarioError(str(exc), file=file, key=f"{name}.lock") from None
    for param, value in side.params.items():
        try:
            load_arm_spec(side.arm, {param: value}, side.lock, tool=getattr(side, "tool", None))
        except ModelError as exc:
            raise ScenarioError(str(exc), file=file, key=f"{name}.params.{param}") from None
    for key in ("q0", "qd0"):
        values = getattr(side, key)
        if values is not None and len(values) != info.ndof:
            raise ScenarioError(
                f"found {len(values)} values; expected {info.ndof}, one per joint "
                f"({', '.join(info.joints)})", file=file, key=f"{name}.{key}")


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Load, override and validate a scenario file.

    ``path`` may also be the bare name of a shipped scenario (``imaida_sim_case2``).
    Raises :class:`ScenarioError` with a message naming file, key, found and expected.
    """
    p = resolve_scenario_path(path)
    raw = read_toml(p)
    data = apply_overrides(raw, overrides, file=str(p))
    return scenario_from_dict(data, file=str(p), path=p)


def resolve_scenario_path(path: str | Path) -> Path:
    """A path as given, or a shipped scenario's file when given its bare name."""
    p = Path(path)
    if p.exists() or p.suffix == ".toml" or len(p.parts) > 1:
        return p
    from teleop_sim.core.paths import shipped_scenarios

    files = shipped_scenarios()  # the papers' cases and the examples
    if p.name in files:
        return files[p.name]
    known = sorted(files)
    close = difflib.get_close_matches(p.name, known, n=1)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    raise ScenarioError(f"no scenario file or shipped scenario named '{path}'{hint}")


def dump_toml(data: Mapping[str, Any]) -> str:
    """Serialize a raw scenario dict back to TOML (tables, arrays, inline tables in arrays)."""
    lines: list[str] = []

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            if isinstance(v, float) and not math.isfinite(v):
                return "inf" if v > 0 else ("-inf" if v < 0 else "nan")
            return repr(v)
        if isinstance(v, (datetime.date, datetime.time)):
            return v.isoformat()  # TOML's local/offset dates and times (datetime is a date)
        if isinstance(v, str):
            return _toml_string(v)
        if isinstance(v, Mapping):
            return "{ " + ", ".join(f"{_key(k)} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        raise TypeError(f"cannot write {type(v).__name__} to TOML")

    def table(prefix: str, t: Mapping[str, Any]) -> None:
        scalars = {k: v for k, v in t.items() if not isinstance(v, Mapping)}
        subs = {k: v for k, v in t.items() if isinstance(v, Mapping)}
        if prefix:
            lines.append(f"[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{_key(k)} = {value(v)}")
        if prefix:
            lines.append("")
        for k, v in subs.items():
            table(f"{prefix}.{_key(k)}" if prefix else _key(k), v)

    table("", data)
    return "\n".join(lines).rstrip() + "\n"


def _toml_string(v: str) -> str:
    """A TOML basic string: JSON's escapes (\\n, \\t, \\", \\uXXXX) are TOML's too; DEL
    is the one control character JSON leaves raw and TOML forbids."""
    return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")


def _key(k: str) -> str:
    bare = k and k.isascii() and k.replace("_", "").replace("-", "").isalnum()
    return k if bare else _toml_string(k)


__all__ = [
    "Scenario",
    "apply_overrides",
    "dump_toml",
    "load_scenario",
    "parse_override",
    "scenario_from_dict",
]
