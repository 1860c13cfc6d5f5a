"""`ros2`: the subset of ros2cli this project's users need, where ros2cli is not installed.

No wheel of ros2cli exists for this platform, so `run`, `node list|info`, `topic list|info|type|echo|hz|pub`,
`param list|get|set|describe|dump|load`, `interface show` and `bag record|play|info` (MCAP only) are provided here
with ros2cli's arguments and output. Where a real ros2cli is importable, it is used instead, unchanged.
"""
from __future__ import annotations

import argparse
import os
import sys


def _real_ros2cli():
    try:
        from ros2cli.cli import main as real_main
    except ImportError:
        return None
    return real_main


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The `ros2` parser; command: the verbs of that command alone (None: every command's, for the help and the
    shell completion)."""
    from quartercar_ros2cli.command import add_commands

    parser = argparse.ArgumentParser(prog="ros2", description="ros2 is an extensible command-line tool for ROS 2.")
    parser.add_argument("--use-python-default-buffering", action="store_true",
                        help="Do not force line buffering in stdout and instead use the python default buffering, "
                             "which might be affected by PYTHONUNBUFFERED/-u and depends on whatever stdout is "
                             "interactive or not")
    commands = parser.add_subparsers(title="Commands", dest="command", metavar="")
    add_commands(commands, command)
    return parser


# Commands of ros2cli that this subset lacks, and what to use here instead.
INSTEAD = {
    "launch": "no launch here: `quartercar simulate` starts and records every node of a run, or `ros2 run` each "
              "node (with a full ROS install: `ros2 launch quartercar simulate.launch.py`)",
    "service": "no services verb here: the nodes' parameters are `ros2 param list|get|set|describe|dump`",
    "action": "no actions in this project",
}


def unknown_command(argv: list[str], commands) -> str | None:
    """The one-line error for a first word that is not one of `commands` (None: it is, or there is none)."""
    first = next((a for a in argv if not a.startswith("-")), None)
    if first is None or first in commands:
        return None
    hint = INSTEAD.get(first, "`ros2 --help` lists them")
    return (f"ros2: error: '{first}' is not a command of this ros2 (the subset of ros2cli in quartercar_ros2cli: "
            f"{', '.join(commands)}): {hint}")


def main(argv: list[str] | None = None) -> int:
    real = _real_ros2cli()
    if real is not None:
        return real()
    argv = sys.argv[1:] if argv is None else argv
    try:
        completing = "_ARGCOMPLETE" in os.environ
        first = next((a for a in argv if not a.startswith("-")), None)
        parser = build_parser(None if completing else first)  # a Ctrl-C while it imports is no error either
        if completing:  # shell completion: `eval "$(register-python-argcomplete ros2)"`
            import argcomplete
            argcomplete.autocomplete(parser, exclude=["-h", "--help"])  # as ros2cli
        commands = next(a.choices for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        error = unknown_command(argv, list(commands))
        if error:
            print(error, file=sys.stderr)
            return 2
        args = parser.parse_args(argv)
        if not args.use_python_default_buffering:  # ros2cli's default: each line is written as it is printed
            try:
                sys.stdout.reconfigure(line_buffering=True)
            except AttributeError:  # not a TextIOWrapper (an embedding's stdout): left as it is
                pass
        if not getattr(args, "func", None):
            parser.print_help()
            return 0
        return args.func(args)
    except KeyboardInterrupt:
        return 2


if __name__ == "__main__":
    sys.exit(main())
