"""`ros2 topic hz TOPIC`, with ros2topic's arguments and output."""
from __future__ import annotations

import argparse

from rclpy.clock import Clock, ClockType

from quartercar_ros2cli.api import CliError, graph
from quartercar_ros2cli.api.arguments import positive_int
from quartercar_ros2cli.api.message import message_filter
from quartercar_ros2cli.api.node import CliNode
from quartercar_ros2cli.api.qos import subscription_qos
from quartercar_ros2cli.api.rate import RateMeter

HELP = "Print the average receiving rate to screen"
DESCRIPTION = ("Print the average receiving rate to screen.\n\nnote:\n  This rate reflects the "
               "receiving rate on subscription, which might be affected by platform resources "
               "and QoS configuration, and may not exactly match the publisher's rate.")
DEFAULT_WINDOW_SIZE = 10000


def add_arguments(parser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter  # DESCRIPTION's line breaks
    arg = parser.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    arg.completer = graph.complete_topic_names
    parser.add_argument("--window", "-w", dest="window_size", type=positive_int, default=DEFAULT_WINDOW_SIZE,
                        metavar="WINDOW",
                        help=f"window size, in # of messages, for calculating rate (default: {DEFAULT_WINDOW_SIZE})")
    parser.add_argument("--filter", dest="filter_expr", default=None, metavar="EXPR",
                        help="only measure messages matching the specified Python expression")
    parser.add_argument("--wall-time", dest="use_wtime", action="store_true",
                        help="calculates rate using wall time which can be helpful when clock is not "
                             "published during simulation")
    parser.add_argument("-s", "--use-sim-time", action="store_true", help="Enable ROS simulation time")


def main(args) -> int:
    accept = message_filter(args.filter_expr) if args.filter_expr else None
    with CliNode(use_sim_time=args.use_sim_time) as cli:
        topic = graph.expand_topic(cli, args.topic_name)
        msg_class = graph.topic_message_class(cli, topic, None, None)  # like ros2cli: wait until it is published
        clock = Clock(clock_type=ClockType.SYSTEM_TIME) if args.use_wtime else cli.node.get_clock()
        meter = RateMeter(args.window_size)
        failure: list[CliError] = []

        def on_message(msg) -> None:
            if accept is not None:
                try:
                    if not accept(msg):
                        return
                except CliError as error:
                    failure.append(error)
                    return
            if meter.add(clock.now().nanoseconds):
                print("time has reset, resetting counters")

        graph.wait_for_publishers(cli, topic, None)  # the topic may be known from a subscriber only
        qos = subscription_qos(cli, topic)
        cli.node.create_subscription(msg_class, topic, on_message, qos, raw=accept is None)
        while cli.ok():
            cli.spin_once(0.1)
            if failure:
                raise failure[0]
            text = meter.report()
            if text:
                print(text)
    return 0
