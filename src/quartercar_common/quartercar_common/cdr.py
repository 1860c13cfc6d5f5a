"""CDR (XCDR1, little endian) encoding of the loop's messages with ``struct``: no rclpy needed.

Two uses:

* :class:`CdrBuilder` and the ``encode_*`` functions write any one message field by field
  (synthetic recordings, tests);
* the ``*Packer`` classes are for the lockstep hot path: a message whose layout is fixed for a
  whole run (the same joint names, array lengths and frame id every step) is one precompiled
  ``struct.pack`` of its stamp and numbers. rclpy instead validates every field in Python
  setters, converts the message to C and serializes it on each publish; publishing the packed
  bytes (``Publisher.publish(bytes)``, rclpy's raw path) skips all three (bench.pingpong --packed
  measures the difference).

The bytes are Fast CDR's serialization except for padding, which Fast CDR leaves uninitialised
and we zero, and for the slack rclpy's serialize_message leaves at the end (tests: rclpy
deserializes ours to the same message).
"""
from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import NamedTuple

ENCAPSULATION_CDR_LE = b"\x00\x01\x00\x00"


class CdrBuilder:
    """Tiny XCDR1 little-endian encoder; alignment is relative to the body (after the encapsulation).

    ``offset`` starts the body that far in (a fragment of a larger message: see _fragment).
    """

    def __init__(self, offset: int = 0):
        self.buf = bytearray(offset)

    def _align(self, n: int) -> None:
        pad = (-len(self.buf)) % n
        if pad:
            self.buf += b"\x00" * pad

    def int32(self, v: int) -> CdrBuilder:
        self._align(4)
        self.buf += struct.pack("<i", v)
        return self

    def uint32(self, v: int) -> CdrBuilder:
        self._align(4)
        self.buf += struct.pack("<I", v)
        return self

    def float64(self, v: float) -> CdrBuilder:
        self._align(8)
        self.buf += struct.pack("<d", v)
        return self

    def string(self, s: str) -> CdrBuilder:
        data = s.encode("utf-8") + b"\x00"
        self.uint32(len(data))
        self.buf += data
        return self

    def float64_seq(self, values: Sequence[float]) -> CdrBuilder:
        self.uint32(len(values))
        if values:  # an empty sequence is its count alone, with no alignment (as Fast CDR writes it)
            self._align(8)
            self.buf += struct.pack(f"<{len(values)}d", *values)
        return self

    def string_seq(self, values: Sequence[str]) -> CdrBuilder:
        self.uint32(len(values))
        for s in values:
            self.string(s)
        return self

    def float64_array(self, values: Sequence[float]) -> CdrBuilder:
        for v in values:
            self.float64(v)
        return self

    def bytes(self) -> bytes:
        return ENCAPSULATION_CDR_LE + bytes(self.buf)


def _stamp(b: CdrBuilder, t_ns: int) -> CdrBuilder:
    return b.int32(t_ns // 1_000_000_000).uint32(t_ns % 1_000_000_000)


def encode_header(b: CdrBuilder, t_ns: int, frame_id: str = "") -> CdrBuilder:
    return _stamp(b, t_ns).string(frame_id)


def encode_joint_state(t_ns: int, names: Sequence[str], position: Sequence[float] = (),
                       velocity: Sequence[float] = (), effort: Sequence[float] = (),
                       frame_id: str = "") -> bytes:
    b = encode_header(CdrBuilder(), t_ns, frame_id)
    return (b.string_seq(names).float64_seq(position).float64_seq(velocity)
            .float64_seq(effort).bytes())


def encode_imu(t_ns: int, orientation: Sequence[float], angular_velocity: Sequence[float],
               linear_acceleration: Sequence[float], frame_id: str = "",
               covariance: Sequence[float] = (0.0,) * 9,
               orientation_covariance: Sequence[float] | None = None) -> bytes:
    b = encode_header(CdrBuilder(), t_ns, frame_id)
    b.float64_array(orientation).float64_array(covariance if orientation_covariance is None
                                                else orientation_covariance)
    b.float64_array(angular_velocity).float64_array(covariance)
    b.float64_array(linear_acceleration).float64_array(covariance)
    return b.bytes()


def encode_float64(v: float) -> bytes:
    return ENCAPSULATION_CDR_LE + struct.pack("<d", v)


def encode_clock(t_ns: int) -> bytes:
    return _stamp(CdrBuilder(), t_ns).bytes()


def encode_string(s: str) -> bytes:
    return CdrBuilder().string(s).bytes()


# -- precompiled packers (one struct.pack per message) -------------------------------------------

def _fragment(offset: int, build) -> bytes:
    """The constant bytes `build(builder)` writes when the body is `offset` bytes long so far."""
    b = CdrBuilder(offset)
    build(b)
    return bytes(b.buf[offset:])


class JointStatePacker:
    """sensor_msgs/JointState with fixed names, frame id and array lengths (0 = the array is empty)."""

    def __init__(self, names: Sequence[str], position: int, velocity: int = 0, effort: int = 0,
                 frame_id: str = ""):
        self.lengths = (position, velocity, effort)
        fmt, offset = "<4siI", 8
        self._constants = []
        for i, n in enumerate(self.lengths):
            if i == 0:  # frame id, names and the position count: constant up to the first number
                blob = _fragment(offset, lambda b, n=n: b.string(frame_id).string_seq(names).uint32(n))
            else:
                blob = _fragment(offset, lambda b, n=n: b.uint32(n))
            if n:
                blob += bytes((-(offset + len(blob))) % 8)  # the doubles are 8-aligned
            self._constants.append(blob)
            fmt += f"{len(blob)}s{n}d"
            offset += len(blob) + 8 * n
        self._struct = struct.Struct(fmt)
        self.size = 4 + offset

    def pack(self, stamp_ns: int, position: Sequence[float], velocity: Sequence[float] = (),
             effort: Sequence[float] = ()) -> bytes:
        """The message's CDR; each array must have the length given at construction."""
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        c0, c1, c2 = self._constants
        return self._struct.pack(ENCAPSULATION_CDR_LE, sec, nanosec, c0, *position, c1, *velocity, c2, *effort)


NO_ORIENTATION_COVARIANCE = (-1.0,) + (0.0,) * 8  # REP 145: an Imu without an orientation estimate


class ImuPacker:
    """sensor_msgs/Imu with a fixed frame id, orientation and covariances; the rates and
    accelerations vary."""

    def __init__(self, frame_id: str = "", orientation: Sequence[float] = (0.0, 0.0, 0.0, 1.0),
                 orientation_covariance: Sequence[float] = (0.0,) * 9,
                 angular_velocity_covariance: Sequence[float] = (0.0,) * 9,
                 linear_acceleration_covariance: Sequence[float] = (0.0,) * 9):
        head = _fragment(8, lambda b: b.string(frame_id)._align(8))
        self._head = head
        self._fixed = (tuple(orientation), tuple(orientation_covariance))
        self._angular_covariance = tuple(angular_velocity_covariance)
        self._linear_covariance = tuple(linear_acceleration_covariance)
        self._struct = struct.Struct(f"<4siI{len(head)}s37d")
        self.size = self._struct.size

    def pack(self, stamp_ns: int, angular_velocity: Sequence[float], linear_acceleration: Sequence[float]) -> bytes:
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        orientation, orientation_covariance = self._fixed
        return self._struct.pack(ENCAPSULATION_CDR_LE, sec, nanosec, self._head, *orientation,
                                 *orientation_covariance, *angular_velocity, *self._angular_covariance,
                                 *linear_acceleration, *self._linear_covariance)


_CLOCK = struct.Struct("<4siI")
_FLOAT64 = struct.Struct("<4sd")


def pack_clock(stamp_ns: int) -> bytes:
    """rosgraph_msgs/Clock."""
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return _CLOCK.pack(ENCAPSULATION_CDR_LE, sec, nanosec)


def pack_float64(value: float) -> bytes:
    """std_msgs/Float64."""
    return _FLOAT64.pack(ENCAPSULATION_CDR_LE, value)


# -- reading (the lockstep hot path's takes) -------------------------------------------------------

class JointStateFields(NamedTuple):
    """What the loop reads of a sensor_msgs/JointState (frame id dropped), from CDR or a message."""

    stamp_ns: int
    name: Sequence[str]
    position: Sequence[float]  # tuples from CDR, the message's arrays from a message
    velocity: Sequence[float]
    effort: Sequence[float]


_U32 = struct.Struct("<I")


def _aligned(offset: int, n: int) -> int:
    """offset (from the start of the data) moved to the next multiple of n in the body."""
    return offset + (-(offset - 4)) % n


def read_joint_state(data: bytes) -> JointStateFields:
    """Decode a little-endian XCDR1 JointState; ValueError for any other encoding or a short buffer."""
    if data[:2] != ENCAPSULATION_CDR_LE[:2]:
        raise ValueError(f"not little-endian CDR (encapsulation {bytes(data[:2]).hex()})")
    try:
        sec, nanosec = _CLOCK.unpack_from(data, 0)[1:]
        length, = _U32.unpack_from(data, 12)
        offset = _aligned(16 + length, 4)  # past the frame id
        count, = _U32.unpack_from(data, offset)
        offset += 4
        names = []
        for _ in range(count):
            offset = _aligned(offset, 4)
            length, = _U32.unpack_from(data, offset)
            names.append(bytes(data[offset + 4:offset + 3 + length]).decode("utf-8"))
            offset += 4 + length
        arrays = []
        for _ in range(3):
            offset = _aligned(offset, 4)
            count, = _U32.unpack_from(data, offset)
            offset += 4
            if count:
                offset = _aligned(offset, 8)
                arrays.append(struct.unpack_from(f"<{count}d", data, offset))
                offset += 8 * count
            else:
                arrays.append(())
    except (struct.error, UnicodeDecodeError) as error:
        raise ValueError(f"malformed JointState CDR: {error}") from None
    return JointStateFields(sec * 1_000_000_000 + nanosec, names, *arrays)


def read_clock(data: bytes) -> int:
    """rosgraph_msgs/Clock's time in ns (also a header's stamp), from XCDR1 of either byte order;
    ValueError otherwise."""
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        raise ValueError("not a CDR Clock")
    sec, nanosec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
    return sec * 1_000_000_000 + nanosec
