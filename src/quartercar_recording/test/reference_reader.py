"""The reference reader: ``mcap.reader`` + ``mcap_ros2`` decoding, message by message.

The tests compare :func:`quartercar_recording.reader.read_recording` with it. It shares only the last step,
:func:`~quartercar_recording.cdr_columns.build_columns` (leaves -> the documented columns of a type), with the
fast reader; finding the messages and decoding their CDR is mcap's.
"""

import os
from collections.abc import Iterable

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from quartercar_recording.cdr_columns import build_columns, want_leaf
from quartercar_recording.cdr_walker import short_name
from quartercar_recording.reader import Recording, RecordingError


def _flatten(msg, prefix: str, out: dict) -> None:
    for name in msg.__slots__:
        value = getattr(msg, name)
        path = prefix + name
        if hasattr(value, "__slots__"):
            _flatten(value, path + ".", out)
        elif isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                if hasattr(item, "__slots__"):
                    _flatten(item, f"{path}[{i}].", out)
                else:
                    out[f"{path}[{i}]"] = item
        else:
            out[path] = value


def read_recording_slow(path: str, topics: Iterable[str] | None = None) -> Recording:
    """Reference reader: ``mcap.reader`` + ``mcap_ros2`` decoding, message by message.

    Complete files only (the mcap reader raises on files without summary).
    """
    path = os.fspath(path)
    wanted = set(topics) if topics is not None else None
    rec = Recording(path=path, complete=True)
    per_topic: dict[str, list] = {}
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            header = reader.get_header()
            rec.profile, rec.library = header.profile, header.library
            for m in reader.iter_metadata():
                rec.metadata[m.name] = dict(m.metadata)
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                    log_time_order=False):
                if wanted is not None and channel.topic not in wanted:
                    continue
                leaves: dict = {}
                _flatten(decoded, "", leaves)
                rec.types[channel.topic] = schema.name if schema else ""
                per_topic.setdefault(channel.topic, []).append(
                    (message.log_time, message.publish_time, leaves))
    except Exception as exc:
        raise RecordingError(f"{path}: unreadable by the reference reader "
                             f"({type(exc).__name__}: {exc})") from None
    for topic, rows in per_topic.items():
        type_key = short_name(rec.types[topic])
        want = want_leaf(type_key)
        n = len(rows)
        paths: list = []
        for _, _, leaves in rows:
            for k in leaves:
                if k not in paths:
                    paths.append(k)
        leaf_arrays = {}
        first_strings = {k: v for k, v in rows[0][2].items() if isinstance(v, str)}
        for p in paths:
            values = [leaves.get(p) for _, _, leaves in rows]
            is_str = any(isinstance(v, str) for v in values)
            if not want(p, "str" if is_str else "num"):
                continue
            if is_str:
                leaf_arrays[p] = np.array(values, dtype=object)
            elif any(v is None for v in values):
                leaf_arrays[p] = np.array([np.nan if v is None else v for v in values],
                                          dtype=np.float64)
            else:
                leaf_arrays[p] = np.array(values)
        cols = build_columns(type_key, leaf_arrays, n, first_strings)
        cols["log_time_ns"] = np.array([r[0] for r in rows], dtype=np.int64)
        cols["publish_time_ns"] = np.array([r[1] for r in rows], dtype=np.int64)
        rec.topics[topic] = cols
        rec.message_counts[topic] = n
    return rec
