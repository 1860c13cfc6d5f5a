"""Write synthetic quarter-car recordings quickly (benchmarks and tests).

Messages are CDR-encoded with :mod:`quartercar_common.cdr` (``struct``, no rclpy
needed, and faster than ``rclpy.serialization``): the XCDR1 little-endian
layout rclpy/Fast-DDS produce, padding bytes zero instead of uninitialised memory.
Independent of :mod:`reader` on purpose: the reader is tested against files it did
not write itself.
"""

import math

from quartercar_common import contract

# Also used as synthetic.encode_* by the tests.
from quartercar_common.cdr import encode_clock, encode_float64, encode_imu, encode_joint_state
from quartercar_common.contract import LOOP_DEPTH

from .writer import DEFAULT_CHUNK_SIZE_BYTES, Ros2McapWriter, qos_profiles_yaml

SYNTHETIC_TOPICS = {topic: contract.TOPIC_TYPES[topic] for topic in (
    contract.CLOCK, contract.PLANT_JOINT_STATES, contract.PLANT_IMU, contract.PLANT_ROAD, contract.ACTUATOR_FORCE,
    contract.ROAD_DISPLACEMENT)}


def synthetic_state(k: int, dt_s: float) -> dict[str, float]:
    """Deterministic smooth signals of step *k* (what the tests compare against)."""
    t = k * dt_s
    return {
        "t": t,
        "x1": 0.05 * math.sin(2 * math.pi * 1.3 * t),
        "x2": 0.02 * math.sin(2 * math.pi * 9.0 * t),
        "v1": 0.05 * 2 * math.pi * 1.3 * math.cos(2 * math.pi * 1.3 * t),
        "v2": 0.02 * 2 * math.pi * 9.0 * math.cos(2 * math.pi * 9.0 * t),
        "F": 100.0 * math.sin(2 * math.pi * 0.7 * t),
        "x3": 0.01 * math.sin(2 * math.pi * 3.0 * t),
        "v3": 0.01 * 2 * math.pi * 3.0 * math.cos(2 * math.pi * 3.0 * t),
        "a1": -9.81 * 0.01 * math.sin(t),
    }


def write_synthetic_recording(path: str, steps: int, dt_s: float = 0.001,
                              t0_ns: int = 0, compression: str = "zstd",
                              chunk_size_bytes: int = DEFAULT_CHUNK_SIZE_BYTES,
                              topics: list[str] | None = None,
                              metadata: dict[str, dict[str, str]] | None = None,
                              close: bool = True) -> Ros2McapWriter:
    """Write *steps* 1 kHz-like steps of the contract topics to *path*.

    Each step publishes one message on each of :data:`SYNTHETIC_TOPICS`
    (or the subset *topics*), log/publish time = stamp = ``t0_ns + k*dt``.
    Returns the writer (already closed unless ``close=False``, which leaves
    an unfinished file as after a crash).
    """
    wanted = list(SYNTHETIC_TOPICS) if topics is None else list(topics)
    qos = qos_profiles_yaml("reliable", "volatile", "keep_last", LOOP_DEPTH)
    w = Ros2McapWriter(path, chunk_size_bytes=chunk_size_bytes, compression=compression)
    for name, data in (metadata or {}).items():
        w.add_metadata(name, data)
    ch = {t: w.add_topic(t, SYNTHETIC_TOPICS[t], qos) for t in wanted}
    dt_ns = int(round(dt_s * 1e9))
    write = w.write
    c_clock = ch.get(contract.CLOCK)
    c_js = ch.get(contract.PLANT_JOINT_STATES)
    c_imu = ch.get(contract.PLANT_IMU)
    c_road = ch.get(contract.PLANT_ROAD)
    c_force = ch.get(contract.ACTUATOR_FORCE)
    c_disp = ch.get(contract.ROAD_DISPLACEMENT)
    q = (0.0, 0.0, 0.0, 1.0)
    for k in range(steps):
        t_ns = t0_ns + k * dt_ns
        s = synthetic_state(k, dt_s)
        if c_clock is not None:
            write(c_clock, t_ns, t_ns, encode_clock(t_ns))
        if c_js is not None:
            write(c_js, t_ns, t_ns, encode_joint_state(
                t_ns, ("body", "wheel"), (s["x1"], s["x2"]), (s["v1"], s["v2"]),
                (s["F"], -s["F"])))
        if c_imu is not None:
            write(c_imu, t_ns, t_ns, encode_imu(
                t_ns, q, (0.0, 0.0, 0.0), (0.0, 0.0, s["a1"]), frame_id="body"))
        if c_road is not None:
            write(c_road, t_ns, t_ns, encode_joint_state(
                t_ns, ("road",), (s["x3"],), (s["v3"],)))
        if c_force is not None:
            write(c_force, t_ns, t_ns, encode_float64(s["F"]))
        if c_disp is not None:
            write(c_disp, t_ns, t_ns, encode_float64(s["x3"]))
    if close:
        w.close()
    return w
