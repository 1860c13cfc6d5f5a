"""The common shape of a controller node: plant state in, force out.

Each answer is published twice: on /actuator/force (std_msgs/Float64, the
public contract) and on /actuator/force_stamped with the stamp of the state
it answers and this node's name, which is how the lockstep plant ties it to
its step and picks the active controller among several.

A node knows it drives the actuator when the force the plant reports as
applied (effort[0]) is one of its own recent answers. Otherwise it is on
standby and, for a bumpless switch, follows the applied force.

Every state gets an answer, also from a controller slower than the plant
(control_period > 0): between its updates it re-sends the force it holds
(a zero-order hold), because the lockstep plant waits for an answer per step.
A controller that needs the road height (needs_road) pairs each state with
the /plant/road sample of the same stamp before it answers. One with a preview_time also gets the road
ahead, /road/preview of the same stamp (lockstep: the state waits for it; realtime: the newest, shifted to
the state's time), resampled to its control period; a rear corner's, its track's `wheelbase_delay` older
(PreviewPairing). Every force computed, its compute time goes out on
/actuator/compute_time (after the force).

With the parameter `corner` (front, rear, front_left ...) the node controls one corner of a half
or full car: it reads that corner's body and wheel joints (body_<corner>, wheel_<corner>) from
/plant/joint_states (and road_<corner> from /plant/road) and answers on
/actuator/<corner>/force(_stamped). The controller then sees the corner as if it were a quarter car.

The node hosts any registered controller (interface.py): `-p controller:=NAME` picks it, its Parameters
become the node's parameters (changed live, validated by the controller's own dataclass), and
`pid_controller`, `lqr_controller`, ... are this node with their controller preselected.
"""
from __future__ import annotations

import dataclasses
import itertools
import re
import signal
import sys
import time
from collections import OrderedDict, deque

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from quartercar_common import contract, polling
from quartercar_common.cdr import JointStateFields
from quartercar_common.loop_publishers import Float64Publisher, JointStatePublisher
from quartercar_common.loop_subscriptions import create_joint_state_subscription
from quartercar_common.node_support import (
    EXIT_BAD_INPUT,
    StartupError,
    declare_settings,
    run_node,
    settings_guard,
    shutdown,
)
from quartercar_common.settings import SettingSpec
from quartercar_controller import built_in
from quartercar_controller.interface import (
    ControllerNotFound,
    Hosted,
    State,
    controller_class,
    make_parameters,
    parameter_specs,
)
from quartercar_controller.schedule import DEFAULT_CONTROLLER, HOST_PARAMETERS, ControlSchedule
from road_profile.preview import moved_preview, preview_steps

PAIRING_DEPTH = 1000  # states or road samples kept while their partner is on its way
PREVIEW_MATCH_S = 5.0  # how long the first state waits for a /road/preview publisher to be matched
CORNER_NAME = re.compile(r"|[a-z]+(_[a-z]+)?")


def requested_controller(cli_args: list[str] | None) -> str | None:
    """The value of `-p controller:=NAME` among ROS arguments, if given (it names the node by default)."""
    for arg in cli_args or ():
        if arg.startswith("controller:="):
            return arg.partition(":=")[2]
    return None


class ControllerNode(Node):
    """One controller of the registry between /plant/joint_states and /actuator/force."""

    def __init__(self, controller: str | None = None, **node_options):
        name = requested_controller(node_options.get("cli_args")) or controller or DEFAULT_CONTROLLER
        super().__init__(f"{name}_controller", **node_options)
        hosting = declare_settings(self, SpecList(HOST_PARAMETERS), {"controller": name})
        name, corner = hosting["controller"], hosting["corner"]
        try:
            cls = controller_class(name)
        except ControllerNotFound as error:  # a bad -p controller:=NAME: run_node's one line and exit 2
            raise StartupError(str(error)) from None
        self.needs_road = bool(getattr(cls, "needs_road", False))
        if not CORNER_NAME.fullmatch(corner):
            raise ValueError(f"corner must be '' or a corner name such as front or rear_left, got {corner!r}")
        self.corner = corner
        # Busy-polling pays for one controller, not for one per corner: 7 pollers on 2 cores lose (polling.py).
        self.polls_in_lockstep = not corner
        self.exit_code = 0
        self._joints = (contract.body_corner_joint(corner), contract.wheel_corner_joint(corner))
        self._indices = None  # of the corner's joints, found by name in the first state
        self._road_index = None if corner else 0
        qos = contract.loop_qos()
        self.force_pub = Float64Publisher(self, contract.actuator_force_topic(corner), qos)
        # name[0] says who answered: the plant applies only the active controller's forces.
        self.stamped_pub = JointStatePublisher(self, contract.actuator_force_stamped_topic(corner), qos,
                                               [self.get_name()], position=0, effort=1)
        self.recent = deque(maxlen=64)  # own answers; realtime applies one a few steps late
        self.schedule = ControlSchedule(hosting["control_period"])
        time_step = hosting["time_step"]
        specs = parameter_specs(cls)
        values = declare_settings(self, SpecList(specs))
        # A slower controller works at its own period (a PID integrates over it, an LQR is designed at it).
        self.controller = Hosted(cls, make_parameters(cls, values), self.control_period or time_step)
        self.parameters = values
        self.time_step = time_step
        self.compute_pub = Float64Publisher(self, contract.actuator_compute_time_topic(corner), qos)
        settings_guard(self, tuple(spec.name for spec in specs), self._change)
        self.get_logger().info(f"{name}: {self.controller.controller.__class__.__name__} {values}")
        self.held = 0.0
        raw = polling.takes_raw(self)  # taken by spin_events, decoded here (loop_subscriptions.py)
        self.ahead = None
        delay = hosting["wheelbase_delay"] if corner.startswith("rear") else 0.0
        if self.controller.preview_time > 0 and delay < 0:
            self.get_logger().warning("a rear corner's controller runs without the road preview (state.preview ()): "
                                      "wheelbase_delay is not given")
        elif self.controller.preview_time > 0:
            # A rear wheel meets its track's road a wheelbase delay after the front one: in whole steps, as the
            # offline engine delays it (quartercar_analysis.offline.corner_track).
            self.ahead = PreviewPairing(self, corner, qos, raw, preview_steps(delay, time_step))
        if not self.needs_road:
            create_joint_state_subscription(self, contract.PLANT_JOINT_STATES, self._on_state, qos, raw)
            return
        self._roads: dict[int, float] = {}
        self._parked: dict[int, JointStateFields] = {}
        road = create_joint_state_subscription(self, contract.PLANT_ROAD, self._on_road, qos, raw)

        # Subscribe to the states only once the road is matched: the plant starts when its states have
        # readers, and a road sample lost to a late match would leave a state unanswered. The road ahead too,
        # for PREVIEW_MATCH_S at most (a road node may send none).
        give_up = time.monotonic() + PREVIEW_MATCH_S

        def subscribe_states():
            ahead = self.ahead is None or self.ahead.subscription.get_publisher_count() > 0
            if road.get_publisher_count() > 0 and (ahead or time.monotonic() > give_up):
                self.destroy_timer(timer)
                create_joint_state_subscription(self, contract.PLANT_JOINT_STATES, self._on_state, qos, raw)
        # steady clock: with use_sim_time a ROS-time timer would wait for a /clock that waits for us
        timer = self.create_timer(0.02, subscribe_states, clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def control_period(self) -> float:
        return self.schedule.control_period

    def _change(self, changes: dict) -> None:
        values = {**self.parameters, **changes}
        self.controller.set_parameters(make_parameters(self.controller.cls, values))  # ValueError refuses
        self.parameters = values

    def _refuse(self, message: str) -> None:
        """A wiring error seen in a message: one line, exit code 2, no traceback from the executor."""
        print(f"{self.get_name()}: error: {message}", file=sys.stderr, flush=True)
        self.exit_code = EXIT_BAD_INPUT
        shutdown.request(signal.SIGTERM)  # stop the spin loop as a terminate would

    def _corner_view(self, state: JointStateFields) -> JointStateFields | None:
        """The corner's [body, wheel] joints as a quarter car's state (a new message: it may be parked)."""
        if self._indices is None:
            try:
                self._indices = tuple(list(state.name).index(joint) for joint in self._joints)
            except ValueError:
                return self._refuse(f"corner {self.corner!r}: the plant's state has no joints "
                                    f"{' and '.join(self._joints)} (is the plant a half or full car?)")
        body, wheel = self._indices
        pick = lambda values: (values[body], values[wheel]) if values else ()
        return JointStateFields(state.stamp_ns, [contract.BODY_JOINT, contract.WHEEL_JOINT], pick(state.position),
                                pick(state.velocity), pick(state.effort))

    def _on_state(self, state: JointStateFields) -> None:
        if self.exit_code:
            return
        if self.corner:
            state = self._corner_view(state)
            if state is None:
                return
        elif state.name and state.name[0] == contract.BODY_HEAVE:
            return self._refuse("the plant is a half or full car: run one controller per corner (corner:=front ...)")
        if len(state.position) < 2:
            return self._refuse(f"{contract.PLANT_JOINT_STATES} with {len(state.position)} position(s): a quarter "
                                f"car's state is [body, wheel]")
        if not self.needs_road:
            self._answer(state, 0.0)
            return
        stamp = state.stamp_ns
        road = self._roads.pop(stamp, None)
        if road is None:
            self._keep(self._parked, stamp, state)  # its road sample is still on its way
        else:
            self._answer(state, road)

    def _on_road(self, msg: JointStateFields) -> None:
        if not msg.position or self.exit_code:
            return
        if self._road_index is None:  # a corner's own road: road_<corner> of the half or full car
            name = f"{contract.ROAD_JOINT}_{self.corner}"
            if name not in msg.name:
                return self._refuse(f"corner {self.corner!r}: the plant's road has no joint {name}")
            self._road_index = list(msg.name).index(name)
        road_height = msg.position[self._road_index]
        stamp = msg.stamp_ns
        for older in sorted(s for s in self._parked if s < stamp):
            # Its road sample was lost (a subscription matched late): answer with the newest road rather
            # than never, which would stall a lockstep plant until its answer_timeout.
            self.get_logger().warning("no /plant/road sample for a state: answered with the next one",
                                      throttle_duration_sec=1.0)
            self._answer(self._parked.pop(older), road_height)
        state = self._parked.pop(stamp, None)
        if state is None:
            self._keep(self._roads, stamp, road_height)
        else:
            self._answer(state, road_height)

    @staticmethod
    def _keep(table: dict, stamp: int, value) -> None:
        table[stamp] = value
        if len(table) > PAIRING_DEPTH:  # partners that never came (realtime drops): forget the oldest
            del table[min(table)]

    def _answer(self, state: JointStateFields, road: float) -> None:
        if self.ahead is not None:
            self.ahead.when_ready(state, road, self._answer_with)
            return
        self._answer_with(state, road, ())

    def _answer_with(self, state: JointStateFields, road: float, preview: tuple) -> None:
        x1, x2 = state.position[0], state.position[1]
        v1, v2 = (state.velocity[0], state.velocity[1]) if len(state.velocity) >= 2 else (0.0, 0.0)
        applied = state.effort[0] if state.effort else None
        computed = self.schedule.due(state.stamp_ns)
        if computed:
            ahead = self.controller.preview_of(preview, self.time_step) if preview else ()
            now = State(state.stamp_ns * 1e-9, x1, x2, v1, v2, road, ahead)
            driving = applied is None or not self.recent or applied in self.recent
            self.held = self.controller.command(now) if driving else self.controller.standby(now, applied)
        force = self.held
        self.recent.append(force)
        self.stamped_pub.publish(state.stamp_ns, (), effort=(force,))
        self.force_pub.publish(force)
        if computed:
            self.compute_pub.publish(self.controller.last_compute_time_s)


class PreviewPairing:
    """The road ahead of each state from its track's /road/preview: the preview stamped delay_steps before the state
    (a front corner's: its own stamp; a rear corner's: its track's a wheelbase delay late), moved by what it misses.
    Lockstep: the state waits for that preview, as it does for its road sample; before the run has one that old,
    the first, moved back (road_profile.preview.RoadPreview's rule, the offline engine's). Realtime: the newest at or
    before it, moved on (or the oldest, moved back). It keeps delay_steps + PAIRING_DEPTH previews at most, in stamp
    order (one road node sends them)."""

    def __init__(self, node: ControllerNode, corner: str, qos, raw: bool, delay_steps: int = 0):
        self.node = node
        self.lockstep = bool(node.get_parameter("use_sim_time").value)
        self.previews: OrderedDict[int, tuple] = OrderedDict()  # stamp -> heights, in arrival (stamp) order
        self.parked: dict[int, tuple] = {}  # the preview's stamp awaited -> (state, road)
        self.step_ns = round(node.time_step * 1e9)
        self.delay_ns = delay_steps * self.step_ns
        self.depth = delay_steps + PAIRING_DEPTH
        self.first_ns: int | None = None  # the run's first state: lockstep, the oldest preview a state waits for
        track = corner.split("_")[1] if "_" in corner else ""  # a corner's road ahead: its track's
        self.topic = contract.road_preview_topic(track)
        self.subscription = create_joint_state_subscription(node, self.topic, self._on_preview, qos, raw)

    def _on_preview(self, msg: JointStateFields) -> None:
        stamp = msg.stamp_ns
        if self.previews and stamp < next(reversed(self.previews)):  # time went back: a new run (or its start again)
            self.previews.clear()
        self.previews[stamp] = tuple(msg.position)
        while len(self.previews) > self.depth:
            self.previews.popitem(last=False)
        for awaited in sorted(s for s in self.parked if s <= stamp):  # older: its preview was lost
            state, road = self.parked.pop(awaited)
            self.node._answer_with(state, road, self._ahead_of(state.stamp_ns))

    def _ahead_of(self, stamp: int) -> tuple:
        """The newest preview at or before stamp - delay (else the oldest), moved to it; the older ones forgotten."""
        previews, wanted = self.previews, stamp - self.delay_ns
        if not previews:
            return ()
        while len(previews) > 1:
            oldest, second = itertools.islice(previews, 2)
            if second > wanted:
                break
            del previews[oldest]
        given, heights = next(iter(previews.items()))
        return moved_preview(heights, round((wanted - given) / self.step_ns))

    def when_ready(self, state: JointStateFields, road: float, answer) -> None:
        stamp = state.stamp_ns
        if not self.lockstep:
            return answer(state, road, self._ahead_of(stamp))
        if self.first_ns is None or stamp < self.first_ns:
            self.first_ns = stamp
        awaited = max(stamp - self.delay_ns, self.first_ns)
        if awaited in self.previews:
            return answer(state, road, self._ahead_of(stamp))
        if self.subscription.get_publisher_count() > 0:
            return ControllerNode._keep(self.parked, awaited, (state, road))
        # a road node without preview_time: waiting would stall the plant
        self.node.get_logger().warning(f"no {self.topic} publisher: answered without the road ahead",
                                       throttle_duration_sec=5.0)
        answer(state, road, ())


@dataclasses.dataclass(frozen=True)
class SpecList:
    """declare_settings' view of a controller's parameter specs (a plain dataclass's too)."""

    items: tuple[SettingSpec, ...]

    def specs(self) -> tuple[SettingSpec, ...]:
        return self.items


def main(args=None):
    """Run the node: every executable is this one. `pid_controller`, `lqr_controller`, ... preselect their
    controller by their name (built_in.py); `-p controller:=NAME` among the arguments wins over it."""
    args = sys.argv if args is None else args
    chosen = requested_controller(args) or (built_in.controller_of_executable(args[0]) if args else None)
    raise SystemExit(run_node(lambda: ControllerNode(chosen), args))


if __name__ == "__main__":
    main()
