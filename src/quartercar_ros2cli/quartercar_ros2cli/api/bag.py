"""`ros2 bag` for MCAP: the recorder and player node command lines, and `bag info`'s text.

`record` runs the recorder node (quartercar_recording recorder_node) and `play` the player node
(player_node), as `ros2 run` would; `info` reads the file itself. The play options are shared with
`quartercar play`.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import signal
import subprocess
import sys
import time

from quartercar_common import contract
from quartercar_common.yaml_file import load_yaml_text
from quartercar_ros2cli.api import CliError
from quartercar_ros2cli.api.arguments import nonnegative_int

STORAGE_ID = "mcap"
RECORDER = ("quartercar_recording", "recorder_node")
PLAYER = ("quartercar_recording", "player_node")
RECORDER_OWN_TOPICS = (contract.RECORDER_STATUS, contract.RECORDER_METADATA)
INDENT = 19  # rosbag2 info: the value column


# ---------------------------------------------------------------------------
# arguments
# ---------------------------------------------------------------------------
def add_storage_argument(parser) -> None:
    parser.add_argument("-s", "--storage", default=STORAGE_ID, metavar="STORAGE_ID",
                        help="Storage implementation of bag (only 'mcap' here)")


def check_positive_float(text: str) -> float:
    """ros2bag's validator and messages (non-finite values are refused too)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text} is not the valid type (float)") from None
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"{text} is not in the valid range (> 0.0)")
    return value


def check_not_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text} is not the valid type (float)") from None
    if not math.isfinite(value) or value < 0.0:
        raise argparse.ArgumentTypeError(f"Value {text} is less than zero.")
    return value


def positive_float(text: str) -> float:
    """ros2bag play's own `positive_float` (--clock, --delay): a ValueError, which argparse reports as
    "invalid positive_float value"."""
    value = float(text)
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f"Value {value} is less than or equal to zero.")
    return value


ROS2BAG_PLAYER_NODE = "rosbag2_player"  # the player node's name under `ros2 bag play`, as in rosbag2


def add_play_arguments(parser, bag_help: str = "Bag to open", ros2bag: bool = True) -> None:
    """The playback options of ros2bag's `play` (Jazzy) that apply here, shared by `ros2 bag play` and
    `quartercar play` (see player_argv); `--wait-for-subscribers` is this project's. With *ros2bag* the
    recorded /clock is replayed like any topic and the node is named rosbag2_player, as in rosbag2;
    `quartercar play` leaves the recorded /clock out unless it is named in --topics (the plant owns /clock)."""
    parser.set_defaults(replay_clock=ros2bag, node_name=ROS2BAG_PLAYER_NODE if ros2bag else None)
    parser.add_argument("bag_path", metavar="BAG", help=bag_help + " (an .mcap file, or a bag "
                        "directory holding one)")
    parser.add_argument("-r", "--rate", type=check_positive_float, default=1.0,
                        help="rate at which to play back messages. Valid range > 0.0.")
    parser.add_argument("--topics", nargs="+", default=[], metavar="topic",
                        help="Space-delimited list of topics to play." + (
                            "" if ros2bag else " Without it every topic but the recorded /clock is played "
                                               "(name /clock here to replay it)."))
    parser.add_argument("--qos-profile-overrides-path", type=argparse.FileType("r"),
                        help="Path to a yaml file defining overrides of the QoS profile for specific topics.")
    parser.add_argument("-l", "--loop", action="store_true",
                        help="enables loop playback when playing a bagfile: it starts back at the "
                             "beginning on reaching the end and plays indefinitely.")
    parser.add_argument("--remap", "-m", nargs="+", default=[],
                        help="list of topics to be remapped: in the form "
                             '"old_topic1:=new_topic1 old_topic2:=new_topic2 etc." ')
    clock = parser.add_mutually_exclusive_group()
    clock.add_argument("--clock", type=positive_float, nargs="?", const=40, default=0,
                       help="Publish to /clock at a specific frequency in Hz, to act as a ROS Time Source. "
                            "Value must be positive. Defaults to not publishing. "
                            "If specified, /clock topic in the bag file is excluded to publish.")
    clock.add_argument("--clock-topics", type=str, default=[], nargs="+",
                       help="List of topics separated by spaces that will trigger a /clock update "
                            "when a message is published on them")
    clock.add_argument("--clock-topics-all", default=False, action="store_true",
                       help="Publishes an update on /clock immediately before each replayed message")
    parser.add_argument("-d", "--delay", type=positive_float, default=0.0,
                        help="Sleep duration before play (each loop), in seconds. Negative durations invalid.")
    parser.add_argument("--playback-duration", type=float, default=-1.0,
                        help="Playback duration, in seconds. Negative durations mark an infinite playback. "
                             "Default is %(default)d. When positive, the maximum effective time between "
                             "`playback-until-*` and this argument will determine when playback stops.")
    until = parser.add_mutually_exclusive_group()
    until.add_argument("--playback-until-sec", type=float, default=-1.,
                       help="Playback until timestamp, expressed in seconds since epoch. Mutually exclusive "
                            "argument with `--playback-until-nsec`. A negative value disables this feature. "
                            "Default is %(default)f.")
    until.add_argument("--playback-until-nsec", type=int, default=-1,
                       help="Playback until timestamp, expressed in nanoseconds since epoch. Mutually "
                            "exclusive argument with `--playback-until-sec`. A negative value disables "
                            "this feature. Default is %(default)s.")
    parser.add_argument("--disable-keyboard-controls", action="store_true",
                        help="disables keyboard controls for playback (accepted: there are none here; "
                             "pause and resume with `ros2 param set /NODE paused true|false`)")
    parser.add_argument("-p", "--start-paused", action="store_true", default=False,
                        help="Start the playback player in a paused state "
                             "(resume: `ros2 param set /rosbag2_player paused false`).")
    parser.add_argument("--start-offset", type=check_not_negative_float, default=0.0,
                        help="Start the playback player this many seconds into the bag file.")
    parser.add_argument("--wait-for-subscribers", type=nonnegative_int, default=0, metavar="N",
                        help="wait until every played topic has N subscribers before starting "
                             "(default 0: do not wait, like ros2 bag play)")


def playback_until_ns(args) -> int:
    """ros2bag's get_playback_until_from_arg_group: --playback-until-sec or -nsec, -1 for neither."""
    if args.playback_until_sec and args.playback_until_sec >= 0.0:
        return int(args.playback_until_sec * 1_000_000_000)
    if args.playback_until_nsec and args.playback_until_nsec >= 0:
        return args.playback_until_nsec
    return -1


def check_qos_overrides(args) -> str | None:
    """The overrides file's path once it reads as ros2bag reads it; CliError with ros2bag's error line."""
    stream = args.qos_profile_overrides_path
    if stream is None:
        return None
    from quartercar_recording.player import load_qos_overrides
    try:
        with stream:
            load_qos_overrides(load_yaml_text(stream.read(), stream.name))
    except ValueError as error:  # a YamlFileError too
        raise CliError(f"[ERROR] [ros2bag]: {str(error).splitlines()[0]}") from None
    return os.path.abspath(stream.name)


def check_storage(storage_id: str) -> None:
    if storage_id != STORAGE_ID:
        raise CliError(f"Storage id '{storage_id}' is not supported here: only 'mcap'")


def executable(package: str, name: str) -> str:
    """The node executable's path, as `ros2 run` finds it; CliError with the rebuild command if absent."""
    from quartercar_scenario.executables import ExecutableError, find_executable
    try:
        return find_executable(package, name)
    except ExecutableError as error:
        raise CliError(f"{package} {name}: {error} (rebuild the overlay: colcon build "
                       f"--symlink-install --packages-select {package})") from None


def _yaml(value) -> str:
    """A parameter value for `-p name:=value` (JSON is YAML; strings stay strings)."""
    return json.dumps(value)


# ---------------------------------------------------------------------------
# play
# ---------------------------------------------------------------------------
def player_argv(args) -> list[str]:
    """The player_node command line for arguments parsed with add_play_arguments."""
    params = [("recording", args.bag_path), ("rate", float(args.rate)), ("loop", bool(args.loop))]
    if args.topics:
        params.append(("topics", list(args.topics)))
    if args.remap:
        params.append(("remap", list(args.remap)))
    if args.clock:
        params.append(("clock_frequency", float(args.clock)))
    if args.clock_topics_all:
        params.append(("clock_topics_all", True))
    if args.clock_topics:
        params.append(("clock_topics", list(args.clock_topics)))
    if getattr(args, "replay_clock", False):
        params.append(("replay_clock", True))
    if args.wait_for_subscribers:
        params.append(("wait_for_subscribers", int(args.wait_for_subscribers)))
    if args.delay:
        params.append(("delay", float(args.delay)))
    if args.start_offset:
        params.append(("start_offset", float(args.start_offset)))
    if args.playback_duration >= 0:
        params.append(("playback_duration", float(args.playback_duration)))
    if playback_until_ns(args) >= 0:
        params.append(("playback_until_ns", playback_until_ns(args)))
    if args.start_paused:
        params.append(("paused", True))
    overrides = check_qos_overrides(args)
    if overrides:
        params.append(("qos_profile_overrides_path", overrides))
    argv = [executable(*PLAYER), "--ros-args"]
    if getattr(args, "node_name", None):
        argv += ["-r", f"__node:={args.node_name}"]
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


# ---------------------------------------------------------------------------
# record
# ---------------------------------------------------------------------------
def _graph_topics(include_hidden: bool) -> list[str]:
    from quartercar_ros2cli.api import graph
    from quartercar_ros2cli.api.node import CliNode
    with CliNode() as cli:
        graph.discover(cli)
        return [name for name, _types in graph.topic_names_and_types(cli, include_hidden=include_hidden)]


def record_topics(topics: list[str], record_all: bool, include_hidden: bool) -> list[str]:
    """The topics to record: those named, plus with `record_all` the contract's and the graph's.

    The recorder's own topics are left out; none at all is a CliError.
    """
    from quartercar_common import contract
    topics = [t if t.startswith("/") else "/" + t for t in topics]
    if record_all:
        topics = list(contract.TOPIC_TYPES) + topics + _graph_topics(include_hidden)
    topics = [t for t in dict.fromkeys(topics) if t not in RECORDER_OWN_TOPICS]
    if not topics:
        raise CliError("Need to specify at least one option out of --all, --all-topics, or topics")
    return topics


def output_path(uri: str | None) -> tuple[str, str | None]:
    """(recorder output, bag directory or None) for `-o URI`; an existing output is a CliError."""
    uri = uri or datetime.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
    if uri.endswith(".mcap"):
        if os.path.exists(uri):
            raise CliError(f"Output file '{uri}' already exists.")
        return uri, None
    if os.path.exists(uri):
        raise CliError(f"Output folder '{uri}' already exists.")
    return uri, uri


def recorder_argv(output: str, topics: list[str], use_sim_time: bool) -> list[str]:
    """The recorder as rosbag2's: each topic is subscribed once it has publishers, on the QoS they offer
    (so a latched topic's last messages are recorded, and best-effort publishers are matched)."""
    argv = [executable(*RECORDER), "--ros-args", "-p", f"output:={_yaml(output)}",
            "-p", f"topics:={_yaml(topics)}", "-p", "qos_from_publishers:=true",
            "-p", "stop_after_run:=false"]  # until Ctrl-C, as rosbag2: not ended by a plant's run
    if use_sim_time:
        argv += ["-p", "use_sim_time:=true"]
    return argv


def run_recorder(argv: list[str]) -> int:
    """Run the recorder until it ends; SIGINT and SIGTERM are passed on to it. Its exit code."""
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
                return child.wait()
            except KeyboardInterrupt:
                continue
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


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


# ---------------------------------------------------------------------------
# info
# ---------------------------------------------------------------------------
def read_info(bag_path: str, sort: str = "name"):
    """The bag's summary (quartercar_recording.player.inspect_bag), topics sorted by name, type or count."""
    from quartercar_recording.player import inspect_bag
    from quartercar_recording.reader import RecordingError
    try:
        info = inspect_bag(bag_path)
    except RecordingError as error:
        raise CliError(f"Error: {str(error).splitlines()[0]}") from None
    key = {"name": lambda t: t.name, "type": lambda t: t.type, "count": lambda t: t.count}[sort]
    info.topics.sort(key=key)
    return info


def shown_files(info, bag_path: str) -> list[str]:
    """The bag's files as rosbag2 info lists them: relative to a bag directory, else the path given."""
    if os.path.isdir(bag_path):
        return [os.path.relpath(f, bag_path) for f in info.files]
    return [bag_path]


def info_warnings(info, bag_path: str) -> list[str]:
    """What to say on stderr about the bag: its readers' warnings, or that it is incomplete."""
    if not info.complete and not info.warnings:
        return [f"{bag_path}: the file is incomplete; shown is what is readable"]
    return list(info.warnings)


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


def format_info(info, files: list[str]) -> str:
    """rosbag2 info's layout of the summary."""
    pad = " " * INDENT
    lines = [""]
    lines.append("Files:             " + ("\n" + pad).join(files))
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
