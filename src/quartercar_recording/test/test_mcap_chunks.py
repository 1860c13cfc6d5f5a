"""McapChunkWriter against the reference: mcap's own Writer, fed the same records, writes the same bytes."""
import io

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from quartercar_recording.mcap_chunks import McapChunkWriter

COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}


def _session(writer, flush):
    """A recorder's life: channels before and after messages, times out of order, metadata between
    chunks, an empty flush, a channel that never gets a message."""
    writer.start(profile="ros2", library="quartercar test")
    schema = writer.register_schema(name="std_msgs/msg/Float64", encoding="ros2msg", data=b"float64 data")
    clock = writer.register_channel(topic="/clock", message_encoding="cdr", schema_id=schema,
                                    metadata={"offered_qos_profiles": "- depth: 1000", "topic_type_hash": "x"})
    writer.register_channel(topic="/silent", message_encoding="cdr", schema_id=schema, metadata={})
    flush()  # no message yet: nothing written
    writer.add_metadata("run", {"seed": "42"})
    for k in range(3000):
        t = 1_000_000 * k
        writer.add_message(clock, t, k.to_bytes(4, "little") * (k % 7), t + 5, k & 0xFFFFFFFF)
        if k == 1000:
            late = writer.register_channel(topic="/late", message_encoding="cdr", schema_id=schema, metadata={})
        if k > 1000 and k % 3 == 0:
            writer.add_message(late, t - 7_000_000, b"\x00\x01", 0, k)  # earlier than the chunk's last message
        if k % 1100 == 0:
            flush()
            writer.add_metadata("between", {"k": str(k)})
    writer.register_channel(topic="/after", message_encoding="cdr", schema_id=schema, metadata={})
    writer.finish()


@pytest.mark.parametrize("compression", list(COMPRESSIONS))
def test_same_bytes_as_mcaps_writer(compression):
    reference_stream, ours_stream = io.BytesIO(), io.BytesIO()
    reference = Writer(reference_stream, chunk_size=1 << 62, compression=COMPRESSIONS[compression])
    _session(reference, reference.flush)
    ours = McapChunkWriter(ours_stream, compression=compression)
    _session(ours, ours.flush_chunk)
    assert len(ours_stream.getvalue()) > 20_000
    assert ours_stream.getvalue() == reference_stream.getvalue()


def test_file_reads_back_with_crcs_checked():
    stream = io.BytesIO()
    writer = McapChunkWriter(stream)
    _session(writer, writer.flush_chunk)
    stream.seek(0)
    reader = make_reader(stream, validate_crcs=True)
    summary = reader.get_summary()
    assert summary.statistics.message_count == 3000 + 666
    assert summary.statistics.channel_message_counts == {1: 3000, 3: 666}
    # Flushed after k = 0, 1100 and 2200, then at the end. A chunk's start is its earliest log time, not
    # its first message's: /late's message of k = 1101 and of k = 2202 is logged 7 ms before that step.
    assert [(c.message_start_time, c.message_end_time) for c in summary.chunk_indexes] == [
        (0, 0), (1_000_000, 1_100_000_000), (1_094_000_000, 2_200_000_000), (2_195_000_000, 2_999_000_000)]
    times = [message.log_time for _, _, message in reader.iter_messages(log_time_order=False)]
    assert len(times) == 3666 and times[-1] == 2_999_000_000


def test_unknown_compression_is_refused():
    with pytest.raises(ValueError, match="compression must be one of"):
        McapChunkWriter(io.BytesIO(), compression="gzip")
