"""The nonlinear corner (quartercar_plant.corner) against an independent reference (nonlinear_reference.py:
solve_ivp at rtol 1e-11 on the physical equations, with events), on the issue's run and on other cars and roads."""
import math

import numpy as np
import pytest
from nonlinear_reference import full, half, quarter, reference

import quartercar
from quartercar_analysis.offline import run_offline
from quartercar_analysis.vehicle_offline import run_vehicle_offline
from quartercar_plant.corner import NonlinearQuarterCar
from quartercar_plant.model import QuarterCar, QuarterCarParameters
from quartercar_plant.vehicles import QuarterCarPlant, VehicleParameters
from quartercar_scenario.offline import controller_for
from road_profile.roads import make_road

ISSUE_SETS = {"amplitude": 0.15, "tire_lift_off": True, "bump_stop_clearance": 0.05, "bump_stop_stiffness": 2e5,
              "rebound_stop_clearance": 0.06, "rebound_stop_stiffness": 1e5, "suspension_damping_rebound": 2400.0}
ISSUE_CAR = {"cb": 0.05, "kb": 2e5, "cr_clearance": 0.06, "kr": 1e5, "c_rebound": 2400.0}


def held_forces(force_n: np.ndarray) -> np.ndarray:
    """The force over the step from each sample: a trajectory's force_n[k] is the one that ended at t_k."""
    return np.append(force_n[1:], 0.0)[:, None]


@pytest.fixture(scope="module")
def issue_run():
    return quartercar.simulate(profile="step", controller="passive", duration=2.0, engine="offline", set=ISSUE_SETS)


@pytest.fixture(scope="module")
def issue_reference(issue_run):
    return reference(quarter(**ISSUE_CAR), issue_run.road[:, None], held_forces(issue_run.force), 1e-3)


def test_the_issue_run_uses_its_settings(issue_run):
    plant = issue_run.parameters["plant"]
    assert {k: plant[k] for k in ISSUE_SETS if k != "amplitude"} == {k: v for k, v in ISSUE_SETS.items()
                                                                    if k != "amplitude"}
    assert issue_run.parameters["road"]["amplitude"] == 0.15
    linear = quartercar.simulate(profile="step", controller="passive", duration=2.0, engine="offline",
                                 set={"amplitude": 0.15})
    assert np.max(np.abs(linear.wheel - issue_run.wheel)) > 0.05  # the wheel flies: far from the linear one


def test_the_issue_run_matches_the_reference(issue_run, issue_reference):
    states, airborne = issue_reference.states, issue_reference.airborne_s
    assert airborne[0] > 0.1   # it does leave the road, and hit the stops (below)
    assert np.max(np.abs(states[:, 0] - issue_run.body)) < 1e-7
    assert np.max(np.abs(states[:, 2] - issue_run.wheel)) < 1e-7
    assert np.max(np.abs(states[:, 3] - issue_run.data.trajectory.wheel_velocity_mps)) < 1e-6
    travel = issue_run.body - issue_run.wheel
    assert travel.min() < -0.05 and travel.max() > 0.06  # both stops engaged


def test_the_issue_run_metrics_match_the_reference(issue_run, issue_reference):
    metrics = issue_run.metrics
    assert abs(metrics["airborne_time_s"] - issue_reference.airborne_s[0]) < 1e-6  # the issue asks 2 ms
    assert metrics["bump_stop_contacts"] == issue_reference.contacts["bump_stop"] >= 1
    assert metrics["rebound_stop_contacts"] == issue_reference.contacts["rebound_stop"] >= 1
    travel = issue_reference.states[:, 0] - issue_reference.states[:, 2]
    assert metrics["peak_bump_stop_force_n"] == pytest.approx(2e5 * (-travel.min() - 0.05), rel=1e-6)
    assert metrics["peak_rebound_stop_force_n"] == pytest.approx(1e5 * (travel.max() - 0.06), rel=1e-6)
    # The largest total tire force: the road's one-step ramp of 0.15 m at t = 0.5 s (ct h / dt) in it.
    wheel, rate = issue_reference.states[:, 2], issue_reference.states[:, 3]
    k = 500
    assert metrics["peak_tire_force_n"] == pytest.approx(350 * 9.80665 + 180000 * (0.15 - wheel[k])
                                                         + 800 * (150.0 - rate[k]), rel=1e-9)
    linear = quartercar.simulate(profile="step", controller="passive", duration=0.1, engine="offline")
    assert linear.metrics["airborne_time_s"] is None and linear.metrics["bump_stop_contacts"] is None
    assert linear.metrics["peak_tire_force_n"] == pytest.approx(350 * 9.80665, rel=1e-12)


def test_with_a_sensor_model_the_metrics_use_the_true_state_and_the_stops(issue_run):
    """The published state is then a measurement: the body acceleration is computed from the true state, with
    the stops and the rebound damping in the suspension's force (the IMU's value otherwise)."""
    measured = quartercar.simulate(profile="step", controller="passive", duration=2.0, engine="offline",
                                   set={**ISSUE_SETS, "sensor_delay_steps": 1})
    np.testing.assert_allclose(measured.body_acceleration, issue_run.body_acceleration, rtol=0, atol=1e-9)
    assert measured.metrics["airborne_time_s"] == pytest.approx(issue_run.metrics["airborne_time_s"], abs=1e-12)


@pytest.mark.parametrize("case", ["other car, sine at wheel hop, skyhook", "10 ms steps"])
def test_other_cars_and_roads_match_the_reference(case):
    if case.startswith("other"):
        params = QuarterCarParameters(sprung_mass=250.0, unsprung_mass=40.0, suspension_stiffness=25000.0,
                                      suspension_damping=1500.0, tire_stiffness=200000.0, tire_damping=500.0,
                                      tire_lift_off=True, bump_stop_clearance=0.03, bump_stop_stiffness=3e5,
                                      suspension_damping_rebound=3000.0)
        car = quarter(250.0, 40.0, 25000.0, 1500.0, 200000.0, 500.0, cb=0.03, kb=3e5, c_rebound=3000.0)
        road, controller, time_step = make_road("sine", amplitude=0.04, frequency=11.0), \
            controller_for("skyhook", {}), 1e-3
    else:
        params = QuarterCarParameters(**{k: v for k, v in ISSUE_SETS.items() if k != "amplitude"})
        car = quarter(**ISSUE_CAR)
        road, controller, time_step = make_road("step", amplitude=0.15), controller_for("passive", {}, 1e-2), 1e-2
    trajectory = run_offline(params, road, controller, 1.0 if case.startswith("other") else 2.0, time_step)
    expected = reference(car, trajectory.road_m[:, None], held_forces(trajectory.force_n), time_step)
    states, airborne = expected.states, expected.airborne_s
    assert np.max(np.abs(states[:, 0] - trajectory.body_displacement_m)) < 1e-7
    assert np.max(np.abs(states[:, 2] - trajectory.wheel_displacement_m)) < 1e-7
    lift_offs = np.count_nonzero(np.diff((trajectory.wheel_displacement_m - trajectory.road_m) > 0.0) == 1)
    assert airborne[0] > 0 and lift_offs >= (3 if case.startswith("other") else 1)


@pytest.mark.parametrize("model", ["half", "full"])
def test_the_half_and_full_car_match_the_reference(model):
    """Every corner nonlinear, the rear wheels on the road 0.178 s later, different tracks on the full car."""
    params = VehicleParameters(front_tire_lift_off=True, rear_tire_lift_off=True, front_bump_stop_clearance=0.04,
                               rear_bump_stop_clearance=0.05, front_rebound_stop_clearance=0.05,
                               rear_rebound_stop_clearance=0.06, front_suspension_damping_rebound=700.0,
                               rear_suspension_damping_rebound=800.0)
    stops = {"cb": np.array([0.04, 0.05]), "cr_clearance": np.array([0.05, 0.06]), "c_rebound": (700.0, 800.0)}
    if model == "half":
        roads, car = [make_road("step", amplitude=0.15)], half(**stops)
        controllers = [controller_for("passive", {}) for _ in range(2)]
    else:
        roads = [make_road("step", amplitude=0.15), make_road("step", amplitude=0.08, start_time=0.6)]
        car = full(**{**stops, "cb": stops["cb"][[0, 0, 1, 1]], "cr_clearance": stops["cr_clearance"][[0, 0, 1, 1]]})
        controllers = [controller_for("passive", {}) for _ in range(4)]
    trajectory = run_vehicle_offline(model, params, roads, controllers, 1.0)
    forces = np.vstack([trajectory.force_n[1:], np.zeros((1, trajectory.force_n.shape[1]))])
    expected = reference(car, trajectory.road_m, forces, 1e-3)
    nb = trajectory.body_position.shape[1]
    assert np.max(np.abs(expected.states[:, :nb] - trajectory.body_position)) < 1e-7
    assert np.max(np.abs(expected.states[:, 2 * nb:2 * nb + car.mu.size] - trajectory.wheel_displacement_m)) < 1e-7
    assert expected.airborne_s.min() > 0 and expected.contacts["bump_stop"] >= 2  # every wheel flies


def test_several_events_in_one_step():
    """50 ms steps over the issue's step: steps with two and three mode changes, each located and crossed, and
    one (into t = 1.1 s) whose damping goes into compression and back to rebound between its ends."""
    params = QuarterCarParameters(**{k: v for k, v in ISSUE_SETS.items() if k != "amplitude"})
    time_step, samples = 5e-2, 40
    roads = np.where(np.arange(samples) >= 10, 0.15, 0.0)
    car = NonlinearQuarterCar(params, time_step)
    states, events = [car.physical_state], []
    for road in roads[1:]:
        car.step(0.0, road)
        states.append(car.physical_state)
        events.append(len(car.last_events))
    expected = reference(quarter(**ISSUE_CAR), roads[:, None], np.zeros((samples, 1)), time_step).states
    assert np.max(np.abs(expected - np.array(states))) < 1e-7
    assert max(events) >= 3 and events.count(2) >= 1


def test_off_by_default_the_linear_model_bit_for_bit():
    assert isinstance(QuarterCarPlant(QuarterCarParameters(), 1e-3).car, QuarterCar)
    assert isinstance(QuarterCarPlant(QuarterCarParameters(tire_lift_off=True), 1e-3).car, NonlinearQuarterCar)
    assert not QuarterCarParameters(suspension_damping_rebound=1200.0).nonlinear  # the same damping both ways
    assert QuarterCarParameters().bump_stop_clearance == math.inf


def test_a_live_change_switches_the_integrator_and_carries_the_state():
    plant = QuarterCarPlant(QuarterCarParameters(), 1e-3)
    linear = QuarterCar(QuarterCarParameters())
    for k in range(300):
        road = 0.02 * math.sin(2 * math.pi * 2.0 * k * 1e-3)
        plant.step([50.0], [road])
        linear.step(50.0, road)
        if k == 100:
            plant.set_parameters(QuarterCarParameters(tire_lift_off=True, bump_stop_clearance=0.2))
            assert isinstance(plant.car, NonlinearQuarterCar)
        if k == 200:
            plant.set_parameters(QuarterCarParameters())
            assert isinstance(plant.car, QuarterCar)
    # in contact and off the stops throughout: the linear model's trajectory, across both switches
    assert np.max(np.abs(np.array(plant.car.physical_state) - linear.physical_state)) < 1e-12
    assert plant.car.road_height == linear.road_height and plant.car.applied_force == 50.0


def test_in_contact_and_off_the_stops_it_is_the_linear_model():
    linear, corner = QuarterCar(QuarterCarParameters()), NonlinearQuarterCar(QuarterCarParameters(
        tire_lift_off=True, bump_stop_clearance=0.2, rebound_stop_clearance=0.2))
    for k in range(3000):
        road = 0.01 * math.sin(2 * math.pi * 1.5 * k * 1e-3)
        linear.step(100.0, road)
        corner.step(100.0, road)
    assert np.max(np.abs(np.array(linear.physical_state) - corner.physical_state)) < 1e-12
    assert corner.last_events == []
