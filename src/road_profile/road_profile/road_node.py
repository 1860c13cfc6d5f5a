"""road_node: publishes the road height the plant will drive over.

Lockstep: each /clock t_k is answered with the sample for t_k + dt (and, for
the first clock, also t_k), because the plant's first-order hold needs both
ends of a step. Realtime: the same answer is triggered by each plant state,
with time measured from the first state's stamp.

With the parameter `track` (left or right) the node is one side's road of a full car and
publishes on /road/<track>/sample and /road/<track>/displacement instead.
"""
from __future__ import annotations

import copy

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from quartercar_common import contract, polling
from quartercar_common.loop_publishers import Float64Publisher, JointStatePublisher
from quartercar_common.loop_subscriptions import create_clock_subscription, create_joint_state_subscription
from quartercar_common.node_support import declare_settings, drive_sim_clock, run_node
from quartercar_plant.stepping import LoopSettings
from road_profile.profiles import RECORDED, RoadSettings, TabulatedRoad, road_height, surface
from road_profile.sampling import BlockSampler


def load_recorded_road(path: str) -> TabulatedRoad:
    """The road an earlier run drove over: its stamped road samples (or, failing those, what the plant used)."""
    from quartercar_recording.reader import read_recording  # noqa: PLC0415 - only this profile needs it

    if not path:
        raise ValueError("profile 'recorded' needs the parameter recording:=RUN.mcap")
    try:
        rec = read_recording(path)
    except (OSError, ValueError) as error:
        raise ValueError(f"cannot read the road of {path}: {error}") from None
    for topic in (contract.ROAD_SAMPLE, contract.PLANT_ROAD):
        columns = rec.topics.get(topic)
        if columns is not None and len(columns["stamp_s"]):
            # Each time once: the road answers a repeated first clock with its first two samples again.
            stamps, first = np.unique(columns["stamp_s"], return_index=True)
            return TabulatedRoad(stamps - stamps[0], columns["position"][first, 0])  # realtime stamps: wall time
    raise ValueError(f"{path} has no {contract.ROAD_SAMPLE} or {contract.PLANT_ROAD} messages")


class RoadNode(Node):
    def __init__(self, **node_options):
        super().__init__("road", **node_options)
        profile = self.declare_parameter("profile", "step",
                                         ParameterDescriptor(dynamic_typing=True, read_only=True)).value
        RoadSettings(profile=profile)  # names an unknown profile before anything else
        values = declare_settings(self, RoadSettings, {"amplitude": RoadSettings.DEFAULT_AMPLITUDE.get(profile, 0.0)},
                                  skip=("profile",))
        self.settings = RoadSettings(profile=profile, **values)
        surface(self.settings)  # iso8608, file: build the road or read the file now, so a bad one fails at start-up
        recording = self.declare_parameter("recording", "").value
        self.table = load_recorded_road(recording) if profile == RECORDED else None
        timing = LoopSettings.pick(declare_settings(self, LoopSettings, only=("mode", "time_step")))
        mode, time_step = timing.mode, timing.time_step
        track = self.declare_parameter("track", "").value
        self.polls_in_lockstep = not track  # one road per track (full car): too many pollers (polling.py)
        if track not in ("", "left", "right"):
            raise ValueError(f"track must be '', left or right, got {track!r}")
        self.mode = mode
        self.dt_ns = round(float(time_step) * 1e9)
        self.sampler = BlockSampler(self._heights, self.dt_ns)
        # The road's shape and timing are fixed once it runs: the recording's provenance and the metrics (a
        # step's height and start) are what the node was started with, so `ros2 param set` is refused.
        for name in (*RoadSettings.names(), "recording", "mode", "time_step", "track"):
            descriptor = copy.copy(self.describe_parameter(name)) if self.has_parameter(name) else None
            if descriptor is not None and not descriptor.read_only:
                descriptor.read_only = True
                self.set_descriptor(name, descriptor)

        qos = contract.loop_qos()
        self.sample_pub = JointStatePublisher(self, contract.road_sample_topic(track), qos,
                                              [f"{contract.ROAD_JOINT}_{track}" if track else contract.ROAD_JOINT], 1)
        self.plain_pub = Float64Publisher(self, contract.road_displacement_topic(track), qos)
        self.last_ns = None
        self.first_ns = None
        self.origin_ns = 0
        self._set_sim_time = None
        raw = polling.takes_raw(self)  # taken by spin_events, decoded here (loop_subscriptions.py)
        if mode == "lockstep":
            create_clock_subscription(self, contract.CLOCK, self.answer, qos, raw)
            self._set_sim_time = drive_sim_clock(self)  # the answering reader is the node's time source too
        else:
            create_joint_state_subscription(self, contract.PLANT_JOINT_STATES,
                                            lambda state: self.answer(state.stamp_ns),
                                            qos, raw)
        self.get_logger().info(f"{mode} road: {self.settings}")

    def answer(self, time_ns: int) -> None:
        if self.last_ns is not None and self.mode == "lockstep" and time_ns <= self.first_ns < self.last_ns:
            # Back to the first clock after a run went on: a new plant's run (one writer's clocks never go
            # back). Answer it as a first clock; otherwise it would be taken for an old clock, and never answered.
            self.last_ns = None
            self.sampler.reset()
        if self.last_ns is None:
            self.origin_ns = time_ns if self.mode == "realtime" else 0
            self.first_ns = time_ns
            self.publish(time_ns)
        elif time_ns == self.first_ns == self.last_ns:
            # The plant repeats its first clock when our first answer did not arrive (the answer
            # went out before our writer matched its reader): send both samples again.
            self.publish(time_ns)
        elif time_ns <= self.last_ns:
            return  # an old clock: already answered
        self.last_ns = time_ns
        self.publish(time_ns + self.dt_ns)
        if self._set_sim_time is not None:
            self._set_sim_time(time_ns)

    def _heights(self, time_s):
        return self.table.height(time_s) if self.table is not None else road_height(self.settings, time_s)

    def height(self, time_ns: int) -> float:
        """The road at time_ns: lockstep steps from the block sampler (sampling.py), other times one by one."""
        offset = time_ns - self.origin_ns
        if self.mode != "lockstep" or offset < 0 or offset % self.dt_ns:
            return float(self._heights(offset * 1e-9))
        return self.sampler.height(offset // self.dt_ns)

    def publish(self, time_ns: int) -> None:
        height = self.height(time_ns)
        self.sample_pub.publish(time_ns, (height,))
        self.plain_pub.publish(height)


def main(args=None):
    raise SystemExit(run_node(RoadNode, args))


if __name__ == "__main__":
    main()
