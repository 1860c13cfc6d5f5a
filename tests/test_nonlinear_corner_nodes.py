"""The nonlinear corner through the nodes (the inprocess engine: every node, lockstep) gives the offline engine's
numbers: the issue's run, and a half car against the offline vehicle loop."""
import numpy as np
import pytest
from test_nonlinear_corner import ISSUE_SETS

import quartercar
from quartercar_analysis.vehicle_offline import run_vehicle_offline
from quartercar_plant.vehicles import VehicleParameters
from quartercar_scenario.offline import controller_for
from road_profile.roads import make_road

CORNER_KEYS = ("airborne_time_s", "peak_tire_force_n", "peak_bump_stop_force_n", "bump_stop_contacts",
               "peak_rebound_stop_force_n", "rebound_stop_contacts")


def test_the_issue_run_through_the_nodes_gives_the_same_numbers():
    offline = quartercar.simulate(profile="step", controller="passive", duration=2.0, engine="offline", set=ISSUE_SETS)
    nodes = quartercar.simulate(profile="step", controller="passive", duration=2.0, engine="inprocess",
                                set=ISSUE_SETS)
    assert nodes.metrics["status"] == "finished" and nodes.parameters["plant"]["tire_lift_off"] is True
    for name in ("body", "wheel", "road"):
        np.testing.assert_allclose(getattr(nodes, name), getattr(offline, name), rtol=0, atol=1e-9, err_msg=name)
    assert offline.metrics["airborne_time_s"] > 0.1 and offline.metrics["bump_stop_contacts"] >= 1
    for key in CORNER_KEYS:
        assert nodes.metrics[key] == pytest.approx(offline.metrics[key], abs=1e-9), key


def test_a_half_car_through_the_nodes_is_the_offline_vehicle_loop():
    sets = {"model": "half", "amplitude": 0.15, "front_tire_lift_off": True, "rear_tire_lift_off": True,
            "front_bump_stop_clearance": 0.04, "rear_rebound_stop_clearance": 0.05,
            "front_suspension_damping_rebound": 700.0}
    nodes = quartercar.simulate(profile="step", controller="passive", duration=1.0, engine="inprocess", set=sets)
    params = VehicleParameters(**{k: v for k, v in sets.items() if k in VehicleParameters.names()})
    offline = run_vehicle_offline("half", params, [make_road("step", amplitude=0.15)],
                                  [controller_for("passive", {})] * 2, 1.0)
    vehicle = nodes.data.vehicle
    np.testing.assert_allclose(vehicle.wheel_displacement_m, offline.wheel_displacement_m, rtol=0, atol=1e-9)
    np.testing.assert_allclose(vehicle.body_position, offline.body_position, rtol=0, atol=1e-9)
    assert nodes.metrics["front_airborne_time_s"] > 0 and nodes.metrics["airborne_time_s"] >= max(
        nodes.metrics["front_airborne_time_s"], nodes.metrics["rear_airborne_time_s"])
