"""The bridge node end to end: a subprocess bridge, a small ROS node here (topics, /clock, a parameter), and a
WebSocket client that is not the foxglove-sdk (quartercar_foxglove.probe over `websockets`)."""
import os
import re
import select
import signal
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET

import psutil
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSCompatibility, ReliabilityPolicy, qos_check_compatible
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from websockets.exceptions import InvalidMessage, InvalidStatus
from websockets.sync.client import connect

from quartercar_common import contract
from quartercar_foxglove.probe import Probe
from quartercar_plant.description import quarter_car_urdf
from quartercar_plant.model import QuarterCarParameters
from quartercar_recording import schemas

PERIOD_S = 0.01


class FakeLoop:
    """A node with a parameter, /plant/joint_states and /clock at 100 Hz (1 ms of sim time each; the body's
    position in m is the time in s), and the quarter car's URDF latched on /robot_description, spun in a thread."""

    def __init__(self):
        self.node = rclpy.create_node("fake_controller")
        self.node.declare_parameter("kp", 2044.0)
        self.node.declare_parameter("mode", "body")
        self.joints = self.node.create_publisher(JointState, contract.PLANT_JOINT_STATES, contract.loop_qos())
        self.clock = self.node.create_publisher(Clock, contract.CLOCK, contract.loop_qos())
        self.description = self.node.create_publisher(String, contract.ROBOT_DESCRIPTION, contract.latched_qos())
        self.urdf = quarter_car_urdf(QuarterCarParameters())
        self.description.publish(String(data=self.urdf))
        self.k = 0
        self.node.create_timer(PERIOD_S, self.tick)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def tick(self):
        self.k += 1
        stamp = Clock()
        stamp.clock.sec, stamp.clock.nanosec = divmod(self.k * 1_000_000, 1_000_000_000)
        self.clock.publish(stamp)
        msg = JointState(name=[contract.BODY_JOINT, contract.WHEEL_JOINT], position=[0.001 * self.k, -0.5])
        msg.header.stamp = stamp.clock
        self.joints.publish(msg)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture(scope="module")
def loop():
    rclpy.init(domain_id=int(os.environ["ROS_DOMAIN_ID"]))  # the module's (conftest.py)
    fake = FakeLoop()
    yield fake
    fake.close()
    rclpy.try_shutdown()


def start_bridge(*parameters: str):
    """A bridge on a free port (port:=0): the process, its URL from the line it logs, the lines seen so far."""
    args = [a for p in ("port:=0", "use_sim_time:=true", *parameters) for a in ("-p", p)]
    process = subprocess.Popen([sys.executable, "-m", "quartercar_foxglove.bridge_node", "--ros-args", *args],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    url, seen = None, []
    deadline = time.monotonic() + 30
    while url is None and time.monotonic() < deadline and process.poll() is None:
        if select.select([process.stdout], [], [], 0.5)[0]:
            line = process.stdout.readline()
            seen.append(line)
            match = re.search(r"foxglove: (ws://\S+)", line)
            url = match.group(1) if match else None
    assert url, "".join(seen)
    return process, url, seen


def stop_bridge(process) -> str:
    """SIGINT, a clean exit, and what it logged after its URL."""
    process.send_signal(signal.SIGINT)
    rest = process.communicate(timeout=15)[0]
    assert process.returncode == 0
    return rest


@pytest.fixture(scope="module")
def writable_bridge(loop):
    """A bridge that lets clients set parameters (read_only:=false): its process and URL."""
    process, url, _ = start_bridge("read_only:=false")
    yield process, url
    stop_bridge(process)


@pytest.fixture(scope="module")
def bridge(writable_bridge):
    return writable_bridge[1]


@pytest.fixture()
def client(bridge):
    probe = Probe(bridge)
    yield probe
    probe.close()


def msg_file(type_name: str) -> str:
    """The .msg file as installed with the message wheels (the venv's share/)."""
    pkg, _, name = type_name.split("/")
    with open(os.path.join(sys.prefix, "share", pkg, "msg", name + ".msg"), encoding="utf-8") as stream:
        return stream.read()


def bridge_endpoints(node, topic):
    return [e for e in node.get_subscriptions_info_by_topic(topic) if e.node_name == "foxglove_bridge"]


def assert_compatible(node, topic, reader):
    """rclpy's QoS check of the topic's writer (as the graph reports it) against the bridge's reader: no error
    (a warning says only that both leave liveliness at the system default)."""
    [writer] = node.get_publishers_info_by_topic(topic)
    result, reason = qos_check_compatible(writer.qos_profile, reader.qos_profile)
    assert result != QoSCompatibility.ERROR, reason


def wait_for(predicate, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def test_server_offers_parameters_and_time_and_advertises_topics_with_ros2msg_schemas(loop, client):
    assert {"parameters", "parametersSubscribe", "time"} <= set(client.server_info["capabilities"])
    channels = client.wait_channels([contract.PLANT_JOINT_STATES, contract.CLOCK, contract.ROBOT_DESCRIPTION])
    joint = channels[contract.PLANT_JOINT_STATES]
    assert (joint["schemaName"], joint["encoding"], joint["schemaEncoding"]) == (
        "sensor_msgs/msg/JointState", "cdr", "ros2msg")
    # The message definition as foxglove_bridge and rosbag2 send it: the .msg verbatim, then each dependency
    # after a line of 80 '=' and 'MSG: <type as written>'.
    first, *rest = joint["schema"].split("\n" + "=" * 80 + "\n")
    assert first == msg_file("sensor_msgs/msg/JointState")
    blocks = dict(block.split("\n", 1) for block in rest)
    assert blocks["MSG: std_msgs/Header"] == msg_file("std_msgs/msg/Header")
    assert blocks["MSG: builtin_interfaces/Time"] == msg_file("builtin_interfaces/msg/Time")
    assert joint["schema"] == schemas.message_definition("sensor_msgs/msg/JointState")  # what recordings hold
    assert channels[contract.CLOCK]["schemaName"] == "rosgraph_msgs/msg/Clock"


def test_a_subscription_delivers_the_cdr_as_published_and_exists_only_while_a_client_subscribes(loop, client):
    client.wait_channels([contract.PLANT_JOINT_STATES])
    assert wait_for(lambda: not bridge_endpoints(loop.node, contract.PLANT_JOINT_STATES))
    ids = client.subscribe(contract.PLANT_JOINT_STATES)
    frame = client.message(ids[contract.PLANT_JOINT_STATES])
    msg = deserialize_message(frame.payload, JointState)
    assert list(msg.name) == [contract.BODY_JOINT, contract.WHEEL_JOINT]
    assert msg.position[1] == -0.5 and msg.position[0] == pytest.approx(0.001 * round(msg.position[0] / 0.001))
    # Logged on sim time: within a few ticks of the message's own stamp.
    assert abs(frame.log_time_ns - contract.stamp_to_ns(msg.header.stamp)) < 50 * 1_000_000
    # Best effort, so the loop's RELIABLE writer never waits for it, and compatible with that writer.
    endpoints = bridge_endpoints(loop.node, contract.PLANT_JOINT_STATES)
    assert [e.qos_profile.reliability for e in endpoints] == [ReliabilityPolicy.BEST_EFFORT]
    assert_compatible(loop.node, contract.PLANT_JOINT_STATES, endpoints[0])
    client.unsubscribe(ids[contract.PLANT_JOINT_STATES])
    assert wait_for(lambda: not bridge_endpoints(loop.node, contract.PLANT_JOINT_STATES))


def test_time_frames_follow_clock(loop, client):
    client.wait_channels([contract.PLANT_JOINT_STATES])
    ids = client.subscribe(contract.PLANT_JOINT_STATES)  # a client that watches something: /clock is read
    first = client.time_ns()
    later = client.wait(lambda m: isinstance(m, tuple) and m[0] == "time" and m[1] >= first + 20_000_000, 10,
                        "a Time frame 20 ms of sim time later")[1]
    assert 0 < first < later <= loop.k * 1_000_000
    client.unsubscribe(ids[contract.PLANT_JOINT_STATES])


def test_the_latched_robot_description_reaches_a_late_subscriber(loop, bridge, client):
    client.wait_channels([contract.ROBOT_DESCRIPTION])
    ids = client.subscribe(contract.ROBOT_DESCRIPTION)
    frame = client.message(ids[contract.ROBOT_DESCRIPTION])
    assert deserialize_message(frame.payload, String).data == loop.urdf
    endpoints = bridge_endpoints(loop.node, contract.ROBOT_DESCRIPTION)
    assert_compatible(loop.node, contract.ROBOT_DESCRIPTION, endpoints[0])
    other = Probe(bridge)
    try:  # a second client while the bridge's subscription already exists gets it too
        other.wait_channels([contract.ROBOT_DESCRIPTION])
        again = other.message(other.subscribe(contract.ROBOT_DESCRIPTION)[contract.ROBOT_DESCRIPTION])
        assert deserialize_message(again.payload, String).data == loop.urdf
    finally:
        other.close()


def test_parameters_get_and_set_reach_the_node(loop, client):
    everything = {p["name"]: p for p in client.parameters({"op": "getParameters", "parameterNames": []})}
    assert everything["/fake_controller.kp"] == {"name": "/fake_controller.kp", "value": 2044.0, "type": "float64"}
    assert everything["/fake_controller.mode"]["value"] == "body"
    assert not [name for name in everything if name.startswith("/foxglove_bridge.")]
    # 1500 without a type hint, as a client may write a whole number: the parameter stays a double.
    answer = client.parameters({"op": "setParameters",
                                "parameters": [{"name": "/fake_controller.kp", "value": 1500}]})
    assert answer == [{"name": "/fake_controller.kp", "value": 1500.0, "type": "float64"}]
    assert loop.node.get_parameter("kp").value == 1500.0
    assert client.parameters({"op": "getParameters", "parameterNames": ["/fake_controller.kp"]}) == answer
    # A refused value (a string for a double) leaves the node's value, and the answer says so.
    refused = client.parameters({"op": "setParameters",
                                 "parameters": [{"name": "/fake_controller.kp", "value": "fast"}]})
    assert refused == answer and loop.node.get_parameter("kp").value == 1500.0


def test_parameter_updates_reach_a_subscribed_client(loop, client):
    client.send({"op": "subscribeParameterUpdates", "parameterNames": ["/fake_controller.mode"]})
    deadline = time.monotonic() + 10
    update, written = None, []
    while update is None and time.monotonic() < deadline:  # until the bridge's /parameter_events reader matched
        written.append(f"wheel{len(written)}")
        loop.node.set_parameters([Parameter("mode", value=written[-1])])
        try:
            update = client.wait(lambda m: isinstance(m, dict) and m.get("op") == "parameterValues"
                                 and "id" not in m, 1.0, "a parameter update")
        except TimeoutError:
            continue
    assert update is not None
    [changed] = update["parameters"]
    assert changed["name"] == "/fake_controller.mode" and changed["value"] in written


def rest_height(urdf: str, joint: str) -> float:
    """A joint's origin z in the URDF (read here with ElementTree, not with the bridge's parser)."""
    [element] = [j for j in ET.fromstring(urdf).iter("joint") if j.get("name") == joint]
    return float(element.find("origin").get("xyz").split()[2])


def test_tf_carries_each_joints_transform_from_the_urdf_and_the_joint_states(loop, client):
    channel = client.wait_channels([contract.TF])[contract.TF]
    assert (channel["schemaName"], channel["encoding"], channel["schemaEncoding"]) == (
        "foxglove.FrameTransforms", "protobuf", "protobuf")
    assert wait_for(lambda: not bridge_endpoints(loop.node, contract.PLANT_JOINT_STATES))  # nobody watches yet
    sub = client.subscribe(contract.TF)[contract.TF]
    received = []
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and (len(received) < 2 or time.monotonic() - received[0][0] < 1.0):
        frame = client.message(sub)
        received.append((time.monotonic(), client.decode(contract.TF, frame.payload), frame.log_time_ns))
    # robot_state_publisher's /tf: parent and child are the URDF's links, each moving joint's origin plus the
    # position (the body's is the time in s, the wheel's -0.5 m), stamped with the joint state's stamp.
    body_rest, wheel_rest = rest_height(loop.urdf, contract.BODY_JOINT), rest_height(loop.urdf, contract.WHEEL_JOINT)
    heights = []
    for _, message, log_time in received:
        got = {t["child_frame_id"]: t for t in message["transforms"]}
        assert sorted(got) == ["body", "wheel"] and {t["parent_frame_id"] for t in got.values()} == {"ground"}
        body = got["body"]
        stamp_ns = body["timestamp"]["seconds"] * 1_000_000_000 + body["timestamp"]["nanos"]
        assert body["translation"]["z"] == pytest.approx(body_rest + stamp_ns * 1e-9, abs=1e-9)
        assert (body["translation"]["x"], body["translation"]["y"]) == (0.0, 0.0)
        assert body["rotation"] == {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
        assert got["wheel"]["translation"]["z"] == pytest.approx(wheel_rest - 0.5)
        assert abs(log_time - stamp_ns) < 50 * 1_000_000  # logged on sim time
        heights.append(body["translation"]["z"])
    assert heights[-1] > heights[0]  # the car moves
    # At most TF_RATE_HZ (60) a wall second, however fast the joint states come.
    span = received[-1][0] - received[0][0]
    assert span >= 1.0 and len(received) <= 60 * span + 2
    # Read only while watched.
    assert bridge_endpoints(loop.node, contract.PLANT_JOINT_STATES)
    client.unsubscribe(sub)
    assert wait_for(lambda: not bridge_endpoints(loop.node, contract.PLANT_JOINT_STATES))


def test_browser_pages_of_other_origins_are_refused_the_apps_and_local_tools_served(bridge):
    for origin in (None, "https://app.foxglove.dev", "https://eu.foxglove.dev", "http://localhost:5173",
                   "http://127.0.0.1:8080"):
        probe = Probe(bridge, origin=origin)
        assert probe.server_info["op"] == "serverInfo"
        probe.close()
    for origin in ("https://evil.example", "https://foxglove.dev.evil.example", "null", "http://localhost.evil.example"):
        with pytest.raises(InvalidStatus) as refused:
            Probe(bridge, origin=origin)
        assert refused.value.response.status_code == 403


def test_the_sdk_server_behind_the_gate_takes_no_plain_websocket(writable_bridge):
    """What a browser could try instead: the bridge's other port (the SDK's, TLS with a certificate of its own)."""
    process, url = writable_bridge
    gate_port = int(url.rsplit(":", 1)[1])
    [inner_port] = {c.laddr.port for c in psutil.Process(process.pid).net_connections("inet")
                    if c.status == psutil.CONN_LISTEN} - {gate_port}
    with pytest.raises((InvalidMessage, InvalidStatus, OSError)):
        connect(f"ws://127.0.0.1:{inner_port}", subprotocols=["foxglove.sdk.v1"], origin="https://evil.example",
                open_timeout=5).__enter__()


def test_a_read_only_bridge_answers_a_set_with_the_value_the_node_keeps(loop):
    process, url, _ = start_bridge()  # read-only: the default
    try:
        client = Probe(url)
        before = loop.node.get_parameter("kp").value
        get = {"op": "getParameters", "parameterNames": ["/fake_controller.kp"]}
        assert wait_for(lambda: client.parameters(get))  # the new bridge has discovered the node's services
        answer = client.parameters({"op": "setParameters", "parameters": [{"name": "/fake_controller.kp",
                                                                           "value": before + 100.0}]})
        assert answer == [{"name": "/fake_controller.kp", "value": before, "type": "float64"}]
        assert loop.node.get_parameter("kp").value == before
        status = client.wait(lambda m: isinstance(m, dict) and m.get("op") == "status", 10, "a status")
        assert status["level"] == 1 and "read-only" in status["message"]  # 1: warning
        assert client.server_info["capabilities"][:1] == ["parameters"]  # still readable
        client.close()
    finally:
        log = stop_bridge(process)
    assert "refused to set /fake_controller.kp: the bridge is read-only" in log
