"""The exit codes of every AGAS process, the ``agas`` commands and the nodes alike (no rclpy).

``agas_tools.errors`` names the errors that end a command with them; a node that refuses
to start (a bad parameter, a malformed file or bad arguments) exits with
:data:`EXIT_USAGE` (``agas_common.node_support.run_node``).
"""

EXIT_OK = 0
"""The process did what it was asked."""
EXIT_FAILED = 1
"""The run failed: the inputs were fine but it could not go on."""
EXIT_USAGE = 2
"""A usage error: an option, a parameter or an input file is unusable (argparse's code too)."""
