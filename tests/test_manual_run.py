"""The four nodes started by hand as the README's "ROS usage" shows: the recorder ends with the plant's run."""
import json
import os
import signal
import subprocess

import pytest
from mcap.reader import make_reader

from quartercar_recording.reader import read_recording

STEPS = 500


def ros2_run(package: str, executable: str, *parameters: str, log) -> subprocess.Popen:
    args = [a for p in parameters for a in ("-p", p)]
    return subprocess.Popen(["ros2", "run", package, executable, "--ros-args", *args], env=dict(os.environ),
                            stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT)


def test_the_recorder_closes_its_file_and_exits_when_the_plants_run_finishes(tmp_path):
    output = tmp_path / "manual.mcap"
    log = open(tmp_path / "nodes.log", "w")
    nodes = {"road": ros2_run("road_profile", "road_node", "use_sim_time:=true", "profile:=sine", log=log),
             "controller": ros2_run("quartercar_controller", "controller_node", "use_sim_time:=true",
                                    "controller:=pid", log=log),
             "recorder": ros2_run("quartercar_recording", "recorder_node", "use_sim_time:=true",
                                  f"output:={output}", log=log),
             "plant": ros2_run("quartercar_plant", "plant_node", f"duration:={STEPS / 1000}",
                               "min_state_subscribers:=2", log=log)}
    try:
        assert nodes["plant"].wait(90) == 0
        try:
            recorder_code = nodes["recorder"].wait(15)
        except subprocess.TimeoutExpired:
            pytest.fail("the recorder still runs 15 s after the plant's run finished")
        assert recorder_code == 0
    finally:
        for process in nodes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
        for process in nodes.values():
            try:
                process.wait(15)
            except subprocess.TimeoutExpired:
                process.kill()
        log.close()
    with open(output, "rb") as stream:  # closed: its summary written, with the count of each channel
        summary = make_reader(stream).get_summary()
    counts = {summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()}
    assert counts["/plant/joint_states"] == STEPS
    recording = read_recording(str(output))
    assert len(recording.topics["/plant/joint_states"]["position"]) == STEPS
    assert len(recording.topics["/plant/road"]["position"]) == STEPS
    events = [json.loads(text)["event"] for text in recording.topics["/plant/events"]["data"]]
    assert events[0] == "started" and events[-1] == "finished"
    assert "the plant's run finished (500 steps): closing" in (tmp_path / "nodes.log").read_text()
