import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from quartercar_recording.writer import Ros2McapWriter, qos_profiles_yaml


def _joint_state(k):
    m = JointState()
    m.header.stamp.sec = k // 1000
    m.header.stamp.nanosec = (k % 1000) * 1_000_000
    m.name = ["body", "wheel"]
    m.position = [0.01 * k, -0.02 * k]
    m.velocity = [1.0 + k, 2.0 - k]
    m.effort = [3.5 * k, -3.5 * k]
    return m


def _write(path, n=50):
    qos = qos_profiles_yaml("reliable", "volatile", "keep_last", 1000)
    with Ros2McapWriter(path) as w:
        w.add_metadata("run", {"seed": "42"})
        js = w.add_topic("/plant/joint_states", "sensor_msgs/msg/JointState", qos)
        f = w.add_topic("/actuator/force", "std_msgs/msg/Float64", qos)
        imu = w.add_topic("/plant/imu", "sensor_msgs/msg/Imu", qos)
        for k in range(n):
            t = 1_000_000 * k
            w.write(js, t, t, serialize_message(_joint_state(k)))
            w.write(f, t, t + 1, serialize_message(Float64(data=0.5 * k)))
            m = Imu()
            m.linear_acceleration.z = 9.81 + k
            m.orientation.w = 1.0
            w.write(imu, t, t, serialize_message(m))
    return n


def test_written_file_decodes_identically_with_mcap_ros2_and_rclpy(tmp_path):
    path = str(tmp_path / "a.mcap")
    n = _write(path)
    seen = {"/plant/joint_states": 0, "/actuator/force": 0, "/plant/imu": 0}
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            k = seen[channel.topic]
            seen[channel.topic] += 1
            if channel.topic == "/plant/joint_states":
                ref = deserialize_message(message.data, JointState)
                assert list(decoded.name) == list(ref.name) == ["body", "wheel"]
                assert list(decoded.position) == list(ref.position) == [0.01 * k, -0.02 * k]
                assert list(decoded.effort) == list(ref.effort)
                assert decoded.header.stamp.nanosec == ref.header.stamp.nanosec
            elif channel.topic == "/actuator/force":
                assert decoded.data == deserialize_message(message.data, Float64).data == 0.5 * k
                assert message.publish_time == message.log_time + 1
            else:
                assert decoded.linear_acceleration.z == 9.81 + k
    assert seen == {t: n for t in seen}


def test_file_is_rosbag2_shaped(tmp_path):
    path = str(tmp_path / "b.mcap")
    n = _write(path)
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary.statistics.message_count == 3 * n
        assert sorted(summary.statistics.channel_message_counts.values()) == [n, n, n]
        assert summary.statistics.chunk_count >= 1
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg"
        assert {s.name for s in summary.schemas.values()} == {
            "sensor_msgs/msg/JointState", "std_msgs/msg/Float64", "sensor_msgs/msg/Imu"}
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert qos[0]["reliability"] == "reliable" and qos[0]["depth"] == 1000
            assert qos[0]["history"] == "keep_last" and qos[0]["durability"] == "volatile"
            assert qos[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}
    assert metadata["run"] == {"seed": "42"}
    bag = yaml.safe_load(metadata["rosbag2"]["serialized_metadata"])
    assert bag["version"] == 9 and bag["storage_identifier"] == "mcap"
    assert bag["message_count"] == 3 * n
    assert bag["duration"]["nanoseconds"] == (n - 1) * 1_000_000
    topics = {t["topic_metadata"]["name"]: t for t in bag["topics_with_message_count"]}
    assert topics["/plant/imu"]["message_count"] == n
    assert topics["/plant/imu"]["topic_metadata"]["type"] == "sensor_msgs/msg/Imu"
    assert topics["/plant/imu"]["topic_metadata"]["offered_qos_profiles"][0]["depth"] == 1000
    assert bag["relative_file_paths"] == ["b.mcap"]


def test_chunks_close_by_log_time(tmp_path):
    path = str(tmp_path / "c.mcap")
    with Ros2McapWriter(path, max_chunk_duration_ns=100_000_000) as w:
        ch = w.add_topic("/actuator/force", "std_msgs/msg/Float64")
        for k in range(1000):   # 1 s at 1 kHz, tiny messages: size bound never hit
            w.write(ch, k * 1_000_000, k * 1_000_000, serialize_message(Float64(data=k)))
    with open(path, "rb") as fh:
        stats = make_reader(fh).get_summary().statistics
    assert stats.chunk_count == 10


def test_qos_yaml_rejects_unknown_policy():
    import pytest
    with pytest.raises(ValueError, match="reliability"):
        qos_profiles_yaml("sometimes")


def test_a_negative_time_is_refused_and_the_file_still_closes(tmp_path):
    import pytest

    from quartercar_recording.writer import WriterError
    path = str(tmp_path / "n.mcap")
    with Ros2McapWriter(path) as w:
        ch = w.add_topic("/actuator/force", "std_msgs/msg/Float64")
        w.write(ch, 1_000_000, 1_000_000, serialize_message(Float64(data=1.0)))
        with pytest.raises(WriterError, match="0..2\\^64-1 ns"):
            w.write(ch, -1_000_000_000, 5, serialize_message(Float64(data=2.0)))
        w.write(ch, 2_000_000, 2_000_000, serialize_message(Float64(data=3.0)))
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        values = [m.data for _, _, _, m in reader.iter_decoded_messages()]
    assert values == [1.0, 3.0]


def test_background_chunks_make_the_same_file_byte_for_byte(tmp_path):
    # Small chunks, so that many are in flight on the worker while messages and a metadata record go on.
    # The same bytes for both files: rclpy leaves CDR padding bytes uninitialised.
    states = [serialize_message(_joint_state(k)) for k in range(3000)]
    forces = [serialize_message(Float64(data=0.5 * k)) for k in range(3000)]

    def write(path, background):
        with Ros2McapWriter(path, chunk_size_bytes=2048, background=background) as w:
            js = w.add_topic("/plant/joint_states", "sensor_msgs/msg/JointState")
            f = w.add_topic("/actuator/force", "std_msgs/msg/Float64")
            for k in range(3000):
                w.write(js, 1_000_000 * k, 1_000_000 * k, states[k])
                w.write(f, 1_000_000 * k, 1_000_000 * k + 1, forces[k])
                if k == 1500:
                    w.add_metadata("midway", {"k": str(k)})
    for where in ("fg", "bg"):  # the same file name: the rosbag2 metadata holds it
        (tmp_path / where).mkdir()
        write(str(tmp_path / where / "run.mcap"), background=where == "bg")
    foreground, background = (tmp_path / "fg" / "run.mcap").read_bytes(), (tmp_path / "bg" / "run.mcap").read_bytes()
    assert len(foreground) > 100 * 2048 // 4  # many chunks
    assert background == foreground
    with open(tmp_path / "bg" / "run.mcap", "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary.statistics.message_count == 6000 and len(summary.chunk_indexes) > 100


def test_a_full_disk_says_no_space_left_on_the_recording(tmp_path):
    from quartercar_recording.writer import DiskFullError
    path = tmp_path / "run.mcap"
    path.symlink_to("/dev/full")   # every write: ENOSPC
    with pytest.raises(DiskFullError, match=f"^no space left on {path}$"):
        Ros2McapWriter(str(path))
