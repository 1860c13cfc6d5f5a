"""The `ros2` command groups, built from the verb modules, and ros2cli's exit behaviour around a verb.

Arguments and output follow ros2cli (Jazzy), so that commands and scripts written for a real ros2cli
work here unchanged. Errors are one line on stderr and exit code 1, as ros2cli does for a verb that
returns a message; Ctrl-C ends a streaming verb without a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys

from quartercar_ros2cli.api import CliError

# (group, its help, its verbs): each verb is the module quartercar_ros2cli.verb.<group>.<verb>
GROUPS = (
    ("bag", "Various rosbag related sub-commands", ("record", "play", "info")),
    ("interface", "Show information about ROS interfaces", ("show",)),
    ("node", "Various node related sub-commands", ("list", "info")),
    ("param", "Various param related sub-commands", ("list", "get", "set", "describe", "dump", "load")),
    ("topic", "Various topic related sub-commands", ("list", "info", "type", "echo", "hz", "pub")),
)


RUN_HELP = "Run a package specific executable"  # verb/run.py's HELP, for the parser of another command


def run_verb(func, args: argparse.Namespace) -> int:
    """Call a verb's main; turn CliError and Ctrl-C into ros2cli's exit behaviour."""
    try:
        rc = func(args)
    except CliError as error:
        print(str(error).splitlines()[0] if str(error) else type(error).__name__, file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return int(signal.SIGINT)  # ros2cli returns signal.SIGINT on Ctrl-C
    except BrokenPipeError:  # `ros2 topic echo ... | head`
        try:  # keep the interpreter's final flush of stdout quiet
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return 0
    return 0 if rc is None else rc


def add_verb(subparsers, name: str, module_name: str) -> None:
    """Add the verb module `module_name` (HELP, optional DESCRIPTION, add_arguments, main) as `name`."""
    module = importlib.import_module(module_name)
    parser = subparsers.add_parser(name, help=module.HELP, description=getattr(module, "DESCRIPTION", module.HELP))
    module.add_arguments(parser)
    parser.set_defaults(func=lambda args: run_verb(module.main, args))


def add_group(commands, name: str, help_text: str):
    """Add a command group (e.g. `topic`) and return its verb subparsers; alone it prints its help."""
    parser = commands.add_parser(name, help=help_text, description=help_text)
    verbs = parser.add_subparsers(title="Commands", dest="verb", metavar="")

    def show_help(_args):
        parser.print_help()
        return 0

    parser.set_defaults(func=show_help)
    return verbs


def add_commands(commands, only: str | None = None) -> None:
    """Add `run` and the command groups to the `ros2` subparsers; only: the verbs of that command alone (its
    modules import rclpy and the message types, which `ros2 run` does not need before it execs the node)."""
    if only in (None, "run"):
        add_verb(commands, "run", "quartercar_ros2cli.verb.run")
    else:
        commands.add_parser("run", help=RUN_HELP)
    for group, help_text, verbs in GROUPS:
        subparsers = add_group(commands, group, help_text)
        for verb in verbs if only in (None, group) else ():
            add_verb(subparsers, verb, f"quartercar_ros2cli.verb.{group}.{verb}")
