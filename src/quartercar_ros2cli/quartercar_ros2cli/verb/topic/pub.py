"""`ros2 topic pub TOPIC TYPE [VALUES]`, with ros2topic's arguments and output."""
from __future__ import annotations

from rclpy.duration import Duration
from rclpy.qos import ReliabilityPolicy

from quartercar_ros2cli.api import CliError, graph, message
from quartercar_ros2cli.api.arguments import nonnegative_int, positive_float
from quartercar_ros2cli.api.node import CliNode
from quartercar_ros2cli.api.qos import add_qos_arguments, qos_profile

HELP = "Publish a message to a topic"
ACK_WAIT = 5.0  # s: --once/--times waits this long for reliable subscribers to acknowledge


def add_arguments(parser) -> None:
    arg = parser.add_argument("topic_name", help="Name of the ROS topic to publish to (e.g. '/chatter')")
    arg.completer = graph.complete_topic_names
    parser.add_argument("message_type", help="Type of the ROS message (e.g. 'std_msgs/String')")
    parser.add_argument("values", nargs="?", default="{}",
                        help="Values to fill the message with in YAML format (e.g. 'data: Hello World'), "
                             "otherwise the message will be published with default values")
    parser.add_argument("-r", "--rate", metavar="N", type=positive_float, default=1.0,
                        help="Publishing rate in Hz (default: 1)")
    parser.add_argument("-p", "--print", metavar="N", type=int, default=1,
                        help="Only print every N-th published message (default: 1)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("-1", "--once", action="store_true", help="Publish one message and exit")
    group.add_argument("-t", "--times", type=nonnegative_int, default=0,
                       help="Publish this number of times and then exit")
    parser.add_argument("-w", "--wait-matching-subscriptions", type=nonnegative_int, default=None,
                        help='Wait until finding the specified number of matching subscriptions. '
                             'Defaults to 1 when using "-1"/"--once"/"--times", otherwise defaults to 0.')
    parser.add_argument("--max-wait-time-secs", type=positive_float, default=None,
                        help="Maximum time in seconds to wait for matching subscriptions "
                             "(default: waits forever)")
    parser.add_argument("--keep-alive", metavar="N", type=float, default=0.1,
                        help="Keep publishing node alive for N seconds after the last msg (default: 0.1)")
    parser.add_argument("-n", "--node-name", help="Name of the created publishing node")
    add_qos_arguments(parser, subscribe=False, default_preset="system_default")
    parser.add_argument("-s", "--use-sim-time", action="store_true", help="Enable ROS simulation time")


def main(args) -> int:
    times = 1 if args.once else args.times
    wait_for = args.wait_matching_subscriptions
    if wait_for is None:
        wait_for = 1 if times else 0
    msg_class = message.get_message_class(args.message_type)
    values = message.parse_yaml_values(args.values)
    with CliNode(node_name=args.node_name, use_sim_time=args.use_sim_time) as cli:
        topic = graph.expand_topic(cli, args.topic_name)
        qos = qos_profile(args.qos_profile, args.qos_depth, args.qos_history,
                          args.qos_reliability, args.qos_durability)

        def filled():
            msg = msg_class()
            message.fill_message(msg, values, now=lambda: cli.node.get_clock().now().to_msg())
            return msg

        msg = filled()
        publisher = cli.node.create_publisher(msg_class, topic, qos)

        if wait_for > 0 and publisher.get_subscription_count() < wait_for:
            print(f"Waiting for at least {wait_for} matching subscription(s)...")
            if not cli.spin_until(lambda: publisher.get_subscription_count() >= wait_for,
                                  args.max_wait_time_secs):
                raise CliError(f"Timed out waiting for subscribers: Expected {wait_for} subscribers "
                               f"but only got {publisher.get_subscription_count()} subscribers")
        print("publisher: beginning loop")
        count = 0
        needs_refresh = message.has_auto_stamps(values)

        def publish() -> None:
            nonlocal count, msg
            if count and needs_refresh:
                msg = filled()
            count += 1
            if args.print and count % args.print == 0:
                print(f"publishing #{count}: {msg!r}\n")
            publisher.publish(msg)

        publish()
        timer = cli.node.create_timer(1.0 / args.rate, publish) if times != 1 else None
        cli.spin_until(lambda: times and count >= times)
        if timer is not None:
            cli.node.destroy_timer(timer)
        if times and qos.reliability == ReliabilityPolicy.RELIABLE:
            # A matched subscription may not have matched us yet (discovery is
            # not symmetric in time): it would drop what we sent if we left now.
            publisher.wait_for_all_acked(Duration(seconds=ACK_WAIT))
        cli.spin_for(args.keep_alive)  # let the last message reach the wire
    return 0
