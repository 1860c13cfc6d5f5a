"""`ros2 node list`, with ros2node's arguments and output."""
from __future__ import annotations

import sys

from quartercar_cli.ros2cli import add_discovery_arguments, add_group, verb_main


def add_command(commands) -> None:
    verbs = add_group(commands, "node", "Various node related sub-commands")
    parser = verbs.add_parser("list", help="Output a list of available nodes",
                              description="Output a list of available nodes")
    add_discovery_arguments(parser)
    parser.add_argument("-a", "--all", action="store_true", help="Display all nodes even hidden ones")
    parser.add_argument("-c", "--count-nodes", action="store_true",
                        help="Only display the number of nodes discovered")
    parser.set_defaults(func=verb_main(_list))


def _list(args) -> int:
    from quartercar_cli.ros2cli import api

    with api.CliNode(use_sim_time=args.use_sim_time) as cli:
        cli.discover(args.spin_time)
        names = cli.node_names(include_hidden=args.all)
    if args.count_nodes:
        print(len(names))
        return 0
    if len(set(names)) != len(names):
        print("WARNING: Be aware that there are nodes in the graph that share an exact name, "
              "which can have unintended side effects.", file=sys.stderr)
    for name in names:
        print(name)
    return 0
