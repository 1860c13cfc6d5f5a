"""`ros2 bag record`, with ros2bag's arguments, for MCAP.

Options of ros2bag that make no sense here (other storage plugins, compression, splitting, QoS
override files) are not offered; `--max-cache-size` is accepted and ignored (the recorder writes
each chunk straight to the file).
"""
from __future__ import annotations

from quartercar_ros2cli.api import bag

HELP = "Record ROS data to a bag"
DESCRIPTION = "Record ROS data to a bag (MCAP)"


def add_arguments(parser) -> None:
    parser.add_argument("topics", nargs="*", default=[], metavar="TOPIC", help="List of topics to record.")
    parser.add_argument("-a", "--all", "--all-topics", dest="all", action="store_true",
                        help="Record all topics: the quartercar contract topics and every topic "
                             "found in the graph. Hidden topics are excluded unless "
                             "--include-hidden-topics.")
    parser.add_argument("--include-hidden-topics", action="store_true",
                        help="Record also hidden topics (with -a).")
    parser.add_argument("-o", "--output", metavar="URI",
                        help="Destination of the bagfile to create: a bag directory (default: "
                             "rosbag2_year_month_day-hour_minute_second), or a file ending in .mcap")
    bag.add_storage_argument(parser)
    parser.add_argument("--max-cache-size", type=int, default=None, metavar="BYTES",
                        help="Accepted for compatibility and ignored: each chunk is written "
                             "straight to the file.")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="Use simulation time for message timestamps by subscribing to /clock")


def main(args) -> int:
    bag.check_storage(args.storage)
    topics = bag.record_topics(args.topics, args.all, args.include_hidden_topics)
    output, directory = bag.output_path(args.output)
    code = bag.run_recorder(bag.recorder_argv(output, topics, args.use_sim_time))
    if code == 0 and directory is not None:
        bag.write_metadata_yaml(directory)
    return code
