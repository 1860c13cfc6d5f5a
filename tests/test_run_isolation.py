"""One run, one domain: a second run or a stranger is refused before the start; a stranger that joins during the
run changes nothing in the recording and is counted; shape parameters are read-only; live changes are recorded."""
import json
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from live_tuner import tuned_run

from quartercar_common import contract
from quartercar_scenario.executables import find_executable as node_executable
from quartercar_scenario.runner import RunError
from quartercar_scenario.scenario import Scenario

# A process on the run's domain that only listens until sim time JOIN_AT_S, then forges answers with the
# controller's name, finished events with the run's id, the provenance of a sine road and notes that the road and
# the controller exited. (Not plant states: the
# controller takes those from anyone, and would answer them from its own publisher.)
STRANGER = textwrap.dedent("""
    import json, sys, time
    import rclpy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from quartercar_common import contract

    join_at_s = float(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node("stranger")
    seen = {"ns": -1, "run_id": ""}
    node.create_subscription(Clock, contract.CLOCK, lambda m: seen.update(ns=contract.stamp_to_ns(m.clock)),
                             contract.loop_qos())
    node.create_subscription(String, contract.PLANT_EVENTS,
                             lambda m: seen.update(run_id=json.loads(m.data).get("run_id", seen["run_id"])),
                             contract.latched_qos())
    while seen["ns"] < join_at_s * 1e9:
        rclpy.spin_once(node, timeout_sec=0.01)
    force = node.create_publisher(JointState, contract.ACTUATOR_FORCE_STAMPED, contract.loop_qos())
    events = node.create_publisher(String, contract.PLANT_EVENTS, contract.latched_qos())
    metadata = node.create_publisher(String, "/recorder/metadata", contract.latched_qos())
    metadata.publish(String(data=json.dumps({"quartercar.parameters.road": {"profile": '"sine"'}})))
    exited = node.create_publisher(String, contract.NODE_EXITED, contract.latched_qos())
    for victim in ("road", "pid_controller"):
        exited.publish(String(data=json.dumps({"run_id": seen["run_id"], "node": victim, "code": -9})))
    print("joined", flush=True)
    last, forged = -1, 0
    while True:
        rclpy.spin_once(node, timeout_sec=0.001)
        if seen["ns"] == last:
            continue
        last = seen["ns"]
        for stamp in (last, last + 1_000_000):
            answer = JointState(name=["pid_controller"], effort=[3000.0])
            contract.set_stamp(answer.header.stamp, stamp)
            force.publish(answer)
        if forged < 50:
            forged += 1
            events.publish(String(data=json.dumps({"event": "finished", "run_id": seen["run_id"], "steps": 3,
                                                   "mode": "lockstep", "wall_time_s": 0.0})))
""")


def _columns(rec, topic):
    """The message fields (not when the recorder took them: its log time is the newest /clock it had then)."""
    return {k: v for k, v in rec.topics[topic].items() if isinstance(v, np.ndarray) and v.dtype != object
            and not k.startswith(("log_time", "publish_time"))}


def test_a_stranger_joining_a_lockstep_run_changes_nothing_and_is_counted(runner, inprocess_runner, tmp_path):
    from quartercar_analysis.recording_metrics import recording_metrics
    from quartercar_recording.reader import read_recording

    def scenario():  # the step at 0.1 s: the body moves before and after the stranger joins at 0.2 s
        return Scenario(profile="step", controller="pid", duration=0.5, sets={"start_time": 0.1})

    clean, dirty = tmp_path / "clean.mcap", tmp_path / "dirty.mcap"
    # The clean reference composed in this process (a lockstep run's data is its scenario's, whichever engine), the
    # run the stranger joins across processes.
    inprocess_runner.run(scenario(), str(clean))
    script = tmp_path / "stranger.py"
    script.write_text(STRANGER)
    stranger = subprocess.Popen([sys.executable, str(script), "0.2"], stdout=subprocess.PIPE, text=True)
    try:
        runner.run(scenario(), str(dirty))
    finally:
        stranger.send_signal(signal.SIGINT)  # not SIGKILL: its endpoints would linger in discovery for a while
        try:
            said, _ = stranger.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            stranger.kill()
            said, _ = stranger.communicate()
    assert "joined" in said  # it did publish during the run
    a, b = read_recording(str(clean)), read_recording(str(dirty))
    for topic in (contract.PLANT_JOINT_STATES, contract.ACTUATOR_FORCE_STAMPED, contract.ROAD_SAMPLE,
                  contract.PLANT_ROAD, contract.PLANT_IMU, contract.CLOCK):
        assert a.message_counts[topic] == b.message_counts[topic], topic
        for name, column in _columns(a, topic).items():
            np.testing.assert_array_equal(column, _columns(b, topic)[name], err_msg=f"{topic} {name}")
    assert b.metadata["quartercar.parameters.road"]["profile"] == '"step"'
    events = [json.loads(e)["event"] for e in b.topics[contract.PLANT_EVENTS]["data"]]
    assert events.count("finished") == 1
    # recorded_fraction: per topic where a recorder counted, which a recorder in this process does for fewer topics
    timing = {"wall_time_s", "steps_per_s", "answer_wait_p50_us", "answer_wait_p99_us", "foreign_messages",
              "controller_compute_p50_us", "controller_compute_p99_us", "recorded_fraction"}
    m_clean, m_dirty = recording_metrics(str(clean)), recording_metrics(str(dirty))
    assert set(m_dirty["recorded_fraction"].values()) - {None} == {1.0}  # the stranger's run lost nothing either
    assert {k: v for k, v in m_dirty.items() if k not in timing} == {k: v for k, v in m_clean.items()
                                                                     if k not in timing}
    assert m_clean["foreign_messages"] == 0
    assert m_dirty["foreign_messages"] > 50  # answers, events and the metadata, all dropped


def test_a_stranger_publishing_on_the_loop_is_refused_before_the_start(runner, tmp_path):
    import rclpy
    from sensor_msgs.msg import JointState

    context = rclpy.Context()  # a participant of its own, as another process's would be
    rclpy.init(context=context)
    node = rclpy.create_node("stranger", context=context)
    node.create_publisher(JointState, contract.ACTUATOR_FORCE_STAMPED, contract.loop_qos())
    try:
        with pytest.raises(RunError, match="is in use: /stranger on /actuator/force_stamped"):
            runner.run(Scenario(profile="step", controller="pid", duration=0.5), str(tmp_path / "no.mcap"))
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert not (tmp_path / "no.logs").exists()  # refused before any node started


def test_a_second_run_on_the_domain_refuses_to_start_with_one_line(module_domain, tmp_path):
    # The first run's nodes in one container process (--engine composed): it holds the domain as any run does.
    first = subprocess.Popen(["quartercar", "simulate", "--duration", "600", "--engine", "composed", "--output",
                              str(tmp_path / "1.mcap")], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             cwd=tmp_path)
    try:
        plant_log = tmp_path / "1.logs" / "container.log"  # the plant's lines among the others
        deadline = time.monotonic() + 90
        while not (plant_log.exists() and "steps of" in plant_log.read_text()):  # the first one is stepping
            assert first.poll() is None and time.monotonic() < deadline, "the first run never started"
            time.sleep(0.2)
        second = subprocess.run(["quartercar", "simulate", "--duration", "1", "--output", str(tmp_path / "2.mcap")],
                                capture_output=True, text=True, timeout=120, cwd=tmp_path)
        assert second.returncode == 2
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and f"ROS domain {module_domain} is taken by another quartercar run" in lines[0]
        assert not (tmp_path / "2.logs").exists()
        assert first.poll() is None  # the first run goes on, undisturbed
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(60)


def _set_parameter(executor, observer, node: str, name: str, value):
    """Set `name` of `node` as `ros2 param set` does (its SetParameters service): the node's result."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(observer, node)
    assert client.wait_for_services(timeout_sec=30), node
    future = client.set_parameters([Parameter(name, value=value)])
    executor.spin_until_future_complete(future, timeout_sec=30)
    return future.result().results[0]


def _get_parameter(executor, observer, node: str, name: str):
    from rclpy.parameter import parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(observer, node)
    assert client.wait_for_services(timeout_sec=30), node
    future = client.get_parameters([name])
    executor.spin_until_future_complete(future, timeout_sec=30)
    return parameter_value_to_python(future.result().values[0])


def test_the_roads_shape_and_the_recorders_output_are_read_only(module_domain, tmp_path):
    nodes = [subprocess.Popen([node_executable("road_profile", "road_node")], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL),
             subprocess.Popen([node_executable("quartercar_recording", "recorder_node"), "--ros-args", "-p",
                               f"output:={tmp_path / 'r.mcap'}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    import rclpy

    context = rclpy.Context()  # waits for the two nodes and asks them here: no `ros2` process per look
    rclpy.init(context=context)
    observer = rclpy.create_node("read_only_observer", context=context)
    executor = rclpy.executors.SingleThreadedExecutor(context=context)
    executor.add_node(observer)
    try:
        deadline = time.monotonic() + 60
        while not {"recorder", "road"} <= set(listed := observer.get_node_names()):
            assert time.monotonic() < deadline and all(p.poll() is None for p in nodes), listed
            time.sleep(0.1)
        for node, name, value in (("/road", "profile", "sine"), ("/road", "amplitude", 0.1),
                                  ("/road", "start_time", 0.0), ("/recorder", "output", str(tmp_path / "x.mcap"))):
            said = _set_parameter(executor, observer, node, name, value)
            assert (said.successful, said.reason) == (False, f"Trying to set a read-only parameter: {name}."), \
                (node, name, said)
        assert _get_parameter(executor, observer, "/road", "profile") == "step"
    finally:
        executor.shutdown()
        observer.destroy_node()
        rclpy.shutdown(context=context)
        for process in nodes:
            process.send_signal(signal.SIGINT)
        for process in nodes:
            process.wait(30)


def test_a_live_gain_change_is_recorded_with_its_time(runner, tmp_path):
    from quartercar_recording.reader import read_recording

    output, clock_ns = tuned_run(runner, tmp_path, Scenario(profile="step", controller="pid", duration=1.0),
                                 "pid_controller", "kp", 2500.0)
    rec = read_recording(output)
    changes = [json.loads(line) for line in rec.topics["/recorder/parameter_changes"]["data"]]
    kp = [c for c in changes if c["name"] == "kp"]
    assert len(kp) == 1 and kp[0]["node"] == "/pid_controller" and kp[0]["value"] == 2500.0
    # Stamped on the controller's clock (sim time: the last /clock it took, a step or two behind the one the tuner
    # had seen when it asked), before the run's end.
    assert clock_ns * 1e-9 - 0.01 <= kp[0]["stamp_s"] < 1.0
    assert kp[0]["stamp_s"] >= 0.29


def test_a_stranger_on_the_plain_force_topic_of_a_manual_loop_is_dropped(module_domain, tmp_path):
    """A loop started by hand with a user's plain Float64 controller (always 0 N); a stranger that joins at 0.1 s
    answers every state with 10 kN on the same topic."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from quartercar_recording.reader import read_recording

    output = tmp_path / "plain.mcap"
    nodes = [subprocess.Popen([node_executable("road_profile", "road_node"), "--ros-args", "-p", "use_sim_time:=true"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL),
             subprocess.Popen([node_executable("quartercar_recording", "recorder_node"), "--ros-args",
                               "-p", f"output:={output}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    contexts, executors = [], []
    for _ in range(2):  # the controller and the stranger, each a participant of its own
        contexts.append(rclpy.Context())
        rclpy.init(context=contexts[-1])
        executors.append(SingleThreadedExecutor(context=contexts[-1]))
    controller = rclpy.create_node("plain_controller", context=contexts[0])
    answer = controller.create_publisher(Float64, contract.ACTUATOR_FORCE, contract.loop_qos())
    controller.create_subscription(JointState, contract.PLANT_JOINT_STATES, lambda m: answer.publish(Float64(data=0.0)),
                                   contract.loop_qos())
    stranger = rclpy.create_node("stranger", context=contexts[1])
    forged = {}

    def on_state(msg):
        if contract.stamp_to_ns(msg.header.stamp) >= 100_000_000:
            if "pub" not in forged:
                forged["pub"] = stranger.create_publisher(Float64, contract.ACTUATOR_FORCE, contract.loop_qos())
            forged["pub"].publish(Float64(data=10_000.0))
    stranger.create_subscription(JointState, contract.PLANT_JOINT_STATES, on_state, contract.loop_qos())
    executors[0].add_node(controller)
    executors[1].add_node(stranger)
    plant = subprocess.Popen([node_executable("quartercar_plant", "plant_node"), "--ros-args", "-p", "duration:=0.5",
                              "-p", "min_state_subscribers:=3", "-p", "answer_timeout:=10.0"],
                             stdout=open(tmp_path / "plant.log", "w"), stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 90
        while plant.poll() is None and time.monotonic() < deadline:
            for executor in executors:
                executor.spin_once(timeout_sec=0.001)
        assert plant.returncode == 0
        time.sleep(1.0)
    finally:
        for process in nodes:
            process.send_signal(signal.SIGINT)
        for process in nodes:
            process.wait(15)
        for executor, context in zip(executors, contexts):
            executor.shutdown()
            rclpy.shutdown(context=context)
    assert "pub" in forged, "the stranger never answered"
    rec = read_recording(str(output))
    effort = rec.topics[contract.PLANT_JOINT_STATES]["effort"][:, 0]
    assert effort.size == 500 and np.all(effort == 0.0)
    finished = next(json.loads(s) for s in rec.topics[contract.PLANT_EVENTS]["data"] if '"finished"' in s)
    assert finished["foreign_messages"] > 0
