"""Operator models: programmed muscle forces, a passive hand impedance and a task operator.

- :mod:`.profiles`: force profiles (constant, step/pulse, sine, raised cosine, ramp-step,
  piecewise-linear table, CSV; lists are summed), also used for the programmed environment force
  at the slave (:class:`ExternalForceConfig`, Delgado et al. Sec. 5).
- :mod:`.core`: :class:`Operator` — Imaida & Senda eq. (3), τ_op = m_op ẍ + b_op ẋ + c_op x + f_m.
- :mod:`.task`: the scripted task operator (phases, perception guards, vision).

TOML shape::

    [operator]
    space = "joint"            # or "task": planar tip force (x, y) in the master base frame
    impedance = { mass = 0.0, damping = 0.0, stiffness = 0.0 }   # kg, N·s/m, N/m (rotary units
                                                                 # in joint space); rest = [..]
    force = [ { kind = "step", value = 1.0, start = 10.0, stop = 20.0 } ]   # summed; each may
                                        # take axis = i (default 0) or direction = [..]
    # [operator.task] ... phases with force laws and `until` guards, see
    # teleop_sim.core.operator.task

Profiles: ``{ kind = "constant", value }``, ``{ kind = "step", value, start, stop = inf }``,
``{ kind = "sine", amplitude, frequency | angular_frequency, phase = 0, offset = 0 }``,
``{ kind = "raised_cosine", amplitude, frequency | angular_frequency }`` (Yokokohji's
5 - 5 cos 4πt: amplitude = 5, frequency = 2), ``{ kind = "ramp_step", value, rise }``,
``{ kind = "table", points = [[t, v], ...] }``, ``{ kind = "csv", file, scale = 1 }``; every
profile also takes ``start`` / ``stop`` (window, s; local time τ = t - start).
"""

from __future__ import annotations

from teleop_sim.core.operator.core import HandImpedanceConfig, Operator, OperatorConfig, Perception
from teleop_sim.core.operator.profiles import (
    ConstantForce,
    CsvForce,
    ExternalForceConfig,
    ForceProfileConfig,
    RaisedCosineForce,
    RampStepForce,
    SineForce,
    StepForce,
    TableForce,
    profile_values,
)
from teleop_sim.core.operator.task import (
    GuardConfig,
    PhaseConfig,
    SlaveViewConfig,
    TaskConfig,
    TaskRunner,
)

__all__ = [
    "ConstantForce",
    "CsvForce",
    "ExternalForceConfig",
    "ForceProfileConfig",
    "GuardConfig",
    "HandImpedanceConfig",
    "Operator",
    "OperatorConfig",
    "Perception",
    "PhaseConfig",
    "RaisedCosineForce",
    "RampStepForce",
    "SineForce",
    "SlaveViewConfig",
    "StepForce",
    "TableForce",
    "TaskConfig",
    "TaskRunner",
    "profile_values",
]
