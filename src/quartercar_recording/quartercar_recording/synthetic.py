"""Write synthetic quarter-car recordings quickly (benchmarks and tests).

Messages are CDR-encoded here with ``struct`` (no rclpy needed, and ~10x
faster than ``rclpy.serialization``); the encoders produce the exact
XCDR1 little-endian layout rclpy/Fast-DDS produce (padding bytes are zero
instead of uninitialised memory).  Independent of :mod:`reader` on purpose:
the reader is tested against files it did not write itself.
"""

import math
import struct
from typing import Dict, List, Optional, Sequence

from .writer import DEFAULT_CHUNK_SIZE_BYTES, Ros2McapWriter, qos_profiles_yaml

_ENCAPSULATION_CDR_LE = b'\x00\x01\x00\x00'


class CdrBuilder:
    """Tiny XCDR1 little-endian encoder (alignment relative to the body)."""

    def __init__(self):
        self.buf = bytearray()

    def _align(self, n: int) -> None:
        pad = (-len(self.buf)) % n
        if pad:
            self.buf += b'\x00' * pad

    def int32(self, v: int) -> 'CdrBuilder':
        self._align(4)
        self.buf += struct.pack('<i', v)
        return self

    def uint32(self, v: int) -> 'CdrBuilder':
        self._align(4)
        self.buf += struct.pack('<I', v)
        return self

    def float64(self, v: float) -> 'CdrBuilder':
        self._align(8)
        self.buf += struct.pack('<d', v)
        return self

    def string(self, s: str) -> 'CdrBuilder':
        data = s.encode('utf-8') + b'\x00'
        self.uint32(len(data))
        self.buf += data
        return self

    def float64_seq(self, values: Sequence[float]) -> 'CdrBuilder':
        self.uint32(len(values))
        if values:
            self._align(8)
            self.buf += struct.pack(f'<{len(values)}d', *values)
        return self

    def string_seq(self, values: Sequence[str]) -> 'CdrBuilder':
        self.uint32(len(values))
        for s in values:
            self.string(s)
        return self

    def float64_array(self, values: Sequence[float]) -> 'CdrBuilder':
        for v in values:
            self.float64(v)
        return self

    def bytes(self) -> bytes:
        return _ENCAPSULATION_CDR_LE + bytes(self.buf)


def _stamp(b: CdrBuilder, t_ns: int) -> CdrBuilder:
    return b.int32(t_ns // 1_000_000_000).uint32(t_ns % 1_000_000_000)


def encode_header(b: CdrBuilder, t_ns: int, frame_id: str = '') -> CdrBuilder:
    return _stamp(b, t_ns).string(frame_id)


def encode_joint_state(t_ns: int, names: Sequence[str], position: Sequence[float] = (),
                       velocity: Sequence[float] = (), effort: Sequence[float] = (),
                       frame_id: str = '') -> bytes:
    b = encode_header(CdrBuilder(), t_ns, frame_id)
    return (b.string_seq(names).float64_seq(position).float64_seq(velocity)
            .float64_seq(effort).bytes())


def encode_imu(t_ns: int, orientation: Sequence[float], angular_velocity: Sequence[float],
               linear_acceleration: Sequence[float], frame_id: str = '',
               covariance: Sequence[float] = (0.0,) * 9) -> bytes:
    b = encode_header(CdrBuilder(), t_ns, frame_id)
    b.float64_array(orientation).float64_array(covariance)
    b.float64_array(angular_velocity).float64_array(covariance)
    b.float64_array(linear_acceleration).float64_array(covariance)
    return b.bytes()


def encode_float64(v: float) -> bytes:
    return _ENCAPSULATION_CDR_LE + struct.pack('<d', v)


def encode_clock(t_ns: int) -> bytes:
    return _stamp(CdrBuilder(), t_ns).bytes()


def encode_string(s: str) -> bytes:
    return CdrBuilder().string(s).bytes()


SYNTHETIC_TOPICS = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/plant/joint_states': 'sensor_msgs/msg/JointState',
    '/plant/imu': 'sensor_msgs/msg/Imu',
    '/plant/road': 'sensor_msgs/msg/JointState',
    '/actuator/force': 'std_msgs/msg/Float64',
    '/road/displacement': 'std_msgs/msg/Float64',
}


def synthetic_state(k: int, dt_s: float) -> Dict[str, float]:
    """Deterministic smooth signals of step *k* (what the tests compare against)."""
    t = k * dt_s
    return {
        't': t,
        'x1': 0.05 * math.sin(2 * math.pi * 1.3 * t),
        'x2': 0.02 * math.sin(2 * math.pi * 9.0 * t),
        'v1': 0.05 * 2 * math.pi * 1.3 * math.cos(2 * math.pi * 1.3 * t),
        'v2': 0.02 * 2 * math.pi * 9.0 * math.cos(2 * math.pi * 9.0 * t),
        'F': 100.0 * math.sin(2 * math.pi * 0.7 * t),
        'x3': 0.01 * math.sin(2 * math.pi * 3.0 * t),
        'v3': 0.01 * 2 * math.pi * 3.0 * math.cos(2 * math.pi * 3.0 * t),
        'a1': -9.81 * 0.01 * math.sin(t),
    }


def write_synthetic_recording(path: str, steps: int, dt_s: float = 0.001,
                              t0_ns: int = 0, compression: str = 'zstd',
                              chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES,
                              topics: Optional[List[str]] = None,
                              metadata: Optional[Dict[str, Dict[str, str]]] = None,
                              close: bool = True) -> Ros2McapWriter:
    """Write *steps* 1 kHz-like steps of the contract topics to *path*.

    Each step publishes one message on each of :data:`SYNTHETIC_TOPICS`
    (or the subset *topics*), log/publish time = stamp = ``t0_ns + k*dt``.
    Returns the writer (already closed unless ``close=False``, which leaves
    an unfinished file as after a crash).
    """
    wanted = list(SYNTHETIC_TOPICS) if topics is None else list(topics)
    qos = qos_profiles_yaml('reliable', 'volatile', 'keep_last', 1000)
    w = Ros2McapWriter(path, chunk_size_bytes=chunk_size_bytes, compression=compression)
    for name, data in (metadata or {}).items():
        w.add_metadata(name, data)
    ch = {t: w.add_topic(t, SYNTHETIC_TOPICS[t], qos) for t in wanted}
    dt_ns = int(round(dt_s * 1e9))
    write = w.write
    c_clock = ch.get('/clock')
    c_js = ch.get('/plant/joint_states')
    c_imu = ch.get('/plant/imu')
    c_road = ch.get('/plant/road')
    c_force = ch.get('/actuator/force')
    c_disp = ch.get('/road/displacement')
    q = (0.0, 0.0, 0.0, 1.0)
    for k in range(steps):
        t_ns = t0_ns + k * dt_ns
        s = synthetic_state(k, dt_s)
        if c_clock is not None:
            write(c_clock, t_ns, t_ns, encode_clock(t_ns))
        if c_js is not None:
            write(c_js, t_ns, t_ns, encode_joint_state(
                t_ns, ('body', 'wheel'), (s['x1'], s['x2']), (s['v1'], s['v2']),
                (s['F'], -s['F'])))
        if c_imu is not None:
            write(c_imu, t_ns, t_ns, encode_imu(
                t_ns, q, (0.0, 0.0, 0.0), (0.0, 0.0, s['a1']), frame_id='body'))
        if c_road is not None:
            write(c_road, t_ns, t_ns, encode_joint_state(
                t_ns, ('road',), (s['x3'],), (s['v3'],)))
        if c_force is not None:
            write(c_force, t_ns, t_ns, encode_float64(s['F']))
        if c_disp is not None:
            write(c_disp, t_ns, t_ns, encode_float64(s['x3']))
    if close:
        w.close()
    return w
