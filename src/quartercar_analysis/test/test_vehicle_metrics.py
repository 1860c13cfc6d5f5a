"""Vehicle metrics: a decoupled half car's corners are quarter cars, so their figures must be the
quarter car's own; body figures against their definitions."""
import numpy as np
import pytest

from quartercar_analysis.metrics import run_metrics
from quartercar_analysis.offline import run_offline
from quartercar_analysis.vehicle_metrics import CORNER_METRICS, vehicle_metrics
from quartercar_analysis.vehicle_offline import run_vehicle_offline
from quartercar_controller.pid import PidController, PidSettings
from quartercar_plant.model import STANDARD_GRAVITY
from quartercar_plant.vehicles import VehicleParameters
from road_profile.roads import make_road

BAJA = VehicleParameters()
DECOUPLED = BAJA.replace(pitch_inertia=BAJA.body_mass * BAJA.front_axle_distance * BAJA.rear_axle_distance)
STEP = make_road("step", amplitude=0.03)


@pytest.fixture(scope="module")
def decoupled_run():
    pid = PidSettings(kp=500.0, ki=2000.0, kd=100.0)
    return run_vehicle_offline("half", DECOUPLED, [STEP], [PidController(pid), PidController(pid)], 3.0,
                               vehicle_speed=0.0), pid


def test_decoupled_corners_have_the_quarter_cars_metrics(decoupled_run):
    traj, pid = decoupled_run
    metrics = vehicle_metrics(traj, DECOUPLED, STEP)
    for axle in ("front", "rear"):
        ref = run_offline(DECOUPLED.quarter_car(axle), STEP, PidController(pid), 3.0)
        np.testing.assert_allclose(traj.corner(axle).body_acceleration_mps2, ref.body_acceleration_mps2, atol=1e-9)
        expected = run_metrics(ref.time_s, ref.body_displacement_m, ref.wheel_displacement_m,
                               ref.body_acceleration_mps2, ref.force_n, ref.road_m, DECOUPLED.quarter_car(axle))
        for key in CORNER_METRICS:
            assert metrics[f"{axle}_{key}"] == pytest.approx(expected[key], rel=1e-9, abs=1e-12), key


def test_body_metrics_follow_their_definitions(decoupled_run):
    traj, _ = decoupled_run
    metrics = vehicle_metrics(traj, DECOUPLED, STEP)
    pitch_rate = traj.body_velocity[:, 1]
    assert metrics["peak_pitch_rate_rad_s"] == np.max(np.abs(pitch_rate))
    assert metrics["rms_pitch_accel_rad_s2"] == pytest.approx(np.sqrt(np.mean(traj.body_acceleration[:, 1] ** 2)))
    assert "peak_roll_rad" not in metrics                       # a half car does not roll
    # heave and pitch acceleration from the corner accelerations (front mount at -a, rear at +b)
    a, b = DECOUPLED.front_axle_distance, DECOUPLED.rear_axle_distance
    front, rear = traj.corner_acceleration_mps2[:, 0], traj.corner_acceleration_mps2[:, 1]
    np.testing.assert_allclose(traj.body_acceleration[:, 1], (rear - front) / (a + b), atol=1e-9)
    np.testing.assert_allclose(traj.body_acceleration[:, 0], (b * front + a * rear) / (a + b), atol=1e-9)
    # the worst corner's tire load relative to its own static load, (Mb/2 share + mu) g
    share = {"front": b / (a + b), "rear": a / (a + b)}
    for i, axle in enumerate(("front", "rear")):
        static = (0.5 * DECOUPLED.body_mass * share[axle] + 15.0) * STANDARD_GRAVITY
        tire = 50000.0 * (traj.road_m[:, i] - traj.wheel_displacement_m[:, i])
        assert metrics[f"{axle}_rms_dynamic_tire_load_pct"] == pytest.approx(
            100.0 * np.sqrt(np.mean(tire ** 2)) / static, rel=1e-12)
    assert metrics["steady_state_error_m"] == traj.body_position[-1, 0]   # the PI part brings heave back


def test_full_car_reports_roll(decoupled_run):
    traj = run_vehicle_offline("full", BAJA, [make_road("bump"), make_road("bump", amplitude=0)],
                               [PidController(PidSettings(kp=0.0, ki=0.0, kd=0.0)) for _ in range(4)], 2.0)
    metrics = vehicle_metrics(traj, BAJA, None)
    assert metrics["peak_roll_rad"] == np.max(np.abs(traj.body_position[:, 2])) > 0.005
    assert metrics["rms_force_n"] == 0.0 and metrics["linear_model_valid"] is True
