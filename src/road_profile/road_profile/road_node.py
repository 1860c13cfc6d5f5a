"""road_node: publishes the road height the plant will drive over.

Lockstep: each /clock t_k is answered with the sample for t_k + dt (and, for
the first clock, also t_k), because the plant's first-order hold needs both
ends of a step. Realtime: the same answer is triggered by each plant state,
with time measured from the first state's stamp.

With the parameter `track` (left or right) the node is one side's road of a full car and
publishes on /road/<track>/sample and /road/<track>/displacement instead.

With preview_time > 0 each answer also goes out as the road ahead from its time on, on /road/preview
(/road/<track>/preview): what a preview sensor reports (preview.py: its delay and noise).
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

from rclpy.node import Node

from quartercar_common import contract, polling
from quartercar_common.loop_publishers import Float64Publisher, JointStatePublisher
from quartercar_common.loop_subscriptions import create_clock_subscription, create_joint_state_subscription
from quartercar_common.node_support import declare_settings, drive_sim_clock, run_node
from quartercar_common.settings import SettingSpec
from road_profile.preview import PreviewSettings, RoadPreview
from road_profile.roads import ProfileError, pick_road, road_height, road_node_specs
from road_profile.sampling import BlockSampler


@dataclass(frozen=True)
class DeclaredSpecs:
    """declare_settings' view of road_node_specs (what the node declares)."""

    items: tuple[SettingSpec, ...]
    error = ProfileError

    def specs(self) -> tuple[SettingSpec, ...]:
        return self.items


class RoadNode(Node):
    def __init__(self, **node_options):
        super().__init__("road", **node_options)
        # The profile first (an unknown one is named before anything else), then what it declares.
        profile = declare_settings(self, DeclaredSpecs(road_node_specs("step")[:1]))["profile"]
        specs = road_node_specs(profile)
        values = declare_settings(self, DeclaredSpecs(specs[1:]))
        # The road is built now (an iso8608 realization, a file read), so a bad one fails at start-up.
        self.road = pick_road(profile, values)
        mode, time_step, track = values["mode"], values["time_step"], values["track"]
        self.polls_in_lockstep = not track  # one road per track (full car): too many pollers (polling.py)
        self.mode = mode
        self.dt_ns = round(float(time_step) * 1e9)
        self.sampler = BlockSampler(self._heights, self.dt_ns)
        # The road's shape and timing are fixed once it runs: the recording's provenance and the metrics (a
        # step's height and start) are what the node was started with, so `ros2 param set` is refused.
        for name in (spec.name for spec in specs):
            descriptor = copy.copy(self.describe_parameter(name)) if self.has_parameter(name) else None
            if descriptor is not None and not descriptor.read_only:
                descriptor.read_only = True
                self.set_descriptor(name, descriptor)

        qos = contract.loop_qos()
        self.sample_pub = JointStatePublisher(self, contract.road_sample_topic(track), qos,
                                              [f"{contract.ROAD_JOINT}_{track}" if track else contract.ROAD_JOINT], 1)
        self.plain_pub = Float64Publisher(self, contract.road_displacement_topic(track), qos)
        self.preview = RoadPreview(self._heights, self.dt_ns, PreviewSettings.pick(values))
        self.preview_pub = JointStatePublisher(self, contract.road_preview_topic(track), qos,
                                               [contract.ROAD_PREVIEW_JOINT], self.preview.steps + 1) \
            if self.preview.active else None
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
        self.get_logger().info(f"{mode} {profile} road: {getattr(self.road, 'parameters', values)}")

    def answer(self, time_ns: int) -> None:
        if self.last_ns is not None and self.mode == "lockstep" and time_ns <= self.first_ns < self.last_ns:
            # Back to the first clock after a run went on: a new plant's run (one writer's clocks never go
            # back). Answer it as a first clock; otherwise it would be taken for an old clock, and never answered.
            self.last_ns = None
            self.sampler.reset()
            self.preview.reset()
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
        return road_height(self.road, time_s)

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
        if self.preview_pub is not None:
            self.preview_pub.publish(time_ns, self.preview.heights(round((time_ns - self.origin_ns) / self.dt_ns)))


def main(args=None):
    raise SystemExit(run_node(RoadNode, args))


if __name__ == "__main__":
    main()
