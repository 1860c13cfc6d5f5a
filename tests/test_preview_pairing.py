"""A rear corner's controller node pairs each state with its track's road ahead a wheelbase delay late (here 3 steps):
lockstep, the preview of that stamp (waiting for it), before the run has one that old the first moved back; realtime,
the newest at or before it moved on; and it keeps no more than the delay and PAIRING_DEPTH previews. The previews
are fed to the node's own callbacks, so the pairing is seen without the timing of a run."""
import time

import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from quartercar_common import contract
from quartercar_common.cdr import JointStateFields
from quartercar_controller.controller_node import PAIRING_DEPTH, ControllerNode

MS = 1_000_000


@pytest.fixture(autouse=True)
def ros(rclpy_initialised):
    return rclpy_initialised


def heights(step: int) -> tuple:
    """The preview stamped at `step`: 6 heights (5 ms ahead) that say which step and offset they are."""
    return tuple(float(10 * step + i) for i in range(6))


def rear_node(lockstep: bool) -> ControllerNode:
    return ControllerNode("lq_preview", parameter_overrides=[
        Parameter("corner", value="rear"), Parameter("wheelbase_delay", value=0.003),
        Parameter("preview_time", value=0.005), Parameter("use_sim_time", value=lockstep)])


class Pairing:
    def __init__(self, node: ControllerNode):
        self.node, self.answers = node, []
        node._answer_with = lambda state, road, preview: self.answers.append((state.stamp_ns // MS, preview))

    def preview(self, step: int) -> None:
        self.node.ahead._on_preview(JointStateFields(step * MS, [contract.ROAD_PREVIEW_JOINT], heights(step), (), ()))

    def state(self, step: int) -> None:
        state = JointStateFields(step * MS, ["body", "wheel"], (0.0, 0.0), (0.0, 0.0), ())
        self.node.ahead.when_ready(state, 0.0, self.node._answer_with)


def test_realtime_the_newest_preview_at_or_before_the_delay_moved_on():
    node = rear_node(lockstep=False)
    try:
        run = Pairing(node)
        for step in range(6):
            run.preview(step)
        run.state(1)   # its track's preview 2 steps before the first one: the first, moved back
        run.state(5)   # preview 2 exactly
        run.preview(8)  # 6, 7 lost
        run.state(11)  # wants 8
        run.preview(10)  # 9 lost
        run.state(12)  # wants 9: 8, moved on one step
        assert run.answers == [(1, (0.0, 0.0, 0.0, 1.0, 2.0, 3.0)), (5, heights(2)), (11, heights(8)),
                               (12, heights(8)[1:])]
        for step in range(20, 5020):  # previews and no state: the memory is bounded
            run.preview(step)
        assert len(node.ahead.previews) == 3 + PAIRING_DEPTH
        run.preview(0)  # time went back: a new run, whose first preview is the only one there is
        run.state(1)
        assert list(node.ahead.previews) == [0] and run.answers[-1] == (1, (0.0, 0.0, 0.0, 1.0, 2.0, 3.0))
    finally:
        node.destroy_node()


def test_lockstep_the_preview_of_the_delayed_stamp_and_before_it_the_first_moved_back():
    node = rear_node(lockstep=True)
    road = node.create_publisher(JointState, contract.ROAD_PREVIEW, contract.loop_qos())  # a road node is there
    try:
        deadline = time.monotonic() + 5.0
        while node.ahead.subscription.get_publisher_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        run = Pairing(node)
        run.preview(0)
        run.preview(1)
        run.state(0)
        run.state(2)
        run.state(4)
        run.state(6)  # waits for preview 3
        run.preview(2)
        assert [step for step, _ in run.answers] == [0, 2, 4]
        run.preview(3)
        assert run.answers == [(0, (0.0, 0.0, 0.0, 0.0, 1.0, 2.0)), (2, (0.0, 0.0, 1.0, 2.0, 3.0, 4.0)),
                               (4, heights(1)), (6, heights(3))]
    finally:
        node.destroy_publisher(road)
        node.destroy_node()
