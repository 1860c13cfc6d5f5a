"""`quartercar play`, driven as a user would.

The command runs as a subprocess from PATH (source /tmp/env.sh first); an
rclpy node in this test process, in its own context, subscribes. All
processes use one ROS_DOMAIN_ID chosen for this module, with discovery
limited to localhost, and are stopped in finally blocks.

The player is started with --wait-for-subscribers 1 so that it publishes only
once this process's subscriber is matched: DDS discovery here takes from 0.2
to ~3.5 s, and without the wait the first messages would race it.
"""
from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import time

import pytest

pytestmark = pytest.mark.skipif(shutil.which("quartercar") is None,
                                reason="quartercar not on PATH: source /tmp/env.sh")

DOMAIN_ID = os.getpid() % 90 + 5
ENV = {**os.environ, "ROS_DOMAIN_ID": str(DOMAIN_ID), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
       "PYTHONUNBUFFERED": "1"}
STEPS = 1000  # 1 s at 1 kHz
QUARTERCAR_PLAY = ("quartercar", "play")


def _clean(stderr: str) -> str:
    """stderr without Fast DDS's shared-memory transport warnings (environment noise)."""
    return "\n".join(line for line in stderr.splitlines() if "RTPS_TRANSPORT_SHM" not in line)


def run(*argv: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    result = subprocess.run(list(argv), env=ENV, capture_output=True, text=True, timeout=timeout)
    result.stderr = _clean(result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    return result


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    from quartercar_recording import synthetic
    path = str(tmp_path_factory.mktemp("bag") / "run.mcap")
    synthetic.write_synthetic_recording(path, STEPS)
    return path


class Ros:
    """An rclpy node in its own context on this module's domain."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, domain_id=DOMAIN_ID)
        self.node = rclpy.create_node(f"_test_bag_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def subscribe(self, msg_type, topic: str, qos=None) -> list:
        from quartercar_common import contract
        received: list = []
        self.node.create_subscription(msg_type, topic, lambda m: received.append((time.monotonic(), m)),
                                      qos or contract.loop_qos())
        return received

    def spin_until(self, done, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while not done() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)
        return done()

    def close(self) -> None:
        import rclpy
        self.executor.shutdown(timeout_sec=0.5)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros():
    handle = Ros()
    try:
        yield handle
    finally:
        handle.close()


def start(*argv: str) -> subprocess.Popen:
    return subprocess.Popen(list(argv), env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def finish(process: subprocess.Popen, ros: Ros, timeout: float = 20.0) -> tuple[int, str, str]:
    """Spin while *process* runs (it publishes to us), then collect its output."""
    try:
        ros.spin_until(lambda: process.poll() is not None, timeout)
        ros.spin_until(lambda: False, 0.3)  # the last samples in flight
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=5)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    err = _clean(err)
    assert "Traceback" not in err, err
    return process.returncode, out, err



def test_quartercar_play_publishes_the_recorded_messages_at_rate(recording, ros):
    from sensor_msgs.msg import Imu, JointState

    from quartercar_common import contract
    states = ros.subscribe(JointState, "/plant/joint_states")
    imu = ros.subscribe(Imu, "/plant/imu")
    process = start(*QUARTERCAR_PLAY, recording, "--rate", "5", "--topics", "/plant/joint_states",
                    "--wait-for-subscribers", "1")
    code, out, err = finish(process, ros)
    assert code == 0, err
    assert len(states) == STEPS and imu == []
    assert [contract.stamp_to_ns(m.header.stamp) for _, m in states] == \
        [k * 1_000_000 for k in range(STEPS)]
    assert list(states[10][1].name) == ["body", "wheel"]
    summary = [line for line in out.splitlines() if line.startswith("player:")]
    assert len(summary) == 1 and f"published {STEPS} messages" in summary[0]
    assert f"/plant/joint_states={STEPS}" in summary[0]
    # 0.999 s of log time at rate 5 take ~0.2 s; loosely, as timing is no test here
    wall = float(re.search(r"in ([0-9.]+) s", summary[0]).group(1))
    assert 0.19 <= wall < 1.5, summary[0]     # never early: the schedule is a lower bound
    assert states[-1][0] - states[0][0] < 2.0


def test_bad_play_input_is_one_line_and_exit_2(recording, tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(os.urandom(512))
    for argv in ([str(tmp_path / "missing.mcap")], [str(junk)],
                 [recording, "--remap", "/plant/imu"], [recording, "--rate", "0"]):
        result = run(*QUARTERCAR_PLAY, *argv)
        assert result.returncode == 2, (argv, result)
        lines = [line for line in result.stderr.splitlines() if line.strip()]
        assert lines and ("error" in lines[-1]), (argv, result.stderr)
        if "--rate" not in argv:      # argparse prints its usage too
            assert len(lines) == 1, (argv, result.stderr)


