"""plant_node: the quarter, half or full car integrated at a fixed time step, in lockstep or real time.

The node only moves data: the physics is QuarterCar (model.py) or VehiclePlant (vehicles.py), the
stepping rules are in stepping.py. A half or full car has one answer buffer per corner (force) and
per track (road); the quarter car is the one-corner case on the original topics.
See the package README for topics and parameters.
"""
from __future__ import annotations

import json
import math
import time

from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from std_msgs.msg import Empty, Float64, String

from quartercar_common import contract, intra_process
from quartercar_common.cdr import JointStateFields
from quartercar_common.loop_publishers import ClockPublisher, ImuPublisher, JointStatePublisher
from quartercar_common.loop_subscriptions import create_joint_state_subscription
from quartercar_common.node_support import StartupError, declare_settings, run_node, settings_guard, shutdown
from quartercar_common.polling import POLL_WINDOW_S, SERVICE_SPIN_S, Poller
from quartercar_plant.actuator import Actuator, ActuatorSettings
from quartercar_plant.model import STANDARD_GRAVITY, QuarterCarParameters
from quartercar_plant.sensors import Sensors, SensorSettings
from quartercar_plant.stepping import AnswerBuffer, CornerChannel, LoopSettings, StepStatistics
from quartercar_plant.vehicles import ModelSettings, QuarterCarPlant, VehicleParameters, VehiclePlant

MATCH_SETTLE_S = 0.25       # peers seen this long before the start: their side of the match is done too
FIRST_CLOCK_REPEAT_S = 1.0  # unanswered first clock: sent again (slow first answers are not repeats)
FIRST_ANSWER_LIMIT_S = 5.0  # at least this long for the road's first answer
EVENTS_ACK_LIMIT_S = 5.0    # at the end: at most this long for the readers to acknowledge the last samples
EVENTS_ACK_SLICE_S = 0.05   # ... checking this often whether a signal came to end the wait


class PlantNode(Node):
    def __init__(self, **node_options):
        super().__init__("plant", **node_options)
        self.model = ModelSettings(**declare_settings(self, ModelSettings))
        # Only the chosen model's parameters are declared: a quarter car has no pitch inertia.
        self.params_class = QuarterCarParameters if self.model.model == "quarter" else VehicleParameters
        physical = declare_settings(self, self.params_class)
        loop = declare_settings(self, LoopSettings)
        self.params = self.params_class(**physical)
        self.loop = LoopSettings(**loop)
        if self.model.model == "quarter":
            self.car = QuarterCarPlant(self.params, self.loop.time_step)
        else:
            self.car = VehiclePlant(self.model.model, self.params, self.loop.time_step, self.model.vehicle_speed)
        self.dt_ns = round(self.loop.time_step * 1e9)
        self.exit_code = 0
        self.first_clock_repeats = 0
        settings_guard(self, self.params_class.names(), self._change_physics)
        settings_guard(self, LoopSettings.names(), self._change_loop)
        settings_guard(self, ModelSettings.names(), self._change_model)
        # Hardware realism (off by default): the actuator between command and masses (one per corner),
        # the sensors' view (the quarter car's state only).
        actuator_settings = ActuatorSettings(**declare_settings(self, ActuatorSettings))
        self.sensors = Sensors(SensorSettings(**declare_settings(self, SensorSettings)))
        if self.sensors.settings.active and self.model.model != "quarter":
            raise ValueError(f"the sensor model measures the quarter car's state: not available for model="
                             f"{self.model.model} (leave its noise and delay parameters at 0)")
        settings_guard(self, ActuatorSettings.names() + SensorSettings.names(), self._refuse_realism_change)

        qos = contract.loop_qos()
        self.clock_pub = ClockPublisher(self, contract.CLOCK, qos)
        joints, roads = self.car.joint_names(), self.car.road_names()
        self.state_pub = JointStatePublisher(self, contract.PLANT_JOINT_STATES, qos, joints, *[len(joints)] * 3)
        self.imu_pub = ImuPublisher(self, contract.PLANT_IMU, qos, frame_id=contract.BODY_JOINT)
        self.road_pub = JointStatePublisher(self, contract.PLANT_ROAD, qos, roads, len(roads), len(roads))
        self.events_pub = self.create_publisher(String, contract.PLANT_EVENTS, contract.latched_qos())
        # With an actuator or sensor model the published state is a measurement: the truth goes here.
        modelled = actuator_settings.active or self.sensors.settings.active
        self.truth_pub = (JointStatePublisher(self, contract.PLANT_TRUE_JOINT_STATES, qos, joints, *[len(joints)] * 3)
                          if modelled else None)

        # One channel per corner (force answers, guard, actuator, active controller), one buffer per road track.
        self.channels = [CornerChannel(corner, self.loop) for corner in self.car.corners]
        for channel in self.channels:
            channel.actuator = Actuator(actuator_settings, self.loop.time_step, self.loop.actuator_force_limit)
            channel.command = 0.0  # the accepted command over the last step: the readback controllers recognise
        self.roads = [AnswerBuffer("road sample") for _ in self.car.tracks]
        # Lockstep across processes busy-polls its answers (polling.py), and then decodes them itself.
        self.polls_answers = self.loop.mode == "lockstep" and not intra_process.active()
        raw = self.polls_answers
        self.loop_subscriptions = []
        for channel in self.channels:
            self.loop_subscriptions += [
                create_joint_state_subscription(self, contract.actuator_force_stamped_topic(channel.corner),
                                                lambda answer, c=channel: self._on_force_stamped(c, answer), qos, raw),
                intra_process.create_subscription(self, Float64, contract.actuator_force_topic(channel.corner),
                                                  lambda msg, c=channel: self._on_force_plain(c, msg), qos)]
        for track, buffer in zip(self.car.tracks, self.roads):
            self.loop_subscriptions += [
                create_joint_state_subscription(self, contract.road_sample_topic(track),
                                                lambda sample, b=buffer: self._on_road_sample(b, sample), qos, raw),
                intra_process.create_subscription(self, Float64, contract.road_displacement_topic(track),
                                                  lambda msg, b=buffer: self._on_road_plain(b, msg), qos)]
        self.start_requested = self.loop.autostart
        self._road_stale = [False] * len(self.roads)
        self._track_heights = [0.0] * len(self.roads)
        self.create_subscription(Empty, "/plant/start", self._on_start, contract.latched_qos())

        # Polling needs an executor that does not queue an event per message (and one that serves raw
        # subscriptions); composed runs and real time use the EventsExecutor.
        self.executor_ = SingleThreadedExecutor() if self.polls_answers else EventsExecutor()
        # Composed runs answer by direct call and a polling plant takes its answers itself: either way the
        # executor is spun every SERVICE_SPIN_S in the lockstep loop, for services and parameters.
        self.service_spin_interval_s = SERVICE_SPIN_S if intra_process.active() or self.polls_answers else None
        self.executor_.add_node(self)

    # parameter changes -------------------------------------------------
    def _change_physics(self, changes: dict) -> None:
        params = self.params.replace(**changes)  # raises ParameterError (a ValueError)
        self.car.set_parameters(params)          # a half or full car refuses a new wheelbase
        self.params = params

    def _change_loop(self, changes: dict) -> None:
        if {"time_step", "mode", "switch_schedule"} & set(changes):
            raise ValueError("time_step, mode and switch_schedule are fixed once the plant runs")
        self.loop = self.loop.replace(**changes)
        for channel in self.channels:
            channel.guard.limit = channel.actuator.force_limit = self.loop.actuator_force_limit
        if "active_controller" in changes:
            if not changes["active_controller"]:
                raise ValueError("active_controller must name a controller node")
            for channel in self.channels:
                channel.select(changes["active_controller"])  # takes effect at the next step boundary

    def _change_model(self, changes: dict) -> None:
        raise ValueError("model and vehicle_speed are fixed once the plant runs")

    @staticmethod
    def _refuse_realism_change(changes: dict) -> None:
        raise ValueError(f"{', '.join(sorted(changes))}: the actuator and sensor models are fixed once the plant runs")

    # subscriptions -----------------------------------------------------
    def _on_force_stamped(self, channel: CornerChannel, answer: JointStateFields) -> None:
        channel.forces.stamped_seen = True
        if not channel.selector.accepts(answer.name[0] if answer.name else ""):
            return  # another controller: warm, tracking, not driving
        if answer.effort:
            channel.forces.put(answer.stamp_ns, answer.effort[0])

    def _on_force_plain(self, channel: CornerChannel, msg: Float64) -> None:
        channel.forces.put_plain(msg.data)

    def _on_road_sample(self, buffer: AnswerBuffer, sample: JointStateFields) -> None:
        buffer.stamped_seen = True
        if sample.position:
            buffer.put(sample.stamp_ns, sample.position[0])

    def _on_road_plain(self, buffer: AnswerBuffer, msg: Float64) -> None:
        buffer.put_plain(msg.data)

    def _on_start(self, _msg: Empty) -> None:
        self.start_requested = True

    # messages ------------------------------------------------------------
    def _publish_step(self, time_ns: int, road_velocity: list[float]) -> None:
        position, velocity, true_effort = self.car.joint_state()
        heave_acceleration, roll_rate, pitch_rate = self.car.imu()
        # The effort published is the accepted command (= the applied force unless an actuator model lags it).
        effort = self.car.efforts([c.command for c in self.channels])
        if self.truth_pub is not None:
            self.truth_pub.publish(time_ns, position, velocity, true_effort)
            if self.sensors.settings.active:  # the quarter car only (refused at start otherwise)
                (x1, x2), (v1, v2) = position, velocity
                x1, v1, x2, v2, heave_acceleration = self.sensors.measure(x1, v1, x2, v2, heave_acceleration)
                position, velocity = [x1, x2], [v1, v2]
        self.state_pub.publish(time_ns, position, velocity, effort)
        # REP 145: the acceleration includes g; REP 103: x forward, y left (a quarter car has no rates).
        self.imu_pub.publish(time_ns, (roll_rate, pitch_rate, 0.0), (0.0, 0.0, heave_acceleration + STANDARD_GRAVITY))
        self.road_pub.publish(time_ns, self.car.road_heights, road_velocity)

    def _road_velocity(self, previous: list[float]) -> list[float]:
        """Mean road velocity under each corner over the last step."""
        return [(now - before) / self.loop.time_step for now, before in zip(self.car.road_heights, previous)]

    def event(self, name: str, **fields) -> None:
        self.events_pub.publish(String(data=json.dumps({"event": name, "run_id": self.loop.run_id, **fields})))

    def destroy_node(self):
        # The executor goes first: left to the garbage collector, it may destroy its guard condition after
        # rclpy's context has shut down, and print a traceback as the process exits.
        executor = getattr(self, "executor_", None)  # None: __init__ failed before it was made
        if executor is not None:
            executor.shutdown(timeout_sec=0.0)
        return super().destroy_node()

    # the loop --------------------------------------------------------------
    def spin_for(self, seconds: float) -> None:
        self.executor_.spin_once(timeout_sec=max(0.0, seconds))

    def wait_for(self, predicate, timeout: float | None, what: str) -> bool:
        deadline = None if timeout is None else time.monotonic() + timeout
        while not predicate():
            if shutdown.requested or (deadline is not None and time.monotonic() > deadline):
                return False
            self.spin_for(0.05 if deadline is None else min(0.05, deadline - time.monotonic()))
        return True

    def wait_for_peers(self) -> None:
        """Start once a controller and a road are matched and, if asked, a start message came."""
        def publishers(*topics) -> int:
            return sum(s.get_publisher_count() for s in self.loop_subscriptions if s.topic_name in topics)

        def ready():
            have_force = all(publishers(contract.actuator_force_topic(c.corner),
                                        contract.actuator_force_stamped_topic(c.corner)) for c in self.channels)
            have_road = all(publishers(contract.road_sample_topic(t), contract.road_displacement_topic(t))
                            for t in self.car.tracks)
            watched = self.state_pub.get_subscription_count() >= self.loop.min_state_subscribers
            clocked = self.loop.mode == "realtime" or self.clock_pub.get_subscription_count() > 0
            if not (have_force and have_road and watched and clocked):
                peers_since[0] = None
                return False
            # Matching is per direction: we see the road's writer before its writer sees our reader.
            # Give the other side MATCH_SETTLE_S to catch up, or the first answers are lost.
            peers_since[0] = peers_since[0] or time.monotonic()
            return self.start_requested and time.monotonic() - peers_since[0] >= MATCH_SETTLE_S
        peers_since = [None]
        self.get_logger().info(
            f"waiting for a controller on {', '.join(contract.actuator_force_topic(c.corner) for c in self.channels)}"
            f" and a road on {', '.join(contract.road_displacement_topic(t) for t in self.car.tracks)}")
        timeout = self.loop.startup_timeout if self.loop.startup_timeout > 0 else None
        if not self.wait_for(ready, timeout, "peers"):
            if shutdown.requested:
                raise KeyboardInterrupt
            raise StartupError(f"no controller and road connected within startup_timeout={self.loop.startup_timeout} s")
        # A stamped publisher means step-tied answers; plain Float64 is matched by order.
        # Then drop the twin we do not use: every callback costs the loop time.
        unused = set()
        for channel in self.channels:
            stamped, plain = (contract.actuator_force_stamped_topic(channel.corner),
                              contract.actuator_force_topic(channel.corner))
            channel.forces.use_stamped = publishers(stamped) > 0
            unused.add(plain if channel.forces.use_stamped else stamped)
        for track, buffer in zip(self.car.tracks, self.roads):
            stamped, plain = contract.road_sample_topic(track), contract.road_displacement_topic(track)
            buffer.use_stamped = publishers(stamped) > 0
            unused.add(plain if buffer.use_stamped else stamped)
        for subscription in [s for s in self.loop_subscriptions if s.topic_name in unused]:
            intra_process.destroy_subscription(self, subscription)
            self.loop_subscriptions.remove(subscription)

    def run(self) -> None:
        self.wait_for_peers()
        steps = self.loop.step_count()
        self.get_logger().info(
            f"{self.loop.mode}: {'unlimited' if steps is None else steps} steps of {self.loop.time_step * 1e3:g} ms")
        stats = StepStatistics(self.loop.mode)
        vehicle = {} if self.model.model == "quarter" else {"model": self.model.model,
                                                            "vehicle_speed": self.model.vehicle_speed}
        self.event("started", mode=self.loop.mode, time_step=self.loop.time_step, steps=steps,
                   parameters=self.params.as_dict(), forces_stamped=all(c.forces.use_stamped for c in self.channels),
                   roads_stamped=all(b.use_stamped for b in self.roads), **vehicle)
        try:
            if self.loop.mode == "lockstep":
                self._run_lockstep(steps, stats)
            else:
                self._run_realtime(steps, stats)
        finally:
            summary = stats.summary()
            summary.update(rejected_forces=sum(c.guard.rejected for c in self.channels),
                           clamped_forces=sum(c.guard.clamped for c in self.channels))
            if self.loop.mode == "lockstep":
                summary.update(first_clock_repeats=self.first_clock_repeats)
            self.event("finished", **summary)
            self.get_logger().info("finished: " + json.dumps(summary))
            self.spin_for(0.05)
            self._wait_until_acked(self._end_of_run_writers())

    def _end_of_run_writers(self) -> list:
        """The writers whose last samples must reach every reader before this process ends: the events,
        and across processes the loop's topics (composed, their readers are in this process)."""
        writers = [self.events_pub]
        if not intra_process.active():
            writers += [p.publisher for p in (self.clock_pub, self.state_pub, self.imu_pub, self.road_pub,
                                               self.truth_pub) if p is not None]
        return writers

    def _wait_until_acked(self, writers) -> None:
        """Wait until every reader (the orchestrator, the recorder) has acknowledged the writers' samples:
        the latched event dies with this process, or a starved reader under SCHED_FIFO peers never learns
        the run ended, and a sample the transport dropped at the end is resent only at the writer's next
        heartbeat (up to ~3 s here), never once the process is gone. The wait is in slices and a signal
        ends it: simulate sends one once it and the recorder have everything. A SIGKILLed reader never
        acknowledges, so a run that lost one waits out EVENTS_ACK_LIMIT_S unless signalled."""
        signals_before = shutdown.count
        deadline = time.monotonic() + EVENTS_ACK_LIMIT_S
        pending = list(writers)
        while pending and shutdown.count == signals_before and time.monotonic() < deadline:
            if pending[0].wait_for_all_acked(Duration(seconds=EVENTS_ACK_SLICE_S)):
                pending.pop(0)

    def _check_divergence(self, k: int) -> bool:
        body, wheel, corner = self.car.divergence()
        limit = self.loop.divergence_limit
        if math.isfinite(body) and math.isfinite(wheel) and max(abs(body), abs(wheel)) <= limit:
            return False
        where = f" at the {corner} corner" if corner else ""
        message = (f"state diverged at t={k * self.loop.time_step:.3f} s: body {body:.3g} m, "
                   f"wheel {wheel:.3g} m from the road{where}, beyond divergence_limit={limit} m (unstable gains?)")
        self.get_logger().error(message)
        self.event("diverged", step=k, message=message)
        self.exit_code = 3
        return True

    def _run_lockstep(self, steps, stats) -> None:
        timeout = self.loop.answer_timeout
        self._first_answer(timeout)
        if shutdown.requested:
            return
        self.car.reset([b.take(0) for b in self.roads])
        # Across processes the answers are busy-polled for a moment before the executor waits (polling.py).
        poller = Poller(self.loop_subscriptions) if self.polls_answers else None
        previous_road = self.car.road_heights
        k = 0
        t_start = next_service_spin = time.monotonic()
        channels = self.channels
        while (steps is None or k < steps) and not shutdown.requested:
            t_k = k * self.dt_ns
            t_next = t_k + self.dt_ns
            self._switch_if_due(k, stats)
            self._publish_step(t_k, self._road_velocity(previous_road) if k else [0.0] * len(previous_road))
            t_wait = time.perf_counter()
            # In lockstep the step waits for every corner's answer and every track's road sample.
            answered = lambda: (all(c.selector.lost or c.forces.has(t_k) for c in channels)
                                and all(b.has(t_next) for b in self.roads))
            ok = ((poller is not None and poller.poll(answered, POLL_WINDOW_S))
                  or self.wait_for(answered, timeout, "answers"))
            stats.answer_wait(time.perf_counter() - t_wait)
            if shutdown.requested:
                break
            if not ok and not all(b.has(t_next) for b in self.roads):
                message = f"the road did not answer step {k} within answer_timeout={timeout} s; stopping"
                self.get_logger().error(message)
                self.event("road_lost", step=k, message=message)
                self.exit_code = 4
                break
            if not ok:
                stats.timeouts += 1
                for channel in channels:
                    if not (channel.selector.lost or channel.forces.has(t_k)):
                        self._lose_controller(channel, k, f"no answer within answer_timeout={timeout} s")
            if steps is None or k + 1 < steps:
                # The next step's /clock goes out before this step is integrated: the road answers it from
                # the time alone, so its round trip overlaps the integration (its answer is most often the last).
                self.clock_pub.publish(t_next)
            forces = []
            for channel in channels:
                if channel.selector.lost:
                    channel.forces.discard_through(t_k)
                    commanded = 0.0  # passive fallback
                else:
                    commanded = channel.forces.take(t_k)
                channel.command = channel.guard.check(commanded, self.get_logger())
                forces.append(channel.actuator.step(channel.command))
            road_next = [b.take(t_next) for b in self.roads]
            previous_road = self.car.road_heights
            self.car.step(forces, road_next)
            k += 1
            stats.steps = k
            if self._check_divergence(k):
                break
            if self.service_spin_interval_s is not None and time.monotonic() >= next_service_spin:
                self.executor_.spin_once(timeout_sec=0.0)
                next_service_spin = time.monotonic() + self.service_spin_interval_s
        stats.wall_time_s = time.monotonic() - t_start
        buffers = [c.forces for c in channels] + self.roads
        stats.late_answers = sum(b.late for b in buffers)
        stats.duplicates = sum(b.duplicates for b in buffers)

    def _first_answer(self, timeout: float) -> None:
        """Step 0 needs the road at t_0 as well as t_1 (first-order hold): the road answers the first
        /clock with both samples. A clock or an answer sent before its reader matched is lost, so
        the first clock is repeated every FIRST_CLOCK_REPEAT_S until answered; the road answers a
        repeat of the first clock again and the buffers drop the duplicates."""
        limit_s = max(timeout, self.loop.startup_timeout, FIRST_ANSWER_LIMIT_S)
        deadline = time.monotonic() + limit_s
        answered = lambda: all(b.has(0) for b in self.roads)
        self._publish_clock_only(0)
        while not self.wait_for(answered, min(FIRST_CLOCK_REPEAT_S, max(0.0, deadline - time.monotonic())),
                                "road"):
            if shutdown.requested:
                return
            if time.monotonic() >= deadline:
                raise StartupError(f"the road did not answer the first /clock within {limit_s:g} s")
            self.first_clock_repeats += 1
            self.get_logger().warning(f"no road answer to the first /clock after "
                                      f"{self.first_clock_repeats * FIRST_CLOCK_REPEAT_S:g} s: sending it again")
            self._publish_clock_only(0)

    def _switch_if_due(self, k: int, stats) -> None:
        switched_any = False
        for channel in self.channels:
            switched = channel.selector.boundary(k)
            if not switched:
                continue
            switched_any = True
            channel.forces.last_put = time.monotonic()  # the watchdog gives the new controller a fresh start
            previous, target = switched
            corner = {"corner": channel.corner} if channel.corner else {}
            self.get_logger().info(f"step {k}: active controller {previous} -> {target}")
            self.event("switched", step=k, time_s=k * self.loop.time_step, previous=previous, active=target, **corner)
        if switched_any:
            stats.switches += 1

    def _lose_controller(self, channel: CornerChannel, k: int, why: str) -> None:
        """Fall back to passive (0 N) once; integrating goes on, the event goes in the recording."""
        selector = channel.selector
        selector.lost = True
        message = f"controller {selector.active} lost at step {k}: {why}; applying 0 N until one is selected"
        corner = {"corner": channel.corner} if channel.corner else {}
        self.get_logger().error(message)
        self.event("controller_lost", step=k, time_s=k * self.loop.time_step, controller=selector.active,
                   message=message, **corner)

    def _watch_road(self, k: int) -> None:
        """Realtime: a silent road is held at its last value, with one warning (and one when it is back)."""
        for i, (track, buffer) in enumerate(zip(self.car.tracks, self.roads)):
            last = buffer.last_put
            stale = last is not None and time.monotonic() - last > self.loop.watchdog_timeout
            if stale == self._road_stale[i]:
                continue
            self._road_stale[i] = stale
            what = "road_stale" if stale else "road_back"
            road = f"the {track} road" if track else "the road"
            message = (f"{road} is silent (> watchdog_timeout={self.loop.watchdog_timeout} s): holding "
                       f"{self._track_heights[i]:.4g} m" if stale else f"{road} answers again")
            self.get_logger().warning(message)
            self.event(what, step=k, message=message)

    def _publish_clock_only(self, time_ns: int) -> None:
        self.clock_pub.publish(time_ns)

    def _run_realtime(self, steps, stats) -> None:
        """Deadline loop: step k starts at t0 + k dt on the monotonic clock, so there is no drift."""
        dt = self.loop.time_step
        busy_tail = self.loop.busy_wait
        buffers = [c.forces for c in self.channels] + self.roads
        for buffer in buffers:
            buffer.keep_stamped = False
        t0_wall_ns = self.get_clock().now().nanoseconds
        self._track_heights = [b.latest(0.0) for b in self.roads]
        self._road_stale = [False] * len(self.roads)
        self.car.reset(self._track_heights)
        previous_road = self.car.road_heights
        t0 = time.monotonic()
        previous_start = t0
        k = 0
        while (steps is None or k < steps) and not shutdown.requested:
            deadline = t0 + k * dt
            received = False
            while True:  # receive while waiting; leave a busy-wait tail for precision
                remaining = deadline - time.monotonic()
                if remaining <= busy_tail:
                    if not received:  # behind schedule: still take what has arrived, or nothing ever would
                        self.spin_for(0.0)
                    break
                self.spin_for(remaining - busy_tail)
                received = True
            while time.monotonic() < deadline:
                pass
            start = time.monotonic()
            stats.step_start(start - deadline)
            if start - previous_start > self.loop.watchdog_timeout:
                # The plant itself did not run (a VM pause, SIGSTOP): it cannot tell who was silent meanwhile.
                for buffer in buffers:
                    buffer.restart_watchdog(start)
            previous_start = start
            stamp_ns = t0_wall_ns + k * self.dt_ns
            self._switch_if_due(k, stats)
            for channel in self.channels:
                last = channel.forces.last_put
                # Armed by the first answer: until then the force is 0 N anyway, and the first message may be slow.
                if last is not None and not channel.selector.lost \
                        and time.monotonic() - last > self.loop.watchdog_timeout:
                    stats.timeouts += 1
                    self._lose_controller(channel, k,
                                          f"silent for more than watchdog_timeout={self.loop.watchdog_timeout} s")
            if k:
                forces = []
                for channel in self.channels:
                    commanded = 0.0 if channel.selector.lost else channel.forces.latest(0.0)
                    channel.command = channel.guard.check(commanded, self.get_logger())
                    forces.append(channel.actuator.step(channel.command))
                self._track_heights = [b.latest(h) for b, h in zip(self.roads, self._track_heights)]
                self._watch_road(k)
                previous_road = self.car.road_heights
                self.car.step(forces, self._track_heights)
                if self._check_divergence(k):
                    break
            self._publish_step(stamp_ns, self._road_velocity(previous_road) if k else [0.0] * len(previous_road))
            now = time.monotonic()
            for channel in self.channels:
                channel.forces.sent(stamp_ns, now)
            k += 1
            stats.steps = k
            for channel in self.channels:
                latency = channel.forces.pop_latency()
                if latency is not None:
                    stats.latency(latency)
        stats.wall_time_s = time.monotonic() - t0
        stats.drift_s = stats.last_lateness()


def main(args=None):
    raise SystemExit(run_node(PlantNode, args, spin=lambda node: node.run()))


if __name__ == "__main__":
    main()
