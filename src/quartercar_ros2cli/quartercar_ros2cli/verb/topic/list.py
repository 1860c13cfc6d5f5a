"""`ros2 topic list`, with ros2topic's arguments and output."""
from __future__ import annotations

from quartercar_ros2cli.api import graph
from quartercar_ros2cli.api.arguments import add_discovery_arguments
from quartercar_ros2cli.api.node import CliNode

HELP = "Output a list of available topics"


def add_arguments(parser) -> None:
    add_discovery_arguments(parser)
    parser.add_argument("-t", "--show-types", action="store_true", help="Additionally show the topic type")
    parser.add_argument("-c", "--count-topics", action="store_true",
                        help="Only display the number of topics discovered")
    parser.add_argument("--include-hidden-topics", "-a", "--all", action="store_true",
                        help="Consider hidden topics as well")
    parser.add_argument("-v", "--verbose", action="store_true", help="List full details about each topic")


def main(args) -> int:
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        graph.discover(cli, args.spin_time)
        topics = graph.topic_names_and_types(cli, include_hidden=args.include_hidden_topics)
        counts = {name: (cli.node.count_publishers(name), cli.node.count_subscribers(name))
                  for name, _ in topics} if args.verbose else {}
    if args.count_topics:
        print(len(topics))
        return 0
    if args.verbose:
        for title, index, word in (("Published", 0, "publisher"), ("Subscribed", 1, "subscriber")):
            lines = [f"{title} topics:"]
            for name, types in topics:
                count = counts[name][index]
                if count:
                    lines.append(f" * {name} [{', '.join(types)}] {count} {word}{'s' if count > 1 else ''}")
            print("\n".join(lines) + "\n")
        return 0
    for name, types in topics:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0
