"""The `ros2` verbs, one module each: `run.py` and `<group>/<verb>.py` (e.g. `topic/echo.py`).

A verb module has HELP (and DESCRIPTION when it differs), add_arguments(parser) and main(args),
which returns the exit code or raises api.CliError. Verbs parse arguments and print; what they share
is in quartercar_ros2cli.api, and no verb imports another.
"""
