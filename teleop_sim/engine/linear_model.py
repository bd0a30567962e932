"""Map a loaded :class:`teleop_sim.core.scenario.Scenario` to its linear model and analysis inputs.

The controller families own their frequency-domain view: each registers its linear model
beside its parameters (:func:`teleop_sim.core.controllers.registry.register`, ``linear=``), or the
reason it has none, so the model analysed here is the one the simulation runs. This module
only gathers the plain inputs:

- plant m, b of each arm: the arm's Pinocchio mass M(q0) (with armature, the tool on the slave)
  and the joint's viscous damping — what the controllers' own plant identification uses;
  both arms must be 1-DOF after locking;
- delays (:func:`analysis_delay`): the frequency-domain models take constant delays e^{−sT}. A
  constant line gives its delay; a time-varying one is evaluated at the largest delay it can
  produce (function: offset + |amplitude|; bounded_random: h_max or h + κ; uniform jitter:
  base + scale; a jitter with ``max_delay``: that cap; trace: the largest delay in the file;
  buffered ``block``: (N − 1)Δt + latency — ``fifo`` is a constant (N − 1)Δt + latency). An
  unbounded jitter (exponential, normal without ``max_delay``) has no worst case: the mean is
  used and the report says so. A constant-delay verdict at the largest delay is not a proof for
  a time-varying delay (only Delgado's μ-test, which also takes the rate bound d, is); the
  report's ``delays`` entry says what was used and why. For the μ-test also (h_max, d);
- operator impedance Z_G = the hand's (mass, damping, stiffness) (Imaida eq. 3);
- environment Z_L: a grasped object is exactly m_w s + b_w + c_w/s; a rigid plate is Z_L = ∞;
  elastic wall, sponge and rubber wall are one-sided, and are analysed *in contact* as their
  plate mass (the simulated one: ``plate_mass`` at the physics timestep) + spring-damper;
  free space is Z_L = 0; other environments are not linear (J_p, J_f are then given for the
  free and rigid limits only). Each kind registers its load (``environments.registry``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from teleop_sim.core.analysis.maneuverability import Load
from teleop_sim.core.analysis.model import LinearTeleoperator
from teleop_sim.core.analysis.report import analyze_linear, json_ready
from teleop_sim.core.analysis.twoport import Impedance
from teleop_sim.core.errors import ConfigError

Plant = tuple[float, float, float, float]  # m_m, b_m, m_s, b_s


def arm_plant(side: Any, *, is_slave: bool) -> tuple[float, float]:
    """(m, b) of a 1-DOF side: M(q0)[0, 0] [kg or kg·m²] and the joint damping."""
    from teleop_sim.core.dynamics import ArmDynamics

    tool = getattr(side, "tool", None) if is_slave else None
    dyn = ArmDynamics.from_arm(side.arm, side.params, side.lock, tool=tool)
    name = "slave" if is_slave else "master"
    if dyn.nv != 1:
        raise ConfigError(
            f"the frequency-domain analysis is 1-DOF; the {name} arm '{side.arm}' has "
            f"{dyn.nv} joints ({', '.join(dyn.joint_names)}): lock all but one"
        )
    q0 = np.zeros(1) if side.q0 is None else np.asarray(side.q0, dtype=float)
    return float(dyn.mass_matrix(q0)[0, 0]), float(dyn.damping[0])


def delay_bounds(line: Any) -> tuple[float, float] | None:
    """(h_max [s], d [-]) bounding a delay line, or None if the profile has no stated bound.

    constant: (delay, 0); bounded_random: (h_max or h + κ, d) (Delgado eqs. 2-3); function:
    (offset + |amplitude|, |amplitude|·ω).
    """
    kind = getattr(line, "kind", None)
    if kind == "constant":
        return float(line.delay), 0.0
    if kind == "bounded_random":
        h_max = line.h_max if line.h_max is not None else line.h + line.kappa
        return float(h_max), float(line.d)
    if kind == "function":
        rate = float(line.max_rate)
        if rate >= 1.0:
            return None
        return float(line.offset + abs(line.amplitude)), rate
    return None


def analysis_delay(line: Any, dt: float, base_dir: Any = None) -> dict[str, Any]:
    """The constant delay (s) the linear model uses for one channel line, and why.

    Returns {"kind", "used", "nominal", "max" (None if unbounded), "note"} (module docstring).
    """
    from teleop_sim.core.channel.line import nominal_delay

    kind = getattr(line, "kind", "?")
    nominal = float(nominal_delay(line, dt, base_dir))
    worst: float | None
    if kind == "constant":
        return {"kind": kind, "used": nominal, "nominal": nominal, "max": nominal,
                "note": "constant delay"}
    if kind == "function":
        worst = float(line.offset + abs(line.amplitude))
        how = (f"τ(t) = {line.offset:g} + {line.amplitude:g} sin(...) s: its largest value "
               "offset + |amplitude|")
    elif kind == "bounded_random":
        worst = float(line.h_max if line.h_max is not None else line.h + line.kappa)
        how = "h_max" if line.h_max is not None else "h + κ"
        how = f"bounded random delay: its bound {how}"
    elif kind == "jitter":
        if line.max_delay is not None and line.distribution != "uniform":
            worst, how = float(line.max_delay), "jitter capped by max_delay"
        elif line.distribution == "uniform":
            worst = float(line.base + line.scale)
            if line.max_delay is not None:
                worst = min(worst, float(line.max_delay))
            how = "uniform jitter U[0, scale] on the base: base + scale"
        else:
            return {"kind": kind, "used": nominal, "nominal": nominal, "max": None,
                    "note": (f"{line.distribution} jitter is unbounded, so there is no worst "
                             f"case to evaluate (set max_delay to get one); the model uses the "
                             f"mean delay {nominal:g} s, which is not a bound")}
    elif kind == "trace":
        from teleop_sim.core.channel.tables import read_numeric_csv, resolve_data_file

        what = f"trace delay '{line.file}'"
        table = read_numeric_csv(resolve_data_file(line.file, base_dir, what=what), what=what)
        worst = float(line.scale * np.max(table[:, 1]) + line.offset)
        how = "the largest delay of the trace"
    elif kind == "buffered":
        worst = (line.size - 1) * dt + float(line.latency)
        if line.release == "fifo":
            return {"kind": kind, "used": nominal, "nominal": nominal, "max": nominal,
                    "note": "FIFO buffer: every sample waits (N − 1)Δt + latency (constant)"}
        how = "block release: the longest wait (N − 1)Δt + latency"
    else:  # pragma: no cover - a new line kind
        return {"kind": kind, "used": nominal, "nominal": nominal, "max": None,
                "note": "no worst case known for this delay kind; the nominal delay is used"}
    return {"kind": kind, "used": worst, "nominal": nominal, "max": worst,
            "note": (f"time-varying: evaluated at {how} = {worst:g} s (nominal {nominal:g} s); "
                     "a constant-delay verdict there does not cover the variation itself")}


def _loss_note(line: Any) -> str | None:
    loss = getattr(line, "loss", None)
    if loss is None:
        return None
    return f"packet loss ({loss.kind}) is not in the linear model"


def _first(value: float | list[float]) -> float:
    return float(value[0]) if isinstance(value, list) else float(value)


def operator_impedance(scenario: Any) -> Impedance:
    """Z_G from ``[operator] impedance`` (first joint's values when given per joint)."""
    imp = scenario.operator.impedance
    return Impedance(_first(imp.mass), _first(imp.damping), _first(imp.stiffness))


def environment_load(scenario: Any) -> tuple[Load | None, str]:
    """(Z_L or None, a one-line description of how the environment was modelled)."""
    from teleop_sim.core.environments import registry

    env = scenario.slave.environment
    if env is None:
        return "free", "free space (Z_L = 0)"
    linear = registry.get(env.kind).linear  # the kind's own linear load, if it has one
    if linear is not None:
        return linear(env, scenario.scenario.physics_timestep)
    return None, f"{env.kind} is not linear: J_p, J_f only for the free and rigid limits"


def model_from_scenario(scenario: Any) -> tuple[LinearTeleoperator, dict[str, Any]]:
    """(model, keyword arguments for :func:`teleop_sim.core.analysis.analyze_linear`).

    Raises ConfigError for a controller kind without a linear model, or non-1-DOF arms.
    """
    from teleop_sim.core.controllers.registry import family, list_controllers

    kind = scenario.controller.get("kind")
    fam = family(kind)
    if fam.linear is None:
        if fam.linear_refusal:
            raise ConfigError(f"controller kind '{kind}' has no linear frequency-domain model: "
                              f"{fam.linear_refusal}")
        supported = sorted(f.kind for f in list_controllers() if f.linear is not None)
        raise ConfigError(
            f"controller kind '{kind}' has no linear frequency-domain model; `analyze` supports "
            f"{', '.join(supported)}"
        )
    params = scenario.controller_params()
    m_m, b_m = arm_plant(scenario.master, is_slave=False)
    m_s, b_s = arm_plant(scenario.slave, is_slave=True)
    dt = scenario.scenario.control_period
    delays = {name: analysis_delay(line, dt, scenario.base_dir)
              for name, line in (("forward", scenario.channel.forward),
                                 ("backward", scenario.channel.backward))}
    for name, line in (("forward", scenario.channel.forward),
                       ("backward", scenario.channel.backward)):
        loss = _loss_note(line)
        if loss:
            delays[name]["note"] += f"; {loss}"
    T1, T2 = delays["forward"]["used"], delays["backward"]["used"]
    model = fam.linear(params, (m_m, b_m, m_s, b_s), T1, T2)
    load, env_note = environment_load(scenario)
    extra: dict[str, Any] = {"operator": operator_impedance(scenario)}
    if load is not None:
        extra["environment"] = load
    if kind == "four_channel":
        bounds = [delay_bounds(scenario.channel.forward), delay_bounds(scenario.channel.backward)]
        if all(b is not None for b in bounds):
            extra["h_max"] = max(b[0] for b in bounds)  # type: ignore[index]
            extra["d"] = max(b[1] for b in bounds)  # type: ignore[index]
    extra["_notes"] = {
        "plant": {"m_m": m_m, "b_m": b_m, "m_s": m_s, "b_s": b_s},
        "delays": delays,
        "environment_model": env_note,
    }
    return model, extra


def analyze_scenario(scenario: object, **kw: Any) -> dict[str, Any]:
    """Map a loaded scenario to its linear model and run :func:`analyze_linear`.

    The mapping (plant from the arms' own models, nominal delays, hand impedance as Z_G, the
    environment as Z_L, delay bounds for the μ-test) is this module.
    ``kw`` overrides any :func:`analyze_linear` argument (e.g. Cho & Park's ``Zh_max``). Adds
    ``plant`` (m_m, b_m, m_s, b_s) and ``environment_model`` (how Z_L was chosen) to the result.
    """
    model, extra = model_from_scenario(scenario)
    notes = extra.pop("_notes", {})
    out = analyze_linear(model, **{**extra, **kw})
    out.update(json_ready(notes))
    return out
