"""The loop's topic contract: names, joint names and QoS, shared by every node.

Users and external nodes rely on these names; change them only with a
major version. Types are given as ROS type strings for the recorder.
No rclpy at import: the ROS-free cores (metrics from a recording, the bench) read the names too;
the QoS profiles are built on first call.
"""
from __future__ import annotations

# Public contract
CLOCK = "/clock"                         # rosgraph_msgs/Clock, lockstep only
ROAD_DISPLACEMENT = "/road/displacement"  # std_msgs/Float64 [m], road height under the tire
ACTUATOR_FORCE = "/actuator/force"        # std_msgs/Float64 [N], + pushes body up, wheel down
PLANT_JOINT_STATES = "/plant/joint_states"  # sensor_msgs/JointState, x_k stamped t_k
PLANT_IMU = "/plant/imu"                  # sensor_msgs/Imu, body acceleration incl. gravity
PLANT_ROAD = "/plant/road"                # sensor_msgs/JointState, road height the plant used at t_k
PLANT_EVENTS = "/plant/events"            # std_msgs/String, JSON lines: started, finished, warnings
ROBOT_DESCRIPTION = "/robot_description"  # std_msgs/String, the plant's URDF, latched (robot_state_publisher's)
# Not a ROS topic: the Foxglove bridge's channel of the URDF's transforms (foxglove.FrameTransforms), what
# robot_state_publisher would publish on /tf from /plant/joint_states and /plant/road.
TF = "/tf"
# Lockstep flow control: a recorder on sim time says up to which time it has taken every message
# (time_ref; source: its output file), and the plant never runs more than max_unrecorded_steps past it.
RECORDER_PROGRESS = "/recorder/progress"  # sensor_msgs/TimeReference
# Not published: a topic of the recording, written by the recorder from /parameter_events. A parameter changed
# live on a node of the run, one JSON line per change: {"event": "parameter_changed", "node", "name", "value",
# "stamp_s"}, stamp_s on the changing node's clock (sim time on use_sim_time; the plant's is the wall clock).
PARAMETER_CHANGES = "/recorder/parameter_changes"  # std_msgs/String
# An orchestrator (quartercar simulate) says a node process of its run exited (JSON: run_id, node, code),
# so a lockstep plant stops waiting for that node's answers at once instead of after answer_timeout.
NODE_EXITED = "/quartercar/node_exited"   # std_msgs/String
# Only from a plant with an actuator or sensor model (then /plant/joint_states is what the sensors
# report and its effort the accepted command): the exact state and the applied force, for the record.
PLANT_TRUE_JOINT_STATES = "/plant/true_joint_states"  # sensor_msgs/JointState, like /plant/joint_states

# The run's start/stop protocol between an orchestrator (quartercar simulate), the plant and the recorder:
# the plant (autostart off) steps once it gets PLANT_START; the orchestrator sends the run's provenance on
# RECORDER_METADATA and reads the recorder's RECORDER_STATUS until it has every message.
PLANT_START = "/plant/start"              # std_msgs/Empty, latched
RECORDER_METADATA = "/recorder/metadata"  # std_msgs/String, JSON {record name: {key: value}}, latched
RECORDER_STATUS = "/recorder/status"      # std_msgs/String, JSON with the STATUS_* keys below
STATUS_OUTPUT = "output"                  # the file it writes
STATUS_MESSAGE_COUNTS = "message_counts"  # {topic: messages written}
STATUS_LOST_MESSAGES = "lost_messages"    # {topic: messages missing in gaps of the sequence}
STATUS_BYTES = "bytes"                    # bytes written so far
STATUS_PENDING_TOPICS = "pending_topics"  # topics not yet subscribed
STATUS_PUBLISHER_COUNTS = "publisher_counts"  # {topic: publishers seen}
STATUS_METADATA_RECORDS = "metadata_records"  # metadata records received
STATUS_FOREIGN_MESSAGES = "foreign_messages"  # {topic: messages dropped from publishers not of the run}
# The plant's events (JSON on PLANT_EVENTS, key "event"): the first of a run, and those that end it ("finished"
# carries the summary).
STARTED, FINISHED, DIVERGED, ROAD_LOST = "started", "finished", "diverged", "road_lost"
FINAL_EVENTS = (FINISHED, DIVERGED, ROAD_LOST)

# Step-tied answers in lockstep (also published in realtime, for the record)
ACTUATOR_FORCE_STAMPED = "/actuator/force_stamped"  # sensor_msgs/JointState, effort [F], stamp = t_k answered
ROAD_SAMPLE = "/road/sample"              # sensor_msgs/JointState, position [x3], stamp = time of the sample
# Only from a road node with preview_time > 0: the road ahead, stamped t; position[i] = x3(t + i time_step), over
# preview_time (name [ROAD_PREVIEW_JOINT]). A JointState: stamped float64 arrays, with the loop's own CDR fast path.
ROAD_PREVIEW = "/road/preview"
ROAD_PREVIEW_JOINT = "road_ahead"
# Every controller node: the wall time (s) its controller took for each force it computed (std_msgs/Float64).
ACTUATOR_COMPUTE_TIME = "/actuator/compute_time"

BODY_JOINT, WHEEL_JOINT = "body", "wheel"
ROAD_JOINT, ACTUATOR_JOINT = "road", "actuator"

TOPIC_TYPES = {
    CLOCK: "rosgraph_msgs/msg/Clock",
    ROAD_DISPLACEMENT: "std_msgs/msg/Float64",
    ACTUATOR_FORCE: "std_msgs/msg/Float64",
    PLANT_JOINT_STATES: "sensor_msgs/msg/JointState",
    PLANT_IMU: "sensor_msgs/msg/Imu",
    PLANT_ROAD: "sensor_msgs/msg/JointState",
    PLANT_EVENTS: "std_msgs/msg/String",
    PLANT_TRUE_JOINT_STATES: "sensor_msgs/msg/JointState",
    ACTUATOR_FORCE_STAMPED: "sensor_msgs/msg/JointState",
    ROAD_SAMPLE: "sensor_msgs/msg/JointState",
}
# The recorder's default: the loop, and the controller's compute times (not the preview: the road is recorded).
ROAD_SAMPLE_TYPE, ACTUATOR_FORCE_TYPE = TOPIC_TYPES[ROAD_SAMPLE], TOPIC_TYPES[ACTUATOR_FORCE]
RECORDED_TOPICS = (*TOPIC_TYPES, ACTUATOR_COMPUTE_TIME)


# Half and full car (plant parameter model): one force per corner, one road per track.
# Corners: front, rear (half); front_left, front_right, rear_left, rear_right (full); "" is the
# quarter car's one corner and keeps the topics above. Tracks: "" (one road) or left, right.
def actuator_force_topic(corner: str) -> str:
    """std_msgs/Float64 [N] for one corner: /actuator/front_left/force."""
    return f"/actuator/{corner}/force" if corner else ACTUATOR_FORCE


def actuator_force_stamped_topic(corner: str) -> str:
    """sensor_msgs/JointState, effort [F], stamp = t_k answered, name [controller node]."""
    return f"/actuator/{corner}/force_stamped" if corner else ACTUATOR_FORCE_STAMPED


def road_sample_topic(track: str) -> str:
    """sensor_msgs/JointState, position [height] under the front wheel of a track: /road/left/sample."""
    return f"/road/{track}/sample" if track else ROAD_SAMPLE


def road_preview_topic(track: str) -> str:
    """sensor_msgs/JointState, the road ahead of the front wheel of a track: /road/left/preview."""
    return f"/road/{track}/preview" if track else ROAD_PREVIEW


def actuator_compute_time_topic(corner: str) -> str:
    """std_msgs/Float64 [s], one corner's controller's compute time per force: /actuator/front/compute_time."""
    return f"/actuator/{corner}/compute_time" if corner else ACTUATOR_COMPUTE_TIME


def road_displacement_topic(track: str) -> str:
    return f"/road/{track}/displacement" if track else ROAD_DISPLACEMENT


# Joint names of a half or full car in /plant/joint_states: the body's coordinates at the centre of
# gravity (m, rad), then the body over each corner and each wheel (m): body_front_left, wheel_front_left.
BODY_HEAVE, BODY_PITCH, BODY_ROLL = "body_heave", "body_pitch", "body_roll"


def body_corner_joint(corner: str) -> str:
    return f"body_{corner}" if corner else BODY_JOINT


def wheel_corner_joint(corner: str) -> str:
    return f"wheel_{corner}" if corner else WHEEL_JOINT


def loop_topic_types(corners: tuple[str, ...], tracks: tuple[str, ...]) -> dict[str, str]:
    """Every topic of a loop with these corners and tracks, with its type (the quarter car's: TOPIC_TYPES)."""
    out = {t: TOPIC_TYPES[t] for t in (CLOCK, PLANT_JOINT_STATES, PLANT_TRUE_JOINT_STATES, PLANT_IMU, PLANT_ROAD,
                                       PLANT_EVENTS)}
    for track in tracks:
        out[road_displacement_topic(track)] = TOPIC_TYPES[ROAD_DISPLACEMENT]
        out[road_sample_topic(track)] = TOPIC_TYPES[ROAD_SAMPLE]
    for corner in corners:
        out[actuator_force_topic(corner)] = TOPIC_TYPES[ACTUATOR_FORCE]
        out[actuator_force_stamped_topic(corner)] = TOPIC_TYPES[ACTUATOR_FORCE_STAMPED]
    return out


def recorded_topic_types(corners: tuple[str, ...], tracks: tuple[str, ...]) -> dict[str, str]:
    """What the recorder records of a loop with these corners and tracks: its loop topics and every corner's
    controller's compute times (the quarter car's: RECORDED_TOPICS)."""
    return {**loop_topic_types(corners, tracks),
            **{actuator_compute_time_topic(corner): ACTUATOR_FORCE_TYPE for corner in corners}}


# Every corner of every model ("": the quarter car's one corner).
ALL_CORNERS = ("", "front", "rear", "front_left", "front_right", "rear_left", "rear_right")
# Every corner's compute-time topic (the metrics read them all).
COMPUTE_TIME_TOPICS = tuple(actuator_compute_time_topic(corner) for corner in ALL_CORNERS)
# The types of every topic any loop uses (the recorder's lookup table).
ALL_TOPIC_TYPES = {**TOPIC_TYPES,
                   **loop_topic_types(ALL_CORNERS[1:], ("left", "right")),
                   **{road_preview_topic(track): ROAD_SAMPLE_TYPE for track in ("", "left", "right")},
                   **{topic: ACTUATOR_FORCE_TYPE for topic in COMPUTE_TIME_TOPICS}}
# Published every step (every model's loop topics); a composed run delivers these in-process (intra_process.py).
LOOP_TOPICS = tuple(t for t in ALL_TOPIC_TYPES if t != PLANT_EVENTS)

# RELIABLE so that a subscriber with default QoS (RELIABLE, depth 10) connects;
# KEEP_LAST 5000 is five seconds of data at 1 kHz: after a peer is SIGKILLed, Fast DDS's
# sends can freeze for 1 s, and a recorder one second behind loses messages with depth 1000.
# A dead reader still cannot grow memory.
LOOP_DEPTH = 5000


def loop_qos(depth: int = LOOP_DEPTH):
    """rclpy QoSProfile of the loop topics: RELIABLE, VOLATILE, KEEP_LAST depth."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: PLC0415 (names without rclpy)

    return QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
    )


def progress_qos():
    """rclpy QoSProfile of /recorder/progress: RELIABLE, VOLATILE, KEEP_LAST 1 (only the newest counts)."""
    return loop_qos(depth=1)


def latched_qos():
    """rclpy QoSProfile for events and status (TRANSIENT_LOCAL): late joiners still get the last messages."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: PLC0415 (names without rclpy)

    return QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
        depth=100,
    )


def stamp_to_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def set_stamp(stamp, time_ns: int) -> None:
    stamp.sec, stamp.nanosec = divmod(int(time_ns), 1_000_000_000)
