"""quartercar frequency through the real nodes: the passive car's measured transmissibility agrees with
the linear model within 2 % at every tone (multisine, tones at multiples of 1/T: exact after settling)."""
import csv
import json
import os

import pytest

from quartercar_analysis.frequency_response import RESPONSES
from quartercar_scenario.frequency import (
    FrequencyError,
    FrequencyOptions,
    measure,
    scenario_for,
    settle_for,
    write_outputs,
)


def test_passive_transmissibility_through_the_nodes_matches_the_model(inprocess_runner, tmp_path):
    # 4 s of settling (the body mode decays as exp(-1.7 t)) and one 1 s period: 5 s simulated
    options = FrequencyOptions(controllers=("passive",), period=1.0, min_frequency=1.0, max_frequency=25.0,
                               tones=20, settle=4.0)
    (result,) = measure(inprocess_runner, options, str(tmp_path / "runs"))
    assert result.status == "finished" and result.analytic is not None
    assert result.frequency_hz.size >= 12 and result.frequency_hz[0] == 1.0 and result.frequency_hz[-1] == 25.0
    errors = result.errors_pct()
    for name in RESPONSES:
        assert errors[name]["complex"] < 2.0, (name, errors[name])
    paths = write_outputs([result], options, str(tmp_path / "report"))
    with open(paths["csv"], encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 3 * result.frequency_hz.size
    assert max(abs(float(r["magnitude_error_pct"])) for r in rows) < 2.0
    with open(paths["summary"], encoding="utf-8") as stream:
        summary = json.load(stream)["controllers"][0]
    assert summary["status"] == "finished" and 1.0 <= summary["body_peak_hz"] <= 1.5  # the body resonance
    assert os.path.getsize(paths["plot"]) > 10_000


@pytest.mark.parametrize("kwargs,message", [
    ({"controllers": ("skyhook-9000",)}, "--controller must be among"),
    ({"period": 2.0, "min_frequency": 0.25}, "multisine_min_frequency must be >= 1/multisine_period"),
    ({"max_frequency": 600.0}, "below the Nyquist frequency 500 Hz"),
    ({"sets": {"start_time": 1.0}}, "--set start_time: the road is set by the frequency options"),
    ({"excitation": "noise"}, "--excitation must be one of multisine, chirp"),
])
def test_bad_options_are_refused_before_any_run(kwargs, message):
    with pytest.raises(FrequencyError, match=message):
        FrequencyOptions(**kwargs)


@pytest.mark.parametrize("excitation,preset,duration", [("chirp", "passive", 45.5), ("multisine", "pi", 16.0)])
def test_run_lengths_follow_the_settle_time_and_reach_the_nodes_as_plain_numbers(excitation, preset, duration):
    options = FrequencyOptions(controllers=(preset,), excitation=excitation)
    settle = settle_for(options, preset)  # passive 5.47 s; PI: its slowest closed-loop pole
    scenario = scenario_for(options, preset, settle)
    assert scenario.duration == pytest.approx(duration)
    for spec in scenario.nodes():
        assert not any("np." in arg for arg in spec.ros_args()), spec.ros_args()
