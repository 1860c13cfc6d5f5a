"""recorded_fraction from a recording's own records: what the file holds of what the plant sent."""
import json
from types import SimpleNamespace

from quartercar_analysis.recording_metrics import recorded_fraction
from quartercar_recording.loss import COUNTS_RECORD

PLANT = {"duration": json.dumps(15.0), "time_step": json.dumps(0.001), "mode": json.dumps("realtime")}


def run_data(finished: dict, received: int) -> SimpleNamespace:
    counts = {topic: json.dumps({"received": received, "lost": 0})
              for topic in ("/plant/joint_states", "/plant/imu", "/plant/road", "/actuator/force_stamped")}
    return SimpleNamespace(finished=finished, message_counts={},
                           metadata={"quartercar.parameters.plant": PLANT, COUNTS_RECORD: counts})


def test_the_plant_topics_are_held_to_the_run_steps():
    fractions = recorded_fraction(run_data({"steps": 15000, "mode": "realtime"}, 12000))
    assert fractions["/plant/joint_states"] == 0.8 and fractions["/actuator/force_stamped"] == 1.0


def test_a_file_without_the_end_of_run_is_held_to_the_steps_its_duration_asks_for():
    """A recorder that went deaf 3 s into a 15 s run sees no gap (nothing came after), and never got the
    plant's summary: 3,002 states are a fifth of the run, not all of it."""
    fractions = recorded_fraction(run_data({}, 3002))
    assert fractions["/plant/joint_states"] == 3002 / 15000
    assert fractions["/actuator/force_stamped"] == 1.0   # a peer's topic: its tail cannot be told
