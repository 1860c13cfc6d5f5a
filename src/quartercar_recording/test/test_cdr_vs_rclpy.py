"""The fast reader's CDR decoding equals rclpy's deserialization of real messages."""
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from quartercar_recording import synthetic
from quartercar_recording.reader import read_recording
from quartercar_recording.writer import Ros2McapWriter

floats = st.floats(allow_nan=False, allow_infinity=True, width=64)
names = st.lists(st.text(max_size=6), max_size=3)
joint_states = st.builds(
    lambda sec, nsec, n, p, v, e, frame: (sec, nsec, n, p, v, e, frame),
    st.integers(-2**31, 2**31 - 1), st.integers(0, 999_999_999), names,
    st.lists(floats, max_size=3), st.lists(floats, max_size=3), st.lists(floats, max_size=3),
    st.text(max_size=5))


def _js(sec, nsec, n, p, v, e, frame):
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = sec, nsec
    m.header.frame_id = frame
    m.name, m.position, m.velocity, m.effort = n, p, v, e
    return m


def _padded(values, k):
    return list(values) + [math.nan] * (k - len(values))


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(joint_states, min_size=1, max_size=40), st.integers(0, 2))
def test_joint_states_match_rclpy(tmp_path, specs, repeat_first):
    # Repeat the first message so that the vectorized path is used too.
    specs = [specs[0]] * (repeat_first * 20) + specs
    blobs = [serialize_message(_js(*s)) for s in specs]
    path = str(tmp_path / "js.mcap")
    with Ros2McapWriter(path, chunk_size_bytes=2048) as w:
        ch = w.add_topic("/plant/joint_states", "sensor_msgs/msg/JointState")
        for i, b in enumerate(blobs):
            w.write(ch, i, i, b)
    cols = read_recording(path).topics["/plant/joint_states"]
    refs = [deserialize_message(b, JointState) for b in blobs]
    assert cols["name"] == list(refs[0].name)
    for field in ("position", "velocity", "effort"):
        k = max(len(getattr(r, field)) for r in refs)
        expected = np.array([_padded(getattr(r, field), k) for r in refs]).reshape(len(refs), k)
        np.testing.assert_array_equal(cols[field], expected)
    stamps = np.array([r.header.stamp.sec for r in refs], float) + np.array(
        [r.header.stamp.nanosec for r in refs], float) * 1e-9
    np.testing.assert_array_equal(cols["stamp_s"], stamps)


def test_imu_and_clock_match_rclpy(tmp_path):
    path = str(tmp_path / "imu.mcap")
    refs = []
    with Ros2McapWriter(path) as w:
        ci = w.add_topic("/plant/imu", "sensor_msgs/msg/Imu")
        cc = w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        for k in range(300):
            m = Imu()
            m.header.frame_id = "body" if k % 100 else "wheel_link"
            m.orientation.x, m.orientation.w = 0.1 * k, 1.0 - k
            m.angular_velocity.y = -k / 7
            m.linear_acceleration.x, m.linear_acceleration.z = k / 3, 9.81
            m.orientation_covariance[4] = 1.0
            refs.append(m)
            w.write(ci, k, k, serialize_message(m))
            c = Clock()
            c.clock.sec, c.clock.nanosec = k, 999_999_999 - k
            w.write(cc, k, k, serialize_message(c))
    rec = read_recording(path)
    imu = rec.topics["/plant/imu"]
    np.testing.assert_array_equal(
        imu["orientation"], [[m.orientation.x, m.orientation.y, m.orientation.z,
                              m.orientation.w] for m in refs])
    np.testing.assert_array_equal(imu["angular_velocity"][:, 1], [-k / 7 for k in range(300)])
    np.testing.assert_array_equal(imu["linear_acceleration"][:, 0], [k / 3 for k in range(300)])
    # Two frame_id layouts ('wheel_link' first, then 'body'): both stay vectorized.
    assert rec.decode_stats["/plant/imu"] == {"fast": 300, "slow": 0, "skipped": 0}
    np.testing.assert_array_equal(rec.topics["/clock"]["clock_s"], [
        k + (999_999_999 - k) * 1e-9 for k in range(300)])


def test_synthetic_encoder_matches_rclpy():
    blob = synthetic.encode_joint_state(1_500_000_000, ("body", "wheel"), (1.0, 2.0),
                                        (3.0, 4.0), (5.0, -5.0))
    m = deserialize_message(blob, JointState)
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (1, 500_000_000)
    assert list(m.name) == ["body", "wheel"] and list(m.effort) == [5.0, -5.0]
    imu = deserialize_message(synthetic.encode_imu(0, (0, 0, 0, 1), (1, 2, 3), (4, 5, 6), "b"), Imu)
    assert imu.header.frame_id == "b" and imu.linear_acceleration.z == 6.0
    assert len(blob) == len(serialize_message(m))
