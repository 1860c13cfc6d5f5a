"""quartercar_common.cdr: the packed loop messages are what rclpy (Fast CDR) reads, and our decoder
reads what rclpy writes, padding garbage and trailing slack included."""
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from quartercar_common import cdr
from quartercar_common.loop_subscriptions import _decode_joint_state, joint_state_fields

floats = st.floats(allow_nan=False, width=64)
text = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12)  # UTF-8; no NUL
names = st.lists(text, max_size=4)
stamps = st.integers(0, 2**31 * 1_000_000_000 - 1)


@settings(max_examples=150, deadline=None)
@given(names, st.integers(0, 3), st.integers(0, 3), st.integers(0, 3), stamps, text, st.data())
def test_packed_joint_state_is_read_back_by_rclpy(joint_names, n_position, n_velocity, n_effort, stamp_ns, frame_id,
                                                  data):
    values = [data.draw(st.lists(floats, min_size=n, max_size=n)) for n in (n_position, n_velocity, n_effort)]
    packer = cdr.JointStatePacker(joint_names, n_position, n_velocity, n_effort, frame_id)
    blob = packer.pack(stamp_ns, *values)
    m = deserialize_message(blob, JointState)
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == divmod(stamp_ns, 1_000_000_000)
    assert m.header.frame_id == frame_id and list(m.name) == joint_names
    assert [list(m.position), list(m.velocity), list(m.effort)] == values
    assert blob == cdr.encode_joint_state(stamp_ns, joint_names, *values, frame_id=frame_id)
    assert len(blob) == packer.size


@settings(max_examples=150, deadline=None)
@given(names, st.lists(floats, max_size=3), st.lists(floats, max_size=3), st.lists(floats, max_size=3),
       stamps, text)
def test_reading_what_rclpy_serialized(joint_names, position, velocity, effort, stamp_ns, frame_id):
    m = JointState(name=joint_names, position=position, velocity=velocity, effort=effort)
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    m.header.frame_id = frame_id
    blob = serialize_message(m)
    fields = cdr.read_joint_state(blob)
    as_lists = lambda f: [f.stamp_ns, list(f.name), list(f.position), list(f.velocity), list(f.effort)]
    assert as_lists(fields) == as_lists(joint_state_fields(deserialize_message(blob, JointState)))
    assert as_lists(fields) == [stamp_ns, joint_names, position, velocity, effort]


def test_packed_imu_equals_the_message_rclpy_reads():
    packer = cdr.ImuPacker("body", orientation_covariance=(-1.0,) + (0.0,) * 8)
    m = deserialize_message(packer.pack(12_000_000_345, (0.1, -0.2, 0.0), (0.0, 0.0, 9.80665 - 1.5)), Imu)
    expected = Imu()
    expected.header.frame_id = "body"
    expected.header.stamp.sec, expected.header.stamp.nanosec = 12, 345
    expected.orientation_covariance[0] = -1.0
    expected.angular_velocity.x, expected.angular_velocity.y = 0.1, -0.2
    expected.linear_acceleration.z = 9.80665 - 1.5
    assert m == expected
    assert expected.orientation.w == 1.0  # the packer's default orientation is rclpy's default too
    assert len(serialize_message(expected)) == packer.size


@pytest.mark.parametrize("stamp_ns", [0, 1, 999_999_999, 1_000_000_000, 3_723_000_000_042])
def test_clock_both_ways(stamp_ns):
    c = Clock()
    c.clock.sec, c.clock.nanosec = divmod(stamp_ns, 1_000_000_000)
    assert cdr.pack_clock(stamp_ns) == serialize_message(c)
    assert cdr.read_clock(serialize_message(c)) == stamp_ns
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    assert cdr.read_clock(b"\x00\x00\x00\x00" + struct.pack(">iI", sec, nanosec)) == stamp_ns  # big endian


def test_float64_is_rclpys_bytes():
    from std_msgs.msg import Float64
    assert cdr.pack_float64(-1234.5) == serialize_message(Float64(data=-1234.5))


def big_endian_answer(stamp_ns: int, name: str, effort: float) -> bytes:
    """A JointState [name], effort [effort] in big-endian CDR (a publisher on another architecture)."""
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    text = name.encode() + b"\x00"
    # stamp, frame id '' (length 1: its NUL, then 3 bytes of padding), one name
    body = struct.pack(">iII", sec, nanosec, 1) + b"\x00" * 4 + struct.pack(">II", 1, len(text)) + text
    body += b"\x00" * (-len(body) % 4)
    body += struct.pack(">III", 0, 0, 1)  # position, velocity empty; one effort
    body += b"\x00" * (-len(body) % 8)
    return b"\x00\x00\x00\x00" + body + struct.pack(">d", effort)


def test_other_encodings_are_refused_by_the_fast_path_and_read_by_rclpy():
    blob = big_endian_answer(2_000_000_007, "lqr_controller", -321.0)
    with pytest.raises(ValueError, match="little-endian"):
        cdr.read_joint_state(blob)
    fields = _decode_joint_state(blob)
    assert (fields.stamp_ns, list(fields.name), list(fields.effort)) == (2_000_000_007, ["lqr_controller"], [-321.0])
    assert not fields.position and not fields.velocity


def test_a_short_buffer_is_a_value_error():
    blob = cdr.JointStatePacker(["body", "wheel"], 2, 2, 2).pack(5, (1.0, 2.0), (3.0, 4.0), (5.0, 6.0))
    for cut in (3, 13, 30, len(blob) - 1):
        with pytest.raises(ValueError):
            cdr.read_joint_state(blob[:cut])


def test_packing_a_wrong_length_fails_loudly():
    packer = cdr.JointStatePacker(["road"], 1, 1)
    with pytest.raises(struct.error):
        packer.pack(0, (0.1, 0.2), (0.0,))
