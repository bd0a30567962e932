"""Sub-command modules of the ``teleop-sim`` CLI (see :mod:`teleop_sim.cli_extra`)."""
