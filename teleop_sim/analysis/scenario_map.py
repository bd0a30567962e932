"""Map a loaded :class:`teleop_sim.scenario.Scenario` to its linear model and analysis inputs.

The controller families own their frequency-domain view (``two_port`` in each controller
module, except ``pd``, whose two-port is :func:`teleop_sim.analysis.imaida_pd`), so the model
analysed here is the one the simulation runs. This module only gathers the plain inputs:

- plant m, b of each arm: the arm's Pinocchio mass M(q0) (with armature, the tool on the slave)
  and the joint's viscous damping — what the controllers' own plant identification uses;
  both arms must be 1-DOF after locking;
- delays: the nominal one-way delays T1 (forward), T2 (backward) of the channel lines, as the
  loop gives them to the controllers; for Delgado's μ-test also the bounds (h_max, d);
- operator impedance Z_G = the hand's (mass, damping, stiffness) (Imaida eq. 3);
- environment Z_L: a grasped object is exactly m_w s + b_w + c_w/s; a rigid plate is Z_L = ∞;
  elastic wall, sponge and rubber wall are one-sided, and are analysed *in contact* as their
  plate mass + spring-damper; free space is Z_L = 0; other environments are not linear
  (J_p, J_f are then given for the free and rigid limits only).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import ConfigError
from .imaida import imaida_pd
from .maneuverability import Load
from .model import LinearTeleoperator
from .twoport import Impedance

Plant = tuple[float, float, float, float]  # m_m, b_m, m_s, b_s


def arm_plant(side: Any, *, is_slave: bool) -> tuple[float, float]:
    """(m, b) of a 1-DOF side: M(q0)[0, 0] [kg or kg·m²] and the joint damping."""
    from ..dynamics import ArmDynamics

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


def _first(value: float | list[float]) -> float:
    return float(value[0]) if isinstance(value, list) else float(value)


def operator_impedance(scenario: Any) -> Impedance:
    """Z_G from ``[operator] impedance`` (first joint's values when given per joint)."""
    imp = scenario.operator.impedance
    return Impedance(_first(imp.mass), _first(imp.damping), _first(imp.stiffness))


def environment_load(scenario: Any) -> tuple[Load | None, str]:
    """(Z_L or None, a one-line description of how the environment was modelled)."""
    env = scenario.slave.environment
    if env is None:
        return "free", "free space (Z_L = 0)"
    kind = env.kind
    if kind == "grasped_object":
        return (Impedance(env.mass, env.damping, env.stiffness),
                f"grasped object m_w s + b_w + c_w/s ({env.mass:g}, {env.damping:g}, "
                f"{env.stiffness:g})")
    if kind == "rigid_plate":
        return "rigid", "rigid plate (Z_L = ∞)"
    if kind in ("elastic_wall", "sponge", "rubber_wall"):
        return (Impedance(env.mass, env.damping, env.stiffness),
                f"{kind} in contact: plate {env.mass:g} kg + {env.damping:g} N·s/m + "
                f"{env.stiffness:g} N/m (one-sided in the simulation)")
    return None, f"{kind} is not linear: J_p, J_f only for the free and rigid limits"


def _pd(params: Any, plant: Plant, T1: float, T2: float) -> LinearTeleoperator:
    g = params.side_gains(1)
    m_m, b_m, m_s, b_s = plant
    return imaida_pd(
        m_m=m_m, b_m=b_m, m_s=m_s, b_s=b_s,
        K_m=float(g["K_m"][0]), K_s=float(g["K_s"][0]),
        D1_m=float(g["D1_m"][0]), D1_s=float(g["D1_s"][0]),
        D2_m=float(g["D2_m"][0]), D2_s=float(g["D2_s"][0]),
        T1=T1, T2=T2, n=float(params.n),
    )


def _cho(params: Any, plant: Plant, T1: float, T2: float) -> LinearTeleoperator:
    from ..controllers.cho_park import Plant1DOF, two_port

    return two_port(params, Plant1DOF(*plant), T1=T1, T2=T2)


def _four_channel(params: Any, plant: Plant, T1: float, T2: float) -> LinearTeleoperator:
    from ..controllers.four_channel import Plant as FCPlant
    from ..controllers.four_channel import two_port

    m_m, b_m, m_s, b_s = plant
    return two_port(params, FCPlant(m_m, b_m, m_s, b_s), T1=T1, T2=T2)


def _yokokohji(params: Any, plant: Plant, T1: float, T2: float) -> LinearTeleoperator:
    from ..controllers.yokokohji import ArmModel, two_port

    lever2 = float(params.lever) ** 2
    m_m, b_m, m_s, b_s = plant
    return two_port(params, ArmModel(m_m / lever2, b_m / lever2, m_s / lever2, b_s / lever2),
                    T1=T1, T2=T2)


BUILDERS: dict[str, Callable[[Any, Plant, float, float], LinearTeleoperator]] = {
    "pd": _pd,
    "impedance_loopback": _cho,
    "four_channel": _four_channel,
    "yokokohji": _yokokohji,
}


def model_from_scenario(scenario: Any) -> tuple[LinearTeleoperator, dict[str, Any]]:
    """(model, keyword arguments for :func:`teleop_sim.analysis.analyze_linear`).

    Raises ConfigError for a controller kind without a linear model, or non-1-DOF arms.
    """
    from ..channel.line import nominal_delay

    kind = scenario.controller.get("kind")
    if kind not in BUILDERS:
        raise ConfigError(
            f"controller kind '{kind}' has no linear frequency-domain model; `analyze` supports "
            f"{', '.join(sorted(BUILDERS))}"
        )
    params = scenario.controller_params()
    m_m, b_m = arm_plant(scenario.master, is_slave=False)
    m_s, b_s = arm_plant(scenario.slave, is_slave=True)
    dt = scenario.scenario.control_period
    T1 = nominal_delay(scenario.channel.forward, dt, scenario.base_dir)
    T2 = nominal_delay(scenario.channel.backward, dt, scenario.base_dir)
    model = BUILDERS[kind](params, (m_m, b_m, m_s, b_s), T1, T2)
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
        "environment_model": env_note,
    }
    return model, extra
