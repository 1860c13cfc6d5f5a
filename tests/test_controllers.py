"""The new controllers and the hardware-realism options through the real nodes (2 s lockstep), composed in
this process, and once as separate processes: each run must equal the offline loop with the same options to
1e-9."""
import numpy as np
import pytest

from quartercar_analysis.offline import run_offline
from quartercar_analysis.recording_metrics import load_run
from quartercar_controller.lqr import LqrController
from quartercar_controller.pid import PidController
from quartercar_controller.skyhook import GroundhookController, GroundhookSettings, HybridController, SkyhookController
from quartercar_plant.actuator import ActuatorSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.sensors import SensorSettings
from quartercar_plant.stepping import LoopSettings
from quartercar_scenario.scenario import Scenario
from road_profile.roads import make_road

REALISM = {"actuator_time_constant": 1.0 / 60.0, "actuator_rate_limit": 1.0e5, "sensor_delay_steps": 2,
           "sensor_position_noise_std": 5e-4, "sensor_velocity_noise_std": 5e-3, "sensor_acceleration_noise_std": 0.05,
           "sensor_seed": 7}

CASES = {
    "skyhook": ("bump", {}, lambda p: SkyhookController(), 0.0),
    "groundhook semi-active": ("sine", {"semi_active": True},
                               lambda p: GroundhookController(GroundhookSettings(semi_active=True)), 0.0),
    "hybrid": ("step", {}, lambda p: HybridController(), 0.0),
    "lqr, realistic hardware, 200 Hz, other plant": (
        "step", {**REALISM, "control_period": 0.005, "sprung_mass": 250.0, "tire_stiffness": 150000.0},
        lambda p: LqrController(p, 0.005), 0.005),
    "pid, lagged actuator, 200 Hz": ("step", {"actuator_time_constant": 1.0 / 60.0, "control_period": 0.005},
                                     lambda p: PidController(time_step=0.005), 0.005),
}


def pick(cls, sets):
    return cls(**{k: v for k, v in sets.items() if k in cls.names()})


# Across processes once, on the case that needs the most: road pairing, truth topic, a second controller rate.
ACROSS_PROCESSES = "lqr, realistic hardware, 200 Hz, other plant"


@pytest.mark.parametrize("case,processes", [(c, False) for c in CASES] + [(ACROSS_PROCESSES, True)])
def test_node_run_equals_the_offline_loop(runner, inprocess_runner, tmp_path, case, processes):
    profile, sets, make, period = CASES[case]
    preset = case.split(",")[0].split(" ")[0]
    result = (runner if processes else inprocess_runner).run(
        Scenario(profile=profile, controller=preset, duration=2.0, sets=sets), str(tmp_path / "run.mcap"))
    assert result.status == "finished"
    assert result.plant_summary["controller_timeouts"] == 0
    run = load_run(result.output)
    params = pick(QuarterCarParameters, sets)
    assert run.params == params
    ref = run_offline(params, make_road(profile), make(params), 2.0, control_period=period,
                      actuator=pick(ActuatorSettings, sets), sensors=pick(SensorSettings, sets),
                      actuator_force_limit=LoopSettings().actuator_force_limit)
    t = run.trajectory
    assert t.time_s.size == 2000
    for name in ("body_displacement_m", "wheel_displacement_m", "body_velocity_mps", "wheel_velocity_mps",
                 "body_acceleration_mps2", "force_n"):
        assert np.max(np.abs(getattr(t, name) - getattr(ref, name))) < 1e-9, name
    assert np.max(np.abs(ref.force_n)) > 10.0  # the controller acted
    realistic = pick(SensorSettings, sets).active or pick(ActuatorSettings, sets).active
    assert (run.message_counts.get("/plant/true_joint_states", 0) == 2000) == realistic
    if realistic:  # the published state was the sensors' view, the readback the accepted command
        np.testing.assert_allclose(t.command_n[:-1], ref.command_n[:-1], rtol=0, atol=1e-9)
