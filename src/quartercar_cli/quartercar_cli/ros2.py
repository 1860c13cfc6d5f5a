"""`ros2`: the subset of ros2cli this project's users need, where ros2cli is not installed.

No wheel of ros2cli exists for this platform, so `run`, `node list`,
`topic list|echo|hz|pub`, `param list|get|set` and `bag record|play|info`
(MCAP only) are provided here with ros2cli's arguments and output (all but
`run` in quartercar_cli.ros2cli).
Where a real ros2cli is importable, it is used instead, unchanged.
"""
from __future__ import annotations

import argparse
import os
import sys

from quartercar_cli.ros2cli import add_commands, bag
from quartercar_scenario.executables import ExecutableError, find_executable


def _real_ros2cli():
    try:
        from ros2cli.cli import main as real_main
    except ImportError:
        return None
    # run as a script, this directory is on sys.path and our own subpackage
    # quartercar_cli/ros2cli could shadow the real one: only take the real one
    here = os.path.dirname(os.path.abspath(__file__))
    found = getattr(sys.modules.get("ros2cli"), "__file__", None) or ""
    if os.path.abspath(found).startswith(os.path.join(here, "ros2cli")):
        return None
    return real_main


def _run(args: argparse.Namespace) -> int:
    try:
        path = find_executable(args.package_name, args.executable_name)
    except ExecutableError as error:
        print(error, file=sys.stderr)
        return 1
    argv = [path, *args.argv]
    if args.prefix:
        argv = [*args.prefix.split(), *argv]
    os.execvp(argv[0], argv)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="ros2", description="ros2 is an extensible command-line tool for ROS 2.")
    verbs = parser.add_subparsers(title="Commands", dest="command", metavar="")
    run = verbs.add_parser("run", help="Run a package specific executable",
                           description="Run a package specific executable")
    run.add_argument("--prefix", help="Prefix command, which should go before the executable.")
    run.add_argument("package_name", help="Name of the ROS package")
    run.add_argument("executable_name", help="Name of the executable")
    run.add_argument("argv", nargs=argparse.REMAINDER, help="Pass arbitrary arguments to the executable")
    run.set_defaults(func=_run)
    bag.add_command(verbs)
    add_commands(verbs)
    return parser


def main(argv: list[str] | None = None) -> int:
    real = _real_ros2cli()
    if real is not None:
        return real()
    argv = sys.argv[1:] if argv is None else argv
    try:
        parser = build_parser()  # imports rclpy: a Ctrl-C this early is no error either
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 0
        return args.func(args)
    except KeyboardInterrupt:
        return 2


if __name__ == "__main__":
    sys.exit(main())
