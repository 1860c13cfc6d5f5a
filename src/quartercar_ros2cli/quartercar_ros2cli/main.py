"""`ros2`: the subset of ros2cli this project's users need, where ros2cli is not installed.

No wheel of ros2cli exists for this platform, so `run`, `node list`, `topic list|echo|hz|pub`,
`param list|get|set` and `bag record|play|info` (MCAP only) are provided here with ros2cli's
arguments and output. Where a real ros2cli is importable, it is used instead, unchanged.
"""
from __future__ import annotations

import argparse
import sys


def _real_ros2cli():
    try:
        from ros2cli.cli import main as real_main
    except ImportError:
        return None
    return real_main


def build_parser() -> argparse.ArgumentParser:
    from quartercar_ros2cli.command import add_commands

    parser = argparse.ArgumentParser(prog="ros2", description="ros2 is an extensible command-line tool for ROS 2.")
    commands = parser.add_subparsers(title="Commands", dest="command", metavar="")
    add_commands(commands)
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
