"""Apps layer: the command line (one module per sub-command in :mod:`teleop_sim.apps.commands`),
sweeps, the Rerun recording, figures and the benchmark. Built on :mod:`teleop_sim.engine`."""
