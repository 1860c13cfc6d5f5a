"""`ros2 bag info BAG`, with ros2bag's arguments and output, for MCAP."""
from __future__ import annotations

import sys

from quartercar_ros2cli.api import bag

HELP = "Print information about a bag to the screen"


def add_arguments(parser) -> None:
    parser.add_argument("bag_path", metavar="BAG", help="Bag to open (an .mcap file or a bag directory)")
    bag.add_storage_argument(parser)
    parser.add_argument("-t", "--topic-name", action="store_true", help="Only display topic names.")
    parser.add_argument("--sort", default="name", choices=("name", "type", "count"),
                        help="Configuration for sorting of output. By default sorts by topic name - "
                             "use this argument to override.")


def main(args) -> int:
    bag.check_storage(args.storage)
    info = bag.read_info(args.bag_path, args.sort)
    if args.topic_name:
        for topic in info.topics:
            print(topic.name)
    else:
        print(bag.format_info(info, bag.shown_files(info, args.bag_path)))
    for warning in bag.info_warnings(info, args.bag_path):
        print(f"WARNING: {warning}", file=sys.stderr)
    return 0
