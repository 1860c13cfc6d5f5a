"""The lockstep start-up handshake: the first /clock and the road's first answer.

Discovery matches each direction separately, so the first clock, or the road's first answer, can
go out before its reader is matched and be lost. The plant then repeats the first clock, and the
road answers a repeat of the first clock again; no other clock is answered twice.
"""
import json
import signal
import subprocess
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from quartercar_common import contract  # noqa: E402

DT_NS = 1_000_000


@pytest.fixture
def node():
    own_context = not rclpy.ok()
    if own_context:
        rclpy.init()
    n = rclpy.create_node("handshake_test")
    yield n
    n.destroy_node()
    if own_context:
        rclpy.shutdown()


def spin_until(node, done, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.01)
    return done()


def stop(process) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
    process.wait(15)


def test_the_road_answers_a_repeated_first_clock_and_a_restarted_plant_and_nothing_else_twice(node):
    road = subprocess.Popen(["ros2", "run", "road_profile", "road_node"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    samples = []
    clock = node.create_publisher(Clock, contract.CLOCK, contract.loop_qos())
    node.create_subscription(JointState, contract.ROAD_SAMPLE,
                             lambda m: samples.append(contract.stamp_to_ns(m.header.stamp)), contract.loop_qos())
    try:
        assert spin_until(node, lambda: clock.get_subscription_count() > 0
                          and node.count_publishers(contract.ROAD_SAMPLE) > 0, 30)
        spin_until(node, lambda: False, 0.5)  # the road's side of the match

        def send(time_ns: int, expected: int) -> None:
            message = Clock()
            contract.set_stamp(message.clock, time_ns)
            clock.publish(message)
            assert spin_until(node, lambda: len(samples) >= expected, 10), samples
            spin_until(node, lambda: False, 0.2)  # nothing more may come

        send(0, 2)                # the first clock: the samples at t_0 and t_1
        send(0, 4)                # its repeat: both again
        send(DT_NS, 5)            # the next clock: t_2 once
        send(DT_NS, 5)            # a repeat of a later clock: ignored
        send(2 * DT_NS, 6)        # t_3
        send(DT_NS, 6)            # an old clock: ignored
        send(0, 8)                # the first clock after a run went on: a restarted plant, answered as a first
        assert samples == [0, DT_NS, 0, DT_NS, 2 * DT_NS, 3 * DT_NS, 0, DT_NS]
    finally:
        stop(road)


def test_the_plant_repeats_a_first_clock_that_got_no_answer(node):
    """A road whose first answer is lost (here: it ignores the first clock) still gets a full run."""
    clocks = []
    sample_pub = node.create_publisher(JointState, contract.ROAD_SAMPLE, contract.loop_qos())
    force_pub = node.create_publisher(JointState, contract.ACTUATOR_FORCE_STAMPED, contract.loop_qos())
    sample, force = JointState(name=[contract.ROAD_JOINT]), JointState(name=["test_controller"])

    def answer_road(time_ns: int) -> None:
        contract.set_stamp(sample.header.stamp, time_ns)
        sample.position = [0.0]
        sample_pub.publish(sample)

    def on_clock(message) -> None:
        time_ns = contract.stamp_to_ns(message.clock)
        clocks.append(time_ns)
        if len(clocks) == 1:
            return  # the lost first answer
        if time_ns == 0:
            answer_road(0)
        answer_road(time_ns + DT_NS)

    def on_state(message) -> None:
        force.header.stamp = message.header.stamp
        force.effort = [0.0]
        force_pub.publish(force)

    events = []
    node.create_subscription(Clock, contract.CLOCK, on_clock, contract.loop_qos())
    node.create_subscription(JointState, contract.PLANT_JOINT_STATES, on_state, contract.loop_qos())
    node.create_subscription(String, contract.PLANT_EVENTS, lambda m: events.append(json.loads(m.data)),
                             contract.latched_qos())
    plant = subprocess.Popen(["ros2", "run", "quartercar_plant", "plant_node", "--ros-args",
                              "-p", "duration:=0.01", "-p", "startup_timeout:=30.0"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        finished = lambda: any(e["event"] == "finished" for e in events)
        assert spin_until(node, lambda: plant.poll() is not None and finished(), 60), plant.stderr.read()
        assert plant.returncode == 0
        summary = next(e for e in events if e["event"] == "finished")
        assert summary["steps"] == 10
        assert summary["first_clock_repeats"] == 1
        assert clocks == [0, 0] + [k * DT_NS for k in range(1, 10)]
    finally:
        stop(plant)
