"""Core layer: configuration, world assembly, dynamics, channel, operator, environments,
controllers and the frequency-domain analysis.

Nothing here imports from :mod:`teleop_sim.engine` or :mod:`teleop_sim.apps`;
:mod:`teleop_sim.core.analysis` is a leaf (pure numpy: it imports only
:mod:`teleop_sim.core.errors`).
"""
