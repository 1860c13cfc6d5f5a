"""Half and full car composed in this process, in lockstep: one PID or passive controller per corner, against the
offline loop. (A half car across processes: test_parameters_in_force.py counts every corner's answers.)"""
import numpy as np

from quartercar_analysis.recording_metrics import load_run, metrics_of
from quartercar_analysis.vehicle_offline import run_vehicle_offline
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.vehicles import CORNERS, VehicleParameters
from quartercar_recording.reader import read_recording
from quartercar_scenario.scenario import Scenario
from road_profile.roads import make_road


def test_half_car_with_a_pid_per_corner_equals_the_offline_loop(inprocess_runner, tmp_path):
    # 10 m/s over a 1.778 m wheelbase: the rear wheel's road is 177.8 steps late (interpolated).
    scenario = Scenario(profile="bump", controller="pid", duration=1.5, sets={"model": "half"})
    result = inprocess_runner.run(scenario, str(tmp_path / "half.mcap"))
    assert result.status == "finished"
    run = load_run(result.output)
    ref = run_vehicle_offline("half", VehicleParameters(), [make_road("bump")],
                              [PidController(PidSettings()) for _ in CORNERS["half"]], 1.5)
    v = run.vehicle
    assert v.time_s.size == 1500
    assert np.max(np.abs(v.body_position - ref.body_position)) < 1e-9
    assert np.max(np.abs(v.wheel_displacement_m - ref.wheel_displacement_m)) < 1e-9
    assert np.max(np.abs(v.force_n - ref.force_n)) < 1e-6
    assert np.max(np.abs(v.road_m - ref.road_m)) < 1e-12
    assert np.max(np.abs(v.body_acceleration[:, 1] - ref.body_acceleration[:, 1])) < 1e-6  # pitch, rad/s^2
    assert np.max(np.abs(ref.road_m[:, 0] - ref.road_m[:, 1])) > 0.01   # the rear really runs behind
    counts = read_recording(result.output).message_counts
    for corner in CORNERS["half"]:
        assert counts[f"/actuator/{corner}/force_stamped"] == 1500
    metrics = metrics_of(run)
    assert metrics["model"] == "half"
    assert metrics["peak_pitch_rate_rad_s"] == np.max(np.abs(v.body_velocity[:, 1]))
    assert metrics["peak_pitch_rate_rad_s"] > 0.05


def test_full_car_with_a_left_only_bump_rolls(inprocess_runner, tmp_path):
    scenario = Scenario(profile="bump", controller="passive", duration=2.0, sets={"model": "full"},
                        right_road={"amplitude": 0.0})
    result = inprocess_runner.run(scenario, str(tmp_path / "full.mcap"))
    assert result.status == "finished"
    run = load_run(result.output)
    ref = run_vehicle_offline("full", VehicleParameters(), [make_road("bump"),
                                                             make_road("bump", amplitude=0.0)],
                              [PidController(PidSettings(kp=0.0, ki=0.0, kd=0.0)) for _ in CORNERS["full"]], 2.0)
    v = run.vehicle
    assert v.time_s.size == 2000
    assert np.max(np.abs(v.body_position - ref.body_position)) < 1e-9
    assert np.all(v.force_n == 0.0)
    assert np.all(v.road_m[:, [1, 3]] == 0.0) and np.max(v.road_m[:, 0]) > 0.04
    metrics = metrics_of(run)
    assert metrics["peak_roll_rad"] > 0.005 and metrics["rms_roll_accel_rad_s2"] > 0.0
