"""Exit codes of every ``teleop-sim`` command (README "Command line" has the per-command table).

0 ok; 1 an expectation failed; 2 bad input or usage, or an output that cannot be written
(one-paragraph message, no traceback); 3 the simulation diverged when the scenario did not expect
it; 130 / 143 interrupted by SIGINT / SIGTERM (``run`` writes what it recorded first); 141 stdout
was closed early (``| head``), silently.
"""

EXIT_OK, EXIT_EXPECTATION, EXIT_BAD_INPUT, EXIT_DIVERGED = 0, 1, 2, 3
EXIT_SIGINT, EXIT_SIGTERM, EXIT_BROKEN_PIPE = 130, 143, 141  # 128 + signal number
