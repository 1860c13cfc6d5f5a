"""`quartercar simulate --foxglove` as a Foxglove user sees it, through a WebSocket client that is not the
foxglove-sdk (quartercar_foxglove.probe): the loop's channels, a JointState, the URDF, its /tf and a gain."""
import json
import os
import re
import select
import socket
import subprocess
import time

import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

from quartercar_common import contract
from quartercar_foxglove.probe import MessageFrame, Probe
from quartercar_foxglove.urdf_tf import UrdfTree
from quartercar_plant.description import quarter_car_urdf
from quartercar_plant.model import QuarterCarParameters

LAYOUT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "docs", "foxglove-layout.json")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def connect(url: str, process, timeout: float = 30.0) -> Probe:
    deadline = time.monotonic() + timeout
    while True:
        try:
            return Probe(url)
        except OSError:  # not listening yet
            if time.monotonic() > deadline or process.poll() is not None:
                raise
            time.sleep(0.1)


@pytest.fixture(scope="module")
def live(tmp_path_factory, realtime_module_slot):
    """A 10 s realtime run (composed: the loop's nodes in one process, what the bridge serves is the same) served on
    a free port (the bridge is listening before the first step; a lockstep run
    could be over before a client has subscribed; 10 s, so that on a loaded machine the client's parameter calls
    still come while the run lasts), a client subscribed to what the layout shows, and what it received. Sim time
    (lockstep's Time capability) is test_bridge_node's."""
    port = free_port()
    output = tmp_path_factory.mktemp("live") / "run.mcap"
    process = subprocess.Popen(["quartercar", "simulate", "--duration", "10", "--mode", "realtime", "--foxglove",
                                str(port), "--foxglove-params", "--engine", "composed", "--output", str(output)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    # Both lines come before the nodes start; what readline() buffered past them communicate() would not see.
    while not any(line.startswith("recording:") for line in lines) and process.poll() is None:
        if select.select([process.stdout], [], [], 1.0)[0]:
            lines.append(process.stdout.readline())
    line = next(line for line in lines if "foxglove:" in line)
    client = connect(f"ws://127.0.0.1:{port}", process)
    topics = [contract.PLANT_JOINT_STATES, contract.ROBOT_DESCRIPTION, contract.ACTUATOR_FORCE,
              contract.PLANT_ROAD]
    channels = client.wait_channels([*topics, contract.TF], timeout=30)
    ids = client.subscribe(*topics, contract.TF)
    got = {"line": line, "channels": {t: channels[t] for t in topics}, "tf_channel": channels[contract.TF],
           "server_info": client.server_info}
    # The latched URDF comes once, at the subscription: take it before the parameter calls, during which the
    # client keeps only its newest 10,000 frames (3 loop topics at 1 kHz).
    got["urdf"] = client.message(ids[contract.ROBOT_DESCRIPTION], timeout=30)
    # The bridge runs at nice 10 beside SCHED_FIFO nodes: on a loaded machine its answers can take seconds.
    got["kp"] = client.parameters({"op": "getParameters", "parameterNames": ["/pid_controller.kp"]}, timeout=30)
    got["set"] = client.parameters({"op": "setParameters",
                                    "parameters": [{"name": "/pid_controller.kp", "value": 2100}]}, timeout=30)
    got["kp_after"] = client.parameters({"op": "getParameters", "parameterNames": ["/pid_controller.kp"]},
                                        timeout=30)
    got["joint"] = client.message(ids[contract.PLANT_JOINT_STATES], timeout=60)
    got["force"] = client.message(ids[contract.ACTUATOR_FORCE], timeout=30)
    # /tf until the body is drawn somewhere else than in its first message: the road steps up at 0.5 s.
    bodies = []

    def body_moved(frame) -> bool:
        if isinstance(frame, MessageFrame) and frame.subscription == ids[contract.TF]:
            bodies.extend(t for t in client.decode(contract.TF, frame.payload)["transforms"]
                          if t["child_frame_id"] == "body")
        return len(bodies) > 1 and abs(bodies[-1]["translation"]["z"] - bodies[0]["translation"]["z"]) > 1e-3
    client.wait(body_moved, 30, "a /tf message with the body moved")
    got["tf"] = [bodies[0], bodies[-1]]
    client.close()
    out, err = process.communicate(timeout=120)
    got.update(code=process.returncode, stdout="".join(lines) + out, stderr=err)
    return got


def test_simulate_prints_where_to_connect_and_finishes(live):
    assert live["code"] == 0, live["stderr"]
    assert re.match(r"foxglove: ws://127\.0\.0\.1:\d+ \(Foxglove: Open connection", live["line"])
    assert "recording:" in live["stdout"]


def test_the_loop_topics_come_as_cdr_with_their_ros_types(live):
    assert "parameters" in live["server_info"]["capabilities"]
    assert "time" not in live["server_info"]["capabilities"]  # realtime: wall time, as foxglove_bridge off sim time
    for topic, channel in live["channels"].items():
        assert (channel["encoding"], channel["schemaEncoding"]) == ("cdr", "ros2msg"), topic
        assert channel["schemaName"] == contract.ALL_TOPIC_TYPES.get(topic, "std_msgs/msg/String"), topic


def test_a_joint_state_a_force_and_the_urdf_decode(live):
    joint = deserialize_message(live["joint"].payload, JointState)
    assert list(joint.name) == [contract.BODY_JOINT, contract.WHEEL_JOINT]
    assert all(abs(x) < 0.5 for x in joint.position)  # within the plant's divergence limit
    assert abs(deserialize_message(live["force"].payload, Float64).data) < 1e5
    assert '<robot name="quarter_car">' in deserialize_message(live["urdf"].payload, String).data


def test_tf_moves_the_urdfs_body_link_as_the_car_moves(live):
    channel = live["tf_channel"]
    assert (channel["schemaName"], channel["encoding"]) == ("foxglove.FrameTransforms", "protobuf")
    first, later = live["tf"]
    assert first["parent_frame_id"] == later["parent_frame_id"] == "ground"  # the URDF's root and links
    assert abs(later["translation"]["z"] - first["translation"]["z"]) > 1e-3


def test_the_pid_gain_is_read_and_set_through_the_bridge(live):
    assert live["kp"] == [{"name": "/pid_controller.kp", "value": 2044.0, "type": "float64"}]
    assert live["set"] == live["kp_after"] == [{"name": "/pid_controller.kp", "value": 2100.0, "type": "float64"}]


def test_the_layout_shows_loop_topics_and_the_urdf_moved_by_tf():
    with open(LAYOUT, encoding="utf-8") as stream:
        layout = json.load(stream)
    paths = [p["value"] for config in layout["configById"].values() for p in config.get("paths", [])]
    assert paths and all(path.split(".")[0] in contract.ALL_TOPIC_TYPES for path in paths)
    urdf = [layer for config in layout["configById"].values() for layer in config.get("layers", {}).values()
            if layer.get("layerId") == "foxglove.Urdf"]
    assert [layer["topic"] for layer in urdf] == [contract.ROBOT_DESCRIPTION]
    # The 3D panel follows the URDF's root link and takes the bridge's /tf, which moves the links.
    [three_d] = [config for key, config in layout["configById"].items() if key.startswith("3D!")]
    assert three_d["followTf"] == UrdfTree.from_urdf(quarter_car_urdf(QuarterCarParameters())).root == "ground"
    assert three_d["topics"][contract.TF]["visible"] is True
