"""Publishers of the loop's per-step messages: one call with the step's numbers.

Through DDS (one node per process) each message goes out pre-serialized: a precompiled
``struct.pack`` of its numbers (:mod:`quartercar_common.cdr`), published with rclpy's raw
``Publisher.publish(bytes)``. Why: a typed publish validates every field in Python setters and
converts the message to C before serializing it, several times the cost of the packing, on the
lockstep round trip's critical path (docs/performance.md). Readers see the same bytes either way.

In a composed run (intra_process active) the loop's own readers get the numbers as given
(values: a cdr.JointStateFields, a time, a float), other in-process readers a reused message
object, and raw or outside readers the packed bytes; each form is built only while a reader
wants it (intra_process.py).
"""
from __future__ import annotations

from collections.abc import Sequence

from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64

from quartercar_common import cdr, contract, intra_process


class _LoopPublisher:
    msg_type = None

    def __init__(self, node, topic: str, qos):
        self.publisher = intra_process.create_publisher(node, self.msg_type, topic, qos)
        self.packed = not intra_process.active()

    @property
    def topic_name(self) -> str:
        return self.publisher.topic_name

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()


class JointStatePublisher(_LoopPublisher):
    """sensor_msgs/JointState with fixed names; position, velocity and effort have these lengths
    (0: left empty) in every message."""

    msg_type = JointState

    def __init__(self, node, topic: str, qos, names: Sequence[str], position: int, velocity: int = 0,
                 effort: int = 0, frame_id: str = ""):
        super().__init__(node, topic, qos)
        self.names = list(names)
        self._names = tuple(names)  # the values readers' name: shared by every sample, so immutable
        self._packer = cdr.JointStatePacker(names, position, velocity, effort, frame_id)
        self._msg = JointState(name=self.names)
        self._msg.header.frame_id = frame_id

    def publish(self, stamp_ns: int, position: Sequence[float], velocity: Sequence[float] = (),
                effort: Sequence[float] = ()) -> None:
        if self.packed:
            self.publisher.publish(self._packer.pack(stamp_ns, position, velocity, effort))
            return
        publisher = self.publisher
        has_position, has_velocity, has_effort = self._packer.lengths  # arrays of length 0 stay empty
        m = values = None
        if publisher.needs_message:
            m = self._msg
            contract.set_stamp(m.header.stamp, stamp_ns)
            if has_position:
                m.position = position
            if has_velocity:
                m.velocity = velocity
            if has_effort:
                m.effort = effort
        if publisher.needs_values:
            values = cdr.JointStateFields(stamp_ns, self._names, position if has_position else (),
                                          velocity if has_velocity else (), effort if has_effort else ())
        publisher.publish(m, self._packer.pack(stamp_ns, position, velocity, effort) if publisher.needs_cdr else None,
                          values)


class ImuPublisher(_LoopPublisher):
    """sensor_msgs/Imu with no orientation estimate (REP 145: orientation_covariance[0] = -1)."""

    msg_type = Imu

    def __init__(self, node, topic: str, qos, frame_id: str):
        super().__init__(node, topic, qos)
        self._packer = cdr.ImuPacker(frame_id, orientation_covariance=cdr.NO_ORIENTATION_COVARIANCE)
        self._msg = Imu()
        self._msg.header.frame_id = frame_id
        self._msg.orientation_covariance[0] = -1.0
        self._vectors = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # the message's angular velocity, linear acceleration

    def publish(self, stamp_ns: int, angular_velocity: Sequence[float], linear_acceleration: Sequence[float]) -> None:
        if self.packed:
            self.publisher.publish(self._packer.pack(stamp_ns, angular_velocity, linear_acceleration))
            return
        publisher = self.publisher
        m = None
        if publisher.needs_message:
            m = self._msg
            contract.set_stamp(m.header.stamp, stamp_ns)
            # Each setter validates in Python: set a vector only when it changed (a quarter car has no rates).
            if angular_velocity != self._vectors[0]:
                m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = angular_velocity
            if linear_acceleration != self._vectors[1]:
                m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = linear_acceleration
            self._vectors = (angular_velocity, linear_acceleration)
        publisher.publish(m, self._packer.pack(stamp_ns, angular_velocity, linear_acceleration)
                          if publisher.needs_cdr else None,
                          (stamp_ns, tuple(angular_velocity), tuple(linear_acceleration))
                          if publisher.needs_values else None)


class _OneValuePublisher(_LoopPublisher):
    """A message of one value (a time, a number): pack(value) through DDS, fill(message, value) for typed
    in-process readers, convert(value) for values readers."""

    pack = None
    fill = None
    convert = None

    def __init__(self, node, topic: str, qos):
        super().__init__(node, topic, qos)
        self._msg = self.msg_type()

    def publish(self, value) -> None:
        if self.packed:
            self.publisher.publish(self.pack(value))
            return
        publisher = self.publisher
        msg = None
        if publisher.needs_message:
            msg = self._msg
            self.fill(msg, value)
        publisher.publish(msg, self.pack(value) if publisher.needs_cdr else None,
                          self.convert(value) if publisher.needs_values else None)


def _set_clock(msg: Clock, stamp_ns: int) -> None:
    contract.set_stamp(msg.clock, stamp_ns)


def _set_data(msg: Float64, value: float) -> None:
    msg.data = float(value)


class ClockPublisher(_OneValuePublisher):
    """rosgraph_msgs/Clock: publish(time in ns)."""

    msg_type = Clock
    pack = staticmethod(cdr.pack_clock)
    fill = staticmethod(_set_clock)
    convert = int


class Float64Publisher(_OneValuePublisher):
    """std_msgs/Float64: publish(value)."""

    msg_type = Float64
    pack = staticmethod(cdr.pack_float64)
    fill = staticmethod(_set_data)
    convert = float
