"""plant_node: the quarter, half or full car integrated at a fixed time step, in lockstep or real time.

The node only moves data: the step sequence is PlantEngine (engine.py), the physics QuarterCar
(model.py) or VehiclePlant (vehicles.py). The node is the engine's transport: its publishers,
subscriptions and executor, and the timing of the waits. A half or full car has one answer buffer per
corner (force) and per track (road); the quarter car is the one-corner case on the original topics.
See the package README for topics and parameters.
"""
from __future__ import annotations

import json
import time

from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import TimeReference
from std_msgs.msg import Empty, Float64, String

from quartercar_common import contract, intra_process
from quartercar_common.cdr import JointStateFields
from quartercar_common.loop_publishers import ClockPublisher, ImuPublisher, JointStatePublisher
from quartercar_common.loop_subscriptions import create_joint_state_subscription
from quartercar_common.node_support import (
    REALTIME_TIMER_SLACK_NS,
    StartupError,
    declare_settings,
    run_node,
    set_timer_slack,
    settings_guard,
    shutdown,
)
from quartercar_common.polling import (
    IDLE_SPIN_S,
    POLL_WINDOW_S,
    SERVICE_SPIN_S,
    PendingWork,
    Poller,
    SelfTakenGroup,
    take_queued,
)
from quartercar_common.run_endpoints import RunEndpoints, graph_publishers
from quartercar_plant.actuator import ActuatorSettings
from quartercar_plant.description import robot_description
from quartercar_plant.engine import PlantEngine, RoadSilentError, StepMessages
from quartercar_plant.model import STANDARD_GRAVITY
from quartercar_plant.node_settings import PHYSICAL_PARAMETERS
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import AnswerBuffer, CornerChannel, LoopSettings, corner_node_name
from quartercar_plant.vehicles import ModelSettings, QuarterCarPlant, VehiclePlant

MATCH_SETTLE_S = 0.25       # peers seen this long before the start: their side of the match is done too
EVENTS_ACK_LIMIT_S = 5.0    # at the end: at most this long for the readers to acknowledge the last samples
EVENTS_ACK_SLICE_S = 0.05   # ... checking this often whether a signal came to end the wait
RECORDER_WAIT_LOG_S = 1.0   # lockstep: say so once the run has waited this long for a recorder


class PlantNode(Node):
    def __init__(self, **node_options):
        super().__init__("plant", **node_options)
        self.model = ModelSettings(**declare_settings(self, ModelSettings))
        # Only the chosen model's parameters are declared: a quarter car has no pitch inertia.
        self.params_class = PHYSICAL_PARAMETERS[self.model.model]
        physical = declare_settings(self, self.params_class)
        loop = LoopSettings(**declare_settings(self, LoopSettings))
        self.params = self.params_class(**physical)
        if self.model.model == "quarter":
            car = QuarterCarPlant(self.params, loop.time_step)
        else:
            car = VehiclePlant(self.model.model, self.params, loop.time_step, self.model.vehicle_speed)
        settings_guard(self, self.params_class.names(), self._change_physics)
        settings_guard(self, LoopSettings.names(), self._change_loop)
        settings_guard(self, ModelSettings.names(), self._change_model)
        # Hardware realism (off by default): the actuator between command and masses (one per corner),
        # the sensors' view (the quarter car's state only).
        actuator_settings = ActuatorSettings(**declare_settings(self, ActuatorSettings))
        sensor_settings = SensorSettings(**declare_settings(self, SensorSettings))
        self.logger = self.get_logger()
        self.engine = PlantEngine(car, loop, self, actuator_settings, sensor_settings)
        settings_guard(self, ActuatorSettings.names() + SensorSettings.names(), self._refuse_realism_change)

        qos = contract.loop_qos()
        self.clock_pub = ClockPublisher(self, contract.CLOCK, qos)
        joints, roads = car.joint_names(), car.road_names()
        self.state_pub = JointStatePublisher(self, contract.PLANT_JOINT_STATES, qos, joints, *[len(joints)] * 3)
        self.imu_pub = ImuPublisher(self, contract.PLANT_IMU, qos, frame_id=contract.BODY_JOINT)
        self.road_pub = JointStatePublisher(self, contract.PLANT_ROAD, qos, roads, len(roads), len(roads))
        self.events_pub = self.create_publisher(String, contract.PLANT_EVENTS, contract.latched_qos())
        # The model's URDF, latched as robot_state_publisher publishes it (RViz, Foxglove's 3D panel).
        self.description_pub = self.create_publisher(String, contract.ROBOT_DESCRIPTION, contract.latched_qos())
        self._publish_description()
        # With an actuator or sensor model the published state is a measurement: the truth goes here.
        self.truth_pub = (JointStatePublisher(self, contract.PLANT_TRUE_JOINT_STATES, qos, joints, *[len(joints)] * 3)
                          if self.engine.modelled else None)

        self._subscribe_answers(car, qos)
        self.start_requested = loop.autostart
        self.create_subscription(Empty, contract.PLANT_START, self._on_start, contract.latched_qos())
        # Lockstep flow control: recorders on sim time say how far they have got (source -> time in ns).
        self._recorded_ns: dict[str, int] = {}
        self._slowest_recorded_ns: int | None = None  # min of _recorded_ns, kept for the per-step check
        # read-only: the lag, in ns of sim time, at which the plant waits (None: never)
        self._unrecorded_limit_ns = loop.max_unrecorded_steps * self.engine.dt_ns or None
        self._published_ns = 0
        self.progress_sub = self.create_subscription(TimeReference, contract.RECORDER_PROGRESS, self._on_progress,
                                                     contract.progress_qos())
        self._road_exit = ""  # an orchestrator said the road's process exited: why, for the road_lost event

        # Taking answers needs an executor that does not queue an event per message (and one that serves raw
        # subscriptions); composed runs use the EventsExecutor.
        self.executor_ = SingleThreadedExecutor() if self.takes_answers else EventsExecutor()
        # Composed runs answer by direct call and across processes the plant takes its answers itself: either
        # way the executor serves services and parameters during a run, every SERVICE_SPIN_S (across processes
        # only when PendingWork sees work for it, or after IDLE_SPIN_S).
        self.executor_.add_node(self)
        self._poller = None
        self._next_service_spin = self._next_idle_spin = 0.0
        self._pending = PendingWork(self) if self.takes_answers else None  # the EventsExecutor queues its own
        self._busy_tail = loop.busy_wait

    def _subscribe_answers(self, car, qos) -> None:
        """The engine's buffers take the answers: one per corner (force), one per road track."""
        # Across processes the plant takes its answers from its readers and decodes them itself: busy-polled in
        # lockstep, from a wait set in real time (polling.py).
        self.takes_answers = not intra_process.active()
        raw = self.takes_answers
        # From the start the answers are the run's own publishers' alone (run_endpoints.py), and only the
        # Poller takes them: the executor would hand over a stranger's sample unchecked.
        self.endpoints = RunEndpoints(self.get_logger().warning)
        self._answers_group = SelfTakenGroup()
        self.loop_subscriptions = []
        for channel in self.engine.channels:
            self.loop_subscriptions += [
                create_joint_state_subscription(self, contract.actuator_force_stamped_topic(channel.corner),
                                                self._force_stamped_callback(channel), qos, raw,
                                                self._answers_group),
                self._plain_subscription(contract.actuator_force_topic(channel.corner),
                                         self._force_plain_callback(channel), qos)]
        for track, buffer in zip(car.tracks, self.engine.roads):
            self.loop_subscriptions += [
                create_joint_state_subscription(self, contract.road_sample_topic(track),
                                                self._road_sample_callback(buffer), qos, raw, self._answers_group),
                self._plain_subscription(contract.road_displacement_topic(track), self._road_plain_callback(buffer),
                                         qos)]
        # Across processes raw, and from the start taken by _take_exit_notes alone: a stranger's note must not
        # stop the run (composed, the EventsExecutor serves only typed subscriptions).
        self._exit_notes = (self.create_subscription(
            String, contract.NODE_EXITED, lambda data: self._on_node_exited(deserialize_message(data, String)),
            contract.latched_qos(), raw=True, callback_group=self._answers_group) if self.takes_answers else
            self.create_subscription(String, contract.NODE_EXITED, self._on_node_exited, contract.latched_qos()))

    def _plain_subscription(self, topic: str, callback, qos):
        """A plain Float64 twin: across processes raw, so that the Poller checks who sent each one."""
        if not self.takes_answers:
            return intra_process.create_subscription(self, Float64, topic, callback, qos)
        return self.create_subscription(Float64, topic, lambda data: callback(deserialize_message(data, Float64)),
                                        qos, raw=True, callback_group=self._answers_group)

    @property
    def loop(self) -> LoopSettings:
        return self.engine.loop

    @property
    def exit_code(self) -> int:
        return self.engine.exit_code

    # parameter changes -------------------------------------------------
    def _change_physics(self, changes: dict) -> None:
        params = self.params.replace(**changes)  # raises ParameterError (a ValueError)
        self.engine.car.set_parameters(params)   # a half or full car refuses a new wheelbase
        self.params = params
        self._publish_description()

    def _publish_description(self) -> None:
        self.description_pub.publish(String(data=robot_description(self.model.model, self.params,
                                                                   self.engine.loop.divergence_limit)))

    def _change_loop(self, changes: dict) -> None:
        if {"time_step", "mode", "switch_schedule"} & set(changes):
            raise ValueError("time_step, mode and switch_schedule are fixed once the plant runs")
        loop = self.loop.replace(**changes)  # validates every change before any takes effect
        target = changes.get("active_controller")
        if target is not None:
            if not target:
                raise ValueError("active_controller must name a controller node")
            if target.lstrip("/") not in self.get_node_names():
                raise ValueError(f"active_controller: no node '{target.lstrip('/')}' in this ROS domain")
        self.engine.set_loop(loop)
        if "divergence_limit" in changes:  # the URDF's joint limits
            self._publish_description()
        if target is not None:
            self._admit_controller(target.lstrip("/"))
            self.engine.select(target)  # takes effect at the next step boundary

    def _admit_controller(self, node: str) -> None:
        """A controller the run is told to switch to is one of its own, also if it started after the run."""
        for channel in self.engine.channels:
            topics = [s.topic_name for s in self.loop_subscriptions if s.topic_name in (
                contract.actuator_force_stamped_topic(channel.corner), contract.actuator_force_topic(channel.corner))]
            self.endpoints.admit(graph_publishers(self, topics, corner_node_name(node, channel.corner)))

    def _change_model(self, changes: dict) -> None:
        raise ValueError("model and vehicle_speed are fixed once the plant runs")

    @staticmethod
    def _refuse_realism_change(changes: dict) -> None:
        raise ValueError(f"{', '.join(sorted(changes))}: the actuator and sensor models are fixed once the plant runs")

    # subscriptions -----------------------------------------------------
    @staticmethod
    def _force_stamped_callback(channel: CornerChannel):
        forces, selector = channel.forces, channel.selector

        def on_force_stamped(answer: JointStateFields) -> None:
            forces.stamped_seen = True
            if not selector.accepts(answer.name[0] if answer.name else ""):
                return  # another controller: warm, tracking, not driving
            if answer.effort:
                forces.put(answer.stamp_ns, answer.effort[0])
        return on_force_stamped

    @staticmethod
    def _force_plain_callback(channel: CornerChannel):
        forces = channel.forces
        return lambda msg: forces.put_plain(msg.data)

    @staticmethod
    def _road_sample_callback(buffer: AnswerBuffer):
        def on_road_sample(sample: JointStateFields) -> None:
            buffer.stamped_seen = True
            if sample.position:
                buffer.put(sample.stamp_ns, sample.position[0])
        return on_road_sample

    @staticmethod
    def _road_plain_callback(buffer: AnswerBuffer):
        return lambda msg: buffer.put_plain(msg.data)

    def _on_start(self, _msg: Empty) -> None:
        self.start_requested = True

    def _on_progress(self, msg: TimeReference) -> None:
        self._recorded_ns[msg.source] = contract.stamp_to_ns(msg.time_ref)
        self._slowest_recorded_ns = min(self._recorded_ns.values())

    def _on_node_exited(self, msg: String) -> None:
        try:
            note = json.loads(msg.data)
            run_id, node, code = note["run_id"], str(note["node"]).lstrip("/"), note.get("code")
        except (ValueError, KeyError, TypeError):
            return
        if self.loop.mode != "lockstep" or run_id != self.loop.run_id:  # realtime: the watchdog's job
            return
        why = f"{node} exited with code {code}"
        roads = {info.node_name for s in self.loop_subscriptions if s.topic_name.startswith("/road/")
                 for info in self.get_publishers_info_by_topic(s.topic_name)}
        if node in roads:
            self._road_exit = why
        self.engine.controller_exited(node, why)

    # the engine's transport ----------------------------------------------
    def stop_requested(self) -> bool:
        return shutdown.requested

    def publish_step(self, time_ns: int, messages: StepMessages) -> None:
        self._published_ns = time_ns
        if self.truth_pub is not None:
            self.truth_pub.publish(time_ns, messages.true_position, messages.true_velocity, messages.true_effort)
        self.state_pub.publish(time_ns, messages.position, messages.velocity, messages.effort())
        heave_acceleration, roll_rate, pitch_rate = messages.imu()
        # REP 145: the acceleration includes g; REP 103: x forward, y left (a quarter car has no rates).
        self.imu_pub.publish(time_ns, (roll_rate, pitch_rate, 0.0), (0.0, 0.0, heave_acceleration + STANDARD_GRAVITY))
        self.road_pub.publish(time_ns, messages.road, messages.road_velocity())

    def publish_clock(self, time_ns: int) -> None:
        self.clock_pub.publish(time_ns)

    def wait(self, answered, timeout: float) -> bool:
        # Across processes the answers are busy-polled for a moment before the Poller waits (polling.py).
        if self._poller is None:
            return self.wait_for(lambda: answered() or bool(self._road_exit), timeout) and answered()
        if self._poller.poll(answered, POLL_WINDOW_S):
            return True
        deadline = time.monotonic() + timeout
        while not (answered() or self._road_exit):
            left = deadline - time.monotonic()
            if shutdown.requested or left < 0:
                return False
            self._poller.wait(min(0.05, left))
            self.executor_.spin_once(timeout_sec=0.0)  # the recorders' progress, services
            self._take_exit_notes()
        return answered()

    def _take_exit_notes(self) -> None:
        """An orchestrator's notes that a node exited, from the run's own orchestrator alone (run_endpoints.py)."""
        if not self._answers_group.taken:
            return
        for data, info in take_queued(self._exit_notes, 10, origin=True):
            if self.endpoints.accepts(contract.NODE_EXITED, info["publisher_gid"]):
                self._on_node_exited(deserialize_message(data, String))

    def silence_reason(self) -> str:
        return self._road_exit

    def wait_until(self, deadline: float) -> None:
        busy_tail = self._busy_tail
        if self._poller is not None and deadline - time.monotonic() > self.loop.time_step / 2:
            self._serve_services()  # early in the period, where the executor's spin delays no step
        received = False
        while True:  # receive while waiting; leave a busy-wait tail for precision
            remaining = deadline - time.monotonic()
            if remaining <= busy_tail:
                if not received:  # behind schedule: still take what has arrived, or nothing ever would
                    self._receive_for(0.0)
                break
            self._receive_for(remaining - busy_tail)
            received = True
        while time.monotonic() < deadline:
            pass

    def _receive_for(self, seconds: float) -> None:
        if self._poller is None:
            self.spin_for(seconds)
        else:
            self._poller.wait(seconds)

    def _serve_services(self) -> None:
        now = time.monotonic()
        if now >= self._next_service_spin:
            if self._pending is None or now >= self._next_idle_spin or self._pending.ready():
                self.executor_.spin_once(timeout_sec=0.0)
                self._next_idle_spin = now + IDLE_SPIN_S
            self._take_exit_notes()
            self._next_service_spin = time.monotonic() + SERVICE_SPIN_S

    def between_steps(self) -> None:
        self._serve_services()
        if self._slowest_recorded_ns is not None and self._unrecorded_limit_ns is not None \
                and self._published_ns - self._slowest_recorded_ns > self._unrecorded_limit_ns:
            self._wait_for_recorders()

    def _unrecorded_steps(self) -> int:
        return (self._published_ns - self._slowest_recorded_ns) // self.engine.dt_ns

    def _wait_for_recorders(self) -> None:
        """Lockstep: a recorder that has fallen max_unrecorded_steps behind (stopped, starved) pauses the run
        until it catches up, instead of losing what its DDS history can no longer hold. A recorder whose
        publisher is gone is forgotten."""
        since, said = time.monotonic(), False
        while self._unrecorded_steps() > self.loop.max_unrecorded_steps and not shutdown.requested:
            if self.progress_sub.get_publisher_count() < len(self._recorded_ns):
                self._recorded_ns.clear()  # a recorder left: follow the others from their next progress
                self._slowest_recorded_ns = None
                return
            if not said and time.monotonic() - since > RECORDER_WAIT_LOG_S:
                said = True
                self.logger.warning(f"waiting for the recorder: {self._unrecorded_steps()} steps not recorded yet")
            self.spin_for(0.05)
        if said:
            self.logger.info(f"the recorder caught up after {time.monotonic() - since:.1f} s")

    def now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def event(self, name: str, **fields) -> None:
        if name == contract.FINISHED:
            fields["foreign_messages"] = self.endpoints.total
        self.events_pub.publish(String(data=json.dumps({"event": name, "run_id": self.loop.run_id, **fields})))

    def destroy_node(self):
        # The executor goes first: left to the garbage collector, it may destroy its guard condition after
        # rclpy's context has shut down, and print a traceback as the process exits.
        executor = getattr(self, "executor_", None)  # None: __init__ failed before it was made
        if executor is not None:
            executor.shutdown(timeout_sec=0.0)
        return super().destroy_node()

    # the run ---------------------------------------------------------------
    def spin_for(self, seconds: float) -> None:
        self.executor_.spin_once(timeout_sec=max(0.0, seconds))

    def wait_for(self, predicate, timeout: float | None) -> bool:
        deadline = None if timeout is None else time.monotonic() + timeout
        while not predicate():
            if shutdown.requested or (deadline is not None and time.monotonic() > deadline):
                return False
            self.spin_for(0.05 if deadline is None else min(0.05, deadline - time.monotonic()))
        return True

    def wait_for_peers(self) -> None:
        """Start once a controller and a road are matched and, if asked, a start message came."""
        channels, tracks = self.engine.channels, self.engine.car.tracks

        def publishers(*topics) -> int:
            return sum(s.get_publisher_count() for s in self.loop_subscriptions if s.topic_name in topics)

        def ready():
            have_force = all(publishers(contract.actuator_force_topic(c.corner),
                                        contract.actuator_force_stamped_topic(c.corner)) for c in channels)
            have_road = all(publishers(contract.road_sample_topic(t), contract.road_displacement_topic(t))
                            for t in tracks)
            watched = self.state_pub.get_subscription_count() >= self.loop.min_state_subscribers
            clocked = self.loop.mode == "realtime" or self.clock_pub.get_subscription_count() > 0
            if not (have_force and have_road and watched and clocked):
                peers_since[0] = None
                return False
            # Matching is per direction: we see the road's writer before its writer sees our reader.
            # Give the other side MATCH_SETTLE_S to catch up, or the first answers are lost.
            peers_since[0] = peers_since[0] or time.monotonic()
            return self.start_requested and time.monotonic() - peers_since[0] >= settle_s
        peers_since = [None]
        settle_s = 0.0 if intra_process.active() else MATCH_SETTLE_S  # in-process peers are matched at once
        self.get_logger().info(
            f"waiting for a controller on {', '.join(contract.actuator_force_topic(c.corner) for c in channels)}"
            f" and a road on {', '.join(contract.road_displacement_topic(t) for t in tracks)}")
        timeout = self.loop.startup_timeout if self.loop.startup_timeout > 0 else None
        if not self.wait_for(ready, timeout):
            if shutdown.requested:
                raise KeyboardInterrupt
            raise StartupError(f"no controller and road connected within startup_timeout={self.loop.startup_timeout} s")
        # A stamped publisher means step-tied answers; plain Float64 is matched by order.
        # Then drop the twin we do not use: every callback costs the loop time.
        unused = set()
        for channel in channels:
            stamped, plain = (contract.actuator_force_stamped_topic(channel.corner),
                              contract.actuator_force_topic(channel.corner))
            channel.forces.use_stamped = publishers(stamped) > 0
            unused.add(plain if channel.forces.use_stamped else stamped)
        for track, buffer in zip(tracks, self.engine.roads):
            stamped, plain = contract.road_sample_topic(track), contract.road_displacement_topic(track)
            buffer.use_stamped = publishers(stamped) > 0
            unused.add(plain if buffer.use_stamped else stamped)
        for subscription in [s for s in self.loop_subscriptions if s.topic_name in unused]:
            intra_process.destroy_subscription(self, subscription)
            self.loop_subscriptions.remove(subscription)

    def run(self) -> None:
        self.wait_for_peers()
        self._poller = None
        if self.takes_answers:
            # The run's own publishers are the ones matched now: a stranger joining later is dropped and counted.
            self.endpoints.close(graph_publishers(self, [*(s.topic_name for s in self.loop_subscriptions),
                                                         contract.NODE_EXITED]))
            self._answers_group.taken = True
            self._poller = Poller(self.loop_subscriptions, self.context, self.endpoints.accepts)
        self._next_service_spin = time.monotonic()
        self._busy_tail = self.loop.busy_wait
        if self.loop.mode == "realtime":
            set_timer_slack(REALTIME_TIMER_SLACK_NS)
        try:
            self.engine.run(self.loop.step_count())
        except RoadSilentError as error:
            raise StartupError(str(error)) from None
        finally:
            # A signal from here on ends the wait below: simulate sends one as soon as it and the recorder
            # have the last event, which can be before the short spin is over.
            signals_at_end = shutdown.count
            self.spin_for(0.05)
            self._wait_until_acked(self._end_of_run_writers(), signals_at_end)

    def _end_of_run_writers(self) -> list:
        """The writers whose last samples must reach every reader before this process ends: the events,
        and across processes the loop's topics (composed, their readers are in this process)."""
        writers = [self.events_pub]
        if not intra_process.active():
            writers += [p.publisher for p in (self.clock_pub, self.state_pub, self.imu_pub, self.road_pub,
                                               self.truth_pub) if p is not None]
        return writers

    def _wait_until_acked(self, writers, signals_before: int) -> None:
        """Wait until every reader (the orchestrator, the recorder) has acknowledged the writers' samples:
        the latched event dies with this process, or a starved reader under SCHED_FIFO peers never learns
        the run ended, and a sample the transport dropped at the end is resent only at the writer's next
        heartbeat (seconds later), never once the process is gone. The wait is in slices and a signal
        ends it: simulate sends one once it and the recorder have everything. A SIGKILLed reader never
        acknowledges, so a run that lost one waits out EVENTS_ACK_LIMIT_S unless signalled."""
        deadline = time.monotonic() + EVENTS_ACK_LIMIT_S
        pending = list(writers)
        while pending and shutdown.count == signals_before and time.monotonic() < deadline:
            if pending[0].wait_for_all_acked(Duration(seconds=EVENTS_ACK_SLICE_S)):
                pending.pop(0)


def main(args=None):
    raise SystemExit(run_node(PlantNode, args, spin=lambda node: node.run()))


if __name__ == "__main__":
    main()
