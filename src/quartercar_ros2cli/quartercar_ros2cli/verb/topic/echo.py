"""`ros2 topic echo TOPIC [TYPE]`, with ros2topic's arguments and output."""
from __future__ import annotations

import sys
import time

import yaml

from quartercar_ros2cli.api import graph, message
from quartercar_ros2cli.api.arguments import nonnegative_int, positive_float
from quartercar_ros2cli.api.node import CliNode
from quartercar_ros2cli.api.qos import adapts_to_publishers, add_qos_arguments, subscription_qos

HELP = "Output messages from a topic"
DEFAULT_TRUNCATE_LENGTH = 128
TYPE_WAIT = 5.0  # s: without a type, wait this long for the topic to be discovered


def add_arguments(parser) -> None:
    arg = parser.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    arg.completer = graph.complete_topic_names
    parser.add_argument("message_type", nargs="?",
                        help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    add_qos_arguments(parser, subscribe=True, default_preset=None)
    parser.add_argument("--csv", action="store_true",
                        help="Output all recursive fields separated by commas (e.g. for plotting). "
                             "If --include-message-info is also passed, the following fields are "
                             "prepended: source_timestamp, received_timestamp, "
                             "publication_sequence_number, reception_sequence_number.")
    parser.add_argument("--field", type=str, default=None,
                        help="Echo a selected field of a message. Use '.' to select sub-fields. "
                             "For example, to echo the position field of a nav_msgs/msg/Odometry "
                             "message: 'ros2 topic echo /odom --field pose.pose.position'")
    parser.add_argument("--full-length", "-f", action="store_true",
                        help="Output all elements for arrays, bytes, and string with a length > "
                             "'--truncate-length', by default they are truncated after "
                             "'--truncate-length' elements with '...'")
    parser.add_argument("--truncate-length", "-l", type=nonnegative_int, default=DEFAULT_TRUNCATE_LENGTH,
                        help="The length to truncate arrays, bytes, and string to "
                             f"(default: {DEFAULT_TRUNCATE_LENGTH})")
    parser.add_argument("--no-arr", action="store_true", help="Don't print array fields of messages")
    parser.add_argument("--no-str", action="store_true", help="Don't print string fields of messages")
    parser.add_argument("--flow-style", action="store_true", help="Print collections in the block style")
    parser.add_argument("--no-lost-messages", action="store_true",
                        help="Don't report when a message is lost (accepted; loss is not reported here)")
    parser.add_argument("--raw", action="store_true", help="Echo the raw binary representation")
    parser.add_argument("--filter", dest="filter_expr", metavar="FILTER_EXPR",
                        help="Python expression to filter messages that are printed. Expression can use Python "
                             "builtins as well as m (the message).")
    parser.add_argument("--once", action="store_true", help="Print the first message received and then exit.")
    parser.add_argument("--timeout", type=positive_float, default=None, metavar="SEC",
                        help="Set a timeout in seconds for waiting (the echo then ends with 0)")
    parser.add_argument("--include-message-info", "-i", action="store_true",
                        help="Shows the associated message info.")
    parser.add_argument("-s", "--use-sim-time", action="store_true", help="Enable ROS simulation time")


def _remaining(deadline: float | None) -> float | None:
    return None if deadline is None else max(0.0, deadline - time.monotonic())


def main(args) -> int:
    truncate = None if args.full_length else args.truncate_length
    accept = message.message_filter(args.filter_expr) if args.filter_expr else None
    deadline = None if args.timeout is None else time.monotonic() + args.timeout
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        topic = graph.expand_topic(cli, args.topic_name)
        msg_class = graph.topic_message_class(cli, topic, args.message_type, TYPE_WAIT)
        if args.field:
            message.check_field(msg_class, args.field)
        # The QoS follows the publishers, type given or not: wait for one (a latched topic's needs TRANSIENT_LOCAL).
        if adapts_to_publishers(args.qos_profile, args.qos_reliability, args.qos_durability) \
                and not graph.wait_for_publishers(cli, topic, _remaining(deadline)):
            return 0    # --timeout and no publisher: as with no message
        qos = subscription_qos(cli, topic, args.qos_profile, args.qos_depth, args.qos_history,
                               args.qos_reliability, args.qos_durability)
        received = 0

        def on_message(msg, info) -> None:  # two parameters: rclpy passes the MessageInfo (a dict)
            nonlocal received
            if args.once and received:
                return
            value = message.get_field(msg, args.field) if args.field else msg
            if accept is not None and not accept(value):   # ros2topic filters the selected field
                return
            received += 1
            # Printed as ros2topic does; stdout is line-buffered unless --use-python-default-buffering (main.py).
            if not hasattr(value, "SLOT_TYPES"):  # --raw's bytes, or a --field that is no message: as Python prints it
                if args.include_message_info:
                    sys.stdout.write(f"---Got new message, message info:---\n{info}\n---Message data:---\n")
                sys.stdout.write(f"{value}\n---\n")
            elif args.csv:
                text = message.message_to_csv(value, truncate, args.no_arr, args.no_str)
                if args.include_message_info:  # source_timestamp, received_timestamp, the two sequence numbers
                    text = ",".join(str(v) for v in info.values()) + "," + text
                sys.stdout.write(text + "\n")
            else:
                if args.include_message_info:
                    sys.stdout.write(yaml.dump(info) + "---\n")
                text = message.message_to_yaml(value, truncate, args.no_arr, args.no_str, args.flow_style)
                sys.stdout.write(text + ("" if text.endswith("\n") else "\n") + "---\n")

        cli.node.create_subscription(msg_class, topic, on_message, qos, raw=args.raw)
        # --timeout ends the echo quietly with 0, whether or not anything came (ros2topic's echo does so).
        cli.spin_until(lambda: args.once and received > 0, _remaining(deadline))
    return 0
