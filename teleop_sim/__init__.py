"""teleop-sim: bilateral (force-reflecting) teleoperation under communication delay.

Python API::

    import teleop_sim
    sc = teleop_sim.load_scenario("imaida_sim_case2", overrides=["controller.D2=0.5"])
    result = teleop_sim.run(sc)
    result.metrics["max_abs_tau_slave"]; result["slave.q"]; result.save("out/case2")
    again = teleop_sim.load_run("out/case2")        # signals read lazily from record.h5

    system = teleop_sim.System.build(sc)            # built once
    run = system.start(); run.advance(500); run.step(); part = run.finish()
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from teleop_sim.core.scenario import Scenario
    from teleop_sim.engine.result import Result
    from teleop_sim.engine.system import System


def load_scenario(path: Any, overrides: Any = ()) -> Scenario:
    """Load and validate a scenario file (or a shipped scenario's bare name)."""
    from teleop_sim.core.scenario import load_scenario as _load

    return _load(path, overrides)


def run(scenario: Scenario, progress: Any = None, stop: Any = None) -> Result:
    """Run a loaded scenario once and return its evaluated
    :class:`~teleop_sim.engine.result.Result`."""
    from teleop_sim.engine.system import run as _run

    return _run(scenario, progress=progress, stop=stop)


def load_run(directory: Any) -> Result:
    """A run folder written by ``teleop-sim run`` / ``Result.save``, signals read lazily."""
    from teleop_sim.engine.result import load_run as _load

    return _load(directory)


def evaluate(result: Result) -> Any:
    """Metrics and ``[expect]`` of a Result (:class:`teleop_sim.engine.evaluate.Evaluation`)."""
    from teleop_sim.engine.evaluate import evaluate as _evaluate

    return _evaluate(result)


def __getattr__(name: str) -> Any:
    if name == "System":  # imported on first use: `import teleop_sim` stays light
        from teleop_sim.engine.system import System

        return System
    raise AttributeError(f"module 'teleop_sim' has no attribute {name!r}")


__all__ = ["System", "__version__", "evaluate", "load_run", "load_scenario", "run"]
