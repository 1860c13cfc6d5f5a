"""The actuator model: the lag's step response against 1 - exp(-t/tau), the rate and force limits."""
import math

import numpy as np
import pytest
import scipy.signal

from quartercar_analysis.offline import run_offline
from quartercar_controller.passive import PassiveController, PassiveSettings
from quartercar_plant.actuator import Actuator, ActuatorSettings
from quartercar_plant.model import QuarterCarParameters, physical_state_space
from road_profile.roads import make_road

TAU = 1.0 / 60.0  # the MathWorks active-suspension example's 1/(s/60 + 1)


def test_off_by_default_passes_the_command_unchanged():
    actuator = Actuator(time_step=1e-3)
    assert not actuator.settings.active
    for command in (0.0, 1234.5678, -1e-300, 19999.0):
        assert actuator.step(command) == command


def test_lag_step_response_is_one_minus_exp():
    dt = 1e-3
    actuator = Actuator(ActuatorSettings(actuator_time_constant=TAU), dt)
    k = np.arange(1, 201)
    means, ends = [], []
    for _ in k:
        means.append(actuator.step(1.0))
        ends.append(actuator.force)
    np.testing.assert_allclose(ends, 1.0 - np.exp(-k * dt / TAU), rtol=0, atol=1e-12)   # f(t_k) exactly
    # the force handed to the plant is the mean of f over the step: (1/dt) * integral of 1 - exp(-t/tau)
    exact_mean = 1.0 - TAU / dt * (np.exp(-(k - 1) * dt / TAU) - np.exp(-k * dt / TAU))
    np.testing.assert_allclose(means, exact_mean, rtol=0, atol=1e-12)
    assert ends[16] == pytest.approx(1.0 - math.exp(-17 / 16.6667), abs=1e-4)  # 63 % near t = tau


def test_plant_with_a_lagged_actuator_follows_the_continuous_augmented_model():
    """Body under a 1000 N command from t = 0 through the lag: the loop (mean force held per step, exact
    plant) against lsim of the continuous plant augmented with tau f' = u - f."""
    params = QuarterCarParameters()
    run = run_offline(params, make_road("step", amplitude=0.0),
                      PassiveController(PassiveSettings(1000.0)), 1.0,
                      actuator=ActuatorSettings(actuator_time_constant=TAU))
    a, b, _, _ = physical_state_space(params)
    aug = np.zeros((5, 5))
    aug[:4, :4], aug[:4, 4], aug[4, 4] = a, b[:, 0], -1.0 / TAU
    bu = np.zeros((5, 1))
    bu[4, 0] = 1.0 / TAU
    _, y, _ = scipy.signal.lsim((aug, bu, np.eye(5), np.zeros((5, 1))), np.full(run.time_s.size, 1000.0), run.time_s)
    # measured: 2.0e-7 m on a 60 mm response (the mean force is held, the lag's shape within the step is not);
    # holding f at the start or the end of the step instead misses by 1.5e-4 m
    assert np.max(np.abs(run.body_displacement_m - y[:, 0])) < 1e-5 * np.max(np.abs(y[:, 0]))
    assert np.max(y[:, 0]) > 0.05  # it did move: 1000 N / ks = 56 mm


def test_rate_limit_ramps_and_the_plant_gets_the_midpoint():
    actuator = Actuator(ActuatorSettings(actuator_rate_limit=1e4), 1e-3)  # 10 N per step
    means = [actuator.step(1000.0) for _ in range(120)]
    np.testing.assert_allclose(means[:100], 10.0 * np.arange(100) + 5.0, rtol=0, atol=1e-9)
    assert actuator.force == 1000.0 and means[-1] == 1000.0
    actuator.reset()
    assert actuator.step(4.0) == pytest.approx(4.0 - 4.0 * 0.4 / 2.0)  # reaches 4 N after 0.4 ms, then holds


def test_rate_limit_with_the_lag_bounds_the_change_per_step():
    actuator = Actuator(ActuatorSettings(actuator_time_constant=TAU, actuator_rate_limit=2e4), 1e-3)
    previous = 0.0
    for command in [3000.0] * 50 + [-3000.0] * 50:
        actuator.step(command)
        assert abs(actuator.force - previous) <= 20.0 + 1e-9
        previous = actuator.force


def test_force_limit_clamps():
    actuator = Actuator(ActuatorSettings(actuator_time_constant=TAU), 1e-3, force_limit=500.0)
    for _ in range(500):
        mean = actuator.step(5000.0)
    assert actuator.force == 500.0 and mean == 500.0


@pytest.mark.parametrize("changes,message", [
    ({"actuator_time_constant": -0.01}, "actuator_time_constant must be a finite number >= 0"),
    ({"actuator_rate_limit": float("inf")}, "actuator_rate_limit must be a finite number >= 0"),
    ({"actuator_time_constant": "fast"}, "actuator_time_constant must be a finite number >= 0"),
])
def test_bad_settings_are_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        ActuatorSettings(**changes)
