"""The plant's step sequence, once, for every way of running it (no ROS imports).

PlantEngine owns the car, one CornerChannel per corner (force answers, guard, actuator, active
controller), one AnswerBuffer per road track, the sensor model and the StepStatistics, and runs
the steps in lockstep or in real time. It reaches the outside only through a Transport: the plant
node implements it with its publishers and executor (across processes and composed), the offline
loop (quartercar_analysis.offline) with direct calls that put the controllers' forces and the
road's heights into the same buffers.
"""
from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from typing import Protocol

from quartercar_common import contract
from quartercar_plant.actuator import Actuator, ActuatorSettings
from quartercar_plant.sensors import Sensors, SensorSettings
from quartercar_plant.stepping import (
    AnswerBuffer,
    CornerChannel,
    LoopSettings,
    Span,
    Spans,
    StepStatistics,
    degradation,
    union_steps,
)

FIRST_CLOCK_REPEAT_S = 1.0  # unanswered first clock: sent again (slow first answers are not repeats)
FIRST_ANSWER_LIMIT_S = 5.0  # at least this long for the road's first answer

EXIT_DIVERGED = 3
EXIT_ROAD_LOST = 4


class RoadSilentError(RuntimeError):
    """The road never answered the first clock: the run cannot start."""


class StepMessages:
    """What the plant publishes for one step, valid while the transport's publish_step runs.

    position and velocity are what the sensors report (the exact state without a sensor model), road
    the road under each corner at the step's time, true_position, true_velocity and true_effort the exact
    state and the applied force. The rest is computed when asked for: effort() is the command accepted
    for the step that ended (the readback controllers recognise), imu() the (heave acceleration, roll
    rate, pitch rate) the sensors report, road_velocity() the road's mean velocity over the last step.
    """

    __slots__ = ("position", "velocity", "road", "true_position", "true_velocity", "true_effort", "_engine",
                 "_imu", "_previous_road")

    def __init__(self, engine: PlantEngine):
        self._engine = engine
        self._imu = None
        self._previous_road = None

    def effort(self) -> list[float]:
        engine = self._engine
        return engine.car.efforts([c.command for c in engine.channels])

    def imu(self) -> tuple[float, float, float]:
        return self._engine.car.imu() if self._imu is None else self._imu

    def road_velocity(self) -> list[float]:
        previous = self._previous_road
        if previous is None:
            return [0.0] * len(self.road)
        time_step = self._engine.loop.time_step
        return [(now - before) / time_step for now, before in zip(self.road, previous)]


class Transport(Protocol):
    """How a PlantEngine talks to its controllers, roads and observers."""

    logger: object | None
    """info/warning/error(message) (the force guard also passes throttle_duration_sec); None: silent."""

    def stop_requested(self) -> bool:
        """True once the run must end (a signal)."""

    def publish_step(self, time_ns: int, messages: StepMessages) -> None:
        """Send the state stamped time_ns to the controllers and the observers."""

    def publish_clock(self, time_ns: int) -> None:
        """Lockstep: send the clock t; the road answers it with its sample for t + dt (and t, the first time)."""

    def wait(self, answered: Callable[[], bool], timeout: float) -> bool:
        """Lockstep: receive until answered() (True) or for timeout s of wall time (False)."""

    def wait_until(self, deadline: float) -> None:
        """Realtime: receive until time.monotonic() reaches deadline."""

    def between_steps(self) -> None:
        """Lockstep: after each step (a driver serves its parameters and services now and then)."""

    def silence_reason(self) -> str:
        """Lockstep: why the last wait ended unanswered before its timeout (a road that exited), '' if it timed out."""

    def now_ns(self) -> int:
        """Realtime: wall time in ns, the origin of the stamps."""

    def event(self, name: str, **fields) -> None:
        """Tell the observers: started, finished, switched, controller_lost, fallback, road_lost, road_stale, ..."""


class PlantEngine:
    """The plant's steps: clock, state, answers, integration and events, in lockstep or in real time.

    Parameters
    ----------
    car : QuarterCarPlant or VehiclePlant
        What is integrated (quartercar_plant.vehicles).
    loop : LoopSettings
        The loop's settings; set_loop() applies a change while running.
    transport : Transport or None
        The outside world; None: set the attribute `transport` before a run.
    actuator, sensors : ActuatorSettings, SensorSettings, optional
        The hardware models (off by default); the sensor model measures the quarter car only.
    force_limit : float, optional
        The guard's and the actuators' force limit in N instead of loop.actuator_force_limit (math.inf: none).
    stop_on_divergence : bool
        Stop with the 'diverged' event once the state leaves loop.divergence_limit (False: integrate on).
    """

    def __init__(self, car, loop: LoopSettings, transport: Transport | None, actuator: ActuatorSettings | None = None,
                 sensors: SensorSettings | None = None, force_limit: float | None = None,
                 stop_on_divergence: bool = True):
        self.sensors = Sensors(sensors)
        self.sensing = self.sensors.settings.active
        if self.sensing and car.model != "quarter":
            raise ValueError(f"the sensor model measures the quarter car's state: not available for model="
                             f"{car.model} (leave its noise and delay parameters at 0)")
        actuator = actuator or ActuatorSettings()
        self.car = car
        self.loop = loop
        self.transport = transport
        self.stop_on_divergence = stop_on_divergence
        self.modelled = actuator.active or self.sensing  # the published state or force is not the truth
        self.dt_ns = round(loop.time_step * 1e9)
        limit = loop.actuator_force_limit if force_limit is None else force_limit
        self.channels = [CornerChannel(corner, loop) for corner in car.corners]
        for channel in self.channels:
            channel.guard.limit = limit
            channel.actuator = Actuator(actuator, loop.time_step, limit)
            channel.command = 0.0  # the accepted command over the last step: the readback controllers recognise
        self.roads = [AnswerBuffer("road sample") for _ in car.tracks]
        self.stats = StepStatistics(loop.mode)
        self.exit_code = 0
        self.first_clock_repeats = 0
        self._messages = StepMessages(self)
        self._waiting_for = (0, 0)  # lockstep: the stamps of the force and the road sample the step waits for
        self._next_switch = self._first_switch_step()
        self._road_stale = [False] * len(self.roads)
        self._road_spans = [Spans() for _ in self.roads]
        self._track_heights = [0.0] * len(self.roads)
        self._fallbacks = 0  # corners whose controller is lost: a step boundary looks for its answers then

    # settings while running --------------------------------------------------
    def set_loop(self, loop: LoopSettings) -> None:
        """New loop settings (time_step, mode and switch_schedule stay as they were)."""
        self.loop = loop
        for channel in self.channels:
            channel.guard.limit = channel.actuator.force_limit = loop.actuator_force_limit

    def select(self, node: str) -> None:
        """Make `node` the active controller of every corner at the next step boundary."""
        for channel in self.channels:
            channel.select(node)
        self._next_switch = 0

    # a run -------------------------------------------------------------------
    def run(self, steps: int | None) -> dict:
        """Run `steps` steps (None: until stopped) in the loop's mode between the 'started' and the
        'finished' events; returns the summary the 'finished' event carries."""
        car, loop = self.car, self.loop
        self._log("info", f"{loop.mode}: {'unlimited' if steps is None else steps} steps of "
                          f"{loop.time_step * 1e3:g} ms")
        vehicle = {} if car.model == "quarter" else {"model": car.model, "vehicle_speed": car.settings.vehicle_speed}
        self.transport.event(contract.STARTED, mode=loop.mode, time_step=loop.time_step, steps=steps,
                             parameters=car.params.as_dict(),
                             forces_stamped=all(c.forces.use_stamped for c in self.channels),
                             roads_stamped=all(b.use_stamped for b in self.roads), **vehicle)
        try:
            if loop.mode == "lockstep":
                self.run_lockstep(steps)
            else:
                self.run_realtime(steps)
        finally:
            self._end_spans(self.stats.steps)
            summary = self.summary()
            self.transport.event(contract.FINISHED, **summary)
            self._log("info", "finished: " + json.dumps(summary))
        return summary

    def summary(self) -> dict:
        """The run's statistics and the guards' counts (what the 'finished' event carries)."""
        summary = self.stats.summary()
        summary.update(rejected_forces=sum(c.guard.rejected for c in self.channels),
                       clamped_forces=sum(c.guard.clamped for c in self.channels))
        summary.update(self._span_summary())
        if self.loop.mode == "lockstep":
            summary.update(first_clock_repeats=self.first_clock_repeats)
        return summary

    def run_lockstep(self, steps: int | None) -> None:
        """Step k: publish x_k, wait for every corner's force for t_k and every track's road for t_k+1,
        send the next clock, integrate. A silent controller falls back to 0 N, a silent road stops the run."""
        transport, stats, channels, roads, car = self.transport, self.stats, self.channels, self.roads, self.car
        stop_requested, logger, answered, perf_counter = transport.stop_requested, transport.logger, \
            self._answered, time.perf_counter
        timeout = self.loop.answer_timeout
        self._first_answer(timeout)
        if stop_requested():
            return
        car.reset([b.take(0) for b in roads])
        road = None  # the road under the corners at the last step
        dt_ns = self.dt_ns
        k = 0
        t_start = time.monotonic()
        while (steps is None or k < steps) and not stop_requested():
            t_k = k * dt_ns
            t_next = t_k + dt_ns
            if k >= self._next_switch:
                self._switch_if_due(k)
            if self._fallbacks:
                self._take_back_answering(k, t_k, None)
            road = self._publish_step(t_k, road)
            t_wait = perf_counter()
            self._waiting_for = (t_k, t_next)
            ok = answered() or transport.wait(answered, timeout)
            stats.answer_wait(perf_counter() - t_wait)
            if stop_requested():
                break
            if not ok and not all(b.has(t_next) for b in roads):
                why = transport.silence_reason() or f"no answer within answer_timeout={timeout} s"
                message = f"the road did not answer step {k} ({why}); stopping"
                self._log("error", message)
                transport.event(contract.ROAD_LOST, step=k, message=message)
                self.exit_code = EXIT_ROAD_LOST
                break
            if not ok:
                stats.timeouts += 1
                for channel in channels:
                    if not (channel.selector.lost or channel.forces.has(t_k)):
                        self._lose_controller(channel, k, f"no answer within answer_timeout={timeout} s")
            if steps is None or k + 1 < steps:
                # The next step's clock goes out before this step is integrated: the road answers it from
                # the time alone, so its round trip overlaps the integration (its answer is most often the last).
                transport.publish_clock(t_next)
            forces = []
            for channel in channels:
                if channel.selector.lost:
                    channel.forces.discard_through(t_k)
                    commanded = 0.0  # passive fallback
                else:
                    commanded = channel.forces.take(t_k)
                channel.command = channel.guard.check(commanded, logger)
                forces.append(channel.actuator.step(channel.command))
            car.step(forces, [b.take(t_next) for b in roads])
            k += 1
            stats.steps = k
            if self.stop_on_divergence and self._diverged(k):
                break
            transport.between_steps()
        stats.wall_time_s = time.monotonic() - t_start
        buffers = [c.forces for c in channels] + roads
        stats.late_answers = sum(b.late for b in buffers)
        stats.duplicates = sum(b.duplicates for b in buffers)

    def run_realtime(self, steps: int | None) -> None:
        """Deadline loop: step k starts at t0 + k dt on the monotonic clock (no drift) with the newest
        answers; a controller silent for watchdog_timeout falls back to 0 N, a silent road is held."""
        transport, stats, channels, car = self.transport, self.stats, self.channels, self.car
        logger = transport.logger
        dt = self.loop.time_step
        buffers = [c.forces for c in channels] + self.roads
        for buffer in buffers:
            buffer.keep_stamped = False
        t0_wall_ns = transport.now_ns()
        self._track_heights = [b.latest(0.0) for b in self.roads]
        self._road_stale = [False] * len(self.roads)
        car.reset(self._track_heights)
        road = None  # the road under the corners at the last step
        t0 = time.monotonic()
        previous_start = t0
        k = 0
        while (steps is None or k < steps) and not transport.stop_requested():
            deadline = t0 + k * dt
            transport.wait_until(deadline)
            start = time.monotonic()
            stats.step_start(start - deadline)
            if start - previous_start > self.loop.watchdog_timeout:
                # The plant itself did not run (a VM pause, SIGSTOP): it cannot tell who was silent meanwhile.
                for buffer in buffers:
                    buffer.restart_watchdog(start)
            previous_start = start
            stamp_ns = t0_wall_ns + k * self.dt_ns
            if k >= self._next_switch:
                self._switch_if_due(k)
            for channel in channels:
                last = channel.forces.last_put
                # Armed by the first answer: until then the force is 0 N anyway, and the first message may be slow.
                if last is not None and not channel.selector.lost \
                        and time.monotonic() - last > self.loop.watchdog_timeout:
                    stats.timeouts += 1
                    self._lose_controller(channel, k,
                                          f"silent for more than watchdog_timeout={self.loop.watchdog_timeout} s")
            if self._fallbacks:
                self._take_back_answering(k, stamp_ns, self.loop.watchdog_timeout)
            if k:
                forces = []
                for channel in channels:
                    commanded = 0.0 if channel.selector.lost else channel.forces.latest(0.0)
                    channel.command = channel.guard.check(commanded, logger)
                    forces.append(channel.actuator.step(channel.command))
                self._track_heights = [b.latest(h) for b, h in zip(self.roads, self._track_heights)]
                self._watch_road(k)
                car.step(forces, self._track_heights)
                if self.stop_on_divergence and self._diverged(k):
                    break
            road = self._publish_step(stamp_ns, road)
            now = time.monotonic()
            for channel in channels:
                channel.forces.sent(stamp_ns, now)
            k += 1
            stats.steps = k
            for channel in channels:
                latency = channel.forces.pop_latency()
                if latency is not None:
                    stats.latency(latency)
        stats.wall_time_s = time.monotonic() - t0
        stats.drift_s = stats.last_lateness()

    # the parts of a step ------------------------------------------------------
    def _first_answer(self, timeout: float) -> None:
        """Step 0 needs the road at t_0 as well as t_1 (first-order hold): the road answers the first
        clock with both samples. A clock or an answer sent before its reader matched is lost, so
        the first clock is repeated every FIRST_CLOCK_REPEAT_S until answered; the road answers a
        repeat of the first clock again and the buffers drop the duplicates."""
        transport = self.transport
        limit_s = max(timeout, self.loop.startup_timeout, FIRST_ANSWER_LIMIT_S)
        deadline = time.monotonic() + limit_s
        roads = self.roads

        def answered():
            return all(b.has(0) for b in roads)
        transport.publish_clock(0)
        while not transport.wait(answered, min(FIRST_CLOCK_REPEAT_S, max(0.0, deadline - time.monotonic()))):
            if transport.stop_requested():
                return
            if time.monotonic() >= deadline:
                raise RoadSilentError(f"the road did not answer the first /clock within {limit_s:g} s")
            self.first_clock_repeats += 1
            self._log("warning", f"no road answer to the first /clock after "
                                 f"{self.first_clock_repeats * FIRST_CLOCK_REPEAT_S:g} s: sending it again")
            transport.publish_clock(0)

    def _answered(self) -> bool:
        """Lockstep: every corner's force (or its fallback) and every track's road sample are in."""
        force_ns, road_ns = self._waiting_for
        for channel in self.channels:
            if not (channel.selector.lost or channel.forces.has(force_ns)):
                return False
        for buffer in self.roads:
            if not buffer.has(road_ns):
                return False
        return True

    def _publish_step(self, time_ns: int, previous_road: list[float] | None) -> list[float]:
        """Publish the state at time_ns (previous_road: the road at the step before, None at the first);
        returns the road under the corners now."""
        car, messages = self.car, self._messages
        position, velocity, messages.true_effort = car.joint_state()
        messages.true_position, messages.true_velocity = position, velocity
        if self.sensing:  # the quarter car only (refused at start otherwise)
            heave_acceleration, roll_rate, pitch_rate = car.imu()
            (x1, x2), (v1, v2) = position, velocity
            x1, v1, x2, v2, heave_acceleration = self.sensors.measure(x1, v1, x2, v2, heave_acceleration)
            position, velocity = [x1, x2], [v1, v2]
            messages._imu = heave_acceleration, roll_rate, pitch_rate
        messages.position, messages.velocity = position, velocity
        messages.road = road = car.road_heights
        messages._previous_road = previous_road
        self.transport.publish_step(time_ns, messages)
        return road

    def _first_switch_step(self) -> float:
        """The first step at which a switch is scheduled or requested (math.inf: none)."""
        selectors = [c.selector for c in self.channels]
        if any(s.pending is not None for s in selectors):
            return 0
        return min((s.schedule[0][0] for s in selectors if s.schedule), default=math.inf)

    def _switch_if_due(self, k: int) -> None:
        switched_any = False
        for channel in self.channels:
            was_lost = channel.selector.lost
            switched = channel.selector.boundary(k)
            if not switched:
                continue
            switched_any = True
            if was_lost:
                self._fallback_ended(channel, channel.fallback.end(k), "a controller was selected")
            channel.forces.last_put = time.monotonic()  # the watchdog gives the new controller a fresh start
            previous, target = switched
            corner = {"corner": channel.corner} if channel.corner else {}
            self._log("info", f"step {k}: active controller {previous} -> {target}")
            self.transport.event("switched", step=k, time_s=k * self.loop.time_step, previous=previous,
                                 active=target, **corner)
        if switched_any:
            self.stats.switches += 1
        self._next_switch = self._first_switch_step()

    def controller_exited(self, node: str, why: str) -> None:
        """Lockstep: the process of controller `node` is gone (an orchestrator says so): every corner it drives
        falls back now, not after answer_timeout."""
        k = self.stats.steps  # the step being waited for, or the next one between steps
        for channel in self.channels:
            if channel.selector.active == node.lstrip("/") and not channel.selector.lost:
                self._lose_controller(channel, k, why)

    def _lose_controller(self, channel: CornerChannel, k: int, why: str) -> None:
        """Fall back to passive (0 N) once; integrating goes on, the event goes in the recording."""
        selector = channel.selector
        channel.lose(k, k * self.dt_ns, time.monotonic())
        self._fallbacks += 1
        message = (f"controller {selector.active} lost at step {k}: {why}; applying 0 N until it answers again or "
                   "one is selected")
        corner = {"corner": channel.corner} if channel.corner else {}
        self._log("error", message)
        self.transport.event("controller_lost", step=k, time_s=k * self.loop.time_step, controller=selector.active,
                             message=message, **corner)

    def _take_back_answering(self, k: int, stamp_ns: int, watchdog_s: float | None) -> None:
        """At the boundary before step k: a lost controller that answers again drives from this step on. Its
        answers while lost came in standby, tracking the 0 N applied, so it takes over without a bump, as after
        a switch (stepping.CornerChannel.answers_again says when it is back)."""
        now = time.monotonic()
        for channel in self.channels:
            if channel.answers_again(now, stamp_ns, watchdog_s):
                self._fallback_ended(channel, channel.take_back(k), "taken back: it answers again")

    def _fallback_ended(self, channel: CornerChannel, span: Span | None, how: str) -> None:
        """A span of fallback is over (the controller is back, another was selected, the run ended): its event."""
        self._fallbacks = sum(c.fallback.open is not None for c in self.channels)
        if span is None:
            return
        dt = self.loop.time_step
        corner = {"corner": channel.corner} if channel.corner else {}
        message = (f"controller {span.who}: {span.steps * dt:.3f} s of fallback (0 N) from step {span.start} to "
                   f"{span.end}; {how}")
        self._log("warning", message)
        self.transport.event("fallback", step=span.end, time_s=span.end * dt, controller=span.who,
                             start_step=span.start, start_s=span.start * dt, duration_s=span.steps * dt, ended=how,
                             message=message, **corner)

    def _end_spans(self, k: int) -> None:
        """The run ended before step k: the fallback spans still open end there."""
        for channel in self.channels:
            if channel.fallback.open is not None:
                self._fallback_ended(channel, channel.fallback.end(k), "the run ended")
        for spans in self._road_spans:
            spans.end(k)

    def _span_summary(self) -> dict:
        """The fallback spans and held-road spans, and the one line saying a run is degraded ('' if it is not)."""
        dt, steps, loop = self.loop.time_step, self.stats.steps, self.loop
        controller = [s for c in self.channels for s in [*c.fallback.closed, *filter(None, [c.fallback.open])]]
        road = [s for spans in self._road_spans for s in [*spans.closed, *filter(None, [spans.open])]]
        lines = [degradation(controller, steps, dt, loop.max_fallback_pct, "controller {who} fell back to 0 N",
                             "max_fallback_pct"),
                 degradation(road, steps, dt, loop.max_road_stale_pct, "{who} was frozen at its last height",
                             "max_road_stale_pct")]
        return {"fallback_spans": len(controller), "fallback_time_s": union_steps(controller) * dt,
                "road_stale_spans": len(road), "road_stale_time_s": union_steps(road) * dt,
                "degraded": "; ".join(filter(None, lines))}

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
            if stale:
                self._road_spans[i].begin(k, road)
            else:
                self._road_spans[i].end(k)
            message = (f"{road} is silent (> watchdog_timeout={self.loop.watchdog_timeout} s): holding "
                       f"{self._track_heights[i]:.4g} m" if stale else f"{road} answers again")
            self._log("warning", message)
            self.transport.event(what, step=k, message=message)

    def _diverged(self, k: int) -> bool:
        body, wheel, corner = self.car.divergence()
        limit = self.loop.divergence_limit
        if math.isfinite(body) and math.isfinite(wheel) and max(abs(body), abs(wheel)) <= limit:
            return False
        where = f" at the {corner} corner" if corner else ""
        message = (f"state diverged at t={k * self.loop.time_step:.3f} s: body {body:.3g} m, "
                   f"wheel {wheel:.3g} m from the road{where}, beyond divergence_limit={limit} m (unstable gains?)")
        self._log("error", message)
        self.transport.event(contract.DIVERGED, step=k, message=message)
        self.exit_code = EXIT_DIVERGED
        return True

    def _log(self, level: str, message: str) -> None:
        logger = self.transport.logger
        if logger is None:
            return
        # One call per severity: rclpy's logger refuses a call site whose severity changes between calls.
        if level == "info":
            logger.info(message)
        elif level == "warning":
            logger.warning(message)
        else:
            logger.error(message)
