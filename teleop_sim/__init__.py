"""teleop-sim: bilateral (force-reflecting) teleoperation under communication delay.

Python API::

    import teleop_sim
    sc = teleop_sim.load_scenario("imaida_sim_case2", overrides=["controller.D2=0.5"])
    result = teleop_sim.run(sc)
    result.metrics["max_abs_tau_slave"]; result["slave.q"]; result.save("out/case2")
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from .result import Result
    from .scenario import Scenario


def load_scenario(path: Any, overrides: Any = ()) -> Scenario:
    """Load and validate a scenario file (or a shipped scenario's bare name)."""
    from .scenario import load_scenario as _load

    return _load(path, overrides)


def run(scenario: Scenario, progress: Any = None) -> Result:
    """Run a loaded scenario once and return its :class:`~teleop_sim.result.Result`."""
    from .loop import run as _run

    return _run(scenario, progress=progress)


__all__ = ["__version__", "load_scenario", "run"]
