"""quartercar_recording.player without ROS: order, filter, counts, timing, damaged files."""
import os
import subprocess
import sys

import pytest
from hostile_files import OP_CHUNK, top_level_records

from quartercar_recording import synthetic
from quartercar_recording.player import (
    BagError,
    Schedule,
    due_time_ns,
    inspect_bag,
    open_bag,
    parse_remaps,
    resolve_bag_path,
    select_topics,
)
from quartercar_recording.reader import RecordingError, read_recording
from quartercar_recording.writer import Ros2McapWriter

STEPS = 1500


@pytest.fixture(scope="module")
def complete_file(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("player") / "run.mcap")
    synthetic.write_synthetic_recording(path, STEPS, chunk_size_bytes=32 * 1024)
    return path


@pytest.fixture(scope="module")
def unfinished_file(tmp_path_factory):
    path = str(tmp_path_factory.mktemp("player") / "killed.mcap")
    synthetic.write_synthetic_recording(path, STEPS, chunk_size_bytes=32 * 1024, close=False)
    return path


def _overlapping(path, close=True):
    """Two chunks whose log times overlap, written out of order: 100..199 then 50..149 ms."""
    w = Ros2McapWriter(path, chunk_size_bytes=1 << 20, max_chunk_duration_ns=None)
    a = w.add_topic("/a", "std_msgs/msg/Float64")
    b = w.add_topic("/b", "std_msgs/msg/Float64")
    for k in range(100, 200):
        w.write(a, k * 1_000_000, k * 1_000_000, synthetic.encode_float64(float(k)))
    w.flush_chunk()
    for k in range(50, 150):
        w.write(b, k * 1_000_000, k * 1_000_000, synthetic.encode_float64(-float(k)))
    w.flush_chunk()
    if close:
        w.close()
    return path


def test_player_module_does_not_import_rclpy():
    code = ('import sys, quartercar_recording.player; '
            'sys.exit(1 if "rclpy" in sys.modules else 0)')
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_messages_in_log_time_order_with_counts_and_types(complete_file):
    bag = open_bag(complete_file)
    assert bag.complete and bag.warnings == []
    assert bag.message_counts == {t: STEPS for t in synthetic.SYNTHETIC_TOPICS}
    assert bag.types == synthetic.SYNTHETIC_TOPICS
    assert (bag.start_ns, bag.end_ns) == (0, (STEPS - 1) * 1_000_000)
    messages = list(bag.messages())
    assert len(messages) == STEPS * len(synthetic.SYNTHETIC_TOPICS)
    times = [m[2] for m in messages]
    assert times == sorted(times)
    topic, type_name, log_time, data = messages[7]
    assert (topic, type_name, log_time) == ("/plant/joint_states", "sensor_msgs/msg/JointState",
                                            1_000_000)
    assert isinstance(data, bytes) and data[:4] == b"\x00\x01\x00\x00"
    # equal to what the fast reader sees
    rec = read_recording(complete_file)
    assert rec.message_counts == bag.message_counts and rec.types == bag.types


def test_overlapping_chunks_are_merged_by_log_time(tmp_path):
    for close in (True, False):
        bag = open_bag(_overlapping(str(tmp_path / f"overlap_{close}.mcap"), close=close))
        assert bag.complete is close
        messages = list(bag.messages())
        times = [m[2] for m in messages]
        assert len(messages) == 200 and times == sorted(times)
        assert messages[0][0] == "/b" and messages[-1][0] == "/a"
        # payloads are the recorded bytes, unchanged
        assert messages[-1][3] == synthetic.encode_float64(199.0)


def test_topic_filter(complete_file):
    bag = open_bag(complete_file)
    got = list(bag.messages(["/plant/imu", "road/displacement"]))
    assert {m[0] for m in got} == {"/plant/imu", "/road/displacement"}
    assert len(got) == 2 * STEPS
    assert list(bag.messages(["/not/recorded"])) == []


def test_unfinished_file_plays_every_complete_chunk(unfinished_file):
    bag = open_bag(unfinished_file)
    rec = read_recording(unfinished_file)
    assert not bag.complete and not rec.complete
    assert any("incomplete" in w for w in bag.warnings)
    assert bag.message_counts == rec.message_counts
    assert 0 < bag.total_messages < STEPS * len(synthetic.SYNTHETIC_TOPICS)
    messages = list(bag.messages(["/plant/joint_states"]))
    assert len(messages) == rec.message_counts["/plant/joint_states"]
    times = [m[2] for m in messages]
    assert times == sorted(times)
    assert times == rec.topics["/plant/joint_states"]["log_time_ns"].tolist()


def test_truncated_files_never_raise_anything_but_bag_error(complete_file, tmp_path):
    data = open(complete_file, "rb").read()
    path = str(tmp_path / "cut.mcap")
    for size in (9, 100, len(data) // 3, len(data) // 2, len(data) - 30, len(data) - 1):
        with open(path, "wb") as f:
            f.write(data[:size])
        try:
            bag = open_bag(path)
        except BagError as exc:
            assert "\n" not in str(exc)
            continue
        total = sum(1 for _ in bag.messages())
        assert total == bag.total_messages
        assert not bag.complete


def test_a_cut_file_gets_one_warning_the_same_from_the_player_and_the_reader(complete_file, tmp_path):
    data = open(complete_file, "rb").read()
    third_chunk = [p for op, p, _ in top_level_records(data) if op == OP_CHUNK][2]
    for size in (third_chunk + 20, len(data) - 30):   # in the data section; in the summary
        path = str(tmp_path / f"cut_{size}.mcap")
        with open(path, "wb") as f:
            f.write(data[:size])
        whole = max(p + 9 + n for _, p, n in top_level_records(data[:size]) if p + 9 + n <= size)
        said = (f"{path}: file is incomplete (no summary/footer; truncated at byte {whole} "
                f"of {size}), e.g. the recorder was killed; read every complete chunk")
        assert open_bag(path).warnings == [said]
        assert read_recording(path).warnings == [said]


def test_corrupt_empty_and_missing_files_give_one_line_errors(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(os.urandom(4096))
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    header_only = tmp_path / "header.mcap"
    header_only.write_bytes(b"\x89MCAP0\r\n")
    for path, words in ((junk, "not an MCAP"), (empty, "empty"),
                        (header_only, "no readable data"), (tmp_path / "missing.mcap", "no such")):
        with pytest.raises(BagError) as info:
            open_bag(str(path))
        assert words in str(info.value) and "\n" not in str(info.value)
        assert isinstance(info.value, RecordingError)


def test_bag_directory(tmp_path, complete_file):
    directory = tmp_path / "bag"
    directory.mkdir()
    with pytest.raises(BagError):
        resolve_bag_path(str(directory))
    target = directory / "bag_0.mcap"
    target.write_bytes(open(complete_file, "rb").read())
    assert resolve_bag_path(str(directory)) == str(target)
    info = inspect_bag(str(directory))
    assert info.storage_id == "mcap" and info.message_count == STEPS * 6
    assert {t.name: t.count for t in info.topics}["/clock"] == STEPS
    assert info.duration_ns == (STEPS - 1) * 1_000_000


def test_timing():
    assert due_time_ns(1_000_000_000, 0, 5_000, 1.0) == 1_000_005_000
    assert due_time_ns(1_000_000_000, 0, 0, 5.0) == 200_000_000
    assert due_time_ns(3_000, 1_000, 10, 0.5) == 4_010
    assert due_time_ns(0, 1_000, 10, 2.0) == 10          # before t0: due at once
    s = Schedule(first_log_time_ns=2_000_000_000, start_wall_ns=100, rate=4.0)
    assert [s.due_ns(2_000_000_000 + k * 1_000_000) for k in (0, 1, 4)] == [100, 250_100, 1_000_100]
    assert s.playback_time_ns(100 + 250_000) == 2_001_000_000
    for rate in (0, -1.0, float("nan")):
        with pytest.raises(ValueError):
            Schedule(0, 0, rate)
        with pytest.raises(ValueError):
            due_time_ns(1, 0, 0, rate)


def test_remap_rules():
    assert parse_remaps(["/a:=/b", "c:=d/e"]) == {"/a": "/b", "/c": "/d/e"}
    assert parse_remaps([]) == {}
    for bad in ("/a", "/a:=", ":=/b", "/a:=/b:=/c", "/a:=/b c", "/a:=/b/"):
        with pytest.raises(ValueError):
            parse_remaps([bad])


def test_recorded_clock_is_skipped_unless_asked_for(complete_file):
    bag = open_bag(complete_file)
    played, notes = select_topics(bag)
    assert "/clock" not in played and len(played) == 5 and notes
    assert select_topics(bag, ["/clock", "/plant/imu"])[0] == ["/clock", "/plant/imu"]
    assert select_topics(bag, ["/clock", "/plant/imu"], clock=True)[0] == ["/plant/imu"]
    played, notes = select_topics(bag, ["/plant/imu", "/nope"])
    assert played == ["/plant/imu"] and any("/nope" in n for n in notes)


def test_playback_window_and_pause_follow_rosbag2():
    from quartercar_recording.player import playback_window
    w = playback_window(1_000, start_offset_ns=500, duration_ns=200)
    assert (w.start_ns, w.until_ns) == (1_500, 1_700) and not w.stops_at(1_700) and w.stops_at(1_701)
    assert playback_window(1_000, 0, 0).stops_at(1_000)                     # duration 0: nothing
    assert playback_window(1_000, 0, 100, until_ns=5_000).until_ns == 5_000  # the later end wins
    assert not playback_window(1_000).stops_at(10**18)
    s = Schedule(first_log_time_ns=0, start_wall_ns=0, rate=1.0)
    s.pause(100)
    assert s.playback_time_ns(900) == 100                                   # stands still while paused
    s.resume(1_100)
    assert s.due_ns(200) == 1_200 and s.playback_time_ns(1_200) == 200


def test_adapted_offer_is_rosbag2s():
    from quartercar_recording.player import adapted_offer, load_qos_overrides
    from quartercar_recording.writer import qos_profiles_yaml
    one = qos_profiles_yaml("best_effort", "transient_local", "keep_last", 7)
    offer, warning = adapted_offer(one + "\n" + qos_profiles_yaml("best_effort", "transient_local", "keep_all", 1))
    assert warning is None and (offer["reliability"], offer["durability"]) == ("best_effort", "transient_local")
    assert "history" not in offer and "depth" not in offer and offer["deadline"] is None   # infinite: the default
    mixed, warning = adapted_offer(one + "\n" + qos_profiles_yaml("reliable"))
    assert mixed is None and "not all original publishers" in warning
    assert adapted_offer("") == (None, None)
    old = "- history: 1\n  depth: 5\n  reliability: 2\n  durability: 2\n"    # metadata before version 9: numbers
    assert adapted_offer(old)[0]["reliability"] == "best_effort"
    with pytest.raises(ValueError, match="Unexpected key `speed` for QoS profile."):
        load_qos_overrides({"/a": {"depth": 1, "speed": 2}})
    with pytest.raises(ValueError, match="History and/or depth"):
        load_qos_overrides({"/a": {"reliability": "reliable"}})


def test_adapted_request_is_rosbag2s():
    from quartercar_recording.player import adapted_request
    latched = ("reliable", "transient_local")
    assert adapted_request([latched, latched]) == ("reliable", "transient_local", None)
    assert adapted_request([("reliable", "volatile")]) == ("reliable", "volatile", None)
    assert adapted_request([("best_effort", "volatile")] * 2) == ("best_effort", "volatile", None)
    reliability, durability, warning = adapted_request([latched, ("best_effort", "volatile")])
    assert (reliability, durability) == ("best_effort", "volatile")
    assert "best_effort" in warning and "latched messages are not retrieved" in warning
    assert adapted_request([])[:2] == ("best_effort", "volatile")
