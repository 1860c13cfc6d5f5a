"""`ros2 bag record|play|info`, with ros2bag's arguments and output, for MCAP only.

`record` runs the recorder node (quartercar_recording recorder_node) and
`play` the player node (player_node), as `ros2 run` would; `info` reads the
file itself. Options of ros2bag that make no sense here (other storage
plugins, compression, splitting, QoS override files) are not offered;
`--max-cache-size` is accepted and ignored (the recorder writes each chunk
straight to the file).
"""
from __future__ import annotations

import datetime
import json
import os
import signal
import subprocess
import sys
import time

from quartercar_cli.ros2cli import CliError, add_group, verb_main
from quartercar_cli.ros2cli.arguments import nonnegative_float, nonnegative_int, positive_float

STORAGE_ID = "mcap"
RECORDER = ("quartercar_recording", "recorder_node")
PLAYER = ("quartercar_recording", "player_node")
RECORDER_OWN_TOPICS = ("/recorder/status", "/recorder/metadata")
INDENT = 19  # rosbag2 info: the value column


# ---------------------------------------------------------------------------
# arguments
# ---------------------------------------------------------------------------
def _add_storage_argument(parser) -> None:
    parser.add_argument("-s", "--storage", default=STORAGE_ID, metavar="STORAGE_ID",
                        help="Storage implementation of bag (only 'mcap' here)")


def add_play_arguments(parser, bag_help: str = "Bag to open") -> None:
    """The playback options, shared by `ros2 bag play` and `quartercar play`."""
    parser.add_argument("bag_path", metavar="BAG", help=bag_help + " (an .mcap file, or a bag "
                        "directory holding one)")
    parser.add_argument("-r", "--rate", type=positive_float, default=1.0,
                        help="rate at which to play back messages. Valid range > 0.0.")
    parser.add_argument("-l", "--loop", action="store_true",
                        help="enables loop playback when playing a bagfile: it starts back at the "
                             "beginning on reaching the end and plays indefinitely.")
    parser.add_argument("--topics", nargs="+", default=[], metavar="TOPIC",
                        help="topics to replay, separated by space. If none specified, all topics "
                             "will be replayed, except the recorded /clock (name /clock here to "
                             "replay it).")
    parser.add_argument("-m", "--remap", nargs="+", default=[], metavar="FROM:=TO",
                        help="list of topics to be remapped: in the form "
                             '"old_topic1:=new_topic1 old_topic2:=new_topic2 etc."')
    parser.add_argument("--clock", type=nonnegative_float, nargs="?", const=0.0, default=None,
                        metavar="HZ",
                        help="publish to /clock, to act as a ROS Time Source: at HZ of wall time "
                             "if given, else at every recorded log time. Off by default: in "
                             "lockstep the plant owns /clock. The recorded /clock topic is never "
                             "replayed while this is on.")
    parser.add_argument("--wait-for-subscribers", type=nonnegative_int, default=0, metavar="N",
                        help="wait until every played topic has N subscribers before starting "
                             "(default 0: do not wait, like ros2 bag play)")


def add_command(commands) -> None:
    verbs = add_group(commands, "bag", "Various rosbag related sub-commands")

    record = verbs.add_parser("record", help="Record ROS data to a bag",
                              description="Record ROS data to a bag (MCAP)")
    record.add_argument("topics", nargs="*", default=[], metavar="TOPIC",
                        help="List of topics to record.")
    record.add_argument("-a", "--all", "--all-topics", dest="all", action="store_true",
                        help="Record all topics: the quartercar contract topics and every topic "
                             "found in the graph. Hidden topics are excluded unless "
                             "--include-hidden-topics.")
    record.add_argument("--include-hidden-topics", action="store_true",
                        help="Record also hidden topics (with -a).")
    record.add_argument("-o", "--output", metavar="URI",
                        help="Destination of the bagfile to create: a bag directory (default: "
                             "rosbag2_year_month_day-hour_minute_second), or a file ending in .mcap")
    _add_storage_argument(record)
    record.add_argument("--max-cache-size", type=int, default=None, metavar="BYTES",
                        help="Accepted for compatibility and ignored: each chunk is written "
                             "straight to the file.")
    record.add_argument("--use-sim-time", action="store_true",
                        help="Use simulation time for message timestamps by subscribing to /clock")
    record.set_defaults(func=verb_main(_record))

    play = verbs.add_parser("play", help="Play back ROS data from a bag",
                            description="Play back ROS data from a bag (MCAP)")
    add_play_arguments(play)
    _add_storage_argument(play)
    play.set_defaults(func=verb_main(_play))

    info = verbs.add_parser("info", help="Print information about a bag to the screen",
                            description="Print information about a bag to the screen")
    info.add_argument("bag_path", metavar="BAG", help="Bag to open (an .mcap file or a bag directory)")
    _add_storage_argument(info)
    info.add_argument("-t", "--topic-name", action="store_true", help="Only display topic names.")
    info.add_argument("--sort", default="name", choices=("name", "type", "count"),
                      help="Configuration for sorting of output. By default sorts by topic name - "
                           "use this argument to override.")
    info.set_defaults(func=verb_main(_info))


def _check_storage(args) -> None:
    if args.storage != STORAGE_ID:
        raise CliError(f"Storage id '{args.storage}' is not supported here: only 'mcap'")


def _executable(package: str, executable: str) -> str:
    from quartercar_scenario.executables import ExecutableError, find_executable
    try:
        return find_executable(package, executable)
    except ExecutableError as error:
        raise CliError(f"{package} {executable}: {error} (rebuild the overlay: colcon build "
                       f"--symlink-install --packages-select {package})") from None


def _yaml(value) -> str:
    """A parameter value for `-p name:=value` (JSON is YAML; strings stay strings)."""
    return json.dumps(value)


# ---------------------------------------------------------------------------
# play
# ---------------------------------------------------------------------------
def player_argv(args) -> list[str]:
    """The player_node command line for parsed play arguments."""
    params = [("recording", args.bag_path), ("rate", float(args.rate)), ("loop", bool(args.loop))]
    if args.topics:
        params.append(("topics", list(args.topics)))
    if args.remap:
        params.append(("remap", list(args.remap)))
    if args.clock is not None:
        params += [("clock", True), ("clock_frequency", float(args.clock))]
    if args.wait_for_subscribers:
        params.append(("wait_for_subscribers", int(args.wait_for_subscribers)))
    argv = [_executable(*PLAYER), "--ros-args"]
    for name, value in params:
        argv += ["-p", f"{name}:={_yaml(value)}"]
    return argv


def exec_player(args) -> int:
    """Replace this process by the player node (the same code path as `ros2 run`)."""
    argv = player_argv(args)
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(argv[0], argv)
    return 0  # not reached


def _play(args) -> int:
    _check_storage(args)
    return exec_player(args)


# ---------------------------------------------------------------------------
# record
# ---------------------------------------------------------------------------
def _graph_topics(include_hidden: bool) -> list[str]:
    from quartercar_cli.ros2cli import api
    with api.CliNode() as cli:
        cli.discover()
        return [name for name, _types in cli.topic_names_and_types(include_hidden=include_hidden)]


def record_topics(args) -> list[str]:
    from quartercar_common import contract
    topics = [t if t.startswith("/") else "/" + t for t in args.topics]
    if args.all:
        topics = list(contract.TOPIC_TYPES) + topics + _graph_topics(args.include_hidden_topics)
    topics = [t for t in dict.fromkeys(topics) if t not in RECORDER_OWN_TOPICS]
    if not topics:
        raise CliError("Need to specify at least one option out of --all, --all-topics, or topics")
    return topics


def _output_path(args) -> tuple[str, str | None]:
    """(recorder output, bag directory or None)."""
    uri = args.output or datetime.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
    if uri.endswith(".mcap"):
        if os.path.exists(uri):
            raise CliError(f"Output file '{uri}' already exists.")
        return uri, None
    if os.path.exists(uri):
        raise CliError(f"Output folder '{uri}' already exists.")
    return uri, uri


def write_metadata_yaml(directory: str) -> str | None:
    """rosbag2's metadata.yaml for a bag directory, from the file's rosbag2 metadata record."""
    from quartercar_recording.player import BagError, open_bag
    try:
        bag = open_bag(directory, count=False)
    except BagError:
        return None
    text = bag.metadata.get("rosbag2", {}).get("serialized_metadata")
    if not text:
        return None
    path = os.path.join(directory, "metadata.yaml")
    body = "\n".join(("  " + line) if line else line for line in text.rstrip("\n").split("\n"))
    with open(path, "w", encoding="utf-8") as stream:
        stream.write("rosbag2_bagfile_information:\n" + body + "\n")
    return path


def _record(args) -> int:
    _check_storage(args)
    topics = record_topics(args)
    output, directory = _output_path(args)
    argv = [_executable(*RECORDER), "--ros-args", "-p", f"output:={_yaml(output)}",
            "-p", f"topics:={_yaml(topics)}"]
    if args.use_sim_time:
        argv += ["-p", "use_sim_time:=true"]
    child = subprocess.Popen(argv)

    def forward(signum, _frame):
        if child.poll() is None:
            child.send_signal(signum)

    # Ctrl-C reaches the whole process group; SIGTERM to us is passed on.
    # Either way the recorder finalizes the file, and we wait for it.
    previous = {s: signal.signal(s, forward) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        while True:
            try:
                code = child.wait()
                break
            except KeyboardInterrupt:
                continue
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    if code == 0 and directory is not None:
        write_metadata_yaml(directory)
    return code


# ---------------------------------------------------------------------------
# info
# ---------------------------------------------------------------------------
def format_file_size(size: int) -> str:
    units = ("B", "KiB", "MiB", "GiB", "TiB")
    value, index = float(size), 0
    while value >= 1024 and index < len(units) - 1:
        value /= 1024
        index += 1
    return f"{value:.0f} {units[index]}" if index == 0 else f"{value:.1f} {units[index]}"


def format_seconds(ns: int) -> str:
    seconds, nanos = divmod(int(ns), 1_000_000_000)
    return f"{seconds}.{nanos:09d}"


def format_time_point(ns: int) -> str:
    seconds, nanos = divmod(int(ns), 1_000_000_000)
    local = time.localtime(seconds)
    day = f"{local.tm_mday:2d}"
    return (f"{time.strftime('%b', local)} {day} {local.tm_year} "
            f"{time.strftime('%H:%M:%S', local)}.{nanos:09d} ({format_seconds(ns)})")


def format_info(info, shown_files: list[str]) -> str:
    pad = " " * INDENT
    lines = [""]
    lines.append("Files:             " + ("\n" + pad).join(shown_files))
    lines.append("Bag size:          " + format_file_size(info.bag_size))
    lines.append("Storage id:        " + info.storage_id)
    lines.append("ROS Distro:        " + info.ros_distro)
    lines.append("Duration:          " + format_seconds(info.duration_ns) + "s")
    lines.append("Start:             " + format_time_point(info.start_ns))
    lines.append("End:               " + format_time_point(info.end_ns))
    lines.append("Messages:          " + str(info.message_count))
    topic_lines = [f"Topic: {t.name} | Type: {t.type} | Count: {t.count} | "
                   f"Serialization Format: {t.serialization_format}" for t in info.topics]
    lines.append("Topic information: " + ("\n" + pad).join(topic_lines))
    lines.append("Service:           0")
    lines.append("Service information: ")
    return "\n".join(lines)


def _info(args) -> int:
    _check_storage(args)
    from quartercar_recording.player import inspect_bag
    from quartercar_recording.reader import RecordingError
    try:
        info = inspect_bag(args.bag_path)
    except RecordingError as error:
        raise CliError(f"Error: {str(error).splitlines()[0]}") from None
    if os.path.isdir(args.bag_path):
        shown = [os.path.relpath(f, args.bag_path) for f in info.files]
    else:
        shown = [args.bag_path]
    key = {"name": lambda t: t.name, "type": lambda t: t.type, "count": lambda t: t.count}[args.sort]
    info.topics.sort(key=key)
    if args.topic_name:
        for topic in info.topics:
            print(topic.name)
    else:
        print(format_info(info, shown))
    for warning in info.warnings:
        print(f"WARNING: {warning}", file=sys.stderr)
    if not info.complete and not info.warnings:
        print(f"WARNING: {args.bag_path}: the file is incomplete; shown is what is readable",
              file=sys.stderr)
    return 0
