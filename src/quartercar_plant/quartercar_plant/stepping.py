"""Stepping rules of the plant loop, free of ROS so they can be unit-tested.

AnswerBuffer ties each answer to its step by stamp; ForceGuard keeps bad force
commands out of the state; StepStatistics summarises timing for the record.
"""
from __future__ import annotations

import array
import math
import re
from collections import deque
from dataclasses import dataclass

import numpy as np

from quartercar_common.settings import POSITIVE, Settings, setting

MODES = ("lockstep", "realtime")
LATE_THRESHOLD_S = 1e-3  # a realtime step starting more than 1 ms after its deadline is late
NODE_NAME = re.compile(r"/?[A-Za-z_][A-Za-z0-9_]*")


def parse_schedule(text: str) -> list[tuple[float, str]]:
    """'2.5:passive_controller,4:pi_controller' -> [(2.5, 'passive_controller'), (4.0, 'pi_controller')]."""
    if not isinstance(text, str):
        raise ValueError(f"switch_schedule must be a string 'TIME:NODE,...', got {text!r}")
    out = []
    for item in filter(None, (part.strip() for part in text.split(","))):
        when, sep, name = item.partition(":")
        try:
            seconds = float(when)
        except ValueError:
            seconds = math.nan
        if not sep or not math.isfinite(seconds) or seconds < 0 or not NODE_NAME.fullmatch(name):
            raise ValueError(f"switch_schedule entry {item!r} must be TIME:NODE with TIME >= 0 s")
        out.append((seconds, name.lstrip("/")))
    return sorted(out)


class ControllerSelector:
    """Which controller drives the actuator, switched only at step boundaries.

    Answers of other controllers are ignored (they stay warm and track the
    applied force). A controller that stops answering is 'lost': the plant
    applies 0 N (passive) until it answers again (CornerChannel.answers_again)
    or a controller is selected.
    """

    def __init__(self, active: str = "", schedule: list[tuple[int, str]] | None = None):
        self.active = active.lstrip("/") or None
        self.pending: str | None = None
        self.schedule = list(schedule or [])   # (step, name), sorted
        self.lost = False
        self.seen: set[str] = set()

    def accepts(self, name: str) -> bool:
        name = name.lstrip("/")
        if not name:  # the contract names the controller in JointState.name[0]: a nameless answer drives nothing
            return False
        self.seen.add(name)
        if self.active is None:
            self.active = name  # a single controller needs no configuration
        return name == self.active

    def select(self, name: str) -> None:
        self.pending = name.lstrip("/")

    def boundary(self, step: int) -> tuple[str | None, str] | None:
        """Apply a due scheduled or requested switch before step `step`; return (from, to) if one happened."""
        target = None
        while self.schedule and self.schedule[0][0] <= step:
            target = self.schedule.pop(0)[1]
        if self.pending is not None:
            target, self.pending = self.pending, None
        if target is None:
            return None
        previous, self.active, self.lost = self.active, target, False
        return previous, target


@dataclass(frozen=True)
class LoopSettings(Settings):
    mode: str = setting("lockstep", "", "lockstep waits for every answer; realtime keeps the wall-clock deadline",
                        choices=MODES, read_only=True)
    time_step: float = setting(1e-3, "s", "integration time step", **POSITIVE, read_only=True)
    duration: float = setting(0.0, "s", "sim time to run; 0 runs until stopped", minimum=0.0, read_only=True)
    autostart: bool = setting(True, "", "false: wait for a message on /plant/start", read_only=True)
    startup_timeout: float = setting(0.0, "s", "wall time to wait for peers; 0 waits forever", minimum=0.0,
                                     read_only=True)
    answer_timeout: float = setting(10.0, "s", "wall time per lockstep step before a fallback: a peer stopped "
                                    "for less (a debugger, SIGSTOP) pauses the run", **POSITIVE, read_only=True)
    divergence_limit: float = setting(0.5, "m", "|x1 - x3| or |x2 - x3| beyond this stops the run", **POSITIVE)
    actuator_force_limit: float = setting(20000.0, "N", "commands beyond it are clamped", **POSITIVE)
    min_state_subscribers: int = setting(1, "", "matched /plant/joint_states readers needed to start", minimum=0,
                                         read_only=True)
    max_unrecorded_steps: int = setting(2500, "", "lockstep: wait while a recorder on /recorder/progress is this "
                                        "many steps behind (half the topics' depth); 0 never waits", minimum=0,
                                        maximum=4000, read_only=True)
    busy_wait: float = setting(5e-5, "s", "realtime: spin-wait this long before each deadline", minimum=0.0,
                               read_only=True)
    active_controller: str = setting("", "", "node whose answers drive the actuator; '' adopts the first to answer")
    switch_schedule: str = setting("", "", "scripted switches TIME:NODE,TIME:NODE (s of sim time)", read_only=True)
    watchdog_timeout: float = setting(0.02, "s", "wall time, realtime: no answer for this long falls back to 0 N",
                                      **POSITIVE)
    run_id: str = setting("", "", "copied into every event, so an orchestrator can tell runs apart", read_only=True)
    max_fallback_pct: float = setting(1.0, "%", "a run whose controller fell back to 0 N for more than this share "
                                      "of its sim time is degraded (quartercar simulate exits 3)", minimum=0.0,
                                      maximum=100.0, read_only=True)
    max_road_stale_pct: float = setting(1.0, "%", "realtime: a run whose road was held at its last height for more "
                                        "than this share of its sim time is degraded", minimum=0.0, maximum=100.0,
                                        read_only=True)

    def __post_init__(self):
        super().__post_init__()
        if not NODE_NAME.fullmatch(self.active_controller or "x"):
            raise ValueError(f"active_controller must be a node name, got {self.active_controller!r}")
        parse_schedule(self.switch_schedule)
        # Under SCHED_FIFO a longer spin would keep a core from everything else, up to the kernel's RT throttle.
        if self.mode == "realtime" and self.busy_wait > self.time_step / 2:
            raise ValueError(f"busy_wait must be at most half the time_step ({self.time_step / 2:g} s), "
                             f"got {self.busy_wait:g}")

    def step_count(self) -> int | None:
        return None if self.duration == 0 else int(round(self.duration / self.time_step))


class AnswerBuffer:
    """Answers to plant steps, keyed by the stamp they answer.

    Stamped answers (a JointState whose stamp names the step) are matched
    exactly; a duplicate or late one is counted, never used twice. Plain
    Float64 answers carry no stamp, so in lockstep they are matched by order:
    the n-th message answers the n-th step. With one_per_step (the forces: the
    plant sends the next state only after it took this step's answer), a plain
    answer still queued after the take answered a state twice: it is counted as
    a duplicate and dropped, so that it cannot answer the next state.
    """

    def __init__(self, what: str, one_per_step: bool = False):
        self.what = what
        self.one_per_step = one_per_step
        self.keep_stamped = True   # keep answers to match them; realtime reads only latest(): keeping them would leak
        self.use_stamped = True
        self.stamped_seen = False
        self._by_stamp: dict[int, float] = {}
        self._plain: deque[float] = deque()
        self._last_taken = -1
        self._latest: float | None = None
        self._latest_stamp = -1  # of the stamped answer in _latest: an older one arriving late never replaces it
        self._sent: dict[int, float] = {}
        self._latency: float | None = None
        self.duplicates = 0
        self.late = 0
        self.last_put: float | None = None  # the watchdog's: restarted after a stall of the plant, or a switch
        self.last_received: float | None = None  # when an answer really came

    @property
    def latest_stamp(self) -> int:
        """The stamp of the newest stamped answer (-1: none yet)."""
        return self._latest_stamp

    def put(self, stamp_ns: int, value: float) -> None:
        if stamp_ns >= self._latest_stamp:
            self._latest, self._latest_stamp = value, stamp_ns
        self.last_put = self.last_received = self._clock()
        if stamp_ns in self._sent:
            self._latency = self._clock() - self._sent.pop(stamp_ns)
        if not self.keep_stamped:
            return
        if stamp_ns <= self._last_taken:
            self.late += 1
        elif stamp_ns in self._by_stamp:
            self.duplicates += 1
        else:
            self._by_stamp[stamp_ns] = value

    def put_plain(self, value: float) -> None:
        self._latest = value
        self.last_put = self.last_received = self._clock()
        if not self.use_stamped and self.keep_stamped:
            self._plain.append(value)

    def restart_watchdog(self, now: float) -> None:
        """Count this peer's silence from `now` (after the plant's own stall); never arms an unarmed one."""
        if self.last_put is not None:
            self.last_put = now

    def has(self, stamp_ns: int) -> bool:
        return stamp_ns in self._by_stamp if self.use_stamped else bool(self._plain)

    def take(self, stamp_ns: int) -> float:
        if stamp_ns > self._last_taken:
            self._last_taken = stamp_ns
        if self.use_stamped or stamp_ns in self._by_stamp:
            return self._by_stamp.pop(stamp_ns)
        value = self._plain.popleft()
        if self.one_per_step and self._plain:
            self.duplicates += len(self._plain)
            self._plain.clear()
        return value

    def discard_through(self, stamp_ns: int) -> None:
        """Forget answers up to stamp_ns (used while falling back without them)."""
        self._last_taken = max(self._last_taken, stamp_ns)
        for stamp in [s for s in self._by_stamp if s <= stamp_ns]:
            del self._by_stamp[stamp]
        self._plain.clear()

    def latest(self, default: float) -> float:
        return default if self._latest is None else self._latest

    # realtime latency: time from publishing a state to the answer that names it
    _clock = staticmethod(__import__("time").monotonic)

    def sent(self, stamp_ns: int, when: float) -> None:
        self._sent[stamp_ns] = when
        if len(self._sent) > 1000:  # answers that never came
            self._sent.pop(next(iter(self._sent)))

    def pop_latency(self) -> float | None:
        latency, self._latency = self._latency, None
        return latency


class ForceGuard:
    """Rejects NaN/inf commands (the last good one is held) and clamps to the actuator limit."""

    def __init__(self, limit: float):
        self.limit = limit
        self.rejected = 0
        self.clamped = 0
        self._last_good = 0.0

    def check(self, force: float, logger=None) -> float:
        if not math.isfinite(force):
            self.rejected += 1
            if logger is not None:
                logger.warning(f"rejected non-finite force command {force} ({self.rejected} so far); "
                               f"holding {self._last_good} N", throttle_duration_sec=1.0)
            return self._last_good
        if abs(force) > self.limit:
            self.clamped += 1
            if logger is not None:
                logger.warning(f"force command {force:.1f} N beyond actuator_force_limit={self.limit} N: "
                               f"clamped ({self.clamped} so far)", throttle_duration_sec=1.0)
            force = math.copysign(self.limit, force)
        self._last_good = force
        return force


class DurationHistogram:
    """Durations in 1 us bins up to 100 ms (plus an overflow bin): percentiles in constant memory,
    so a realtime soak of any length does not grow the plant."""

    BIN_S = 1e-6
    BINS = 100_000

    def __init__(self):
        # array.array, not numpy: one element's increment, on every step, costs less (docs/performance.md).
        self.counts = array.array("q", bytes(8 * (self.BINS + 1)))
        self.count = 0
        self.max_s: float | None = None
        self.last_s: float | None = None

    def add(self, seconds: float) -> None:
        # Comparisons, not min()/max(): this runs on every step, and two calls cost more than two comparisons.
        index = int(seconds / self.BIN_S)
        if index > self.BINS:
            index = self.BINS
        elif index < 0:
            index = 0
        self.counts[index] += 1
        self.count += 1
        self.last_s = seconds
        if self.max_s is None or seconds > self.max_s:
            self.max_s = seconds

    def above(self, seconds: float) -> int:
        return sum(self.counts[int(seconds / self.BIN_S) + 1:])

    def percentile_us(self, q: float) -> float | None:
        if not self.count:
            return None
        rank = int(np.searchsorted(np.cumsum(self.counts), q / 100.0 * self.count))
        return float(min(rank, self.BINS) * self.BIN_S * 1e6)


class StepStatistics:
    def __init__(self, mode: str):
        self.mode = mode
        self.steps = 0
        self.wall_time_s = 0.0
        self.drift_s = None
        self.timeouts = 0
        self.switches = 0
        self.duplicates = 0
        self.late_answers = 0
        self._lateness = DurationHistogram()
        self._latency = DurationHistogram()
        self._wait = DurationHistogram()

    def step_start(self, lateness_s: float) -> None:
        self._lateness.add(lateness_s)

    def last_lateness(self) -> float | None:
        """Sim time vs wall time at the last step: the deadline loop should keep it near 0."""
        return self._lateness.last_s

    def latency(self, seconds: float) -> None:
        self._latency.add(seconds)

    def answer_wait(self, seconds: float) -> None:
        self._wait.add(seconds)

    def summary(self) -> dict:
        out = {"mode": self.mode, "steps": self.steps, "wall_time_s": self.wall_time_s,
               "steps_per_s": self.steps / self.wall_time_s if self.wall_time_s > 0 else None,
               "controller_timeouts": self.timeouts, "controller_switches": self.switches,
               "duplicate_answers": self.duplicates, "late_answers": self.late_answers}
        if self.mode == "realtime":
            late, n = self._lateness.above(LATE_THRESHOLD_S), self._lateness.count
            out.update(late_steps=late,
                       late_steps_pct=100.0 * late / n if n else None,
                       jitter_p50_us=self._lateness.percentile_us(50),
                       jitter_p99_us=self._lateness.percentile_us(99),
                       jitter_max_us=None if self._lateness.max_s is None else self._lateness.max_s * 1e6,
                       latency_p50_us=self._latency.percentile_us(50),
                       latency_p99_us=self._latency.percentile_us(99),
                       drift_s=self.drift_s)
        else:
            out.update(answer_wait_p50_us=self._wait.percentile_us(50),
                       answer_wait_p99_us=self._wait.percentile_us(99))
        return out


def corner_node_name(node: str, corner: str) -> str:
    """The controller node answering for one corner of a half or full car: pid_controller_front_left.
    The quarter car's one corner ("") keeps the node's own name."""
    node = node.lstrip("/")
    return f"{node}_{corner}" if node and corner else node


@dataclass
class Span:
    """Steps start..end (end excluded) spent in a fallback by `who` (a controller, a road track)."""
    start: int
    end: int
    who: str

    @property
    def steps(self) -> int:
        return self.end - self.start


class Spans:
    """The fallback spans of one corner's controller or one road track, from plain step numbers."""

    def __init__(self):
        self.closed: list[Span] = []
        self.open: Span | None = None

    def begin(self, step: int, who: str) -> None:
        if self.open is None:
            self.open = Span(step, step, who)

    def end(self, step: int) -> Span | None:
        """Close the open span before step `step` (it ran the steps before); the span, None if none was open."""
        span, self.open = self.open, None
        if span is not None:
            span.end = max(step, span.start)
            self.closed.append(span)
        return span


def union_steps(spans: list[Span]) -> int:
    """The steps in at least one of the spans (corners that fell back together count once)."""
    total, reach = 0, -1
    for span in sorted(spans, key=lambda s: s.start):
        if span.end > max(reach, span.start):
            total += span.end - max(reach, span.start)
            reach = span.end
    return total


def degradation(spans: list[Span], steps: int, time_step: float, limit_pct: float, what: str, bound: str) -> str:
    """One line when the spans cover more than limit_pct of the run's steps, else ''.

    what: what happened, with {who} for the first span's node ("controller {who} fell back to 0 N");
    bound: the setting's name, for the line."""
    if not spans or steps <= 0:
        return ""
    covered = union_steps(spans)
    pct = 100.0 * covered / steps
    if pct <= limit_pct:
        return ""
    first = min(spans, key=lambda s: s.start)
    count = f"{len(spans)} span{'s' if len(spans) > 1 else ''}"
    return (f"{what.format(who=first.who)} for {covered * time_step:.3f} s of {steps * time_step:.3f} s "
            f"({pct:.1f} % > {bound}={limit_pct:g} %), {count} from t={first.start * time_step:.3f} s")


class CornerChannel:
    """One corner's answers: its buffer, its force guard, which controller drives it and its fallback spans."""

    def __init__(self, corner: str, settings: LoopSettings):
        self.corner = corner
        self.forces = AnswerBuffer("force", one_per_step=True)
        self.guard = ForceGuard(settings.actuator_force_limit)
        self.selector = ControllerSelector(corner_node_name(settings.active_controller, corner), [
            (round(t / settings.time_step), corner_node_name(name, corner))
            for t, name in parse_schedule(settings.switch_schedule)])
        self.fallback = Spans()
        self.lost_at = 0.0     # monotonic time of the loss
        self.lost_stamp = -1   # the stamp of the step it was lost at

    def select(self, node: str) -> None:
        self.selector.select(corner_node_name(node, self.corner))

    def lose(self, step: int, stamp_ns: int, now: float) -> None:
        self.selector.lost = True
        self.lost_at, self.lost_stamp = now, stamp_ns
        self.fallback.begin(step, self.selector.active or "")

    def answers_again(self, now: float, stamp_ns: int, watchdog_s: float | None) -> bool:
        """Whether the lost controller answers again, so that it can drive from this step (stamp_ns) on.

        Real time (watchdog_s): an answer received after the loss, within watchdog_s, that names a state at most
        watchdog_s old (a plain answer names none: its arrival is enough); a burst of answers to states queued
        while it was stopped does not count. Lockstep (watchdog_s None): an answer that names a state published
        after the loss; plain answers are matched by order, which a loss breaks: never."""
        forces = self.forces
        if not self.selector.lost:
            return False
        if watchdog_s is None:
            return forces.use_stamped and forces.latest_stamp > self.lost_stamp
        received = forces.last_received
        if received is None or received <= self.lost_at or now - received > watchdog_s:
            return False
        return not forces.use_stamped or forces.latest_stamp >= stamp_ns - round(watchdog_s * 1e9)

    def take_back(self, step: int) -> Span | None:
        self.selector.lost = False
        self.forces.last_put = self.forces.last_received
        return self.fallback.end(step)
