"""A half or full car's model-based controllers (the LQR, the LQ preview, the MPC: those that declare the quarter car's
parameters) each design on their own corner's quarter car by default, from the plant's vehicle values; a --params
section for a corner's node (or /**) still wins. Through the nodes: composed engine, lockstep."""
import json

import numpy as np
import pytest

from quartercar_analysis.recording_metrics import load_run, metrics_of
from quartercar_analysis.run import run_of
from quartercar_scenario.scenario import Scenario

# The Baja car's corners, per wheel (VehicleParameters' defaults: 207 kg of body, a = 0.816 m, b = 0.962 m): a wheel
# carries its axle's static share of half the body, Mb/2 b/L at the front and Mb/2 a/L at the rear.
BAJA_CORNERS = {
    "front": {"sprung_mass": 0.5 * 207.0 * 0.962 / 1.778, "unsprung_mass": 15.0, "suspension_stiffness": 4800.0,
              "suspension_damping": 300.0, "tire_stiffness": 50000.0, "tire_damping": 100.0},
    "rear": {"sprung_mass": 0.5 * 207.0 * 0.816 / 1.778, "unsprung_mass": 15.0, "suspension_stiffness": 7600.0,
             "suspension_damping": 350.0, "tire_stiffness": 50000.0, "tire_damping": 100.0}}


def half_car_mpc(runner, tmp_path, duration: float, sections: dict | None = None) -> str:
    """A half car's MPC over a 5 cm bump: its recording. sections: a --params file's, by node name."""
    params = tmp_path / "sections.yaml"
    params.write_text(json.dumps({node: {"ros__parameters": values} for node, values in (sections or {}).items()}))
    scenario = Scenario(profile="bump", controller="mpc", duration=duration, sets={"model": "half"},
                        params_files=[str(params)] if sections else [])
    result = runner.run(scenario, str(tmp_path / "half.mcap"), composed=True)
    assert result.status == "finished"
    return result.output


def recorded_parameters(recording: str) -> dict:
    """Every node's parameters as the run recorded them from the nodes, by node name."""
    return run_of(load_run(recording)).parameters


def model_of(values: dict, corner: str) -> dict:
    return {name: values[name] for name in BAJA_CORNERS[corner]}


@pytest.fixture(scope="module")
def default_run(runner, tmp_path_factory):
    return half_car_mpc(runner, tmp_path_factory.mktemp("default"), 1.0)


def test_each_corners_mpc_designs_on_its_corners_quarter_car_by_default(default_run):
    nodes = recorded_parameters(default_run)
    for corner, model in BAJA_CORNERS.items():
        assert model_of(nodes[f"mpc_controller_{corner}"], corner) == pytest.approx(model, rel=1e-12)


def test_a_half_car_mpc_on_its_corners_models_stays_far_from_its_force_limit(default_run):
    """Nothing to saturate on a 5 cm bump for a controller designed on the car it drives (on the controller's own
    defaults, a 300 kg quarter car, both corners sit at the 10 kN limit and the car diverges)."""
    run = load_run(default_run)
    limit = recorded_parameters(default_run)["mpc_controller_front"]["output_limit"]
    assert limit == 10000.0
    assert np.max(np.abs(run.vehicle.force_n)) < 0.2 * limit
    assert metrics_of(run)["control_cost"] < 0.5


def test_a_params_section_for_a_corners_node_wins_over_its_corners_model(runner, tmp_path):
    recording = half_car_mpc(runner, tmp_path, 0.2, {"mpc_controller_rear": {"sprung_mass": 60.0,
                                                                             "suspension_damping": 400.0}})
    nodes = recorded_parameters(recording)
    assert model_of(nodes["mpc_controller_front"], "front") == pytest.approx(BAJA_CORNERS["front"], rel=1e-12)
    assert model_of(nodes["mpc_controller_rear"], "rear") == pytest.approx(
        {**BAJA_CORNERS["rear"], "sprung_mass": 60.0, "suspension_damping": 400.0}, rel=1e-12)


def test_a_corners_model_follows_the_plants_vehicle_values_and_yields_to_the_runs_own(tmp_path):
    """The plant's values (--set, its --params section) make the corners' models; a /** section is the node's own."""
    params = tmp_path / "sections.yaml"
    params.write_text(json.dumps({"plant": {"ros__parameters": {"rear_tire_stiffness": 60000.0}},
                                  "/**": {"ros__parameters": {"tire_damping": 50.0}}}))
    scenario = Scenario(controller="lqr", sets={"model": "full", "front_unsprung_mass": 20.0},
                        params_files=[str(params)])
    front, rear = (scenario.controller_spec("lqr", {}, corner).parameters for corner in ("front_right", "rear_left"))
    assert front["unsprung_mass"] == 20.0 and front["tire_stiffness"] == 50000.0
    assert rear["unsprung_mass"] == 15.0 and rear["tire_stiffness"] == 60000.0
    assert "tire_damping" not in front and "tire_damping" not in rear   # the node reads the file's
    offline = scenario.controller_values("lqr", "rear_left")            # what an engine without nodes applies
    assert offline["tire_damping"] == 50.0
    assert offline["sprung_mass"] == pytest.approx(BAJA_CORNERS["rear"]["sprung_mass"], rel=1e-12)
    assert "sprung_mass" not in Scenario(controller="pid", sets={"model": "half"}).controller_spec(
        "pid", {}, "front").parameters   # a controller without a model gets none
    assert "sprung_mass" not in Scenario(controller="lqr").controller_spec("lqr", {}).parameters  # --set reaches both


def test_a_half_cars_control_cost_is_its_front_mpcs_own_weighted_sum(default_run):
    """control_cost of a half car: the mean over the run of the cost its front corner's MPC minimizes, with that
    node's own weights (written out here: the body's acceleration from the corner's spring, damper and force)."""
    run = load_run(default_run)
    weights = recorded_parameters(default_run)["mpc_controller_front"]
    corner, t = BAJA_CORNERS["front"], run.trajectory
    travel, travel_rate = t.body_displacement_m - t.wheel_displacement_m, t.body_velocity_mps - t.wheel_velocity_mps
    acceleration = (-corner["suspension_stiffness"] * travel - corner["suspension_damping"] * travel_rate
                    + t.force_n) / corner["sprung_mass"]
    cost = (weights["body_acceleration_weight"] * acceleration ** 2 + weights["suspension_travel_weight"] * travel ** 2
            + weights["body_velocity_weight"] * t.body_velocity_mps ** 2
            + weights["tire_deflection_weight"] * (t.wheel_displacement_m - t.road_m) ** 2
            + weights["wheel_velocity_weight"] * t.wheel_velocity_mps ** 2 + weights["force_weight"] * t.force_n ** 2)
    assert weights["tire_deflection_weight"] != 1e4  # the MPC's own, not the LQR's default
    assert metrics_of(run)["control_cost"] == pytest.approx(float(np.mean(cost)), rel=1e-9)
