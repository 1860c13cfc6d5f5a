"""`ros2 topic list|echo|hz|pub`, with ros2topic's arguments and output."""
from __future__ import annotations

import argparse
import math
import sys

from quartercar_cli.ros2cli import CliError, add_discovery_arguments, add_group, verb_main
from quartercar_cli.ros2cli.arguments import nonnegative_int, positive_float, positive_int

DEFAULT_TRUNCATE_LENGTH = 128
DEFAULT_WINDOW_SIZE = 10000
ACK_WAIT = 5.0  # s: pub --once/--times waits this long for reliable subscribers to acknowledge
TYPE_WAIT = 5.0  # s: echo without a type waits this long for the topic to be discovered


def _add_qos_arguments(parser, subscribe: bool, default_preset: str | None) -> None:
    from quartercar_cli.ros2cli import api

    what = "subscribe with" if subscribe else "publish with"
    parser.add_argument("--qos-profile", choices=api.QOS_PROFILES, default=default_preset,
                        help=f"Quality of service preset profile to {what}"
                             + (f" (default: {default_preset})" if default_preset else
                                " (default: what the publishers offer)"))
    parser.add_argument("--qos-depth", metavar="N", type=int,
                        help=f"Queue size setting to {what} (overrides depth value of --qos-profile option)")
    parser.add_argument("--qos-history", choices=api.QOS_HISTORY,
                        help=f"History of samples setting to {what} "
                             "(overrides history value of --qos-profile option, default: keep_last)")
    parser.add_argument("--qos-reliability", choices=api.QOS_RELIABILITY,
                        help=f"Quality of service reliability setting to {what} "
                             "(overrides reliability value of --qos-profile option)")
    parser.add_argument("--qos-durability", choices=api.QOS_DURABILITY,
                        help=f"Quality of service durability setting to {what} "
                             "(overrides durability value of --qos-profile option)")


def add_command(commands) -> None:
    verbs = add_group(commands, "topic", "Various topic related sub-commands")

    parser = verbs.add_parser("list", help="Output a list of available topics",
                              description="Output a list of available topics")
    add_discovery_arguments(parser)
    parser.add_argument("-t", "--show-types", action="store_true", help="Additionally show the topic type")
    parser.add_argument("-c", "--count-topics", action="store_true",
                        help="Only display the number of topics discovered")
    parser.add_argument("--include-hidden-topics", "-a", "--all", action="store_true",
                        help="Consider hidden topics as well")
    parser.add_argument("-v", "--verbose", action="store_true", help="List full details about each topic")
    parser.set_defaults(func=verb_main(_list))

    parser = verbs.add_parser("echo", help="Output messages from a topic",
                              description="Output messages from a topic")
    parser.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    parser.add_argument("message_type", nargs="?",
                        help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    _add_qos_arguments(parser, subscribe=True, default_preset=None)
    parser.add_argument("--csv", action="store_true",
                        help="Output all recursive fields separated by commas (e.g. for plotting)")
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
    parser.add_argument("--once", action="store_true", help="Print the first message received and then exit.")
    parser.add_argument("--timeout", type=positive_float, default=None, metavar="SEC",
                        help="Exit with an error if no message arrives within SEC seconds")
    parser.add_argument("-s", "--use-sim-time", action="store_true", help="Enable ROS simulation time")
    parser.set_defaults(func=verb_main(_echo))

    parser = verbs.add_parser(
        "hz", help="Print the average receiving rate to screen",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Print the average receiving rate to screen.\n\nnote:\n  This rate reflects the "
                    "receiving rate on subscription, which might be affected by platform resources "
                    "and QoS configuration, and may not exactly match the publisher's rate.")
    parser.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    parser.add_argument("--window", "-w", dest="window_size", type=positive_int, default=DEFAULT_WINDOW_SIZE,
                        metavar="WINDOW",
                        help=f"window size, in # of messages, for calculating rate (default: {DEFAULT_WINDOW_SIZE})")
    parser.add_argument("--filter", dest="filter_expr", default=None, metavar="EXPR",
                        help="only measure messages matching the specified Python expression")
    parser.add_argument("--wall-time", dest="use_wtime", action="store_true",
                        help="calculates rate using wall time which can be helpful when clock is not "
                             "published during simulation")
    parser.add_argument("-s", "--use-sim-time", action="store_true", help="Enable ROS simulation time")
    parser.set_defaults(func=verb_main(_hz))

    parser = verbs.add_parser("pub", help="Publish a message to a topic",
                              description="Publish a message to a topic")
    parser.add_argument("topic_name", help="Name of the ROS topic to publish to (e.g. '/chatter')")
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
    _add_qos_arguments(parser, subscribe=False, default_preset="system_default")
    parser.add_argument("-s", "--use-sim-time", action="store_true", help="Enable ROS simulation time")
    parser.set_defaults(func=verb_main(_pub))


# --------------------------------------------------------------------------
# list
# --------------------------------------------------------------------------
def _list(args) -> int:
    from quartercar_cli.ros2cli import api

    with api.CliNode(use_sim_time=args.use_sim_time) as cli:
        cli.discover(args.spin_time)
        topics = cli.topic_names_and_types(include_hidden=args.include_hidden_topics)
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


def _resolve_type(cli, topic: str, given: str | None, wait: float | None):
    """The message class for topic: the given type, else the one type it is published with."""
    from quartercar_cli.ros2cli import api

    if given:
        return api.get_message_class(given)
    cli.spin_until(lambda: bool(cli.topic_types(topic)), wait)
    types = cli.topic_types(topic)
    if not types:
        raise CliError(f"Could not determine the type for the passed topic '{topic}' "
                       "(it is not published; pass the type as second argument to wait for it)")
    if len(types) > 1:
        raise CliError(f"Cannot echo topic '{topic}', as it contains more than one type: [{', '.join(types)}]")
    return api.get_message_class(types[0])


# --------------------------------------------------------------------------
# echo
# --------------------------------------------------------------------------
def _echo(args) -> int:
    from quartercar_cli.ros2cli import api

    truncate = None if args.full_length else args.truncate_length
    with api.CliNode(use_sim_time=args.use_sim_time) as cli:
        topic = api.expand_topic(cli, args.topic_name)
        msg_class = _resolve_type(cli, topic, args.message_type, TYPE_WAIT)
        if args.field:
            api.check_field(msg_class, args.field)
        qos = api.subscription_qos(cli, topic, args.qos_profile, args.qos_depth, args.qos_history,
                                   args.qos_reliability, args.qos_durability)
        received = 0

        def on_message(msg) -> None:
            nonlocal received
            if args.once and received:
                return
            received += 1
            value = api.get_field(msg, args.field) if args.field else msg
            if args.csv:
                text = api.message_to_csv(value, truncate, args.no_arr, args.no_str)
                print(text, flush=True)
            else:
                text = api.message_to_yaml(value, truncate, args.no_arr, args.no_str, args.flow_style)
                sys.stdout.write(text + ("" if text.endswith("\n") else "\n") + "---\n")
                sys.stdout.flush()

        cli.node.create_subscription(msg_class, topic, on_message, qos)
        done = cli.spin_until(lambda: args.once and received > 0, args.timeout)
        if args.timeout is not None and not received and not done:
            raise CliError(f"No message received on '{topic}' within {args.timeout:g} s")
    return 0


# --------------------------------------------------------------------------
# hz
# --------------------------------------------------------------------------
class RateMeter:
    """Inter-arrival times of the last `window` messages; a report at most once a second."""

    def __init__(self, window: int):
        self.window = window
        self.deltas: list[int] = []
        self.last = None
        self.last_printed = None

    def add(self, now_ns: int) -> None:
        if now_ns == 0:  # ROS time not yet received (use_sim_time)
            return
        if self.last is None or now_ns < self.last:  # first message, or time jumped back
            if self.last is not None and self.deltas:
                print("time has reset, resetting counters", flush=True)
            self.last, self.deltas = now_ns, []
            return
        self.deltas.append(now_ns - self.last)
        self.last = now_ns
        if len(self.deltas) > self.window:
            del self.deltas[0]

    def report(self) -> str | None:
        if not self.deltas:
            return None
        if self.last_printed is None:
            self.last_printed = self.last
            return None
        if self.last < self.last_printed + 1_000_000_000:
            return None
        self.last_printed = self.last
        n = len(self.deltas)
        mean = sum(self.deltas) / n
        rate = 1e9 / mean if mean > 0 else 0.0
        std = math.sqrt(sum((d - mean) ** 2 for d in self.deltas) / n)
        return (f"average rate: {rate:.3f}\n\tmin: {min(self.deltas) * 1e-9:.3f}s "
                f"max: {max(self.deltas) * 1e-9:.3f}s std dev: {std * 1e-9:.5f}s window: {n}")


def _hz(args) -> int:
    from rclpy.clock import Clock, ClockType

    from quartercar_cli.ros2cli import api

    if args.filter_expr:
        try:
            compiled = compile(args.filter_expr, "<filter>", "eval")
        except SyntaxError as error:
            raise CliError(f"Invalid --filter expression: {error.msg}") from None

        def accept(m) -> bool:
            try:
                return bool(eval(compiled, {}, {"m": m}))
            except Exception as error:
                raise CliError(f"--filter expression failed: {error}") from None
    else:
        accept = None
    with api.CliNode(use_sim_time=args.use_sim_time) as cli:
        topic = api.expand_topic(cli, args.topic_name)
        msg_class = _resolve_type(cli, topic, None, None)  # like ros2cli: wait until it is published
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
            meter.add(clock.now().nanoseconds)

        qos = api.subscription_qos(cli, topic)
        cli.node.create_subscription(msg_class, topic, on_message, qos, raw=accept is None)
        while cli.ok():
            cli.spin_once(0.1)
            if failure:
                raise failure[0]
            text = meter.report()
            if text:
                print(text, flush=True)
    return 0


# --------------------------------------------------------------------------
# pub
# --------------------------------------------------------------------------
def _pub(args) -> int:
    from rclpy.duration import Duration
    from rclpy.qos import ReliabilityPolicy

    from quartercar_cli.ros2cli import api

    times = 1 if args.once else args.times
    wait_for = args.wait_matching_subscriptions
    if wait_for is None:
        wait_for = 1 if times else 0
    msg_class = api.get_message_class(args.message_type)
    values = api.parse_yaml_values(args.values)
    with api.CliNode(node_name=args.node_name, use_sim_time=args.use_sim_time) as cli:
        topic = api.expand_topic(cli, args.topic_name)
        qos = api.qos_profile(args.qos_profile, args.qos_depth, args.qos_history,
                              args.qos_reliability, args.qos_durability)
        msg = msg_class()
        api.fill_message(msg, values, now=lambda: cli.node.get_clock().now().to_msg())
        publisher = cli.node.create_publisher(msg_class, topic, qos)

        if wait_for > 0 and publisher.get_subscription_count() < wait_for:
            print(f"Waiting for at least {wait_for} matching subscription(s)...", flush=True)
            if not cli.spin_until(lambda: publisher.get_subscription_count() >= wait_for,
                                  args.max_wait_time_secs):
                raise CliError(f"Timed out waiting for subscribers: Expected {wait_for} subscribers "
                               f"but only got {publisher.get_subscription_count()} subscribers")
        print("publisher: beginning loop", flush=True)
        count = 0
        needs_refresh = _has_auto_stamps(values)

        def publish() -> None:
            nonlocal count, msg
            if count and needs_refresh:
                msg = msg_class()
                api.fill_message(msg, values, now=lambda: cli.node.get_clock().now().to_msg())
            count += 1
            if args.print and count % args.print == 0:
                print(f"publishing #{count}: {msg!r}\n", flush=True)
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


def _has_auto_stamps(values) -> bool:
    if isinstance(values, dict):
        return any(_has_auto_stamps(v) for v in values.values())
    if isinstance(values, list):
        return any(_has_auto_stamps(v) for v in values)
    return values in ("now", "auto")
