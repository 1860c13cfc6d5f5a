import math

import pytest

from quartercar_plant.stepping import (
    AnswerBuffer,
    ControllerSelector,
    CornerChannel,
    ForceGuard,
    LoopSettings,
    Span,
    Spans,
    StepStatistics,
    degradation,
    union_steps,
)


def test_stamped_answers_are_matched_by_stamp_and_never_used_twice():
    buffer = AnswerBuffer("force")
    buffer.put(2_000_000, 3.0)   # an answer for a later step waits its turn
    buffer.put(1_000_000, 2.0)
    assert buffer.has(1_000_000) and buffer.take(1_000_000) == 2.0
    buffer.put(1_000_000, 9.0)   # late duplicate of a step already taken
    assert buffer.late == 1 and not buffer.has(1_000_000)
    buffer.put(2_000_000, 4.0)   # duplicate of a pending step: the first one stands
    assert buffer.duplicates == 1 and buffer.take(2_000_000) == 3.0


def test_plain_answers_are_matched_by_order():
    buffer = AnswerBuffer("force")
    buffer.use_stamped = False
    buffer.put_plain(1.0)
    buffer.put_plain(2.0)
    assert buffer.take(0) == 1.0 and buffer.take(1_000_000) == 2.0
    assert not buffer.has(2_000_000)


def test_a_plain_force_answering_one_state_twice_does_not_answer_the_next():
    """The plant sends state k+1 only after it took the answer to state k: a second answer queued by then
    answered state k again (a controller that publishes twice per state, or on a timer)."""
    forces = AnswerBuffer("force", one_per_step=True)
    forces.use_stamped = False
    forces.put_plain(1.0)
    forces.put_plain(1.5)                # the same state answered again
    assert forces.take(0) == 1.0 and forces.duplicates == 1
    assert not forces.has(1_000_000)     # waits for the answer to the next state
    forces.put_plain(2.0)
    assert forces.take(1_000_000) == 2.0


def test_restarting_the_watchdog_moves_only_an_armed_one(monkeypatch):
    now = [10.0]
    monkeypatch.setattr(AnswerBuffer, "_clock", staticmethod(lambda: now[0]))
    silent, heard = AnswerBuffer("force"), AnswerBuffer("force")
    heard.put_plain(1.0)                 # last heard at t = 10 s
    for buffer in (silent, heard):
        buffer.restart_watchdog(16.5)    # the plant itself stood still until t = 16.5 s
    assert silent.last_put is None       # a peer never heard from stays unarmed
    assert heard.last_put == 16.5 and heard.latest(0.0) == 1.0


def test_force_guard_rejects_nan_and_clamps():
    guard = ForceGuard(limit=100.0)
    assert guard.check(50.0) == 50.0
    assert guard.check(math.nan) == 50.0 and guard.check(math.inf) == 50.0
    assert guard.check(-500.0) == -100.0
    assert (guard.rejected, guard.clamped) == (2, 1)


def test_loop_settings_validation():
    assert LoopSettings(duration=2.0, time_step=1e-3).step_count() == 2000
    assert LoopSettings().step_count() is None
    with pytest.raises(ValueError, match="mode must be one of lockstep, realtime, got 'fast'"):
        LoopSettings(mode="fast")
    with pytest.raises(ValueError, match="time_step must be > 0"):
        LoopSettings(time_step=-1e-3)
    assert LoopSettings(mode="realtime", time_step=1e-3, busy_wait=5e-4).busy_wait == 5e-4
    assert LoopSettings(mode="lockstep", time_step=1e-4).busy_wait == 5e-5  # lockstep never busy-waits
    with pytest.raises(ValueError, match=r"busy_wait must be at most half the time_step \(0.0005 s\), got 0.0006"):
        LoopSettings(mode="realtime", time_step=1e-3, busy_wait=6e-4)


def test_realtime_summary_counts_late_steps():
    stats = StepStatistics("realtime")
    for lateness in [0.0, 1e-5, 2e-3, 5e-5]:
        stats.step_start(lateness)
    stats.steps, stats.wall_time_s = 4, 0.004
    summary = stats.summary()
    assert summary["late_steps"] == 1 and summary["late_steps_pct"] == 25.0
    assert summary["jitter_max_us"] == pytest.approx(2000.0)


def test_duration_histogram_percentiles_in_constant_memory():
    from quartercar_plant.stepping import DurationHistogram
    histogram = DurationHistogram()
    for us in range(1, 1001):           # 1..1000 us
        histogram.add(us * 1e-6)
    histogram.add(5.0)                  # beyond the range: counted in the overflow bin
    assert histogram.percentile_us(50) == pytest.approx(500.0, abs=2.0)
    assert histogram.percentile_us(99) == pytest.approx(991.0, abs=2.0)
    assert histogram.above(1e-3) == 1 and histogram.max_s == 5.0
    assert histogram.counts.itemsize * len(histogram.counts) == 8 * (DurationHistogram.BINS + 1)


def test_a_nameless_answer_is_never_adopted_as_the_active_controller():
    selector = ControllerSelector()
    assert not selector.accepts("") and selector.active is None
    assert selector.accepts("/pid_controller") and selector.active == "pid_controller"
    assert not selector.accepts("pi_controller") and not selector.accepts("")


def test_realtime_keeps_only_the_newest_answer():
    buffer = AnswerBuffer("force")
    buffer.keep_stamped = False  # realtime
    buffer.put(2_000_000, 20.0)
    buffer.put(1_000_000, 10.0)  # an older step's answer, arriving late
    assert buffer.latest(0.0) == 20.0
    buffer.use_stamped = False   # a plain Float64 controller: nothing queues up over a long run
    for k in range(10_000):
        buffer.put_plain(float(k))
    assert buffer.latest(0.0) == 9999.0 and not buffer.has(0)


def test_fallback_spans_count_the_steps_between_their_boundaries():
    spans = Spans()
    assert spans.end(5) is None                       # nothing open
    spans.begin(10, "pid")
    spans.begin(12, "pid")                            # already open: the first start stands
    assert spans.end(15) == Span(10, 15, "pid") and spans.open is None
    spans.begin(20, "pid")
    assert spans.end(20).steps == 0                   # back at the same boundary: no step at 0 N
    assert [s.steps for s in spans.closed] == [5, 0]


def test_spans_of_corners_falling_back_together_count_once():
    spans = [Span(10, 20, "a"), Span(15, 30, "b"), Span(40, 45, "a"), Span(41, 42, "b")]
    assert union_steps(spans) == 10 + 10 + 5          # 10..30 and 40..45
    assert union_steps([]) == 0


def test_a_run_is_degraded_when_its_spans_exceed_the_bound():
    spans = [Span(500, 520, "pid_controller"), Span(900, 905, "pid_controller")]
    what, bound = "controller {who} fell back to 0 N", "max_fallback_pct"
    # 25 of 2000 steps = 1.25 %
    assert degradation(spans, 2000, 1e-3, 1.25, what, bound) == ""
    assert degradation(spans, 2000, 1e-3, 1.0, what, bound) == (
        "controller pid_controller fell back to 0 N for 0.025 s of 2.000 s (1.2 % > max_fallback_pct=1 %), "
        "2 spans from t=0.500 s")
    assert degradation([], 2000, 1e-3, 0.0, what, bound) == ""


def test_a_lost_controller_answers_again_with_an_answer_to_a_current_state(monkeypatch):
    """Real time: an answer after the loss, within the watchdog, naming a state at most the watchdog old."""
    now = [10.0]
    monkeypatch.setattr(AnswerBuffer, "_clock", staticmethod(lambda: now[0]))
    channel = CornerChannel("", LoopSettings(mode="realtime"))
    channel.forces.put(1_000_000_000, 5.0)            # the answer to the state stamped 1 s, at t = 10 s
    assert not channel.answers_again(10.0, 1_001_000_000, 0.02)   # not lost: nothing to take back
    channel.lose(30, 1_030_000_000, now=10.03)
    assert not channel.answers_again(10.03, 1_030_000_000, 0.02)  # nothing came since the loss
    now[0] = 10.5
    channel.forces.put(1_040_000_000, 0.0)            # after a stop: the answer to a state 0.46 s old
    assert not channel.answers_again(10.5, 1_500_000_000, 0.02)
    channel.forces.put(1_481_000_000, 0.0)            # 19 ms old
    assert channel.answers_again(10.5, 1_500_000_000, 0.02)
    assert not channel.answers_again(10.521, 1_521_000_000, 0.02)  # and silent since: not any more
    assert channel.take_back(530) == Span(30, 530, "") and not channel.selector.lost


def test_in_lockstep_a_lost_controller_answers_again_with_an_answer_to_a_later_step():
    channel = CornerChannel("", LoopSettings(active_controller="pid"))
    channel.lose(50, 50_000_000, now=0.0)
    channel.forces.put(50_000_000, 1.0)               # the answer it owed for the step it was lost at: too late
    assert not channel.answers_again(0.0, 52_000_000, None)
    channel.forces.put(51_000_000, 1.0)
    assert channel.answers_again(0.0, 52_000_000, None)
    channel.forces.use_stamped = False                # plain answers: which step they answer is unknown
    assert not channel.answers_again(0.0, 52_000_000, None)
