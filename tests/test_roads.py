"""The iso8608 and file roads through the real nodes: the CLI's --set reaches the road node, the recorded
road is the offline generator's, and a bad road file is one line naming file and line."""
import json
import subprocess

import numpy as np
import pytest

from quartercar_analysis.recording_metrics import load_run
from quartercar_recording.reader import read_recording
from road_profile.roads import make_road, road_height


def test_simulate_iso8608_records_the_offline_generators_road(tmp_path):
    output = tmp_path / "iso.mcap"
    # inprocess: the loop's nodes over DDS in the command's process (the road node is the same node)
    result = subprocess.run(["quartercar", "simulate", "--profile", "iso8608", "--set", "road_class=C",
                             "--set", "seed=3", "--controller", "passive", "--duration", "1", "--engine", "inprocess",
                             "--output", str(output), "--json"], capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr
    live = json.loads(result.stdout)
    assert live["steps"] == 1000
    expected = make_road("iso8608", road_class="C", seed=3)
    run = load_run(str(output))
    assert run.road.parameters == expected.parameters            # provenance: class and seed were recorded
    road = read_recording(str(output)).topics["/plant/road"]
    recorded = road["position"][:, 0]
    offline = road_height(expected, road["stamp_s"])
    assert np.max(np.abs(recorded)) > 0.005                      # a real road, not zeros
    np.testing.assert_allclose(recorded, offline, rtol=0, atol=1e-12)
    assert live["weighted_rms_body_accel_mps2"] > 0 and live["vdv_body_accel_mps1_75"] > 0
    assert live["comfort_reaction"]


def test_road_node_with_a_malformed_file_exits_2_naming_file_and_line(tmp_path):
    bad = tmp_path / "road.csv"
    bad.write_text("time,height\n0.0,0.0\n0.5,0.01\n0.4,0.02\n")
    result = subprocess.run(["ros2", "run", "road_profile", "road_node", "--ros-args", "-p", "profile:=file",
                             "-p", f"road_file:={bad}"], capture_output=True, text=True, timeout=30)
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if "error" in line]
    assert errors == [f"road_node: error: {bad}:4: the first column must increase (0.5 then 0.4)"]
    assert "Traceback" not in result.stderr + result.stdout


@pytest.mark.parametrize("profile,sets,message", [
    ("iso8608", ["--set", "road_class=Z"], "road: road_class must be one of A, B, C, D, E, F, G, H, got 'Z'"),
    ("file", ["--set", "road_file=/no/such/road.csv"], "road: /no/such/road.csv: cannot read road file"),
])
def test_simulate_with_a_bad_road_is_one_line_before_any_node_starts(profile, sets, message, capsys):
    from quartercar_cli.main import main  # in this process: the CLI refuses before anything starts

    assert main(["simulate", "--profile", profile, *sets, "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_the_road_answers_a_restarted_plants_first_clock_again():
    import rclpy
    from rclpy.parameter import Parameter

    from road_profile.road_node import RoadNode

    context = rclpy.Context()
    rclpy.init(context=context)
    road = RoadNode(context=context, parameter_overrides=[Parameter("profile", value="sine")])
    answered = []
    road.publish = answered.append
    try:
        for k in (0, 1, 2, 2, 1):  # a run, then a repeated and an old clock: answered once each
            road.answer(k * road.dt_ns)
        first_run = list(answered)
        answered.clear()
        for k in (0, 1):            # a new plant's run starts again at the first clock
            road.answer(k * road.dt_ns)
    finally:
        road.destroy_node()
        rclpy.shutdown(context=context)
    dt = road.dt_ns
    assert first_run == [0, dt, 2 * dt, 3 * dt]
    assert answered == [0, dt, 2 * dt]


def test_a_recording_whose_first_clock_was_repeated_replays_its_road(tmp_path):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from quartercar_recording.writer import Ros2McapWriter
    from road_profile.recorded import load_recorded_road

    path = str(tmp_path / "repeated.mcap")
    with Ros2McapWriter(path) as writer:
        channel = writer.add_topic("/road/sample", "sensor_msgs/msg/JointState")
        for k in (0, 1, 0, 1, 2, 3):  # the first clock answered twice
            sample = JointState(name=["road"], position=[0.01 * k])
            sample.header.stamp.nanosec = k * 1_000_000
            writer.write(channel, k * 1_000_000, k * 1_000_000, serialize_message(sample))
    road = load_recorded_road(path)
    np.testing.assert_allclose(road.height(np.array([0.0, 0.001, 0.0025, 0.003])), [0.0, 0.01, 0.025, 0.03])
