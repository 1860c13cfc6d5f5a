"""`ros2 run PACKAGE EXECUTABLE [ARGS]`: find the executable as ros2run does and run it in this process."""
from __future__ import annotations

import argparse
import os
import sys

from quartercar_ros2cli.command import RUN_HELP
from quartercar_scenario.executables import ExecutableError, find_executable

HELP = RUN_HELP


def add_arguments(parser) -> None:
    parser.add_argument("--prefix", help="Prefix command, which should go before the executable.")
    parser.add_argument("package_name", help="Name of the ROS package")
    parser.add_argument("executable_name", help="Name of the executable")
    parser.add_argument("argv", nargs=argparse.REMAINDER, help="Pass arbitrary arguments to the executable")


def main(args) -> int:
    try:
        path = find_executable(args.package_name, args.executable_name)
    except ExecutableError as error:
        print(error, file=sys.stderr)
        return 1
    argv = [path, *args.argv]
    if args.prefix:
        argv = [*args.prefix.split(), *argv]
    os.execvp(argv[0], argv)
