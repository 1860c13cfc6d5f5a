import os

import lz4.frame
import numpy as np
import pytest
import zstandard
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from reference_reader import read_recording_slow
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String

from quartercar_recording import synthetic
from quartercar_recording.reader import RecordingError, read_recording
from quartercar_recording.writer import Ros2McapWriter


def assert_same(fast, slow):
    assert fast.message_counts == slow.message_counts
    assert fast.types == slow.types
    for topic, cols in slow.topics.items():
        assert set(fast.topics[topic]) == set(cols), topic
        for name, ref in cols.items():
            got = fast.topics[topic][name]
            if isinstance(ref, list):
                assert got == ref, (topic, name)
            else:
                assert got.shape == ref.shape, (topic, name)
                np.testing.assert_allclose(got, ref, rtol=1e-15, atol=0, equal_nan=True)


@pytest.fixture(scope="module")
def synthetic_file(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("syn") / "syn.mcap")
    synthetic.write_synthetic_recording(path, 3000, chunk_size_bytes=64 * 1024,
                                        metadata={"run": {"scenario": "bump"}})
    return path


def test_fast_reader_equals_slow_reader(synthetic_file):
    fast = read_recording(synthetic_file)
    slow = read_recording_slow(synthetic_file)
    assert fast.complete and fast.warnings == []
    assert fast.message_counts == {t: 3000 for t in synthetic.SYNTHETIC_TOPICS}
    assert_same(fast, slow)
    assert all(st == {"fast": 3000, "slow": 0, "skipped": 0}
               for st in fast.decode_stats.values()), fast.decode_stats
    assert fast.metadata["run"] == {"scenario": "bump"}
    assert "rosbag2" in fast.metadata


def test_fast_reader_values(synthetic_file):
    rec = read_recording(synthetic_file)
    js = rec.topics["/plant/joint_states"]
    k = 1234
    s = synthetic.synthetic_state(k, 0.001)
    assert js["name"] == ["body", "wheel"]
    assert js["position"][k].tolist() == [s["x1"], s["x2"]]
    assert js["effort"][k].tolist() == [s["F"], -s["F"]]
    assert js["stamp_s"][k] == pytest.approx(1.234, abs=1e-12)
    assert js["log_time_ns"][k] == 1_234_000_000
    assert rec.topics["/clock"]["clock_s"][k] == pytest.approx(1.234, abs=1e-12)
    imu = rec.topics["/plant/imu"]
    assert imu["orientation"][k].tolist() == [0.0, 0.0, 0.0, 1.0]
    assert imu["linear_acceleration"][k, 2] == s["a1"]
    assert rec.topics["/road/displacement"]["data"][k] == s["x3"]
    assert rec.types["/plant/imu"] == "sensor_msgs/msg/Imu"


def test_topic_filter(synthetic_file):
    rec = read_recording(synthetic_file, topics=["/actuator/force"])
    assert list(rec.topics) == ["/actuator/force"]
    assert rec.topics["/actuator/force"]["data"].shape == (3000,)


def test_variable_size_messages_fall_back_correctly(tmp_path):
    path = str(tmp_path / "var.mcap")
    with Ros2McapWriter(path, chunk_size_bytes=4096) as w:
        js = w.add_topic("/plant/joint_states", "sensor_msgs/msg/JointState")
        ev = w.add_topic("/plant/events", "std_msgs/msg/String")
        f = w.add_topic("/actuator/force", "std_msgs/msg/Float64")
        for k in range(400):
            m = JointState()
            m.header.stamp.sec, m.header.stamp.nanosec = k, 7 * k
            # Same size, different names / layouts, and a 3-joint message now and then.
            m.name = ["body", "wheel"] if k % 7 else ["bodx", "wheel"]
            m.position = [k * 0.5, -k * 0.25] + ([9.0] if k % 50 == 3 else [])
            m.velocity = [1.0, 2.0] if k % 11 else [1.0]
            m.effort = [3.0, 4.0] if k % 11 else [3.0, 4.0, 5.0]
            w.write(js, k, k, serialize_message(m))
            w.write(ev, k, k, serialize_message(String(data=f"event {k // 100}")))
            w.write(f, k, k, serialize_message(Float64(data=k / 3)))
    fast = read_recording(path)
    slow = read_recording_slow(path)
    assert_same(fast, slow)
    pos = fast.topics["/plant/joint_states"]["position"]
    assert pos.shape == (400, 3)
    assert pos[3].tolist() == [1.5, -0.75, 9.0]
    assert pos[4, 0] == 2.0 and np.isnan(pos[4, 2])
    assert fast.topics["/plant/events"]["data"][250] == "event 2"
    # The odd messages really went through the per-message fallback.
    stats = fast.decode_stats["/plant/joint_states"]
    assert stats["slow"] > 0 and stats["fast"] > 300 and stats["skipped"] == 0
    assert stats["slow"] + stats["fast"] == 400


@pytest.mark.parametrize("bad", [50, 0])   # in a batch of the vectorized path; the first (message by message)
def test_a_message_that_does_not_decode_is_dropped_from_every_column(tmp_path, bad):
    """Its log and publish times too: every column of a topic holds one entry per message read."""
    path = str(tmp_path / "cut_message.mcap")
    with Ros2McapWriter(path, chunk_size_bytes=1 << 20) as w:
        force = w.add_topic("/actuator/force", "std_msgs/msg/Float64")
        for k in range(100):
            data = serialize_message(Float64(data=float(k)))
            w.write(force, k, 2 * k, data[:6] if k == bad else data)   # cut short: no room for the float64
    rec = read_recording(path)
    cols = rec.topics["/actuator/force"]
    kept = [k for k in range(100) if k != bad]
    assert rec.message_counts["/actuator/force"] == 99
    assert cols["data"].tolist() == [float(k) for k in kept]
    assert cols["log_time_ns"].tolist() == kept
    assert cols["publish_time_ns"].tolist() == [2 * k for k in kept]
    assert rec.warnings == ["/actuator/force: skipped 1 malformed messages"]


def test_unfinished_file_reads_closed_chunks(tmp_path):
    path = str(tmp_path / "open.mcap")
    w = synthetic.write_synthetic_recording(path, 2500, chunk_size_bytes=64 * 1024, close=False)
    # Simulates SIGKILL: the writer is never closed, the open chunk is lost.
    rec = read_recording(path)
    assert rec.complete is False
    assert any("incomplete" in x for x in rec.warnings)
    n = rec.message_counts["/plant/imu"]
    assert 0 < n < 2500
    assert 2500 - n <= 1000   # at most 1 s of 1 kHz data lost
    full_prefix = rec.topics["/plant/joint_states"]["position"]
    s = synthetic.synthetic_state(n - 1, 0.001)
    assert full_prefix[n - 1].tolist() == [s["x1"], s["x2"]]
    del w


def test_truncated_mid_chunk(tmp_path, synthetic_file):
    data = open(synthetic_file, "rb").read()
    cut = str(tmp_path / "cut.mcap")
    with open(cut, "wb") as f:
        f.write(data[:len(data) // 2])
    rec = read_recording(cut)
    assert rec.complete is False
    full = read_recording(synthetic_file)
    n = rec.message_counts["/plant/joint_states"]
    assert 0 < n < 3000
    np.testing.assert_array_equal(rec.topics["/plant/joint_states"]["position"],
                                  full.topics["/plant/joint_states"]["position"][:n])


def test_empty_and_garbage_files_raise_clear_errors(tmp_path):
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(RecordingError, match="empty file"):
        read_recording(str(empty))
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(os.urandom(4096))
    with pytest.raises(RecordingError, match="not an MCAP file"):
        read_recording(str(garbage))
    with pytest.raises(RecordingError, match="cannot open"):
        read_recording(str(tmp_path / "missing.mcap"))
    header_only = tmp_path / "header.mcap"
    header_only.write_bytes(b"\x89MCAP0\r\n")
    with pytest.raises(RecordingError, match="no readable data"):
        read_recording(str(header_only))


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=2000), st.booleans())
def test_random_bytes_only_raise_recording_error(tmp_path, data, with_magic):
    path = tmp_path / "random.mcap"
    path.write_bytes((b"\x89MCAP0\r\n" if with_magic else b"") + data)
    try:
        read_recording(str(path))
    except RecordingError:
        pass


_SMALL = {}


def _small_file():
    if "data" not in _SMALL:
        import tempfile
        d = tempfile.mkdtemp()
        p = os.path.join(d, "small.mcap")
        synthetic.write_synthetic_recording(p, 300, chunk_size_bytes=8 * 1024)
        _SMALL["data"] = open(p, "rb").read()
    return _SMALL["data"]


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(min_value=0), st.integers(0, 255)), max_size=20),
       st.integers(min_value=0))
def test_corrupted_valid_file_never_crashes(tmp_path, flips, cut):
    data = bytearray(_small_file())
    for pos, value in flips:
        data[pos % len(data)] = value
    data = data[:max(8, cut % (len(data) + 1))]
    path = tmp_path / "corrupt.mcap"
    path.write_bytes(bytes(data))
    try:
        rec = read_recording(str(path))
    except RecordingError:
        return
    for cols in rec.topics.values():
        assert len(cols["log_time_ns"]) == len(cols["publish_time_ns"])


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_compressions_and_mid_chunk_channel(tmp_path, compression):
    path = str(tmp_path / f"{compression}.mcap")
    with Ros2McapWriter(path, compression=compression, chunk_size_bytes=16 * 1024) as w:
        a = w.add_topic("/actuator/force", "std_msgs/msg/Float64")
        for k in range(500):
            w.write(a, k, k, serialize_message(Float64(data=float(k))))
            if k == 250:   # a channel registered in the middle of an open chunk
                b = w.add_topic("/road/displacement", "std_msgs/msg/Float64")
            if k >= 250:
                w.write(b, k, k, serialize_message(Float64(data=-float(k))))
    fast = read_recording(path)
    assert fast.warnings == [] or all("index" in x for x in fast.warnings)
    assert_same(fast, read_recording_slow(path))
    expected = [-float(k) for k in range(250, 500)]
    assert fast.topics["/road/displacement"]["data"].tolist() == expected


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_a_chunk_never_decompresses_past_the_size_it_declares(compression):
    from quartercar_recording.mcap_file import MAX_CHUNK_BYTES, MalformedData, decompress

    records = bytes(range(256)) * 4096  # 1 MiB
    packed = zstandard.compress(records) if compression == "zstd" else lz4.frame.compress(records)
    assert decompress(compression, packed, len(records)) == records
    with pytest.raises(MalformedData, match="decompress"):
        decompress(compression, packed, 1000)  # a bomb: the frame holds far more than the chunk says
    with pytest.raises(MalformedData, match="more than the reader's cap"):
        decompress(compression, packed, MAX_CHUNK_BYTES + 1)
