"""The metric registry: the built-in metrics are registered functions of a Run, merged in order; a failing or
malformed metric is one line naming it; a loaded run carries what the metrics read."""
import math

import numpy as np
import pytest

from quartercar_analysis import run as runs
from quartercar_analysis.recording_metrics import at_rest, metrics_of
from quartercar_analysis.run import MetricError, compute_metrics, metric_keys, run_of

BUILT_IN = ("controller", "motion", "run_length", "timing", "topics")


def test_the_built_in_metrics_are_registered_and_give_the_keys_of_a_run():
    functions = runs.metric_functions()
    assert list(functions)[:5] == list(BUILT_IN)
    assert {dist for _, dist in functions.values()} >= {runs.BUILT_IN}
    keys = metric_keys()
    assert {"overshoot_pct", "weighted_rms_body_accel_mps2", "peak_tire_unloading_n", "diverged"} <= set(keys["motion"])
    assert keys["run_length"] == ("steps", "sim_time_s", "wall_time_s")
    assert {"late_steps", "road_stale_time_s", "foreign_messages"} <= set(keys["timing"])
    assert keys["topics"] == ()  # recorded_fraction is a mapping per topic, not a figure


def test_a_run_at_rest_has_every_figure_and_no_motion():
    metrics = metrics_of(at_rest(steps=100))
    assert metrics["steps"] == 100 and metrics["sim_time_s"] == pytest.approx(0.1)
    assert metrics["peak_body_displacement_m"] == 0.0 and metrics["rms_force_n"] == 0.0
    assert metrics["steady_state_error_m"] == 0.0 and metrics["overshoot_pct"] == -100.0  # x1 stays 0 under a step
    assert metrics["diverged"] is False and metrics["linear_model_valid"] is True


def test_a_later_metric_replaces_an_earlier_key_and_adds_its_own(monkeypatch):
    functions = dict(runs.metric_functions())
    functions["zz_user"] = (lambda run: {"steps": -1, "mean_road_m": float(np.mean(run.road))}, "someone-else")
    monkeypatch.setattr(runs, "metric_functions", lambda: functions)
    metrics = compute_metrics(run_of(at_rest()))
    assert metrics["steps"] == -1 and metrics["mean_road_m"] == 0.0
    assert list(metrics)[-1] == "mean_road_m"
    monkeypatch.setattr(runs, "metric_keys", lambda: {"motion": ("overshoot_pct",), "zz_user": ("mean_road_m",)})
    assert runs.added_metric_keys() == ["mean_road_m"]


def test_a_new_built_in_metric_is_a_column_with_no_table_edited(monkeypatch):
    """Only the metrics the tables choose from are left to them: one more of ours, like anyone's, adds its keys."""
    monkeypatch.setattr(runs, "metric_keys", lambda: {"motion": ("overshoot_pct",), "timing": ("late_steps",),
                                                      "landing": ("peak_tire_force_n",), "zz_user": ("mean_road_m",)})
    assert runs.added_metric_keys() == ["peak_tire_force_n", "mean_road_m"]


@pytest.mark.parametrize("metric,message", [
    (lambda run: 1 / 0, "metric 'broken' failed: ZeroDivisionError: division by zero"),
    (lambda run: [1.0], "metric 'broken' must return a dict of names to values, got list"),
    (lambda run: {1: 2.0}, "metric 'broken' must return a dict of names to values, got dict"),
])
def test_a_failing_or_malformed_metric_is_named(monkeypatch, metric, message):
    monkeypatch.setattr(runs, "metric_functions", lambda: {"broken": (metric, "someone-else")})
    with pytest.raises(MetricError) as error:
        compute_metrics(run_of(at_rest()))
    assert str(error.value) == message


def test_a_run_carries_its_parameters_signals_and_events(tmp_path):
    import quartercar

    run = quartercar.simulate(profile="sine", controller="passive", duration=1.0,
                              set={"frequency": 2.0, "start_time": 0.1}, output=str(tmp_path / "sine.mcap"))
    again = quartercar.load(run.recording)
    assert isinstance(again, quartercar.Run) and again.recording == run.recording
    assert again.parameters["road"]["profile"] == "sine" and again.parameters["road"]["frequency"] == 2.0
    assert again.parameters["plant"]["sprung_mass"] == 300.0
    assert [e["event"] for e in again.events][:1] == ["started"] and again.events[-1]["event"] == "finished"
    np.testing.assert_allclose(again.road, 0.05 * np.sin(2 * math.pi * 2.0 * np.maximum(again.t - 0.1, 0.0)),
                               rtol=0, atol=1e-15)
    # body acceleration: the IMU's, as the plant's own formula gives it on the recorded state
    p = again.parameters["plant"]
    formula = (-p["suspension_stiffness"] * (again.body - again.wheel)
               - p["suspension_damping"] * np.gradient(again.body - again.wheel, again.t) + again.force)
    assert again.body_acceleration.shape == again.t.shape and np.isfinite(again.body_acceleration).all()
    assert np.corrcoef(again.body_acceleration[10:], formula[10:] / p["sprung_mass"])[0, 1] > 0.99
    assert again.metrics == {**run.metrics, "recording": run.recording}
