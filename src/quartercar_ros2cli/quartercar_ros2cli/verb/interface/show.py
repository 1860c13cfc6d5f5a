"""`ros2 interface show TYPE`, with ros2interface's arguments, output and errors: the definition file with each
nested message type expanded under its field (one tab deeper), comments kept at the top level."""
from __future__ import annotations

import argparse
import sys

from quartercar_ros2cli.api import interface

HELP = "Output the interface definition"


class ReadStdinPipe(argparse.Action):
    """'-' reads the type from stdin (`ros2 topic type /x | ros2 interface show -`), as ros2interface does."""

    def __call__(self, parser, namespace, values, option_string=None):
        if values == "-":
            if sys.stdin.isatty():
                parser.error("expected stdin pipe")
            values = sys.stdin.readline().strip()
        if not values:
            parser.error("the passed value is empty")
        setattr(namespace, self.dest, values)


def add_arguments(parser) -> None:
    comments = parser.add_mutually_exclusive_group()
    comments.add_argument("--all-comments", action="store_true",
                          help="Show all comments, including for nested interface definitions")
    comments.add_argument("--no-comments", action="store_true", help="Show no comments or whitespace")
    arg = parser.add_argument("type", action=ReadStdinPipe,
                              help="Show an interface definition (e.g. 'example_interfaces/msg/String'). "
                                   "Passing '-' reads the argument from stdin (e.g. "
                                   "'ros2 topic type /chatter | ros2 interface show -').")
    arg.completer = lambda **_kwargs: interface.interface_types()


def main(args) -> int:
    lines = list(interface.show_lines(args.type, comments=not args.no_comments,
                                      nested_comments=args.all_comments))
    print("\n".join(lines))
    return 0
