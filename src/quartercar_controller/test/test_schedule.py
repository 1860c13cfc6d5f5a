"""A controller slower than the plant: the update grid, the zero-order hold, and the offline loop's options."""
import numpy as np
import pytest

from quartercar_analysis.offline import run_offline
from quartercar_controller.lqr import LqrController
from quartercar_controller.schedule import ControlSchedule
from quartercar_controller.skyhook import SkyhookController, SkyhookSettings
from quartercar_plant.model import QuarterCarParameters
from quartercar_plant.sensors import SensorSettings
from road_profile.roads import make_road

MS = 1_000_000  # ns


def due_steps(period, steps=12, start_ns=0):
    schedule = ControlSchedule(period)
    return [k for k in range(steps) if schedule.due(start_ns + k * MS)]


def test_every_state_without_a_period():
    assert due_steps(0.0) == list(range(12))


def test_a_multiple_of_the_step_updates_every_nth_state():
    assert due_steps(0.005) == [0, 5, 10]
    assert due_steps(0.005, start_ns=1_700_000_000_123_456_789) == [0, 5, 10]  # realtime stamps: from the first


def test_a_period_off_the_grid_keeps_its_mean_rate():
    assert due_steps(0.0025) == [0, 3, 5, 8, 10]           # first step at or after 0, 2.5, 5, 7.5, 10 ms
    assert len(due_steps(0.0025, steps=1000)) == 400       # 400 Hz on average, no drift


@pytest.mark.parametrize("value", [-0.001, float("nan"), "fast", True])
def test_bad_periods_are_refused(value):
    with pytest.raises(ValueError, match="control_period must be a finite number >= 0 s"):
        ControlSchedule(value)


def test_offline_loop_holds_the_force_between_updates():
    params, road = QuarterCarParameters(), make_road("sine")
    run = run_offline(params, road, SkyhookController(), 1.0, control_period=0.005)
    blocks = run.command_n.reshape(-1, 5)
    assert np.all(blocks == blocks[:, :1])                                  # held for 5 steps
    np.testing.assert_allclose(blocks[:, 0], -4000.0 * run.body_velocity_mps[::5], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(run.force_n[1:], run.command_n[:-1])      # the plant applied what was held


def test_lqr_at_200_hz_matches_its_5_ms_design_model():
    """Sampled every 5th plant step on a constant road, the 1 kHz plant under the held force must obey the
    design's own z[j+1] = phi z[j] + gamma F[j] at 5 ms: the hold, the grid and the design agree."""
    params, road = QuarterCarParameters(), make_road("step")
    lqr = LqrController(params, 0.005)
    run = run_offline(params, road, lqr, 3.0, control_period=0.005)
    z = np.c_[run.body_displacement_m - run.wheel_displacement_m, run.body_velocity_mps,
              run.wheel_displacement_m - run.road_m, run.wheel_velocity_mps][::5]
    f = run.command_n[::5]
    after = slice(101, None)  # from t = 0.505 s: the road is constant after its step at 0.5 s
    predicted = z[after][:-1] @ lqr.design.phi.T + np.outer(f[after][:-1], lqr.design.gamma[:, 0])
    np.testing.assert_allclose(z[after][1:], predicted, rtol=0, atol=1e-12)
    np.testing.assert_allclose(f, [lqr.update(*row) for row in z], rtol=0, atol=1e-9)
    assert abs(run.body_displacement_m[-1] - 0.05) < 1e-3   # stable: settled on the new road height


def test_offline_controller_sees_the_delayed_state():
    params, road = QuarterCarParameters(), make_road("sine")
    run = run_offline(params, road, SkyhookController(SkyhookSettings(sky_damping=3000.0)), 1.0,
                      sensors=SensorSettings(sensor_delay_steps=3))
    np.testing.assert_allclose(run.command_n[3:], -3000.0 * run.body_velocity_mps[:-3], rtol=0, atol=1e-12)
    assert np.all(run.command_n[:4] == run.command_n[0])
