"""The `node`, `topic` and `param` verbs of the `ros2` subset (see quartercar_cli.ros2).

Each verb group lives in its own module (argument parsing and printing);
the ROS work is in `api`. Arguments and output follow ros2cli (Jazzy) so that
commands and scripts written for a real ros2cli work here unchanged.

Errors are one line on stderr and exit code 1, as ros2cli does for a verb
that returns a message; Ctrl-C ends a streaming verb without a traceback.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys


class CliError(Exception):
    """A user-facing problem; its message is printed on one line, without traceback."""


def add_commands(commands) -> None:
    """Add the node, topic and param command groups to the `ros2` subparsers."""
    from quartercar_cli.ros2cli import node, param, topic

    for module in (node, param, topic):
        module.add_command(commands)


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


def verb_main(func):
    """Wrap a verb's main for argparse's set_defaults(func=...)."""
    def main(args: argparse.Namespace) -> int:
        return run_verb(func, args)
    return main


def add_group(commands, name: str, help_text: str):
    """Add a command group (e.g. `topic`) and return its verb subparsers."""
    parser = commands.add_parser(name, help=help_text, description=help_text)
    verbs = parser.add_subparsers(title="Commands", dest="verb", metavar="")

    def show_help(_args):
        parser.print_help()
        return 0

    parser.set_defaults(func=show_help)
    return verbs


def add_discovery_arguments(parser) -> None:
    """ros2cli's daemon options: accepted for compatibility; discovery is always direct here."""
    parser.add_argument("--spin-time", type=float, default=None, metavar="SPIN_TIME",
                        help="Spin time in seconds to wait for discovery (default: until the "
                             "graph is quiet, 2 to 3 s)")
    parser.add_argument("-s", "--use-sim-time", action="store_true",
                        help="Enable ROS simulation time")
    parser.add_argument("--no-daemon", action="store_true",
                        help="Do not spawn nor use an already running daemon (always the case here)")
