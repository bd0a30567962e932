"""Engine layer: scenario → :class:`~teleop_sim.engine.system.System` (built once) →
:class:`~teleop_sim.engine.run.Run` (tick by tick) → :class:`~teleop_sim.engine.result.Result`
(pure data) → :func:`~teleop_sim.engine.evaluate.evaluate` (metrics, ``[expect]``).

Imports from :mod:`teleop_sim.core` only, never from :mod:`teleop_sim.apps`.
"""
