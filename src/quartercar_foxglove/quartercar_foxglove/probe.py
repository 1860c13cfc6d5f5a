"""A minimal Foxglove WebSocket client over `websockets` (not the foxglove-sdk): for the tests and the bench.

It speaks the protocol as the Foxglove app does (foxglove/ws-protocol docs/spec.md; foxglove-sdk 0.30 servers
select the subprotocol ``foxglove.sdk.v1`` only, the spec's older name ``foxglove.websocket.v1`` gets HTTP 400):
JSON text messages with an ``op``, binary frames with a one-byte opcode, little-endian:

* 0x01 Message Data: uint32 subscription id, uint64 log time [ns], the message (CDR, or protobuf for /tf);
* 0x02 Time: uint64 time [ns].

Synchronous (websockets.sync): recv() with a timeout; advertisements are collected as they come. A protobuf
channel's messages decode with the schema its advertisement carries (a base64 google.protobuf.FileDescriptorSet),
read by the few lines below rather than the protobuf package: :meth:`Probe.decode`.
"""
from __future__ import annotations

import base64
import json
import struct
import time
from dataclasses import dataclass

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA, TIME = 0x01, 0x02


@dataclass
class MessageFrame:
    subscription: int
    log_time_ns: int
    payload: bytes


def parse_binary(frame: bytes):
    """A MessageFrame, ('time', ns), or ('other', opcode, bytes)."""
    if frame[0] == MESSAGE_DATA:
        subscription, log_time = struct.unpack_from("<IQ", frame, 1)
        return MessageFrame(subscription, log_time, bytes(frame[13:]))
    if frame[0] == TIME:
        return ("time", struct.unpack_from("<Q", frame, 1)[0])
    return ("other", frame[0], bytes(frame[1:]))


# --- protobuf: the wire format (protobuf.dev/programming-guides/encoding) and descriptor.proto's field numbers ---
VARINT, I64, LEN, I32 = 0, 1, 2, 5
REPEATED = 3  # FieldDescriptorProto.Label
# FieldDescriptorProto.Type
(DOUBLE, FLOAT, INT64, UINT64, INT32, FIXED64, FIXED32, BOOL, STRING, GROUP, MESSAGE, BYTES, UINT32, ENUM, SFIXED32,
 SFIXED64, SINT32, SINT64) = range(1, 19)
_FIXED = {DOUBLE: "d", FLOAT: "f", FIXED64: "Q", SFIXED64: "q", FIXED32: "I", SFIXED32: "i"}


def _varint(data: bytes, i: int) -> tuple[int, int]:
    value = shift = 0
    while True:
        byte = data[i]
        i += 1
        value |= (byte & 0x7F) << shift
        if byte < 0x80:
            return value, i
        shift += 7


def wire_fields(data: bytes):
    """(field number, wire type, value) of each field of a protobuf message: an int for a varint, bytes else."""
    i = 0
    while i < len(data):
        key, i = _varint(data, i)
        number, wire = key >> 3, key & 7
        if wire == VARINT:
            value, i = _varint(data, i)
        elif wire in (I64, I32):
            size = 8 if wire == I64 else 4
            value, i = data[i:i + size], i + size
        elif wire == LEN:
            size, i = _varint(data, i)
            value, i = data[i:i + size], i + size
        else:
            raise ValueError(f"protobuf wire type {wire} (groups) is not read here")
        yield number, wire, value


@dataclass(frozen=True)
class ProtoField:
    name: str
    number: int
    label: int
    type: int
    type_name: str  # of a message field: '.package.Message'


def _proto_field(data: bytes) -> ProtoField:
    got = {number: value for number, _, value in wire_fields(data)}  # FieldDescriptorProto
    return ProtoField(got[1].decode(), got[3], got.get(4, 1), got[5], got.get(6, b"").decode())


def message_types(descriptor_set: bytes) -> dict[str, dict[int, ProtoField]]:
    """{'.package.Message': {field number: field}} of every message in a FileDescriptorSet."""
    types: dict[str, dict[int, ProtoField]] = {}

    def add(scope: str, data: bytes) -> None:  # DescriptorProto: name 1, field 2, nested_type 3
        parts = list(wire_fields(data))
        name = next(value.decode() for number, _, value in parts if number == 1)
        fields = [_proto_field(value) for number, _, value in parts if number == 2]
        types[f"{scope}.{name}"] = {f.number: f for f in fields}
        for number, _, value in parts:
            if number == 3:
                add(f"{scope}.{name}", value)

    for number, _, file in wire_fields(descriptor_set):  # FileDescriptorSet: file 1
        if number == 1:  # FileDescriptorProto: package 2, message_type 4
            parts = list(wire_fields(file))
            package = next((value.decode() for n, _, value in parts if n == 2), "")
            for n, _, value in parts:
                if n == 4:
                    add(f".{package}" if package else "", value)
    return types


def _signed(value: int, bits: int = 64) -> int:
    return value - (1 << bits) if value >= 1 << (bits - 1) else value


def _scalar(types, field: ProtoField, value):
    kind = field.type
    if kind in _FIXED:
        return struct.unpack("<" + _FIXED[kind], value)[0]
    if kind in (INT64, INT32, ENUM):
        return _signed(value)
    if kind in (SINT32, SINT64):
        return (value >> 1) ^ -(value & 1)
    if kind == BOOL:
        return bool(value)
    if kind == STRING:
        return value.decode("utf-8")
    if kind == MESSAGE:
        return decode_message(types, field.type_name, value)
    return value  # UINT32, UINT64, BYTES


def _packed(types, field: ProtoField, data: bytes) -> list:
    if field.type in _FIXED:
        size = struct.calcsize(_FIXED[field.type])
        return [_scalar(types, field, data[i:i + size]) for i in range(0, len(data), size)]
    out, i = [], 0
    while i < len(data):
        value, i = _varint(data, i)
        out.append(_scalar(types, field, value))
    return out


def _default(field: ProtoField):
    if field.label == REPEATED:
        return []
    if field.type == MESSAGE:
        return None
    return {DOUBLE: 0.0, FLOAT: 0.0, BOOL: False, STRING: "", BYTES: b""}.get(field.type, 0)


def decode_message(types, type_name: str, data: bytes) -> dict:
    """A protobuf message as {field name: value}, proto3's defaults for the fields it leaves out (0, '', an
    absent message None); unknown fields are skipped."""
    fields = types[type_name]
    out = {f.name: _default(f) for f in fields.values()}
    for number, wire, value in wire_fields(data):
        field = fields.get(number)
        if field is None:
            continue
        packed = field.label == REPEATED and wire == LEN and field.type not in (STRING, BYTES, MESSAGE)
        values = _packed(types, field, value) if packed else [_scalar(types, field, value)]
        if field.label == REPEATED:
            out[field.name].extend(values)
        else:
            out[field.name] = values[-1]
    return out


class Probe:
    """One client connection: serverInfo first, then channels (by topic) as advertised."""

    def __init__(self, url: str, timeout: float = 10.0, origin: str | None = None):
        """origin: the Origin header a browser's page would send (None: none, as a local tool)."""
        from websockets.sync.client import connect  # noqa: PLC0415 (a test requirement, not the bridge's)

        # Entered by hand: websockets 17 warns about a connection not opened in a with block; close() ends it.
        self.ws = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout, max_size=None,
                          origin=origin).__enter__()
        self.server_info = json.loads(self.ws.recv(timeout=timeout))
        self.channels: dict[str, dict] = {}
        self.subscriptions: dict[int, str] = {}
        self.frames: list = []      # binary frames read while waiting for something else (the newest 10,000)
        self.texts: list[dict] = []  # JSON messages likewise
        self._next_id = 1
        self._types: dict[int, dict] = {}  # a protobuf channel's message types, by channel id

    def close(self) -> None:
        self.ws.close()

    def _take(self, timeout: float):
        """The next message, parsed; channels are noted on the way."""
        raw = self.ws.recv(timeout=timeout)
        if isinstance(raw, (bytes, bytearray)):
            return parse_binary(raw)
        msg = json.loads(raw)
        if msg.get("op") == "advertise":
            for channel in msg["channels"]:
                self.channels[channel["topic"]] = channel
        elif msg.get("op") == "unadvertise":
            gone = set(msg["channelIds"])
            self.channels = {t: c for t, c in self.channels.items() if c["id"] not in gone}
        return msg

    def wait(self, predicate, timeout: float = 10.0, what: str = "a message"):
        """The first message, kept from earlier waits or read now, for which predicate(message) is true.
        TimeoutError after timeout."""
        for kept in (self.frames, self.texts):
            for i, msg in enumerate(kept):
                if predicate(msg):
                    return kept.pop(i)
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no {what} within {timeout:g} s")
            try:
                msg = self._take(left)
            except TimeoutError:
                continue
            if predicate(msg):
                return msg
            kept = self.texts if isinstance(msg, dict) else self.frames
            kept.append(msg)
            del kept[:-10_000]

    def wait_channels(self, topics, timeout: float = 10.0) -> dict[str, dict]:
        if not set(topics) <= set(self.channels):
            self.wait(lambda _: set(topics) <= set(self.channels), timeout, f"advertisement of {sorted(topics)}")
        return {t: self.channels[t] for t in topics}

    def subscribe(self, *topics: str) -> dict[str, int]:
        """Subscribe to advertised topics; {topic: subscription id}."""
        ids = {}
        for topic in topics:
            ids[topic] = self._next_id
            self.subscriptions[self._next_id] = topic
            self._next_id += 1
        self.send({"op": "subscribe", "subscriptions": [{"id": i, "channelId": self.channels[t]["id"]}
                                                         for t, i in ids.items()]})
        return ids

    def unsubscribe(self, *subscription_ids: int) -> None:
        self.send({"op": "unsubscribe", "subscriptionIds": list(subscription_ids)})

    def send(self, msg: dict) -> None:
        self.ws.send(json.dumps(msg))

    def message(self, subscription: int, timeout: float = 10.0) -> MessageFrame:
        return self.wait(lambda m: isinstance(m, MessageFrame) and m.subscription == subscription, timeout,
                         f"message on {self.subscriptions.get(subscription)}")

    def decode(self, topic: str, payload: bytes) -> dict:
        """A message of a protobuf channel, decoded with the schema the channel was advertised with."""
        channel = self.channels[topic]
        if (channel["encoding"], channel["schemaEncoding"]) != ("protobuf", "protobuf"):
            raise ValueError(f"{topic}: not a protobuf channel ({channel['encoding']}, {channel['schemaEncoding']})")
        if channel["id"] not in self._types:
            self._types[channel["id"]] = message_types(base64.b64decode(channel["schema"]))
        return decode_message(self._types[channel["id"]], "." + channel["schemaName"], payload)

    def time_ns(self, timeout: float = 10.0) -> int:
        return self.wait(lambda m: isinstance(m, tuple) and m[0] == "time", timeout, "Time frame")[1]

    def parameters(self, op: dict, timeout: float = 10.0) -> list[dict]:
        """Send getParameters/setParameters with a request id; the parameterValues that answers it."""
        request = f"r{self._next_id}"
        self._next_id += 1
        self.send({**op, "id": request})
        answer = self.wait(lambda m: isinstance(m, dict) and m.get("op") == "parameterValues"
                           and m.get("id") == request, timeout, f"parameterValues {request}")
        return answer["parameters"]
